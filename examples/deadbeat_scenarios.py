"""Write the apex-sequence scenarios of section 5.3 (``problems/deadbeat/*.toml``).

The thesis assumes a high-level planner that hands the controller a sequence of apexes each
reachable within the control limits. This script plays that planner without using any
controller of slipopt: each target is the exact SLIP's next apex (``slipopt.step``, DOP853
at 1e-12) from the previous target under a known control, so every scenario is reachable by
construction. The known control is a leg length control (LLC, section 5.1.1) with
``k = 500`` N/m and the touchdown leg at ``R_TD = 0.92 l0`` (150 N/m and 0.88 ``l0`` for
``soft``): the liftoff leg from eq. 5.3 for
the wanted energy change, and the touchdown angle that gives the wanted apex speed, found by
Brent's method on the exact step. Its legs are inside the default bounds, so no mode's
solution is forced onto a bound by the way the targets were made. Each target records that
control beside it.

Run from the repository root (about a minute)::

    python examples/deadbeat_scenarios.py [--out problems/deadbeat]
"""

from __future__ import annotations

import argparse
import math
from itertools import pairwise
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from slipopt import Apex, Control, Params, Terrain, step
from slipopt.control.modes import DB_PARAM, energy_change, get_mode

K = 500.0  # N/m, the stiffness of the planning control and LLC's fixed stiffness
R_TD = 0.92  # l0, the planning control's touchdown leg (eq. 5.3 keeps r_lo in [0.8, 1] l0)
THETA_SCAN = np.linspace(-0.2, 1.0, 61)  # rad, where the touchdown angle is bracketed

#: name -> (description, terrain, start (x, y, vx), wanted (y, vx) of each next apex)
SCENARIOS = {
    "symmetric": ("Symmetric steps on flat ground (Figs. 5.1 to 5.3): eight steps that keep "
                  "the apex at 1.2 m and 2.5 m/s.", "flat", (0.0, 1.2, 2.5),
                  [(1.2, 2.5)] * 8),
    "speed_up": ("Non-symmetric steps on flat ground (Figs. 5.4 to 5.6): speeding up from 2.0 "
                 "to 3.6 m/s at a 1.2 m apex, 0.2 m/s a step.", "flat", (0.0, 1.2, 2.0),
                 [(1.2, 2.0 + 0.2 * i) for i in range(1, 9)]),
    "slow_down": ("Non-symmetric steps on flat ground (Figs. 5.4 to 5.6): slowing down from "
                  "3.6 to 2.0 m/s at a 1.2 m apex, 0.2 m/s a step.", "flat", (0.0, 1.2, 3.6),
                  [(1.2, 3.6 - 0.2 * i) for i in range(1, 9)]),
    "height": ("Non-symmetric steps on flat ground (Figs. 5.4 to 5.6): the apex rises from "
               "1.2 to 1.5 m and back at 2.5 m/s, 0.1 m a step.", "flat", (0.0, 1.2, 2.5),
               [(y, 2.5) for y in (1.3, 1.4, 1.5, 1.5, 1.4, 1.3, 1.2, 1.2)]),
    "stairs": ("Stairs up and down (Figs. 5.7 to 5.9): three 0.1 m steps up and three down, "
               "one hop a tread, the apex following the ground at 2.5 m/s.", "stairs",
               (0.7, 1.2, 2.5), [(y, 2.5) for y in (1.3, 1.4, 1.5, 1.5, 1.4, 1.3, 1.2, 1.2)]),
    "soft": ("A soft leg (k = 150 N/m, compressions of 30-45 %, where a single-arc map is "
             "weakest): speeding up from 1.5 to 2.7 m/s at a 1.3 m apex, up to 1.4 m and back.",
             "flat", (0.0, 1.3, 1.5),
             [(1.3, 1.8), (1.3, 2.1), (1.3, 2.4), (1.3, 2.7), (1.4, 2.7), (1.4, 2.4), (1.3, 2.1),
              (1.3, 1.8)]),
}
#: LLC's stiffness [N/m] and the touchdown leg [l0] where a scenario is not at ``K``,
#: ``R_TD`` (a soft leg needs a shorter touchdown leg for the same energy change, eq. 5.3)
STIFFNESS = {"soft": (150.0, 0.88)}


def planned_control(start: Apex, y: float, vx: float, terrain: Terrain,
                    params: Params = Params(), k: float = K, r_td: float = R_TD) -> Control:
    """The LLC control (stiffness ``k``, touchdown leg ``r_td l0``) whose exact step from
    ``start`` ends at height ``y`` with speed ``vx``: ``r_lo`` by eq. 5.3 (slipopt's LLC
    relation, evaluated numerically), the touchdown angle by Brent."""
    p = DB_PARAM.pack(x=start.x, y=start.y, vx=start.vx, x_target=start.x, y_target=y,
                      vx_target=vx, k=k, y_ground=0.0, m=params.m, l0=params.l0, g=params.g,
                      f_wind=params.f_wind, k_nom=k)
    llc = get_mode("LLC")
    # LLC's free leg control is the total shortening s (slipopt.control.modes): the s whose
    # touchdown shortening is a = (1 - r_td) l0, the larger root of s^2 - 2 a s + c = 0
    a = (1 - r_td) * params.l0
    c = 2 * float(energy_change(p)) / k
    if a**2 < c:
        raise RuntimeError(f"a touchdown leg of {r_td} l0 cannot gain {c * k / 2:.3f} J at k = {k}")
    s = a + math.sqrt(a**2 - c)

    def control(theta):
        u = llc.control(ca.DM([theta, s]), p)
        return Control(**{name: float(value) for name, value in u.items()})

    def speed_error(theta):
        res = step(start, control(theta), params, terrain)
        return res.apex.vx - vx if res.ok else math.nan

    errs = [speed_error(t) for t in THETA_SCAN]
    for (a, b), (fa, fb) in zip(pairwise(THETA_SCAN), pairwise(errs), strict=True):
        if fa > 0 >= fb:  # the apex speed falls as the leg lands further ahead
            return control(brentq(speed_error, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps))
    raise RuntimeError(f"no touchdown angle in [{THETA_SCAN[0]}, {THETA_SCAN[-1]}] reaches "
                       f"vx = {vx} from {start}")


def scenario_toml(name: str) -> str:
    """The TOML text of one scenario."""
    description, terrain_name, start, wanted = SCENARIOS[name]
    terrain = Terrain.load(terrain_name)
    k, r_td = STIFFNESS.get(name, (K, R_TD))
    lines = ["# Written by examples/deadbeat_scenarios.py: each target is the exact next apex from",
             f"# the previous one under the control beside it (LLC, k = {k:g} N/m).", "",
             f'name = "{name}"', f'description = "{description}"', f'terrain = "{terrain_name}"',
             f"k = {k!r}  # N/m, LLC's fixed stiffness", "",
             "[start]", f"x = {start[0]!r}", f"y = {start[1]!r}", f"vx = {start[2]!r}"]
    apex = Apex(*start)
    for y, vx in wanted:
        u = planned_control(apex, y, vx, terrain, k=k, r_td=r_td)
        apex = step(apex, u, terrain=terrain).apex
        ctl = ", ".join(f"{k} = {v!r}" for k, v in u.as_dict().items())
        lines += ["", "[[target]]", f"x = {apex.x!r}", f"y = {apex.y!r}", f"vx = {apex.vx!r}",
                  f"control = {{ {ctl} }}"]
        print(f"{name}: theta_td = {u.theta_td:.4f}, r_td = {u.r_td:.4f}, r_lo = {u.r_lo:.4f} "
              f"-> x = {apex.x:.3f}, y = {apex.y:.3f}, vx = {apex.vx:.3f}", flush=True)
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="problems/deadbeat", help="folder of the scenario files")
    ap.add_argument("names", nargs="*", default=list(SCENARIOS), help="scenarios to write")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names:
        if name not in SCENARIOS:
            ap.error(f"unknown scenario {name!r}; scenarios: {', '.join(SCENARIOS)}")
        (out / f"{name}.toml").write_text(scenario_toml(name))


if __name__ == "__main__":
    main()
