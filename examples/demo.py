"""The README's demonstration (``slipopt demo``): exact SLIP hops over a terrain, and one step's
apex return map. Also a script: ``python examples/demo.py [--out demo.png] [--terrain FILE]``.

Left: the hopper starts on flat ground and, at every apex, places its leg at the numerically
found neutral angle for its height above the ground ahead; the terrain's steps, hole and wall end
the run with a classified failure. Right: the next apex height and speed against the touchdown
angle for the first apex, from 400 exact steps in one batch.
"""

from __future__ import annotations

import math
import numpy as np

from slipopt import Apex, Control, Params, Terrain, neutral_angle, step, step_batch
from slipopt.layouts import APEX, CONTROL
from slipopt.steps import STATUSES, Status

__all__ = ["run_demo"]


def hop_sequence(apex: Apex, k: float, terrain: Terrain, params: Params, max_steps: int = 12):
    """Hop at the neutral angle until a step fails; returns the list of ``StepResult``."""
    results = []
    for _ in range(max_steps):
        ground = terrain.height_at(apex.x + params.l0 * 0.3)
        ground = 0.0 if not math.isfinite(ground) else ground
        rel = Apex(0.0, apex.y - ground, apex.vx)
        try:
            theta = neutral_angle(rel, k, params=params)
        except ValueError:
            theta = 0.2
        res = step(apex, Control.passive(theta, k, params.l0), params, terrain, dense=True)
        results.append(res)
        if not res.ok:
            break
        apex = res.apex
    return results


def run_demo(out="demo.png", terrain="steps") -> dict:
    """Write the demonstration figure to ``out``; returns a summary dict. ``terrain``: a
    ``Terrain``, a shipped terrain's name or a TOML path (``Terrain.load``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    params = Params()
    terrain = Terrain.load(terrain)
    apex0 = Apex(0.0, 1.25, 2.5)
    k = 400.0
    hops = hop_sequence(apex0, k, terrain, params)

    thetas = np.linspace(-0.2, 0.7, 400)
    n = thetas.size
    ctrl = CONTROL.stack(theta_td=thetas, r_td=np.ones(n), r_lo=np.ones(n), k_c=np.full(n, k),
                         k_d=np.full(n, k))
    br = step_batch(np.tile(apex0.as_list(), (n, 1)), ctrl, params, clearance=0.0)
    theta_n = neutral_angle(apex0, k, params=params)

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [2, 1]})
    xs = [s.x0 for s in terrain.segments if math.isfinite(s.x0)]
    x_lo = min(xs + [-1.0])
    for s in terrain.segments:
        a, b = max(s.x0, x_lo), min(s.x1, 12.0)
        ax.fill_between([a, b], [s.height - 2] * 2, [s.height] * 2,
                        color="0.75" if s.foothold else "white", hatch=None if s.foothold else "//",
                        edgecolor="0.5", lw=0.5)
    for i, r in enumerate(hops):
        tr = r.trajectory
        ax.plot(tr.x, tr.y, color="C0" if r.ok else "C3", lw=1.5)
        if r.touchdown is not None:
            ax.plot([r.x_toe, r.touchdown.x], [r.y_ground, r.touchdown.y], color="k", lw=0.8)
    last = hops[-1]
    ax.set_title(f"{len(hops)} exact steps at the neutral angle; last: {last.status.value}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_ylim(-0.5, 2.0)
    ax.set_xlim(x_lo if x_lo > -1 else -0.5, max(r.trajectory.x.max() for r in hops) + 0.5)

    ok = br.ok | np.array([STATUSES[s] is Status.LOW_APEX for s in br.status])
    bx.plot(thetas[ok], br.apex[ok, APEX.y], ".", ms=2, label="next apex height y [m]")
    bx.plot(thetas[ok], br.apex[ok, APEX.vx], ".", ms=2, label="next apex speed vx [m/s]")
    bx.axvline(theta_n, color="k", lw=0.8, ls="--", label=f"neutral angle {theta_n:.4f} rad")
    bx.axhline(apex0.y, color="C0", lw=0.5)
    bx.axhline(apex0.vx, color="C1", lw=0.5)
    bx.set_xlabel("touchdown angle theta_td [rad]")
    bx.set_title(f"apex return map from y={apex0.y}, vx={apex0.vx}, k={k:g}")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return {"steps": len(hops), "last_status": last.status.value, "neutral_angle": theta_n,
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
