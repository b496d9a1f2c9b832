"""Global domain and goal coverage on the rough ground (Figs. 6.4 to 6.6).

* ``fig6_4_domain_3d.png``: the global domain ``D_g`` (union of the ordered policies'
  domains) as points in (x, y, vx) — the thesis's depth axis is the apex speed;
* ``fig6_5_6_slices.png``: slices of ``D_g`` (green) and of the goal coverage
  ``G_g = D_g & union of goal sets`` (red) at apex speeds -1, 0 and 1 m/s (Fig. 6.5 is the
  1 m/s slice).

With ``--hopper slip``, the same for the SLIP hopper and its goal ``(10.55, 1.6, 1.0)``:
``slip_domain_3d.png`` and ``slip_global_domain.png``, slices at -1.25, 0.75, 1.25 and
1.75 m/s (the SLIP's bands start at 0.5 m/s: a slice at rest would be empty).

    python examples/planning_coverage.py [--hopper ball|slip] [--out docs/planning]
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from slipopt.layouts import APEX
from slipopt.planning.core.figures import coverage_figure
from slipopt.planning.core.montecarlo import sample_starts
from slipopt.planning.planner import Planner

#: per hopper: the goal, the speeds of the slices and the figures' names
CASES = {"ball": ((10.6, 1.7, 0.0), (-1.0, 0.0, 1.0), "fig6_5_6_slices.png", "fig6_4_domain_3d.png"),
         "slip": ((10.55, 1.6, 1.0), (-1.25, 0.75, 1.25, 1.75), "slip_global_domain.png",
                  "slip_domain_3d.png")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/planning")
    ap.add_argument("--points", type=int, default=6000, help="points of the 3-D view")
    ap.add_argument("--hopper", default="ball", choices=tuple(CASES))
    args = ap.parse_args()
    goal, speeds, slices, view = CASES[args.hopper]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    planner = Planner("rough", hopper=args.hopper)
    order = planner.order(goal)
    pol = planner.policies
    coverage_figure(out / slices, pol, order, speeds=speeds)
    X = sample_starts(order, pol, args.points, seed=6)
    c = APEX.columns(X)
    fig = plt.figure(figsize=(11, 5))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(c["x"], c["vx"], c["y"], c=c["vx"], cmap="coolwarm", s=2, alpha=0.5)
    for s in pol.terrain.segments:
        ax.plot([s.x0, s.x1], [0, 0], [s.height] * 2, color="k" if s.foothold else "0.6")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("vx [m/s]")
    ax.set_zlabel("y [m]")
    ax.set_title(f"{args.hopper} hopper, global domain D_g for the goal {goal}: {len(order)} ordered "
                 f"policies of {pol.size}, {args.points} points drawn from it")
    fig.tight_layout()
    fig.savefig(out / view, dpi=100)
    print(f"{len(order)} of {pol.size} policies ordered; figures in {out}")


if __name__ == "__main__":
    main()
