"""Apex return maps evaluated at many points at once, through compiled C.

``apex_map_batch`` is the maps' counterpart of ``slipopt.step_batch``: the same ``(n, 3)`` apex
and ``(n, 5)`` control arrays (``APEX`` and ``CONTROL`` layouts), the map's ``apex_map`` Function
compiled and mapped over the rows; NaN with ``valid = False`` where the map leaves its domain.
With ``error=True`` it also evaluates the map's error estimate (``functions.error_function_of``)
and says which rows it ``trusted``: those whose estimated position error is at most
``tolerance`` of the predicted step (PE_ap's measure, docs/maps.md "Error estimates").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..jit import RowKernel
from ..layouts import APEX, CONTROL
from ..quantities import Params, check_batch, check_rows, column
from ..symbolic import mapped
from .base import StanceMap
from .catalog import get_map
from .functions import error_function_of, functions_of

__all__ = ["MapBatch", "apex_map_batch", "TRUST"]

#: the error, as a fraction of the predicted step, up to which ``trusted`` holds (1 %: the
#: accuracy goal over the control box)
TRUST = 0.01

_COMPILED: dict[tuple[object, ...], RowKernel] = {}
#: inputs of ``apex_map`` shared by every point; the others (apex, u, y_ground) are per point
_SHARED = ("m", "l0", "g", "f_wind")
#: the outputs of every map's ``apex_map`` (``slipopt.maps.functions``)
_OUTPUTS = ("apex_next", "liftoff", "touchdown", "x_toe", "stance_time", "t_apex", "valid")
#: what ``apex_error`` adds to them (``functions.error_function_of``)
_ERROR_OUTPUTS = ("error_position", "error_speed", "error_valid")


def _compiled_apex_map(method: StanceMap, error: bool = False) -> RowKernel:
    """The compiled apex map of ``method`` (its error estimate with ``error``); with a warm
    cache its symbolic graph is never built (the cache key is the map's definition key)."""
    key = (*method.key(), "error") if error else method.key()
    if key not in _COMPILED:
        build = (lambda: error_function_of(method)) if error else (lambda: functions_of(method).apex_map)
        _COMPILED[key] = RowKernel("slipopt_map_" + "_".join(str(k) for k in key), key, build, __name__,
                                   shared=_SHARED, what=f"the {method.name} map" + (" and its error" if error else ""))
    return _COMPILED[key]


@dataclass(frozen=True)
class MapBatch:
    """Apex-map results for ``n`` points (rows); NaN where ``valid`` is False.

    ``apex``: next apex (``APEX`` layout); ``liftoff``: body state at liftoff (``BODY`` layout);
    ``x_toe``, ``stance_time``, ``t_apex`` as in ``slipopt.exact``. With ``error=True``:
    ``error_position`` [m] and ``error_speed`` [m/s], the estimated errors of the next apex's
    position and speed (NaN where the map or its error chain leaves its domain), and
    ``trusted``, the rows whose estimate is within the tolerance; None otherwise.
    """

    apex: np.ndarray
    liftoff: np.ndarray
    x_toe: np.ndarray
    stance_time: np.ndarray
    t_apex: np.ndarray
    valid: np.ndarray
    error_position: np.ndarray | None = None
    error_speed: np.ndarray | None = None
    trusted: np.ndarray | None = None


def apex_map_batch(name: str, apex: ArrayLike, control: ArrayLike, params: Params = Params(),
                   y_ground: ArrayLike = 0.0, compile: bool = True, error: bool = False,
                   tolerance: float = TRUST, **options: Any) -> MapBatch:
    """Evaluate the apex return map of stance map ``name`` at ``n`` points (compiled,
    vectorised).

    ``apex`` is ``(n, 3)``, ``control`` ``(n, 5)`` as in ``step_batch``. Single-stiffness maps
    (``geyer``, ``schwind``, ``gravity``, ``momentum``) need ``k_d == k_c``. ``error``: also
    the error estimate and ``trusted`` (module docstring), at ``tolerance`` of the step.
    """
    if not (isinstance(tolerance, (int, float)) and 0 < tolerance < 1):
        raise ValueError(f"tolerance = {tolerance!r}: must be a fraction of the step in (0, 1)")
    method = get_map(name, **options)
    apex, control = check_batch(apex, control, params)
    n = apex.shape[0]
    yg = column("y_ground", y_ground, n)
    if not method.two_phase:
        k_c, k_d = control[:, CONTROL.k_c], control[:, CONTROL.k_d]
        check_rows("k_d", k_d, k_d == k_c, f"must equal k_c: {name!r} is a single-stiffness map")
    shared = [getattr(params, p) for p in _SHARED]

    # with ``error``, one kernel gives the apex map and its error estimate
    names = _OUTPUTS + _ERROR_OUTPUTS if error else _OUTPUTS
    if compile:
        kernel = _compiled_apex_map(method, error)
        assert tuple(kernel.name_out) == names
        out = kernel(apex, control, yg[:, None], *shared)
    else:
        f = error_function_of(method) if error else functions_of(method).apex_map
        out = [o.full().T for o in mapped(f, n)(apex.T, control.T, yg[None, :], *shared)]
    res = dict(zip(names, out, strict=True))
    ok = res["valid"].ravel() > 0.5
    cols = dict(apex=res["apex_next"], liftoff=res["liftoff"], x_toe=res["x_toe"].ravel(),
                stance_time=res["stance_time"].ravel(), t_apex=res["t_apex"].ravel())
    for a in cols.values():
        a[~ok] = np.nan
    if not error:
        return MapBatch(**cols, valid=ok)
    e_pos, e_speed, e_ok = (res[k].ravel().copy() for k in _ERROR_OUTPUTS)
    both = ok & (e_ok > 0.5)
    e_pos[~both], e_speed[~both] = np.nan, np.nan
    step = np.hypot(*(cols["apex"] - apex)[:, [APEX.x, APEX.y]].T)
    # the exact step is at least ``step - error`` long: trusted when the error is within
    # ``tolerance`` of that
    with np.errstate(invalid="ignore"):
        trusted = both & (e_pos <= tolerance * (step - e_pos))
    return MapBatch(**cols, valid=ok, error_position=e_pos, error_speed=e_speed, trusted=trusted)
