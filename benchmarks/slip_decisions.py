"""The SLIP planner's reactive decision times, alone on the machine: for a few goals (running,
backward, a stop), starts drawn from the ordered domains (the global sampler, seeded), runs in
still air and in a 0.02 N wind, with and without the recovery step; the decision times
(median, 95th and 99th percentile, largest) by what decided (a policy, a stop's last stance or
hold, a recovery), each goal and wind run once before it is timed. A decision is the domain
test, the deadbeat solve and its exact checks; the stride itself (the world's exact step) is
not in it. Run it with nothing else on the cores:
the figures under load are two to three times these.

    python benchmarks/slip_decisions.py [--terrain rough] [--goal X,Y,VX ...] [--n 30] [--seed 3]
"""

import argparse
from collections import defaultdict

import numpy as np

from slipopt.planning.core.executor import Disturbance, run_reactive
from slipopt.planning.core.montecarlo import sample_starts
from slipopt.planning.planner import Planner

#: a running, a backward and a stop goal of ``rough``'s random draw (docs/planning.md)
GOALS = ("5.698,2.675,1.35", "6.983,2.875,-1.85", "5.863,2.725,0")


def kind(name: str) -> str:
    return name if name in ("stop", "recovery") else "policy"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--terrain", default="rough")
    ap.add_argument("--goal", nargs="+", default=list(GOALS))
    ap.add_argument("--n", type=int, default=30, help="starts per goal and condition")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    planner = Planner(args.terrain, hopper="slip")
    print("| goal | wind [N] | recovery | decided by | decisions | median [ms] | p95 | p99 | largest |")
    print("|---|---|---|---|---|---|---|---|---|")
    every = defaultdict(list)
    for text in args.goal:
        goal = tuple(float(v) for v in text.split(","))
        order = planner.order(goal)
        starts = sample_starts(order, planner.policies, args.n, args.seed, planner.world(args.terrain))
        for wind in (0.0, 0.02):
            world = planner.world(args.terrain, wind)
            # once first, not timed: the first call of each compiled function loads it
            run_reactive(order, planner.policies, world, starts[0], Disturbance(wind=wind))
            for recover in (False, True):
                runs = [run_reactive(order, planner.policies, world, s, Disturbance(wind=wind), recover=recover)
                        for s in starts]
                by = defaultdict(list)
                for r in runs:
                    for name, t in zip(r.policies, r.decision_times, strict=False):
                        by[kind(name)].append(1e3 * t)
                for k, t in sorted(by.items()):
                    every[(recover, k)] += t
                    print(f"| {goal} | {wind:g} | {'with' if recover else 'without'} | {k} | {len(t)} | "
                          f"{np.median(t):.2f} | {np.percentile(t, 95):.2f} | {np.percentile(t, 99):.2f} | "
                          f"{max(t):.1f} |")
    print()
    for (recover, k), t in sorted(every.items()):
        print(f"all goals, {'with' if recover else 'without'} recovery, {k}: {len(t)} decisions, median "
              f"{np.median(t):.2f} ms, p99 {np.percentile(t, 99):.2f} ms, largest {max(t):.1f} ms")
    plain = every[(False, "policy")]
    print(f"policies' decisions of the runs without recovery: p99 {np.percentile(plain, 99):.2f} ms (goal <= 5 ms)")


if __name__ == "__main__":
    main()
