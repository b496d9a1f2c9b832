"""The deadbeat problem of one mode on one model, as SX expressions: written once, solved by
IPOPT, by ``sqpmethod`` and by slipopt's fixed-iteration Gauss-Newton, and generated to C.

Symbols: ``z`` the mode's free controls (``Mode.layout``; for the exact model followed by the
compression and decompression durations), ``p`` the parameters (``DB_PARAM``), ``ulo``, ``uhi``
the bounds ``U`` of every control (``CONTROL`` layout).

The target is met when the weighted residual ``r = W (apex_pred - target)`` vanishes,
``W = diag(1/l0, 1/l0, 1/sqrt(g l0))``: positions in leg lengths, speed in ``sqrt(g l0)``; its
norm is the residual every solve reports. The exact model adds the bottom and liftoff
conditions to ``r``. Least squares over the three components covers both kinds of model: on an
energy-consistent model (the mode fixes the energy change, so height and speed are one
condition) a reachable target has ``r = 0``; on another the three conditions overdetermine the
two unknowns and the least-squares minimum is the answer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeAlias

import casadi as ca

from ..dynamics import flight
from ..dynamics.coordinates import polar_to_cartesian
from ..dynamics.stance import stance_expressions
from ..exact.tableau import rk8_step
from ..layouts import APEX, BODY, CONTROL, POLAR, Layout
from ..maps.base import StanceMap
from ..maps.functions import functions_of
from .modes import DB_PARAM, Mode

__all__ = ["Problem", "map_problem", "exact_problem", "EXACT_STEPS", "effort"]

#: RK8 steps per stance subphase in the exact-dynamics NLP (its integration error is ~1e-11)
EXACT_STEPS = 16


#: a symbolic expression: SX for the maps, MX for the exact problem (multiple shooting)
Sym: TypeAlias = "ca.SX | ca.MX"


@dataclass
class Problem:
    """One deadbeat problem (module doc). Every field but ``mode`` and ``consistent`` is SX
    (MX for the exact problem)."""

    mode: Mode
    consistent: bool         # a reachable target gives r = 0 (energy-consistent, no wind)
    z: Sym
    p: Sym
    ulo: Sym
    uhi: Sym
    zlayout: Layout
    u: Sym                 # the full control, CONTROL layout
    apex_next: Sym         # the predicted next apex, APEX layout
    x_toe: Sym
    valid: Sym | float     # 1 where the model stays in its domain
    residual: Sym          # weighted; zero at a reached target
    target_rows: int         # how many leading rows of ``residual`` are the target's
    lbz: Sym
    ubz: Sym
    constraints: list = field(default_factory=list)  # (expression, low, high)
    extra: dict = field(default_factory=dict)         # model-specific outputs (durations)

    @property
    def inputs(self) -> dict:
        return dict(z=self.z, p=self.p, ulo=self.ulo, uhi=self.uhi)


def _symbols(mode: Mode, extra_z=()):
    zl = Layout(f"Z_{mode.name}" + ("_exact" if extra_z else ""), mode.free + tuple(extra_z))
    return zl, zl.sym("z"), DB_PARAM.sym("p"), CONTROL.sym("ulo"), CONTROL.sym("uhi")


def _target_residual(apex_next, p):
    P = DB_PARAM.unpack(p)
    l0, g = P["l0"], P["g"]
    a = APEX.unpack(apex_next)
    return ca.vertcat((a["x"] - P["x_target"]) / l0, (a["y"] - P["y_target"]) / l0,
                      (a["vx"] - P["vx_target"]) / ca.sqrt(g * l0))


def effort(u: dict, p) -> ca.SX:
    """The free mode's cost: squared distances of the leg lengths from rest (in ``l0``) and of
    the stiffnesses from the nominal ``k_nom`` (relative)."""
    P = DB_PARAM.unpack(p)
    l0, kn = P["l0"], P["k_nom"]
    return (((l0 - u["r_td"]) / l0) ** 2 + ((l0 - u["r_lo"]) / l0) ** 2
            + ((u["k_c"] - kn) / kn) ** 2 + ((u["k_d"] - kn) / kn) ** 2)


def _apex_args(p, u: dict) -> dict:
    P = DB_PARAM.unpack(p)
    return dict(apex=APEX.pack(x=P["x"], y=P["y"], vx=P["vx"]), u=CONTROL.pack(u),
                y_ground=P["y_ground"], m=P["m"], l0=P["l0"], g=P["g"], f_wind=P["f_wind"])


def map_problem(mode: Mode, method: StanceMap) -> Problem:
    """The deadbeat problem of ``mode`` on the stance map ``method``."""
    zl, z, p, ulo, uhi = _symbols(mode)
    F = functions_of(method).apex_detail
    r_b = None
    if mode.name == "TPSC":
        # the bottom depends on the compression only: k_d is not needed to find it
        rest = mode.control(z, p, r_b=DB_PARAM.unpack(p)["l0"] * 0.5)
        r_b = F.call(_apex_args(p, dict(rest, k_d=rest["k_c"])))["q_b"][POLAR.r]
    u = mode.control(z, p, r_b)
    if not method.two_phase:
        u = dict(u, k_d=u["k_c"])  # a single-stiffness map only reads k_c
    d = F.call(_apex_args(p, u))
    lbz, ubz = mode.box(p, ulo, uhi)
    return Problem(mode, method.energy_consistent, z, p, ulo, uhi, zl, CONTROL.pack(u),
                   d["apex_next"], d["x_toe"], d["valid"], _target_residual(d["apex_next"], p), 3,
                   lbz, ubz, mode.constraints(u, ulo, uhi),
                   dict(liftoff=d["liftoff"], t_b=d["t_b"], stance_time=d["stance_time"]))


def _rk8_step() -> ca.Function:
    """One RK8 step of the stance ODE: ``(q, k, h, m, l0, g, f_wind) -> q_next`` (SX)."""
    q = POLAR.sym("q")
    k, h, m, l0, g, fw = (ca.SX.sym(s) for s in ("k", "h", "m", "l0", "g", "f_wind"))
    qn = rk8_step(lambda y: stance_expressions(y, k, m, l0, g, fw), q, h)
    return ca.Function("stance_rk8", [q, k, h, m, l0, g, fw], [qn], ["q", "k", "h", "m", "l0", "g", "f_wind"],
                       ["q_next"], {"cse": True})


def exact_problem(mode: Mode, steps: int = EXACT_STEPS) -> Problem:
    """The deadbeat problem of ``mode`` on the exact SLIP: multiple shooting of the stance ODE
    of ``slipopt.dynamics.stance`` over the compression and decompression durations ``t_c``,
    ``t_d`` (decision variables, ``steps`` RK8 steps each), with the bottom (``r_dot = 0``,
    eq. 2.3) and liftoff (``r = r_lo``, eq. 2.4) as residual rows. MX: each subphase is one
    ``mapaccum`` of one RK8 step, so the generated code holds the step once."""
    zl = Layout(f"Z_{mode.name}_exact", mode.free + ("t_c", "t_d"))
    z, p = ca.MX.sym("z", zl.size), ca.MX.sym("p", DB_PARAM.size)
    ulo, uhi = ca.MX.sym("ulo", CONTROL.size), ca.MX.sym("uhi", CONTROL.size)
    Z, P = zl.unpack(z), DB_PARAM.unpack(p)
    m, l0, g, fw = P["m"], P["l0"], P["g"], P["f_wind"]
    zc = ca.vertcat(*[Z[f] for f in mode.free])
    # the touchdown does not depend on the stiffnesses: any placeholder bottom for TPSC
    u0 = mode.control(zc, p, r_b=0.5 * l0)
    td = flight.touchdown_polar().call(dict(x=P["x"], y=P["y"], vx=P["vx"], theta_td=u0["theta_td"],
                                            r_td=u0["r_td"], y_ground=P["y_ground"], m=m, g=g,
                                            f_wind=fw))
    q_td = td["q_td"]
    stance = _rk8_step().mapaccum(f"stance{steps}", steps)

    def subphase(q, k, duration):
        return stance(q, k, duration / steps, m, l0, g, fw)[:, -1]

    q_b = subphase(q_td, u0["k_c"], Z["t_c"])
    u = mode.control(zc, p, r_b=q_b[POLAR.r])
    q_lo = subphase(q_b, u["k_d"], Z["t_d"])
    lo = polar_to_cartesian().call(dict(q=q_lo, x_toe=td["x_toe"], y_ground=P["y_ground"]))
    ap = flight.liftoff_to_apex().call(dict({f: lo[f] for f in BODY.fields}, m=m, g=g, f_wind=fw))
    apex_next = APEX.pack(x=ap["x_apex"], y=ap["y_apex"], vx=ap["vx_apex"])
    events = ca.vertcat(q_b[POLAR.r_dot] / ca.sqrt(g * l0), (q_lo[POLAR.r] - u["r_lo"]) / l0)
    residual = ca.vertcat(_target_residual(apex_next, p), events)
    lbz, ubz = mode.box(p, ulo, uhi)
    # durations: positive and below ten undamped periods of the softer spring
    t_max = 10 * 2 * ca.pi / ca.sqrt(ca.fmin(ulo[CONTROL.k_c], ulo[CONTROL.k_d]) / m)
    lbz, ubz = ca.vertcat(lbz, 1e-4, 1e-4), ca.vertcat(ubz, t_max, t_max)
    valid = ca.logic_and(td["valid"], ap["valid"])
    return Problem(mode, True, z, p, ulo, uhi, zl, CONTROL.pack(u), apex_next, td["x_toe"], valid,
                   residual, 3, lbz, ubz, mode.constraints(u, ulo, uhi),
                   dict(liftoff=BODY.pack({f: lo[f] for f in BODY.fields}), q_b=q_b, q_lo=q_lo,
                        events=events))
