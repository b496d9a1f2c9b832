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
from ..dynamics.tableau import rk8_step
from ..layouts import APEX, BODY, CONTROL, POLAR, Layout
from ..maps.base import StanceMap
from ..maps.functions import functions_of
from .modes import DB_PARAM, Mode

__all__ = ["Problem", "map_problem", "exact_problem", "forward_check", "physical_stance", "EXACT_STEPS",
           "SUBPHASE_LIMIT", "STANCE_RULES", "constraint_labels", "effort", "map_key", "problem_name"]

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
    exact: bool = False      # the exact model's (multiple shooting), not a map's

    @property
    def inputs(self) -> dict:
        return dict(z=self.z, p=self.p, ulo=self.ulo, uhi=self.uhi)


def map_key(mode: Mode, method: StanceMap) -> tuple:
    """What identifies ``mode``'s problem on the map ``method`` (with its options): the key of
    its compiled library, and of its guide's part in another's."""
    return ("map", mode.name) + method.key()


def problem_name(key: tuple) -> str:
    """The C prefix and library name of the problem ``key`` identifies (``slipopt_db_...``)."""
    return "slipopt_db_" + "_".join(str(k) for k in key)


def _symbols(mode: Mode, extra_z=()):
    zl = Layout(f"Z_{mode.name}" + ("_exact" if extra_z else ""), mode.free + tuple(extra_z))
    return zl, zl.sym("z"), DB_PARAM.sym("p"), CONTROL.sym("ulo"), CONTROL.sym("uhi")


def _target_residual(apex_next, p, free_x: bool = False):
    """The target's rows of the residual, scaled: ``x``, ``y`` by ``l0``, ``vx`` by ``sqrt(g
    l0)``; without the ``x`` row with ``free_x`` (targets of height and speed only)."""
    P = DB_PARAM.unpack(p)
    l0, g = P["l0"], P["g"]
    a = APEX.unpack(apex_next)
    rows = [(a["y"] - P["y_target"]) / l0, (a["vx"] - P["vx_target"]) / ca.sqrt(g * l0)]
    return ca.vertcat(*([] if free_x else [(a["x"] - P["x_target"]) / l0]), *rows)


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


def map_problem(mode: Mode, method: StanceMap, free_x: bool = False) -> Problem:
    """The deadbeat problem of ``mode`` on the stance map ``method`` (``free_x``: the target's
    ``x`` left free)."""
    zl, z, p, ulo, uhi = _symbols(mode)
    F = functions_of(method).apex_detail
    r_b = None
    if mode.bottom_dependent:
        # the bottom depends on the compression only: k_d is not needed to find it
        rest = mode.control(z, p, r_b=DB_PARAM.unpack(p)["l0"] * 0.5)
        r_b = F.call(_apex_args(p, dict(rest, k_d=rest["k_c"])))["q_b"][POLAR.r]
    u = mode.control(z, p, r_b)
    if not method.two_phase:
        u = dict(u, k_d=u["k_c"])  # a single-stiffness map only reads k_c
    d = F.call(_apex_args(p, u))
    lbz, ubz = mode.box(p, ulo, uhi)
    return Problem(mode, method.energy_consistent, z, p, ulo, uhi, zl, CONTROL.pack(u),
                   d["apex_next"], d["x_toe"], d["valid"], _target_residual(d["apex_next"], p, free_x),
                   2 if free_x else 3,
                   lbz, ubz, mode.constraints(u, ulo, uhi),
                   dict(liftoff=d["liftoff"], t_b=d["t_b"], stance_time=d["stance_time"]))


def forward_check(method: StanceMap, name: str = "forward_check", free_x: bool = False) -> ca.Function:
    """``(p, u) -> (residual, valid)``: the weighted target residual of the map's own forward
    step of the full control ``u`` (``CONTROL`` layout) from the apex in ``p`` (``DB_PARAM``) to
    its target, with no mode relation in between: the check a map controller's ``ok`` passes
    before it is returned."""
    p, u = DB_PARAM.sym("p"), CONTROL.sym("u")
    U = CONTROL.unpack(u)
    if not method.two_phase:
        U = dict(U, k_d=U["k_c"])
    d = functions_of(method).apex_detail.call(_apex_args(p, U))
    return ca.Function(name, [p, u], [ca.norm_2(_target_residual(d["apex_next"], p, free_x)), d["valid"]],
                       ["p", "u"], ["residual", "valid"])


def _rk8_step() -> ca.Function:
    """One RK8 step of the stance ODE: ``(q, k, h, m, l0, g, f_wind) -> q_next`` (SX)."""
    q = POLAR.sym("q")
    k, h, m, l0, g, fw = (ca.SX.sym(s) for s in ("k", "h", "m", "l0", "g", "f_wind"))
    qn = rk8_step(lambda y: stance_expressions(y, k, m, l0, g, fw), q, h)
    return ca.Function("stance_rk8", [q, k, h, m, l0, g, fw], [qn], ["q", "k", "h", "m", "l0", "g", "f_wind"],
                       ["q_next"], {"cse": True})


#: the longest a stance subphase may last, in units of ``1 / sqrt(k / m)`` of its spring: the
#: first bottom (and the first liftoff after it) come within half an undamped oscillation, ``pi``,
#: when the leg meets the ground at rest length and the centrifugal term only stiffens the leg;
#: ``1.5 pi`` leaves room for gravity and a shortened leg and is still short of the next bottom
#: (a whole period, ``2 pi``, or less)
SUBPHASE_LIMIT = 1.5 * ca.pi

#: what each row group of ``physical_stance`` says, for the judge's messages
STANCE_RULES = ("the radial speed is positive during compression",
                "the radial speed is negative during decompression",
                "the leg grows longer than its liftoff length before liftoff",
                "a subphase outlasts the first half-oscillation of its spring")


def constraint_labels(mode: Mode, exact_steps: int | None = None) -> list[str]:
    """What each row of a problem's constraints says (``Mode.constraints``, then for the exact
    problem with ``exact_steps`` the rows of ``physical_stance``): the judge's words for a
    violated or active row."""
    rows = list(mode.constraint_labels)
    if exact_steps is not None:
        n = exact_steps
        rows += [STANCE_RULES[0]] * (n - 1) + [STANCE_RULES[1]] * n + [STANCE_RULES[2]] * (n - 1)
        rows += [STANCE_RULES[3]] * 2
    return rows


def physical_stance(nodes_c, nodes_d, u: dict, Z: dict, m, l0, g) -> list:
    """``(expression, low, high)`` rows that keep the exact problem's stance the SLIP's own: the
    compression runs to the *first* bottom and the decompression to the *first* liftoff
    crossing. At every shooting node of the compression (``nodes_c``, 4 x steps, the bottom last)
    the radial speed is at most 0; of the decompression (``nodes_d``, the liftoff last) at least
    0, with the leg no longer than its liftoff length ``r_lo`` before the last node; each
    subphase lasts at most ``SUBPHASE_LIMIT / sqrt(k / m)`` of its spring (eq. 2.3 and 2.4 hold
    at the first crossings only). Without these rows a solution can take 1.5 spring
    oscillations, the leg pulling on the ground, and meet the bottom and liftoff residuals at a
    later crossing that the SLIP never reaches. Speeds in ``sqrt(g l0)``, lengths in ``l0``."""
    v, rd, r = ca.sqrt(g * l0), POLAR.r_dot, POLAR.r
    inf = ca.inf
    n = nodes_c.size2()
    down = ca.vec(nodes_c[rd, : n - 1]) / v
    up = ca.vec(nodes_d[rd, :]) / v
    inside = ca.vec(nodes_d[r, : n - 1] - u["r_lo"]) / l0
    lasting = ca.vertcat(Z["t_c"] * ca.sqrt(u["k_c"] / m), Z["t_d"] * ca.sqrt(u["k_d"] / m))
    zeros = ca.DM.zeros
    return [(down, -inf * ca.DM.ones(down.numel()), zeros(down.numel())),
            (up, zeros(up.numel()), inf * ca.DM.ones(up.numel())),
            (inside, -inf * ca.DM.ones(inside.numel()), zeros(inside.numel())),
            (lasting, zeros(2), SUBPHASE_LIMIT * ca.DM.ones(2))]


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
        """The states after each of the ``steps`` RK8 steps (4 x steps)."""
        return stance(q, k, duration / steps, m, l0, g, fw)

    nodes_c = subphase(q_td, u0["k_c"], Z["t_c"])
    q_b = nodes_c[:, -1]
    u = mode.control(zc, p, r_b=q_b[POLAR.r])
    nodes_d = subphase(q_b, u["k_d"], Z["t_d"])
    q_lo = nodes_d[:, -1]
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
                   residual, 3, lbz, ubz,
                   mode.constraints(u, ulo, uhi) + physical_stance(nodes_c, nodes_d, u, Z, m, l0, g),
                   dict(liftoff=BODY.pack({f: lo[f] for f in BODY.fields}), q_b=q_b, q_lo=q_lo,
                        events=events), exact=True)
