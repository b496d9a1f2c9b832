"""Global domain and goal coverage on the rough ground (Figs. 6.4 to 6.6).

* ``fig6_4_domain_3d.png``: the global domain ``D_g`` (union of the ordered policies'
  domains) as points in (x, y, vx) — the thesis's depth axis is the apex speed;
* ``fig6_5_6_slices.png``: slices of ``D_g`` (green) and of the goal coverage
  ``G_g = D_g & union of goal sets`` (red) at apex speeds -1, 0 and 1 m/s (Fig. 6.5 is the
  1 m/s slice).

    python examples/planning_coverage.py [--out docs/planning]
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

GOAL = (10.6, 1.7, 0.0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/planning")
    ap.add_argument("--points", type=int, default=6000, help="points of the 3-D view")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    planner = Planner("rough")
    order = planner.order(GOAL)
    pol = planner.policies
    coverage_figure(out / "fig6_5_6_slices.png", pol, order, speeds=(-1.0, 0.0, 1.0))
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
    ax.set_title(f"global domain D_g: {len(order)} ordered policies of {pol.size}, "
                 f"{args.points} points drawn from it")
    fig.tight_layout()
    fig.savefig(out / "fig6_4_domain_3d.png", dpi=100)
    print(f"{len(order)} of {pol.size} policies ordered; figures in {out}")


if __name__ == "__main__":
    main()
