"""The receding-horizon baseline beside the SLIP planner, on the same starts (issue: the SLIP
planner as a tool, "baselines a reviewer would accept").

The starts, goal, grounds and disturbances are ``planner_monte_carlo.py --hopper slip``'s (the
same seed draws the same starts): the goal (10.55, 1.6, 1.0) on ``rough``; ideal, wind 0.02 N,
and the sensed map (the planners are told ``rough_sensed``, the hopper runs on ``rough``);
starts from the SLIP's global domain and from the box ``x`` in [0, 4] m. Each start is run by
the SLIP planner (its policies, order and recovery) and by the receding horizon
(``slipopt.planning.baselines.receding``: a two-step lookahead over foothold candidates with
the deadbeat, no precomputed policies), both reactive. Prints, per condition and sampler, the
success rates with 95 % Wilson intervals, the failures by cause and the decision times (median,
99th percentile) of each.

    python benchmarks/receding_baseline.py [--n 80] [--seed 1] [--out FILE.md]

A receding-horizon decision is a few hundred deadbeat solves (about 0.5 s on a 2-core machine),
so ``--n`` is smaller than the Monte-Carlo's: 80 starts per row take about 45 minutes.
"""

import argparse
import time

import numpy as np

from slipopt.planning.baselines.receding import RecedingHorizon
from slipopt.planning.core.executor import Disturbance
from slipopt.planning.core.montecarlo import run_many, sample_box, sample_starts, wilson
from slipopt.planning.planner import Planner

GOAL = (10.55, 1.6, 1.0)
BOX_X = (0.0, 4.0)


def _rate(t):
    lo, hi = wilson(t.reached, t.n)
    return f"{t.reached / t.n:.1%} ({lo:.1%}-{hi:.1%})"


def _fails(t):
    return ", ".join(f"{k.split('/')[1]} {v}" for k, v in sorted(t.outcomes.items())
                     if not k.startswith("reached")) or "none"


def _times(t):
    d = 1e3 * np.asarray(t.decision_times)
    return f"{np.median(d):.3g} / {np.percentile(d, 99):.3g}" if d.size else "-"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=80, help="starts per condition and sampler")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="also write the table as Markdown to this file")
    args = ap.parse_args()
    slip = {"rough": Planner("rough", hopper="slip"), "rough_sensed": Planner("rough_sensed", hopper="slip")}
    receding = {g: RecedingHorizon(g) for g in slip}
    lines = [f"goal {GOAL} on `rough`, {args.n} starts per condition and sampler (seed {args.seed}), "
             "the same starts for both planners, reactive", "",
             "| condition | sampler | SLIP planner (95 % interval) | its failures | its decision median / p99 [ms] "
             "| receding horizon (95 % interval) | its failures | its decision median / p99 [ms] |",
             "|---|---|---|---|---|---|---|---|"]
    t0 = time.perf_counter()
    for name, ground, wind in (("ideal", "rough", 0.0), ("wind", "rough", 0.02), ("sensed", "rough_sensed", 0.0)):
        planner, rh = slip[ground], receding[ground]
        order = planner.order(GOAL)
        world = planner.world("rough", wind)
        box = sample_box(order, planner.policies, args.n, args.seed, x=BOX_X, world=world)
        for sname, starts in (("global", sample_starts(order, planner.policies, args.n, args.seed, world)),
                              ("box", box.starts)):
            s = run_many(order, planner.policies, world, starts, "reactive", Disturbance(wind=wind), progress=True)
            r = run_many(rh.order(GOAL), rh, world, starts, "reactive", Disturbance(wind=wind), progress=True)
            lines.append(f"| {name} | {sname} | {_rate(s)} | {_fails(s)} | {_times(s)} | {_rate(r)} | "
                         f"{_fails(r)} | {_times(r)} |")
            print(lines[-1], flush=True)
    lines += ["", f"wall time {time.perf_counter() - t0:.0f} s"]
    print("\n".join(lines))
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
