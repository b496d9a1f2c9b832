"""Robustness and speed of the chapter-6 planner, measured (issue: reactive footstep planning).

Start states drawn from the global domain of the rough ground (seeded), one goal (Fig. 6.7's),
three conditions, each run reactive and open-loop:

* ideal: the planner's ground is the actual one, no wind;
* wind: a constant 0.02 N to the east (Fig. 6.8);
* sensed: the planner is told ``rough_sensed`` (off by up to 0.1 m) and the ball runs on
  ``rough`` (Fig. 6.9).

Prints success rates with 95 % Wilson intervals and the failure classes, then the times: the
960-policy graph build and the ordering (medians of repeated runs, side by side), and the
median reactive decision (inclusion test and deadbeat control) over every apex of the runs.

    python benchmarks/planner_monte_carlo.py [--n 1000] [--seed 1] [--out FILE.md]
"""

import argparse

import numpy as np
from bench_exact import median_time  # this folder's timing helper (a warm-up, then the median)

from slipopt.planning.executor import BallWorld, Disturbance
from slipopt.planning.graph import PreparesGraph, plan
from slipopt.planning.montecarlo import run_many, sample_starts
from slipopt.planning.planner import Planner

GOAL = (10.6, 1.7, 0.0)
GOALS = {"ideal": 1.0, "wind": 0.95, "sensed": 0.95}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000, help="start states per condition (>= 500)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="also write the tables as Markdown to this file")
    args = ap.parse_args()
    ideal = Planner("rough")
    sensed = Planner("rough_sensed")
    conditions = [("ideal", ideal, 0.0), ("wind", ideal, 0.02), ("sensed", sensed, 0.0)]
    lines = [f"{args.n} starts per condition from the global domain (seed {args.seed}), goal "
             f"{GOAL}, ground `rough`", "",
             "| condition | reactive | 95 % interval | open loop | 95 % interval | goal | "
             "reactive failures | open-loop failures |",
             "|---|---|---|---|---|---|---|---|"]
    decisions = []
    for name, planner, wind in conditions:
        order = planner.order(GOAL)
        world = BallWorld("rough", planner.params, wind)
        starts = sample_starts(order, planner.policies, args.n, args.seed, world)
        r = run_many(order, planner.policies, world, starts, "reactive",
                     Disturbance(wind=wind), progress=True)
        o = run_many(order, planner.policies, world, starts, "open_loop", progress=True)
        decisions += r.decision_times

        def fails(t):
            return ", ".join(f"{k} {v}" for k, v in sorted(t.outcomes.items())
                             if not k.startswith("reached")) or "none"

        ok = "met" if r.rate >= GOALS[name] else "MISSED"
        lines.append(f"| {name} | {r.rate:.1%} | {r.interval[0]:.1%}-{r.interval[1]:.1%} | "
                     f"{o.rate:.1%} | {o.interval[0]:.1%}-{o.interval[1]:.1%} | "
                     f">= {GOALS[name]:.0%} {ok} | {fails(r)} | {fails(o)} |")
        print(lines[-1], flush=True)
    pol = ideal.policies
    build = median_time(lambda: PreparesGraph.build(pol), 3)
    order_t = median_time(lambda: plan(ideal.graph, GOAL), 5)
    dec = float(np.median(decisions))
    lines += ["", "| time (2-core machine) | median | goal |", "|---|---|---|",
              f"| prepares graph, {pol.size} policies, {ideal.graph.size} edges | "
              f"{build:.2f} s | <= 5 s |",
              f"| ordering (Table 6.2), {len(plan(ideal.graph, GOAL))} policies ordered | "
              f"{order_t * 1e3:.0f} ms | <= 500 ms |",
              f"| reactive decision, {len(decisions)} apexes | {dec * 1e3:.2f} ms | <= 1 ms |",
              "", f"graph build / ordering: {build / order_t:.0f}x"]
    print("\n".join(lines[-7:]))
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
