"""Apex return maps evaluated at many points at once, through compiled C.

``apex_map_batch`` is the maps' counterpart of ``slipopt.step_batch``: the same ``(n, 3)`` apex
and ``(n, 5)`` control arrays (``APEX`` and ``CONTROL`` layouts), the map's ``apex_map`` Function
compiled and mapped over the rows; NaN with ``valid = False`` where the map leaves its domain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..jit import RowKernel
from ..layouts import CONTROL
from ..model import Params, check_batch, check_rows, column
from ..symbolic import mapped
from .base import StanceMap
from .catalog import get_map
from .functions import functions_of

__all__ = ["MapBatch", "apex_map_batch"]

_COMPILED: dict[tuple[object, ...], RowKernel] = {}
#: inputs of ``apex_map`` shared by every point; the others (apex, u, y_ground) are per point
_SHARED = ("m", "l0", "g", "f_wind")
#: the outputs of every map's ``apex_map`` (``slipopt.maps.functions``)
_OUTPUTS = ("apex_next", "liftoff", "touchdown", "x_toe", "stance_time", "t_apex", "valid")


def _compiled_apex_map(method: StanceMap) -> RowKernel:
    """The compiled apex map of ``method``; with a warm cache its symbolic graph is never
    built (the cache key is the map's definition key)."""
    key = method.key()
    if key not in _COMPILED:
        _COMPILED[key] = RowKernel("slipopt_map_" + "_".join(str(k) for k in key), key,
                                   lambda: functions_of(method).apex_map, shared=_SHARED)
    return _COMPILED[key]


@dataclass(frozen=True)
class MapBatch:
    """Apex-map results for ``n`` points (rows); NaN where ``valid`` is False.

    ``apex``: next apex (``APEX`` layout); ``liftoff``: body state at liftoff (``BODY`` layout);
    ``x_toe``, ``stance_time``, ``t_apex`` as in ``slipopt.exact``.
    """

    apex: np.ndarray
    liftoff: np.ndarray
    x_toe: np.ndarray
    stance_time: np.ndarray
    t_apex: np.ndarray
    valid: np.ndarray


def apex_map_batch(name: str, apex: ArrayLike, control: ArrayLike, params: Params = Params(),
                   y_ground: ArrayLike = 0.0, compile: bool = True, **options: Any) -> MapBatch:
    """Evaluate the apex return map of stance map ``name`` at ``n`` points (compiled,
    vectorised).

    ``apex`` is ``(n, 3)``, ``control`` ``(n, 5)`` as in ``step_batch``. Single-stiffness maps
    (``geyer``, ``schwind``, ``gravity``, ``momentum``) need ``k_d == k_c``.
    """
    method = get_map(name, **options)
    apex, control = check_batch(apex, control, params)
    n = apex.shape[0]
    yg = column("y_ground", y_ground, n)
    if not method.two_phase:
        k_c, k_d = control[:, CONTROL.k_c], control[:, CONTROL.k_d]
        check_rows("k_d", k_d, k_d == k_c, f"must equal k_c: {name!r} is a single-stiffness map")
    shared = [getattr(params, p) for p in _SHARED]
    if compile:
        kernel = _compiled_apex_map(method)
        assert tuple(kernel.name_out) == _OUTPUTS
        out = kernel(apex, control, yg[:, None], *shared)
    else:
        f = functions_of(method).apex_map
        out = [o.full().T for o in mapped(f, n)(apex.T, control.T, yg[None, :], *shared)]
    res = dict(zip(_OUTPUTS, out, strict=True))
    ok = res["valid"].ravel() > 0.5
    cols = dict(apex=res["apex_next"], liftoff=res["liftoff"], x_toe=res["x_toe"].ravel(),
                stance_time=res["stance_time"].ravel(), t_apex=res["t_apex"].ravel())
    for a in cols.values():
        a[~ok] = np.nan
    return MapBatch(**cols, valid=ok)
