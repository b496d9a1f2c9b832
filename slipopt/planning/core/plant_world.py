"""Any plant as the planning core's ``World`` (``PlantWorld``): the reactive executor's strides
flown by a ``slipopt.plants`` plant (the MuJoCo hopper, or a robot behind the same interface)
instead of the policy set's own simulator. For hoppers whose controls are the SLIP's
(``CONTROL``: ``theta_td, r_td, r_lo, k_c, k_d``)."""

from __future__ import annotations

import math

import numpy as np

from ...plants.base import Plant, check_plant
from ...quantities import Apex, Control, Params
from ...terrain import Terrain
from .geometry import Ground
from .protocols import Flight, as_start

__all__ = ["PlantWorld"]

#: an apex handed to ``stride`` within this of the plant's own [m, m/s] is where the plant is
_SAME = 1e-12


class PlantWorld:
    """``plant`` over its ``terrain`` (the plant's, if it has one). The plant keeps its state
    between strides: it is reset only when a stride starts from an apex other than the one its
    last stride reached (the first stride of a run). An apex is one the hopper can be at when the
    body is at least ``l0`` above the ground under it, as the SLIP's world."""

    def __init__(self, plant: Plant, terrain: Terrain | str | None = None, params: Params | None = None):
        self.plant = check_plant(plant)
        own = getattr(plant, "terrain", None)
        self.terrain = Terrain.load(terrain if terrain is not None else own)
        self.params = params or getattr(plant, "params", None) or Params()
        self._ground = Ground(self.terrain)
        self._at: np.ndarray | None = None

    def free(self, X: np.ndarray) -> np.ndarray:
        return self._ground.clear(X, self.params.l0)

    def check_start(self, apex: object) -> np.ndarray:
        self._at = None  # a new run: the first stride resets the plant
        return as_start(apex, self.free)

    def stride(self, apex, u) -> Flight:
        """One stride of the plant from ``apex`` (``APEX``) with ``u`` (``CONTROL``); ``crashed``
        with the plant's status as the reason when it fails."""
        a = np.asarray(apex, dtype=float)
        if self._at is None or np.max(np.abs(a - self._at)) > _SAME:
            self.plant.reset(Apex.from_array(a))
        s = self.plant.stride(Control.from_array(np.asarray(u, dtype=float)))
        tr = s.trajectory
        path = np.column_stack([tr.x, tr.y]) if tr is not None else np.zeros((0, 2))
        x_td = s.x_toe if s.x_toe is not None else math.nan
        y_td = self.terrain.height_at(x_td) if math.isfinite(x_td) else math.nan
        if not s.ok or s.apex is None:
            self._at = None
            return Flight("crashed", s.status, x_td, y_td, path=path)
        self._at = np.array(s.apex.as_list())
        return Flight("ok", "", x_td, y_td, math.nan, self._at.copy(), path)
