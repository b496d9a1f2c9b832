"""Robustness and speed of the chapter-6 planner, measured (issues: reactive footstep planning,
and the planning core's "robust wherever the run starts").

One goal (Fig. 6.7's) on the rough ground, three conditions, each run reactive and open-loop
from the same starts:

* ideal: the planner's ground is the actual one, no wind;
* wind: a constant 0.02 N to the east (Fig. 6.8);
* sensed: the planner is told ``rough_sensed`` (off by up to 0.1 m) and the ball runs on
  ``rough`` (Fig. 6.9).

Starts are drawn two ways (seeded): ``global``, uniformly from the global domain (the union
of the ordered policies' domains); ``box``, uniformly over ``x`` in [0, 4] m, the apex heights
and the speeds of the policies, keeping those some ordered policy can act from (the count
dropped is printed). Prints success rates with 95 % Wilson intervals and the failures, per
1 m band of start position, the mean strides of the runs that reached the goal beside the
prepares graph's shortest path from the start's policy, runs with detours (a hole crossed
twice, or a hop back over ground already left while the goal lay ahead) and, in brackets,
with forced run-ups (no ordered policy for the apex went on), and fallbacks; each stride's
prediction error (``Run.prediction_errors``: the map's, the ground's and the wind's); then
the times: the graph build and the ordering (medians of repeated runs, side by side), and the
median reactive decision.

    python benchmarks/planner_monte_carlo.py [--hopper ball|slip] [--families FILE] [--n 1000]
        [--seed 1] [--out FILE.md] [--figure FILE.png]

``--hopper slip`` runs the SLIP hopper (its policies from ``slip_hopper``, or ``--families``)
to its own goal (a SLIP cannot stop dead at a chosen point in one stride, docs/planning.md), and
also reports the fraction of the ball's global domain (states drawn from it) that the SLIP's
ordered domains cover.

``--figure`` also draws the reactive success per 0.5 m band of start position for both
samplers, with 95 % Wilson intervals (``docs/planning/success_by_start.png``).
"""

import argparse

import numpy as np
from bench_exact import median_time  # this folder's timing helper (a warm-up, then the median)

from slipopt.layouts import APEX
from slipopt.planning.core.executor import Disturbance
from slipopt.planning.core.graph import PreparesGraph, plan
from slipopt.planning.core.montecarlo import run_many, sample_box, sample_starts, wilson
from slipopt.planning.planner import Planner

#: each hopper's global goal apex
GOAL = {"ball": (10.6, 1.7, 0.0), "slip": (10.55, 1.6, 1.0)}
#: success goals: reactive, per sampler; and every 1 m band of the box sampler
GOALS = {"ball": {"ideal": 1.0, "wind": 0.95, "sensed": 0.95},
         "slip": {"ideal": 0.95, "wind": 0.95, "sensed": 0.95}}
#: the median reactive decision's goal [s]: the ball's closed form, the SLIP's deadbeat solve
DECISION = {"ball": 1e-3, "slip": 5e-3}
BAND_GOAL = 0.90
BOX_X = (0.0, 4.0)


def _rate(k, n):
    lo, hi = wilson(k, n)
    return f"{k / n:.1%} ({lo:.1%}-{hi:.1%})" if n else "-"


def _fails(t):
    return ", ".join(f"{k.split('/')[1]} {v}" for k, v in sorted(t.outcomes.items())
                     if not k.startswith("reached")) or "none"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hopper", default="ball", choices=sorted(GOAL))
    ap.add_argument("--families", help="the hopper's planning file (default its own)")
    ap.add_argument("--n", type=int, default=1000, help="start states per condition and sampler")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="also write the tables as Markdown to this file")
    ap.add_argument("--figure", help="also draw the success per band of start position here")
    args = ap.parse_args()
    GOAL_X, goals = GOAL[args.hopper], GOALS[args.hopper]
    curves = []
    import time

    t0 = time.perf_counter()
    ideal = Planner("rough", args.families, hopper=args.hopper)
    t_build = time.perf_counter() - t0
    sensed = Planner("rough_sensed", args.families, hopper=args.hopper)
    conditions = [("ideal", ideal, 0.0), ("wind", ideal, 0.02), ("sensed", sensed, 0.0)]
    # the 2012 baseline beside the SLIP: the ball's plan flown by the SLIP, same starts, goal and
    # disturbances
    base = ({"ideal": Planner("rough", hopper="ball-on-slip"), "sensed": Planner("rough_sensed", hopper="ball-on-slip")}
            if args.hopper == "slip" else {})
    base["wind"] = base.get("ideal")
    lines = [f"hopper `{args.hopper}`: {args.n} starts per condition and sampler (seed {args.seed}), "
             f"goal {GOAL_X}, ground `rough`", "",
             "| condition | sampler | reactive (95 % interval) | open loop (95 % interval) | "
             "goal | strides (shortest path) | detours (run-ups) | fallbacks | reactive failures | "
             "open-loop failures |" + (" ball-on-slip reactive (same starts) | its failures |" if base["wind"] else ""),
             "|---|---|---|---|---|---|---|---|---|---|" + ("---|---|" if base["wind"] else "")]
    bands = ["", "reactive success per 1 m band of start position (box sampler, x in "
             f"[{BOX_X[0]:g}, {BOX_X[1]:g}] m; goal >= {BAND_GOAL:.0%} in every band):", "",
             "| condition | " + " | ".join(f"{b} to {b + 1} m" for b in range(int(BOX_X[1])))
             + " |", "|---|" + "---|" * int(BOX_X[1])]
    gbands = ["", "reactive success per 1 m band of start position (global sampler):", "",
              "| condition | " + " | ".join(f"{b}-{b + 1}" for b in range(11)) + " |",
              "|---|" + "---|" * 11]
    errs = ["", "each stride's prediction error, its apex minus the apex its control was solved "
            "for (reactive runs; |x| [mm], |y| [mm], |vx| [mm/s]: median, 95th percentile, largest):",
            "", "| condition | sampler | strides | x | y | vx |", "|---|---|---|---|---|---|"]
    drops = []
    decisions = []
    first_order = {}
    for name, planner, wind in conditions:
        t1 = time.perf_counter()
        order = planner.order(GOAL_X)
        first_order.setdefault(id(planner), time.perf_counter() - t1)
        world = planner.world("rough", wind)
        box = sample_box(order, planner.policies, args.n, args.seed, x=BOX_X, world=world)
        drops.append(f"{name}: box kept {len(box.starts)} of {box.drawn} draws ({box.dropped} "
                     f"dropped: out of every ordered domain or inside the ground; box y "
                     f"{box.box[1][0]:.2f}-{box.box[1][1]:.2f} m, vx {box.box[2][0]:g} to "
                     f"{box.box[2][1]:g} m/s)")
        samplers = [("global", sample_starts(order, planner.policies, args.n, args.seed, world)),
                    ("box", box.starts)]
        for sname, starts in samplers:
            r = run_many(order, planner.policies, world, starts, "reactive",
                         Disturbance(wind=wind), progress=True, graph=planner.graph)
            o = run_many(order, planner.policies, world, starts, "open_loop", progress=True)
            decisions += r.decision_times
            e = 1e3 * np.abs(r.errors)
            errs.append(f"| {name} | {sname} | {len(e)} | " + " | ".join(
                f"{np.median(c):.3g} / {np.percentile(c, 95):.3g} / {c.max():.3g}" if len(c) else "-"
                for c in e.T) + " |")
            strides, shortest = r.mean_strides()
            ok = "met" if r.rate >= goals[name] else "MISSED"
            lines.append(f"| {name} | {sname} | {_rate(r.reached, r.n)} | {_rate(o.reached, o.n)} "
                         f"| >= {goals[name]:.0%} {ok} | {strides:.2f} ({shortest:.2f}) | "
                         f"{r.detours} ({r.run_ups}) | {r.fallbacks} | {_fails(r)} | {_fails(o)} |")
            if base["wind"]:
                bp = base[name]
                b = run_many(bp.order(GOAL_X), bp.policies, bp.world("rough", wind), starts, "reactive",
                             Disturbance(wind=wind), progress=True)
                lines[-1] += f" {_rate(b.reached, b.n)} | {_fails(b)} |"
            print(lines[-1], flush=True)
            xs = APEX.columns(starts)["x"]
            curves.append((name, sname, xs, r))
            if sname == "box":
                cells = []
                for b in range(int(BOX_X[1])):
                    k, m = r.subset((xs >= b) & (xs < b + 1))
                    mark = "" if m == 0 or k / m >= BAND_GOAL else " MISSED"
                    cells.append(f"{_rate(k, m)} n={m}{mark}")
                bands.append(f"| {name} | " + " | ".join(cells) + " |")
            else:
                cells = [f"{k / m:.0%} ({wilson(k, m)[0]:.0%}-{wilson(k, m)[1]:.0%}) n={m}"
                         if m else "-"
                         for k, m in (r.subset((xs >= b) & (xs < b + 1)) for b in range(11))]
                gbands.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += bands + gbands + errs + [""] + [f"- {d}" for d in drops]
    if args.hopper == "slip":
        lines.append(f"- {_ball_coverage(ideal, args.n, args.seed)}")
    pol = ideal.policies
    build = median_time(lambda: PreparesGraph.build(pol), 3)
    order_t = median_time(lambda: plan(ideal.graph, GOAL_X), 5)
    dec = float(np.median(decisions))
    lines += ["", "| time (2-core machine) | median | goal |", "|---|---|---|",
              f"| policies on `rough` (the first planner: templates from the cache or solved, "
              f"instances, graph) | {t_build:.1f} s | {'<= 300 s' if args.hopper == 'slip' else '-'} |",
              f"| prepares graph, {pol.size} policies, {ideal.graph.size} edges | "
              f"{build:.2f} s | <= 5 s |",
              f"| ordering (Table 6.2), {len(plan(ideal.graph, GOAL_X))} policies ordered | "
              f"{order_t * 1e3:.0f} ms | <= 500 ms |",
              f"| the first ordering for the goal (with the hopper's goal policies, then cached) | "
              f"{first_order[id(ideal)] * 1e3:.0f} ms | - |",
              f"| reactive decision (with its deadbeat solve), {len(decisions)} apexes | {dec * 1e3:.2f} ms | "
              f"<= {DECISION[args.hopper] * 1e3:g} ms |",
              "", f"graph build / ordering: {build / order_t:.0f}x"]
    print("\n".join(lines[len(lines) - len(bands) - len(gbands) - len(errs) - len(drops) - 9:]))
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    if args.figure:
        _figure(args.figure, curves, args.n)


def _ball_coverage(slip, n, seed):
    """How much of the ball planner's global domain (for its own goal) the SLIP's ordered
    domains cover: states drawn uniformly from the ball's, the fraction in some ordered SLIP
    domain."""
    from slipopt.planning.core.montecarlo import _ordered_domain

    ball = Planner("rough")
    X = sample_starts(ball.order(GOAL["ball"]), ball.policies, n, seed, ball.world())
    inside = _ordered_domain(slip.order(GOAL["slip"]), slip.policies, X, slip.world())
    k = int(inside.sum())
    lo, hi = wilson(k, n)
    return (f"the SLIP's ordered domains hold {k} of {n} states drawn from the ball planner's global "
            f"domain: {k / n:.1%} ({lo:.1%}-{hi:.1%})")


def _figure(path, curves, n):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
    for ax, sname, hi in zip(axes, ("global", "box"), (11.0, BOX_X[1]), strict=True):
        edges = np.arange(0.0, hi + 1e-9, 0.5)
        for name, s, xs, r in curves:
            if s != sname:
                continue
            k_n = [r.subset((xs >= a) & (xs < b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
            mid = 0.5 * (edges[:-1] + edges[1:])
            rate = np.array([k / m if m else np.nan for k, m in k_n])
            lo_hi = np.array([wilson(k, m) for k, m in k_n])
            ax.errorbar(mid, 100 * rate, yerr=100 * np.abs(lo_hi.T - rate), marker="o", ms=3,
                        capsize=2, label=name)
        ax.axhline(100 * BAND_GOAL, color="0.5", ls=":", lw=1)
        ax.set_xlabel("start x [m] (0.5 m bands)")
        ax.set_title(f"{sname} sampler, {n} starts per condition", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("reactive success [%]")
    axes[0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
