"""The ideal plant: the exact SLIP of ``slipopt.step`` (the reference simulator)."""

from __future__ import annotations

from typing import Any

from ..exact.reference import step
from ..quantities import Apex, Control, Params, check_leg_mass
from ..results import Status
from ..terrain import Terrain
from .base import PlantStride

__all__ = ["ExactSLIP"]


class ExactSLIP:
    """The exact SLIP as a plant: each stride is ``slipopt.step`` from the current apex, on
    ``terrain`` (flat at 0 by default) with ``params``; ``record`` keeps each stride's dense
    body path (``PlantStride.trajectory``); ``leg_mass`` (a share of the body's mass) latches a
    leg of that mass at each liftoff (``step``'s leg-mass model)."""

    def __init__(self, terrain: Terrain | str | list[Any] | None = None, params: Params | None = None,
                 record: bool = False, leg_mass: float = 0.0) -> None:
        self.terrain = Terrain.load(terrain)
        self.params = Params() if params is None else params
        if not isinstance(self.params, Params):
            raise ValueError(f"params must be a Params, got {type(self.params).__name__}")
        self.record = bool(record)
        self.leg_mass = check_leg_mass(leg_mass)
        self.apex: Apex | None = None

    def reset(self, apex: Apex) -> None:
        if not isinstance(apex, Apex):
            raise ValueError(f"apex must be an Apex, got {type(apex).__name__}")
        self.apex = apex

    def stride(self, control: Control) -> PlantStride:
        if self.apex is None:
            raise ValueError("the plant has no state: call reset(apex) first")
        r = step(self.apex, control, self.params, self.terrain, dense=self.record, leg_mass=self.leg_mass)
        if r.status is not Status.OK:
            self.apex = None
            return PlantStride(r.status.value, None, r.message, r.x_toe, r.trajectory)
        assert r.apex is not None
        self.apex = r.apex
        return PlantStride("ok", r.apex, "", r.x_toe, r.trajectory)
