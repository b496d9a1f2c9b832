"""Neutral touchdown angle of the exact SLIP, found numerically.

Two definitions are used by the thesis (spec-notes, "readings"):

``"symmetric"`` (section 3.2.2)
    the angle whose step is symmetric, ``theta_lo = -theta_td``; with ``k_c = k_d`` and
    rest-length legs it returns the body to its own apex height and speed.
``"vertical_bottom"`` (section 3.3.3, footnote 5)
    the angle whose leg is vertical at the bottom, ``theta_b = 0``; equal to the first when
    ``k_c = k_d``, and the one used for two-phase stiffness (``k_d != k_c``).

Both are roots of a residual that grows with ``theta_td`` for a forward hopper; a step that
fails at large angles (it bounces backwards and falls) counts as a positive residual.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..layouts import APEX, CONTROL, EVENT
from ..quantities import Apex, Control, Params
from .batch import step_batch

__all__ = ["neutral_angle", "neutral_angle_batch", "DEFINITIONS"]

DEFINITIONS = ("symmetric", "vertical_bottom")
# Search bracket [rad]: a forward hopper's neutral angle lies in [0, pi/2).
_BRACKET = (0.0, 1.45)


def _check_definition(definition):
    if definition not in DEFINITIONS:
        raise ValueError(f"definition must be one of {DEFINITIONS}, got {definition!r}")


def neutral_angle(apex: Apex, k_c: float, k_d: float | None = None, params: Params = Params(),
                  definition: str = "symmetric", xtol: float = 1e-13) -> float:
    """Neutral touchdown angle [rad] for ``apex`` on flat ground at 0, with the reference simulator.

    Rest-length touchdown and liftoff. For ``vx < 0`` the mirror image is solved.
    """
    from .reference import step  # the scalar search is the reference simulator's user

    _check_definition(definition)
    k_d = k_c if k_d is None else k_d
    if apex.vx < 0:
        return -neutral_angle(Apex(-apex.x, apex.y, -apex.vx), k_c, k_d, params, definition, xtol)
    if apex.vx == 0:
        return 0.0

    def residual(theta):
        r = step(apex, Control(theta, params.l0, params.l0, k_c, k_d), params, clearance=0.0)
        if definition == "vertical_bottom":
            return r.bottom.theta if r.bottom is not None else 1.0
        return r.liftoff.theta + theta if r.liftoff is not None else 1.0

    lo, hi = _BRACKET
    hi = min(hi, math.acos(min(apex.y / params.l0, 1.0)) - 1e-9) if apex.y < params.l0 else hi
    if residual(lo) >= 0 or residual(hi) <= 0:
        raise ValueError(f"no neutral angle in [{lo}, {hi:.3g}] rad for apex {apex}, "
                         f"k_c = {k_c!r}, k_d = {k_d!r}")
    from scipy.optimize import brentq

    return brentq(residual, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps)


def neutral_angle_batch(y: ArrayLike, vx: ArrayLike, k_c: ArrayLike, k_d: ArrayLike | None = None,
                        params: Params = Params(),
                        definition: str = "symmetric", xtol: float = 2e-16) -> np.ndarray:
    """Neutral angles [rad] of many apex states at once: a vectorised bracketing root search
    (Chandrupatla's method, ``scipy.optimize.elementwise.find_root``: inverse quadratic
    interpolation safeguarded by bisection) on ``step_batch``, about 16 passes.

    ``y, vx, k_c, k_d`` broadcast to one shape; apex heights are above flat ground at 0. Each
    root is found to ``xtol`` [rad] (the bisection of earlier versions stopped at
    ``1.45 / 2**52 ~ 3e-16``). NaN marks a state whose residual does not change sign over the
    bracket (none in the thesis's domains).
    """
    from scipy.optimize.elementwise import find_root

    _check_definition(definition)
    y, vx, k_c = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (y, vx, k_c)))
    k_d = k_c if k_d is None else np.broadcast_to(np.asarray(k_d, dtype=float), y.shape)
    shape = y.shape
    y, vx, k_c, k_d = (a.ravel() for a in (y, vx, k_c, k_d))
    sign = np.where(vx < 0, -1.0, 1.0)
    speed = np.abs(vx)
    l0 = params.l0

    def residual(theta, y, speed, k_c, k_d):
        # the solver passes the states still searching, in its own shape
        shp = theta.shape
        theta, y, speed, k_c, k_d = (np.broadcast_to(a, shp).ravel()
                                     for a in (theta, y, speed, k_c, k_d))
        m = theta.size
        ctrl = CONTROL.stack(theta_td=theta, r_td=np.full(m, l0), r_lo=np.full(m, l0), k_c=k_c,
                             k_d=k_d)
        br = step_batch(APEX.stack(x=np.zeros(m), y=y, vx=speed), ctrl, params, clearance=-np.inf)
        if definition == "vertical_bottom":
            res = br.bottom[:, EVENT.theta]
        else:
            res = br.liftoff[:, EVENT.theta] + theta
        return np.where(np.isfinite(res), res, 1.0).reshape(shp)

    lo = np.zeros(y.size)
    hi = np.full(y.size, _BRACKET[1])
    if (y < l0).any():
        hi = np.where(y < l0, np.arccos(np.minimum(y / l0, 1.0)) - 1e-9, hi)
    found = find_root(residual, (lo, hi), args=(y, speed, k_c, k_d),
                      tolerances=dict(xatol=xtol, xrtol=xtol, fatol=0.0, frtol=0.0))
    out = np.where(found.success, found.x, np.nan) * sign
    out[speed == 0] = 0.0
    return out.reshape(shape)
