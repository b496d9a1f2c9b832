"""The thesis's deadbeat solver, for comparison: two nested one-dimensional searches
(Tables 5.3 to 5.5) with the costs of eqs. 5.6 and 5.7, on a stance map.

The outer search chooses the mode's second free control (for LLC the total leg shortening
``s``, one to one with the thesis's ``r_td``; ``k`` for LSC; ``k_c`` for TPSC), the inner one
the touchdown angle for it; both are scipy's bounded scalar minimiser
(``minimize_scalar(method="bounded")``, Brent's method on an interval). The relations of the
modes, the bounds and the map are the very ones the single-NLP controller uses.

Readings of the costs (docs/deadbeat.md):

* inner (eq. 5.6): ``w1 F_DT^2 + w2 (vx_target - vx_lo)^2 + w3 D_ss``, with ``F_DT`` the
  horizontal distance from the predicted liftoff point to the flight path that ends at the
  target apex (at the liftoff's height), ``pi_2`` the horizontal velocity (which flight keeps),
  and ``D_ss`` the Euclidean distance of the target from the predicted apex ``(x, y, vx)``;
* outer (eq. 5.7): ``w2 (vx_target - vx)^2 + w3 D_ss``; ``w1 = w2 = w3 = 1``.
"""

from __future__ import annotations

import math
import time
from functools import cache

import casadi as ca
import numpy as np

from ..control.bounds import Bounds, nominal_stiffness
from ..control.deadbeat import DeadbeatResult
from ..control.judge import TOL
from ..control.modes import DB_PARAM, get_mode
from ..layouts import APEX, BODY, CONTROL
from ..maps.catalog import get_map
from ..maps.functions import functions_of
from ..quantities import Apex, Control, Params

__all__ = ["nested_deadbeat", "WEIGHTS", "INVALID"]

#: w1, w2, w3 of eqs. 5.6 and 5.7
WEIGHTS = (1.0, 1.0, 1.0)
#: the cost of a control outside the map's domain (no bottom, no liftoff): above any real cost
INVALID = 1e10


@cache
def _relations(mode_name: str):
    """The mode's relation and box as numeric Functions: ``u(z, p, r_b)``, ``box(p, ulo, uhi)``."""
    mode = get_mode(mode_name)
    z, p = mode.layout.sym("z"), DB_PARAM.sym("p")
    r_b, ulo, uhi = ca.SX.sym("r_b"), CONTROL.sym("ulo"), CONTROL.sym("uhi")
    u = ca.Function("u", [z, p, r_b], [CONTROL.pack(mode.control(z, p, r_b))])
    lb, ub = mode.box(p, ulo, uhi)
    return u, ca.Function("box", [p, ulo, uhi], [lb, ub])


def nested_deadbeat(mode: str, model: str, apex: Apex, target: Apex, k: float | None = None,
                    params: Params = Params(), bounds: Bounds | None = None, y_ground: float = 0.0,
                    xatol: float = 1e-9, **options) -> DeadbeatResult:
    """The control from ``apex`` to ``target`` by the nested line searches (module doc).
    ``iterations`` counts the map evaluations."""
    from scipy.optimize import minimize_scalar

    t0 = time.perf_counter()
    md = get_mode(mode)
    if md.least_effort:
        raise ValueError("the nested searches solve two unknowns; the free mode has five")
    method = get_map(model, **options)
    if md.two_phase and not method.two_phase:
        raise ValueError(f"mode {md.name} needs a two-phase map, not {model!r}")
    bounds = bounds or Bounds.default(params)
    F = functions_of(method).apex_detail
    rel, box = _relations(md.name)
    p = DB_PARAM.pack(x=apex.x, y=apex.y, vx=apex.vx, x_target=target.x, y_target=target.y,
                      vx_target=target.vx, k=k or 0.0, y_ground=y_ground, m=params.m, l0=params.l0,
                      g=params.g, f_wind=params.f_wind, k_nom=nominal_stiffness(params))
    lb, ub = (np.asarray(v).ravel() for v in box(p, bounds.lo, bounds.hi))
    calls = [0]
    w1, w2, w3 = WEIGHTS
    tgt = np.array(target.as_list())

    def predict(theta, second):
        calls[0] += 1
        z = np.array([theta, second])
        r_b = params.l0
        if md.bottom_dependent:
            rest = np.asarray(rel(z, p, 0.5 * params.l0)).ravel()
            rest[CONTROL.k_d] = rest[CONTROL.k_c]
            r_b = float(_call(F, apex, rest, y_ground, params)["q_b"][2])
        u = np.asarray(rel(z, p, r_b)).ravel()
        if not method.two_phase:
            u[CONTROL.k_d] = u[CONTROL.k_c]
        return u, _call(F, apex, u, y_ground, params)

    def usable(d) -> bool:
        return float(d["valid"]) > 0.5 and bool(np.isfinite(d["apex_next"]).all())

    def inner_cost(theta, second):
        _, d = predict(theta, second)
        if not usable(d):  # outside the map's domain: worse than any step it can predict
            return INVALID
        ap, lo = np.asarray(d["apex_next"]).ravel(), BODY.unpack(np.asarray(d["liftoff"]).ravel())
        fall = math.sqrt(max(2 * (target.y - lo["y"]) / params.g, 0.0))
        f_dt = lo["x"] - (target.x - target.vx * fall)
        return (w1 * f_dt**2 + w2 * (target.vx - lo["vx"]) ** 2
                + w3 * float(np.linalg.norm(ap - tgt)))

    def best_theta(second):
        res = minimize_scalar(lambda th: inner_cost(th, second), bounds=(lb[0], ub[0]),
                              method="bounded", options={"xatol": xatol})
        return float(res.x)

    def outer_cost(second):
        th = best_theta(second)
        _, d = predict(th, second)
        if not usable(d):
            return INVALID
        ap = np.asarray(d["apex_next"]).ravel()
        return w2 * (target.vx - ap[APEX.vx]) ** 2 + w3 * float(np.linalg.norm(ap - tgt))

    res = minimize_scalar(outer_cost, bounds=(lb[1], ub[1]), method="bounded",
                          options={"xatol": xatol * max(1.0, abs(ub[1]))})
    second = float(res.x)
    theta = best_theta(second)
    u, d = predict(theta, second)
    if not usable(d):
        return DeadbeatResult("failed", Control.from_array(u), None, math.inf, 0, calls[0],
                              time.perf_counter() - t0, "nested",
                              "the searches ended outside the map's domain")
    ap = np.asarray(d["apex_next"]).ravel()
    w = np.array([1 / params.l0, 1 / params.l0, 1 / math.sqrt(params.g * params.l0)])
    residual = float(np.linalg.norm(w * (ap - tgt)))
    status = "ok" if residual <= max(TOL, 1e3 * xatol) else "infeasible"
    return DeadbeatResult(status, Control.from_array(u), Apex.computed_from(ap), residual, 0, calls[0],
                          time.perf_counter() - t0, "nested")


def _call(F, apex: Apex, u, y_ground: float, params: Params) -> dict:
    out = F(apex=apex.as_list(), u=u, y_ground=y_ground, m=params.m, l0=params.l0, g=params.g,
            f_wind=params.f_wind)
    return {k: np.asarray(v).ravel() if v.numel() > 1 else float(v) for k, v in out.items()}
