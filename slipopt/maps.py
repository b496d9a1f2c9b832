"""Analytic stance maps as CasADi Functions, and the apex return maps built on them (eq. 5.1).

For each method (``METHODS``) ``functions(name, **options)`` returns named Functions:

``td_to_bottom(q_td, u, m, l0, g) -> (q_b, t_b, valid)``
``bottom_to_lo(q_b, u, m, l0, g) -> (q_lo, t, valid)``
``td_to_lo(q_td, u, m, l0, g) -> (q_lo, t_lo, valid)``          (the stance map)
``apex_map(apex, u, y_ground, m, l0, g, f_wind) -> (apex_next, liftoff, touchdown, x_toe,
  stance_time, t_apex, valid)``                                   (``F_a`` of eq. 5.1)
``apex_detail``: the apex map plus ``q_td``, ``q_b``, ``t_b``, ``q_lo`` (for the JSON interface)

with ``q = [theta, theta_dot, r, r_dot]`` about the toe, ``u = [theta_td, r_td, r_lo, k_c, k_d]``,
``apex = [x, y, vx]`` (absolute), ``liftoff``/``touchdown = [x, y, vx, vy]`` (absolute). The stance
part ignores the wind; the flight parts include it. ``valid`` is 1 where every ``sqrt`` and
``asin`` argument stayed in its domain, the leg reaches the ground and the body rises after
liftoff; elsewhere the outputs are finite but meaningless.

``apex_map_batch`` evaluates an apex map at many points through compiled C (``Function.map``),
and returns NaN with ``valid = False`` where the map is invalid.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import flight
from .codegen import BlockFunction
from .coordinates import cartesian_to_polar, polar_to_cartesian
from .exact.reference import find_foothold, low_apex_message
from .exact.results import EventState, Status, StepResult
from .model import Apex, Params, check_batch, check_finite, check_rows, column
from .stance.base import StanceMap
from .stance.common import Guard
from .stance.geyer import Geyer, SimpleVS
from .stance.gravity import Gravity, GravityVS
from .stance.momentum import Momentum, MomentumVS
from .stance.schwind import IterativeVS, Schwind
from .symbolic import evaluate, mapped
from .terrain import Terrain

__all__ = ["METHODS", "get_map", "functions", "apex_map_batch", "MapBatch", "ITERATIVE", "map_step"]

#: every stance map by name
METHODS: dict[str, type[StanceMap]] = {cls.name: cls for cls in (
    Geyer, Schwind, Gravity, SimpleVS, IterativeVS, GravityVS, Momentum, MomentumVS)}
#: methods that take ``iterations`` (and ``bottom``, ``xi_touchdown``)
ITERATIVE = ("schwind", "iterative_vs")


def get_map(name: str, **options) -> StanceMap:
    """The stance map ``name``; options go to iterative maps (``iterations``, ``bottom``, ...)."""
    if name not in METHODS:
        raise ValueError(f"unknown stance map {name!r}; known: {', '.join(METHODS)}")
    if options and name not in ITERATIVE:
        raise ValueError(f"stance map {name!r} takes no options, got {sorted(options)}")
    return METHODS[name](**options)


def _inputs():
    q = ca.SX.sym("q", 4)
    u = ca.SX.sym("u", 5)
    m, l0, g = ca.SX.sym("m"), ca.SX.sym("l0"), ca.SX.sym("g")
    return q, u, m, l0, g


def _udict(u):
    return dict(theta_td=u[0], r_td=u[1], r_lo=u[2], k_c=u[3], k_d=u[4])


@dataclass(frozen=True)
class MapFunctions:
    """The Functions of one method (see module docstring)."""

    td_to_bottom: ca.Function
    bottom_to_lo: ca.Function
    td_to_lo: ca.Function
    apex_map: ca.Function
    apex_detail: ca.Function
    method: StanceMap


def _stance_function(name, method_fn, in_name, out_name):
    q, u, m, l0, g = _inputs()
    guard = Guard()
    par = dict(m=m, l0=l0, g=g)
    q_out, t = method_fn(guard, q, _udict(u), par)
    return ca.Function(name, [q, u, m, l0, g], [ca.densify(q_out), ca.densify(t), ca.densify(guard.valid)],
                       [in_name, "u", "m", "l0", "g"], [out_name, "t", "valid"], {"cse": True})


def _apex_expressions(method: StanceMap, detail: bool):
    apex = ca.SX.sym("apex", 3)
    u = ca.SX.sym("u", 5)
    yg, m, l0, g, fw = (ca.SX.sym(n) for n in ("y_ground", "m", "l0", "g", "f_wind"))
    ud = _udict(u)
    par = dict(m=m, l0=l0, g=g)
    td = flight.apex_to_touchdown().call(dict(x=apex[0], y=apex[1], vx=apex[2], theta_td=u[0],
                                              r_td=u[1], y_ground=yg, m=m, g=g, f_wind=fw))
    pol = cartesian_to_polar().call(dict(x=td["x_td"], y=td["y_td"], vx=td["vx_td"],
                                         vy=td["vy_td"], x_toe=td["x_toe"], y_ground=yg))["q"]
    q_td = ca.vertcat(u[0], pol[1], u[1], pol[3])  # angle and length exact by construction
    guard = Guard()
    q_lo, t_st = method.td_to_lo(guard, q_td, ud, par)
    lo = polar_to_cartesian().call(dict(q=q_lo, x_toe=td["x_toe"], y_ground=yg))
    ap = flight.liftoff_to_apex().call(dict(x=lo["x"], y=lo["y"], vx=lo["vx"], vy=lo["vy"],
                                            m=m, g=g, f_wind=fw))
    valid = ca.logic_and(ca.logic_and(guard.valid, td["valid"]), ap["valid"])
    outs = dict(apex_next=ca.vertcat(ap["x_apex"], ap["y_apex"], ap["vx_apex"]),
                liftoff=ca.vertcat(lo["x"], lo["y"], lo["vx"], lo["vy"]),
                touchdown=ca.vertcat(td["x_td"], td["y_td"], td["vx_td"], td["vy_td"]),
                x_toe=td["x_toe"], stance_time=t_st, t_apex=td["t_fall"] + t_st + ap["t_rise"],
                valid=valid)
    if detail:
        g2 = Guard()
        q_b, t_b = method.td_to_bottom(g2, q_td, ud, par)
        outs.update(q_td=q_td, q_b=q_b, t_b=t_b, q_lo=q_lo, t_td=td["t_fall"], valid_bottom=g2.valid)
    ins = dict(apex=apex, u=u, y_ground=yg, m=m, l0=l0, g=g, f_wind=fw)
    return ins, outs


_FUNCTIONS: dict[tuple, MapFunctions] = {}
_COMPILED: dict[tuple, BlockFunction] = {}


def _functions(key: tuple, method: StanceMap) -> MapFunctions:
    """The Functions of ``method``, built once per definition ``key``."""
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _build(key, method)
    return _FUNCTIONS[key]


def _build(key: tuple, method: StanceMap) -> MapFunctions:
    base = "_".join(str(k) for k in key)
    fs = [_stance_function(f"{base}_td_to_bottom", method.td_to_bottom, "q_td", "q_b"),
          _stance_function(f"{base}_bottom_to_lo", method.bottom_to_lo, "q_b", "q_lo"),
          _stance_function(f"{base}_td_to_lo", method.td_to_lo, "q_td", "q_lo")]
    for name, detail in ((f"{base}_apex_map", False), (f"{base}_apex_detail", True)):
        ins, outs = _apex_expressions(method, detail)
        fs.append(ca.Function(name, list(ins.values()), [ca.densify(o) for o in outs.values()],
                              list(ins), list(outs), {"cse": True}))
    return MapFunctions(*fs, method)


def functions(name: str, **options) -> MapFunctions:
    """The named CasADi Functions of stance map ``name`` (module docstring)."""
    method = get_map(name, **options)
    return _functions(method.key(), method)


def _compiled_apex_map(key: tuple, method: StanceMap) -> BlockFunction:
    if key not in _COMPILED:
        f = _functions(key, method).apex_map
        # apex, u, y_ground per point; m, l0, g, f_wind shared
        _COMPILED[key] = BlockFunction(f, "slipopt_map_" + "_".join(str(k) for k in key),
                                       shared=(3, 4, 5, 6))
    return _COMPILED[key]


@dataclass(frozen=True)
class MapBatch:
    """Apex-map results for ``n`` points (rows); NaN where ``valid`` is False.

    ``apex``: next apex ``x, y, vx``; ``liftoff``: ``x, y, vx, vy``; ``x_toe``, ``stance_time``,
    ``t_apex`` as in ``slipopt.exact``.
    """

    apex: np.ndarray
    liftoff: np.ndarray
    x_toe: np.ndarray
    stance_time: np.ndarray
    t_apex: np.ndarray
    valid: np.ndarray


def apex_map_batch(name: str, apex, control, params: Params = Params(), y_ground=0.0,
                   compile: bool = True, **options) -> MapBatch:
    """Evaluate the apex return map of ``name`` at ``n`` points (compiled, vectorised).

    ``apex`` is ``(n, 3)``, ``control`` ``(n, 5)`` as in ``step_batch``. Single-stiffness maps
    (``geyer``, ``schwind``, ``gravity``, ``momentum``) need ``k_d == k_c``.
    """
    method = get_map(name, **options)
    apex, control, cols = check_batch(apex, control, params.l0)
    n = apex.shape[0]
    yg = column("y_ground", y_ground, n)
    if not method.two_phase:
        check_rows("k_d", cols[7], cols[7] == cols[6],
                   f"must equal k_c: {name!r} is a single-stiffness map")
    args = (apex, control, yg[:, None], params.m, params.l0, params.g, params.f_wind)
    if compile:
        out = _compiled_apex_map(method.key(), method)(*args)
    else:
        f = _functions(method.key(), method).apex_map
        out = [o.full().T for o in mapped(f, n)(apex.T, control.T, yg[None, :], *args[3:])]
    ap, lo, _, x_toe, t_st, t_ap, valid = out
    ok = valid.ravel() > 0.5
    bad = ~ok
    res = [ap, lo, x_toe.ravel(), t_st.ravel(), t_ap.ravel()]
    for a in res:
        a[bad] = np.nan
    return MapBatch(*res, ok)


def map_step(name: str, apex, control, params: Params = Params(), terrain=None,
             clearance: float | None = None, **options):
    """One step predicted by stance map ``name``, as a ``StepResult`` like the exact simulator's.

    The foothold is found on ``terrain`` exactly as by ``slipopt.step`` (the descent is exact);
    the stance is the map's. ``Status.INVALID`` when the map leaves its domain. Event times
    count from the starting apex; ``bottom`` comes from the map's touchdown-to-bottom part.
    """
    method = get_map(name, **options)
    terrain = Terrain.load(terrain)
    control.check_against(params)
    if not method.two_phase and control.k_d != control.k_c:
        raise ValueError(f"k_d = {control.k_d!r} must equal k_c = {control.k_c!r}: "
                         f"{name!r} is a single-stiffness map (use a *_vs map)")
    clearance = params.l0 if clearance is None else check_finite("clearance", clearance)
    fh = find_foothold(apex, control, params, terrain)
    if fh.status is not Status.OK:
        return StepResult(fh.status, fh.message)
    yg = fh.y_ground
    F = _functions(method.key(), method).apex_detail
    d = evaluate(F, apex=apex.as_list(), u=control.as_list(), y_ground=yg, m=params.m,
                 l0=params.l0, g=params.g, f_wind=params.f_wind)
    x_toe = d["x_toe"]

    def ev(t, q):
        b = evaluate(polar_to_cartesian(), q=q, x_toe=x_toe, y_ground=yg)
        return EventState(float(t), b["x"], b["y"], b["vx"], b["vy"], *map(float, q))

    t_td = d["t_td"]
    events = dict(touchdown=ev(t_td, d["q_td"]), x_toe=x_toe, y_ground=yg)
    if d["valid"] < 0.5:
        return StepResult(Status.INVALID, f"the {name} map leaves its domain (no liftoff on its "
                                          "arc, or a negative square-root argument)", **events)
    if d["valid_bottom"] > 0.5:
        events["bottom"] = ev(t_td + d["t_b"], d["q_b"])
    events.update(liftoff=ev(t_td + d["stance_time"], d["q_lo"]), stance_time=d["stance_time"])
    nxt = Apex(*d["apex_next"])
    events.update(apex=nxt, t_apex=d["t_apex"])
    low = low_apex_message(nxt, terrain, yg, clearance)
    return StepResult(Status.LOW_APEX if low else Status.OK, low, **events)
