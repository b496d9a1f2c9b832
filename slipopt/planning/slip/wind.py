"""The wind a SLIP stride showed: the horizontal force (``Params.f_wind``) under which the exact
step of the control flown from the apex measured before it ends at the apex measured after it.

The planner's model has no wind, and a stop goal is where that tells most: a hop in place a
metre or more above ``l0`` flies a second per stride, and the push that shifts its touchdown
by millimetres tilts the leg it lands on, so that the stance ends 5-12 cm/s from rest (0.02 N,
``rough``'s stop at 2.7 m). Solving the next stance under the wind the last one showed lets the
hold lean into it. The estimate is one Gauss-Newton step on the force from the exact step
(``exact.batch.step_batch``, over the ground the toe comes down on in the planner's map,
``dynamics.footholds.find_foothold``), kept only
when it explains most of the miss: a miss the wind cannot explain (a ground mapped wrong) is
left to the confirmations that follow.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ...dynamics.footholds import find_foothold
from ...exact.batch import step_batch
from ...layouts import APEX
from ...quantities import Apex, Control, Params
from ...results import Status
from ...terrain import Terrain

__all__ = ["wind_of", "newton_step", "FIT", "LIMIT"]

#: the finite-difference step on the force [N]
_STEP = 0.01
#: the largest wind a fit may give, over the weight ``m g`` (0.49 N for the default hopper,
#: 25 times the Monte-Carlo's): beyond it the miss is not a wind
LIMIT = 0.05
#: the share of the last stride's miss (scaled by the tolerance) the fitted wind must leave
FIT = 0.5


def newton_step(miss: Callable[[float], np.ndarray | None], p: float, e: np.ndarray, step: float) -> float | None:
    """One Gauss-Newton step on the scalar ``p`` for the residual ``miss`` (``e = miss(p)``), its
    derivative a forward difference of ``step``; None where the nudged residual fails or does not
    move (also ``slip.ground``'s)."""
    nudged = miss(p + step)
    if nudged is None:
        return None
    j = (nudged - e) / step
    if not np.any(j):
        return None
    return p - float(j @ e) / float(j @ j)


def wind_of(start: np.ndarray, u: np.ndarray, end: np.ndarray, terrain: Terrain, params: Params,
            scale: tuple[float, float, float]) -> Params:
    """``params`` with the wind under which the exact step of the control ``u`` (``CONTROL``)
    from the apex ``start`` ends nearest the apex ``end`` (both ``APEX``, as measured), the miss
    in each coordinate over ``scale`` [m, m, m/s]; ``params`` itself when no stride ends there
    or the wind leaves more than ``FIT`` of the miss (module docstring)."""
    x = np.asarray(start, dtype=float).reshape(APEX.size)
    c = np.asarray(u, dtype=float).reshape(-1)
    b = np.asarray(end, dtype=float).reshape(APEX.size)
    s = np.asarray(scale, dtype=float)
    if not (np.isfinite(x).all() and np.isfinite(c).all() and np.isfinite(b).all()):
        return params

    # the ground the toe comes down on (under the model's wind: a wind moves it by millimetres)
    f0 = params.f_wind
    try:
        foot = find_foothold(Apex.from_array(x), Control.from_array(c), params, terrain)
    except ValueError:  # the toe would start under the ground
        return params
    if foot.status != Status.OK or foot.y_ground is None:
        return params
    h = foot.y_ground

    def miss(f: float) -> np.ndarray | None:
        """The scaled miss of the exact step under the force ``f`` [N] over the foothold's
        ground; None where the step fails."""
        try:
            e = step_batch(x[None, :], c[None, :], replace(params, f_wind=f), h)
        except ValueError:  # a force beyond the documented range
            return None
        if not e.ok[0]:
            return None
        (apex,) = e.apex
        return (apex - b) / s

    e0 = miss(f0)
    if e0 is None:
        return params
    f = newton_step(miss, f0, e0, _STEP)
    if f is None or abs(f) > LIMIT * params.m * params.g:
        return params
    fitted = miss(f)
    if fitted is None or np.linalg.norm(fitted) > FIT * np.linalg.norm(e0):
        return params
    return replace(params, f_wind=f)
