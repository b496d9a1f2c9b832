"""The runs of chapter 6 (Figs. 6.7 to 6.9) on the rough ground, to the goal of Fig. 6.7.

* ``fig6_7_ideal.png``: reactive run in the ideal model (the planner's ground is the actual
  one, no wind), with the domain (green) and goal (red) slices at each apex;
* ``fig6_8_wind_open_loop.png`` and ``fig6_8_wind_reactive.png``: a 0.02 N wind to the east,
  the plan replayed blind against the reactive controller;
* ``fig6_9_sensed_open_loop.png`` and ``fig6_9_sensed_reactive.png``: the planner is told
  ``rough_sensed`` (off by up to 0.1 m, most in the first metre) while the ball runs on
  ``rough``.

    python examples/planning_runs.py [--out docs/planning] [--animate]
"""

import argparse
from pathlib import Path

from slipopt.planning.figures import animate_run, run_figure
from slipopt.planning.planner import Planner
from slipopt.terrain import Terrain

START = (0.2, 2.2, 0.0)   # Fig. 6.7: y = 0.2 m, z = 1.2 m above the virtual ground, at rest
GOAL = (10.6, 1.7, 0.0)   # y = 10.6 m, z = 0.7 m, at rest


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/planning")
    ap.add_argument("--animate", action="store_true", help="also write ideal_run.gif")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    actual = Terrain.load("rough")
    ideal = Planner(actual)
    sensed = Planner("rough_sensed")
    cases = [
        ("fig6_7_ideal", ideal, dict(), "ideal model, reactive"),
        ("fig6_8_wind_open_loop", ideal, dict(wind=0.02, open_loop=True),
         "wind 0.02 N, open loop"),
        ("fig6_8_wind_reactive", ideal, dict(wind=0.02), "wind 0.02 N, reactive"),
        ("fig6_9_sensed_open_loop", sensed, dict(open_loop=True),
         "sensed ground off by up to 0.1 m, open loop"),
        ("fig6_9_sensed_reactive", sensed, dict(), "sensed ground off by up to 0.1 m, reactive"),
    ]
    for name, planner, kw, what in cases:
        order = planner.order(GOAL)
        run = planner.run(order, START, actual, **kw)
        title = f"{what}: {run.status} ({run.reason}) after {run.steps} steps"
        run_figure(out / f"{name}.png", planner.policies, order, run, actual, title=title)
        print(f"{name}: {run.status} ({run.reason}), {run.steps} steps")
        if args.animate and name == "fig6_7_ideal":
            animate_run(out / "ideal_run.gif", planner.policies, run, actual)


if __name__ == "__main__":
    main()
