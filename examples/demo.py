"""The README's demonstration (``slipopt demo``): the hopper crosses a terrain under deadbeat
control computed on a stance map, and the exact simulator flies every control.

At each apex the controller (``Deadbeat("LSC", "momentum_vs")``, chapter 5) is asked for the
next apex target: one stride ahead at the same speed, a fixed height above the highest ground
within a stride (so the hopper climbs before a step, not into it). Its control is applied to the
exact hybrid SLIP (``slipopt.step``), whose achieved apex starts the next step. The figure shows
the exact trajectories, the targets and the achieved apexes (left), and how far each achieved
apex is from its target (right): the map's prediction error where the controller says ``ok``,
the distance the bounds ``U`` leave where it says ``infeasible`` (it then flies the closest
allowed control). Also a script: ``python examples/demo.py [--out demo.png] [--terrain NAME]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slipopt import Apex, Deadbeat, DeadbeatResult, Params, StepResult, Terrain, step

__all__ = ["DemoStep", "cross", "run_demo"]

#: the demonstration's hop: stride [m], speed [m/s], apex height above the ground ahead [m]
STRIDE, SPEED, HEIGHT = 1.6, 2.5, 1.25
#: at most this many steps
MAX_STEPS = 10


@dataclass(frozen=True)
class DemoStep:
    """One step of the demonstration: the target asked for, the controller's answer and what
    the exact simulator made of its control."""

    target: Apex
    deadbeat: DeadbeatResult
    exact: StepResult

    @property
    def miss(self) -> float:
        """Largest difference of the achieved apex from the target [m or m/s]; inf without
        an apex."""
        if self.exact.apex is None:
            return math.inf
        return max(abs(a - b) for a, b in zip(self.exact.apex.as_list(), self.target.as_list(), strict=True))


def _ground_ahead(terrain: Terrain, x0: float, x1: float) -> float:
    """The highest foothold ground over ``[x0, x1]`` (0 where there is none) [m]."""
    h = [seg.height for seg in terrain.segments if seg.foothold and seg.x0 < x1 and seg.x1 > x0]
    return max(h, default=0.0)


def _last_foothold_end(terrain: Terrain) -> float:
    return max(s.x1 for s in terrain.segments if s.foothold)


def cross(terrain: Terrain, params: Params = Params(), start: Apex = Apex(0.0, HEIGHT, SPEED),
          mode: str = "LSC", model: str = "momentum_vs") -> list[DemoStep]:
    """Hop across ``terrain`` under deadbeat control (module doc) until the next target would
    lie beyond the last foothold, a step fails on the exact simulator, or ``MAX_STEPS``."""
    ctrl = Deadbeat(mode, model, params)
    end = min(_last_foothold_end(terrain), start.x + 50.0)
    steps: list[DemoStep] = []
    apex = start
    for _ in range(MAX_STEPS):
        x = apex.x + STRIDE
        if x + STRIDE / 2 > end:
            break
        target = Apex(x, _ground_ahead(terrain, x - STRIDE / 2, x + STRIDE) + HEIGHT, SPEED)
        db = ctrl.make_step(apex, target, terrain=terrain)
        if db.control is None:
            break
        exact = step(apex, db.control, params, terrain, dense=True)
        steps.append(DemoStep(target, db, exact))
        if not exact.ok:
            break
        apex = exact.apex
    return steps


def run_demo(out="demo.png", terrain="steps") -> dict:
    """Write the demonstration figure to ``out``; returns a summary dict. ``terrain``: a
    ``Terrain``, a shipped terrain's name or a TOML path (``Terrain.load``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from slipopt.atomic_write import atomic_path

    terrain = Terrain.load(terrain)
    steps = cross(terrain)
    if not steps:
        raise ValueError("the terrain leaves no room for a single stride of the demonstration "
                         f"({STRIDE} m from x = 0)")

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [2.2, 1]})
    x_end = max(s.exact.trajectory.x.max() for s in steps) + 0.8
    for s in terrain.segments:
        a, b = max(s.x0, -0.5), min(s.x1, x_end)
        if a < b:
            ax.fill_between([a, b], [s.height - 2] * 2, [s.height] * 2,
                            color="0.75" if s.foothold else "white",
                            hatch=None if s.foothold else "//", edgecolor="0.5", lw=0.5)
    for i, s in enumerate(steps):
        r = s.exact
        ax.plot(r.trajectory.x, r.trajectory.y, color="C0" if s.deadbeat.ok else "C1", lw=1.4)
        if r.touchdown is not None:
            ax.plot([r.x_toe, r.touchdown.x], [r.y_ground, r.touchdown.y], color="k", lw=0.8)
        ax.plot(s.target.x, s.target.y, "x", color="C3", ms=7, label="target" if i == 0 else None)
        if r.apex is not None:
            ax.plot(r.apex.x, r.apex.y, "o", mfc="none", color="k", ms=6,
                    label="achieved (exact)" if i == 0 else None)
    ax.set_title(f"{len(steps)} steps, LSC deadbeat on momentum_vs, flown by the exact SLIP")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_ylim(-0.5, max(s.target.y for s in steps) + 0.5)
    ax.set_xlim(-0.5, x_end)
    ax.legend(fontsize=8, loc="upper left")

    idx = np.arange(1, len(steps) + 1)
    miss = np.array([s.miss for s in steps])
    colors = ["C0" if s.deadbeat.ok else "C1" for s in steps]
    bx.bar(idx, np.where(np.isfinite(miss), miss, np.nan), color=colors)
    bx.set_yscale("log")
    bx.set_xticks(idx, [f"{i}\n{s.deadbeat.status}" for i, s in zip(idx, steps, strict=True)], fontsize=8)
    bx.set_ylabel("|achieved - target| [m, m/s], largest of x, y, vx")
    bx.set_title("ok: the map's error; infeasible: out of U's reach", fontsize=10)
    fig.tight_layout()
    with atomic_path(out, suffix=str(out)[str(out).rfind("."):]) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    ok = [s for s in steps if s.deadbeat.ok]
    return {"steps": len(steps), "ok": len(ok),
            "statuses": [s.deadbeat.status for s in steps],
            "worst_ok_miss": max((s.miss for s in ok), default=math.nan),
            "last_exact_status": steps[-1].exact.status.value,
            "figure": str(out)}


def main():
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="demo.png")
    ap.add_argument("--terrain", default="steps")
    args = ap.parse_args()
    print(run_demo(args.out, args.terrain))


if __name__ == "__main__":
    main()
