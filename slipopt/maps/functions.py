"""Analytic stance maps as CasADi Functions, and the apex return maps built on them (eq. 5.1).

For each map of ``MAPS``, ``functions(name, **options)`` returns named Functions:

``td_to_bottom(q_td, u, m, l0, g) -> (q_b, t, valid)``
``bottom_to_lo(q_b, u, m, l0, g) -> (q_lo, t, valid)``
``td_to_lo(q_td, u, m, l0, g) -> (q_lo, t, valid)``             (the stance map)
``apex_map(apex, u, y_ground, m, l0, g, f_wind) -> (apex_next, liftoff, touchdown, x_toe,
  stance_time, t_apex, valid)``                                   (``F_a`` of eq. 5.1)
``apex_detail``: the apex map plus ``q_td``, ``q_b``, ``t_b``, ``q_lo``, ``t_td``,
``valid_bottom`` (for ``map_step`` and the JSON interface)

and, built on first use by ``error_function_of(method)``,
``apex_error(apex, u, y_ground, m, l0, g, f_wind) -> (apex_map's outputs, error_position,
error_speed, error_valid)``: the apex map and the estimated error of ``apex_next``'s position
[m] and speed [m/s], the summed disagreements along the map's ``error_chain``
(``StanceMap.error_chain``); ``error_valid`` where the map and every map of the chain are. The
map itself is evaluated once, for both.

with ``q`` in the ``POLAR`` layout about the toe, ``u`` in the ``CONTROL`` layout, ``apex`` and
``apex_next`` in the ``APEX`` layout (absolute), ``liftoff`` and ``touchdown`` in the ``BODY``
layout (absolute); see ``slipopt.layouts``. The stance part ignores the wind; the flight parts
include it. ``valid`` is 1 where every ``sqrt`` and ``asin`` argument stayed in its domain, the
leg reaches the ground and the body rises after liftoff; elsewhere the outputs are finite but
meaningless.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import casadi as ca

from ..dynamics import flight
from ..dynamics.coordinates import polar_to_cartesian
from ..layouts import APEX, BODY, CONTROL, POLAR
from .base import StanceMap
from .catalog import get_map
from .common import Guard

__all__ = ["MapFunctions", "functions", "functions_of", "error_function_of", "error_chain", "DEFAULT_JUDGE"]


@dataclass(frozen=True)
class MapFunctions:
    """The Functions of one stance map (see module docstring)."""

    td_to_bottom: ca.Function
    bottom_to_lo: ca.Function
    td_to_lo: ca.Function
    apex_map: ca.Function
    apex_detail: ca.Function
    method: StanceMap


def _stance_function(name, method_fn, in_name, out_name):
    q, u = POLAR.sym("q"), CONTROL.sym("u")
    m, l0, g = ca.SX.sym("m"), ca.SX.sym("l0"), ca.SX.sym("g")
    guard = Guard()
    q_out, t = method_fn(guard, q, CONTROL.unpack(u), dict(m=m, l0=l0, g=g))
    return ca.Function(name, [q, u, m, l0, g],
                       [ca.densify(q_out), ca.densify(t), ca.densify(guard.valid)],
                       [in_name, "u", "m", "l0", "g"], [out_name, "t", "valid"], {"cse": True})


def _apex_inputs(leg: bool = False):
    """The inputs of an apex map; with ``leg``, the leg-mass model's ``leg_mass`` too (the
    detailed map of ``map_step``; the compiled batch kernels keep the massless leg)."""
    apex, u = APEX.sym("apex"), CONTROL.sym("u")
    yg, m, l0, g, fw = (ca.SX.sym(n) for n in ("y_ground", "m", "l0", "g", "f_wind"))
    ins = dict(apex=apex, u=u, y_ground=yg, m=m, l0=l0, g=g, f_wind=fw)
    if leg:
        ins["leg_mass"] = ca.SX.sym("leg_mass")
    return ins


def _apex_expressions(method: StanceMap, detail: bool, ins=None):
    ins = _apex_inputs() if ins is None else ins
    apex, u, yg, m, l0, g, fw = (ins[n] for n in ("apex", "u", "y_ground", "m", "l0", "g", "f_wind"))
    ud = CONTROL.unpack(u)
    a = APEX.unpack(apex)
    par = dict(m=m, l0=l0, g=g)
    # the step in the frame of its apex (x = 0 there), moved back at the end: no digits lost
    # to a large x
    td = flight.touchdown_polar().call(dict(a, x=0, theta_td=ud["theta_td"], r_td=ud["r_td"],
                                            y_ground=yg, m=m, g=g, f_wind=fw))
    q_td = td["q_td"]
    guard = Guard()
    q_lo, t_st = method.td_to_lo(guard, q_td, ud, par)
    lo = polar_to_cartesian().call(dict(q=q_lo, x_toe=td["x_toe"], y_ground=yg))
    body = {f: lo[f] for f in BODY.fields}
    if "leg_mass" in ins:  # the leg latched at liftoff (flight.leg_latch)
        after = flight.leg_latch().call(dict(vx=lo["vx"], vy=lo["vy"], leg_mass=ins["leg_mass"]))
        body.update(vx=after["vx_after"], vy=after["vy_after"])
    ap = flight.liftoff_to_apex().call(dict(body, m=m, g=g, f_wind=fw))
    valid = ca.logic_and(ca.logic_and(guard.valid, td["valid"]), ap["valid"])
    x0 = a["x"]
    outs = dict(apex_next=APEX.pack(x=x0 + ap["x_apex"], y=ap["y_apex"], vx=ap["vx_apex"]),
                liftoff=BODY.pack(dict({f: lo[f] for f in BODY.fields}, x=x0 + lo["x"])),
                touchdown=BODY.pack(x=x0 + td["x_td"], y=td["y_td"], vx=td["vx_td"], vy=td["vy_td"]),
                x_toe=x0 + td["x_toe"], stance_time=t_st,
                t_apex=td["t_fall"] + t_st + ap["t_rise"], valid=valid)
    if detail:
        g2 = Guard()
        q_b, t_b = method.td_to_bottom(g2, q_td, ud, par)
        outs.update(q_td=q_td, q_b=q_b, t_b=t_b, q_lo=q_lo, t_td=td["t_fall"], valid_bottom=g2.valid)
    return ins, outs


#: the map that judges every map without a chain of its own (``StanceMap.error_chain``)
DEFAULT_JUDGE = "split_vs"


def error_chain(method: StanceMap) -> list[StanceMap]:
    """``method``'s error chain (``StanceMap.error_chain``), the default one filled in."""
    chain = method.error_chain()
    if chain is None:
        judge = get_map(DEFAULT_JUDGE)
        return [judge, *error_chain(judge)]
    return chain


def _error_expressions(method: StanceMap):
    """``apex_error``'s inputs and outputs: ``method``'s apex map, and ``sum_i |A_i - A_{i+1}|``
    over the apexes of ``method`` and its error chain, in position (x, y) and in speed."""
    ins = _apex_inputs()
    outs = [_apex_expressions(mp, False, ins)[1] for mp in [method, *error_chain(method)]]
    own, *_ = outs
    pos, speed, valid = ca.SX(0), ca.SX(0), own["valid"]
    for a, b in pairwise(outs):
        d = APEX.unpack(a["apex_next"] - b["apex_next"])
        pos = pos + ca.sqrt(d["x"] ** 2 + d["y"] ** 2)
        speed = speed + ca.fabs(d["vx"])
        valid = ca.logic_and(valid, b["valid"])
    return ins, dict(own, error_position=pos, error_speed=speed, error_valid=valid)


_FUNCTIONS: dict[tuple, MapFunctions] = {}


def functions_of(method: StanceMap) -> MapFunctions:
    """The Functions of the stance map object ``method``, built once per definition
    (``method.key()``)."""
    key = method.key()
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _build(key, method)
    return _FUNCTIONS[key]


def _build(key: tuple, method: StanceMap) -> MapFunctions:
    base = "_".join(str(k) for k in key)
    fs = dict(td_to_bottom=_stance_function(f"{base}_td_to_bottom", method.td_to_bottom, "q_td", "q_b"),
              bottom_to_lo=_stance_function(f"{base}_bottom_to_lo", method.bottom_to_lo, "q_b", "q_lo"),
              td_to_lo=_stance_function(f"{base}_td_to_lo", method.td_to_lo, "q_td", "q_lo"))
    for name, detail in (("apex_map", False), ("apex_detail", True)):
        fs[name] = _function(f"{base}_{name}", *_apex_expressions(method, detail, _apex_inputs(leg=detail)))
    return MapFunctions(**fs, method=method)


def _function(name, ins, outs):
    return ca.Function(name, list(ins.values()), [ca.densify(o) for o in outs.values()],
                       list(ins), list(outs), {"cse": True})


_ERRORS: dict[tuple, ca.Function] = {}


def error_function_of(method: StanceMap) -> ca.Function:
    """``apex_error`` of the stance map object ``method`` (module docstring), built once per
    definition."""
    key = method.key()
    if key not in _ERRORS:
        _ERRORS[key] = _function("_".join(str(k) for k in key) + "_apex_error", *_error_expressions(method))
    return _ERRORS[key]


def functions(name: str, **options) -> MapFunctions:
    """The named CasADi Functions of stance map ``name`` (module docstring)."""
    return functions_of(get_map(name, **options))
