"""A plant made to fly as the exact SLIP does (``Compensated``): what a planner or a
controller that plans with the massless SLIP needs from a plant that is not one.

Each control ``u`` given to it is first flown on the exact SLIP (``slipopt.step``): that apex is
what its caller planned. A deadbeat controller of its own (for a leg with mass, a
``LegMassAware``) is asked for that apex, through a model-mismatch correction, and its control is
what the plant flies; the correction learns from each stride. A control the SLIP itself cannot
fly (or one the controller finds no answer to) is passed to the plant as it is."""

from __future__ import annotations

from typing import Any

from ..exact.reference import step
from ..quantities import Apex, Control, Params
from .base import Plant, PlantStride, check_controller, check_plant
from .correction import Correction, get_correction

__all__ = ["Compensated", "compensated_for_leg"]


class Compensated:
    """``plant`` flying the exact SLIP's apex-to-apex map (module docstring): ``controller``
    (any ``make_step``: a ``Deadbeat`` on the exact model, all of whose controls are free in the
    ``free`` mode, or a ``LegMassAware`` around one) solves each stride for the SLIP's apex of the
    control given, through ``correct`` (``get_correction``: True the ratio estimator). Keeps the
    plant's ``terrain`` and ``params``; ``last`` is the controller's answer of the last stride."""

    def __init__(self, plant: Plant, controller: Any, correct: bool | str | Correction | None = True,
                 params: Params | None = None) -> None:
        self.plant, self.controller = check_plant(plant), check_controller(controller)
        self.correction = get_correction(correct)
        self.terrain = getattr(plant, "terrain", None)
        self.params = params or getattr(plant, "params", None) or Params()
        self.apex: Apex | None = None
        self.last: Any = None

    def reset(self, apex: Apex) -> None:
        self.plant.reset(apex)
        self.correction.reset()
        if callable(getattr(self.controller, "reset", None)):
            self.controller.reset()
        self.apex = apex

    def stride(self, control: Control) -> PlantStride:
        if self.apex is None:
            raise ValueError("the plant has no state: call reset(apex) first")
        apex = self.apex
        planned = step(apex, control, self.params, self.terrain)
        flown, res = control, None
        if planned.ok and planned.apex is not None:
            res = self.controller.make_step(apex, self.correction.target(apex, planned.apex), terrain=self.terrain)
            if res.control is not None:
                flown = res.control
        if flown is control and hasattr(self.controller, "leg"):
            self.controller.leg = None  # the leg flown is not the one the controller predicted
        self.last = res
        s = self.plant.stride(flown)
        if s.ok and s.apex is not None and res is not None and res.control is not None and res.predicted is not None:
            self.correction.update(apex, res.predicted, s.apex)
        self.apex = s.apex
        return s


def compensated_for_leg(plant: Plant, leg_mass: float, controller: Any = None) -> Compensated:
    """``plant`` (a hopper with a leg of ``leg_mass``, a share of the body's mass, that holds the
    leg at its liftoff angle and swings it in the descent: the MuJoCo hopper) compensated the
    default way: the free mode on the exact model (``controller``, built here if None: every
    control free, so any SLIP apex can be asked for) planning with the leg-mass model, latch and
    swing (``LegMassAware``), and the ratio estimator on the rest."""
    from ..control.deadbeat import Deadbeat
    from .leg_model import LegMassAware

    free = Deadbeat("free", "exact").prepare() if controller is None else controller
    return Compensated(plant, LegMassAware(free, leg_mass, swing=True))
