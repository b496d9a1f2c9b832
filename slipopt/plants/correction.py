"""Model-mismatch correction: what a controller is asked for so that a plant its model does not
describe exactly lands on the target.

After each stride the estimator compares the controller's prediction (the next apex its model
gives for the control it returned) with the apex the plant reached; before the next solve it
moves the target by what it learnt. Two estimators (both removing a constant mismatch of their
own form in one stride):

- ``Bias``: the mismatch is an offset in ``x``, ``y`` and ``vx`` (``actual - predicted``), asked
  for less next time;
- ``Ratio``: the stride length ``x - x_apex`` and the speed ``vx`` are scaled (``actual /
  predicted``), the height offset: what a leg's mass does (the speed at liftoff shared with the
  leg, ``M / (M + m_leg)``), so one estimate holds across speeds and stride lengths.

``NoCorrection`` asks for the target itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..layouts import APEX
from ..quantities import Apex

__all__ = ["Correction", "NoCorrection", "Bias", "Ratio", "get_correction", "CORRECTIONS"]

#: a ratio is estimated only over a predicted stride at least this long [m] or a predicted speed at
#: least this fast [m/s]; below, the offset is used (a stride in place has no length to scale)
_MIN_LENGTH, _MIN_SPEED = 0.01, 0.05
#: a ratio outside this range is not a model error but a failed stride: it is not learnt
_RATIO_RANGE = (0.5, 2.0)


@runtime_checkable
class Correction(Protocol):
    def reset(self) -> None:
        """Forget what was learnt (a new run)."""

    def target(self, apex: Apex, target: Apex) -> Apex:
        """The target to ask the controller for, from ``apex``, for the plant to reach ``target``."""

    def update(self, apex: Apex, predicted: Apex, actual: Apex) -> None:
        """Learn from one stride from ``apex``: the model predicted ``predicted``, the plant
        reached ``actual``."""


class NoCorrection:
    """The target as it is."""

    def reset(self) -> None:
        pass

    def target(self, apex: Apex, target: Apex) -> Apex:
        return target

    def update(self, apex: Apex, predicted: Apex, actual: Apex) -> None:
        pass


def _gain(gain: float) -> float:
    g = float(gain)
    if not 0.0 < g <= 1.0:
        raise ValueError(f"gain must be in (0, 1], got {gain!r}")
    return g


@dataclass
class Bias:
    """The mismatch as an offset ``actual - predicted`` in ``(x, y, vx)`` [m, m, m/s], learnt with
    ``gain`` (1: the last stride's; below, an exponential average that smooths noise)."""

    gain: float = 1.0
    offset: np.ndarray = field(default_factory=lambda: np.zeros(APEX.size))

    def __post_init__(self) -> None:
        self.gain = _gain(self.gain)

    def reset(self) -> None:
        self.offset = np.zeros(APEX.size)

    def target(self, apex: Apex, target: Apex) -> Apex:
        return Apex.computed_from(np.array(target.as_list()) - self.offset)

    def update(self, apex: Apex, predicted: Apex, actual: Apex) -> None:
        self._learn_offset(predicted, actual)

    def _learn_offset(self, predicted: Apex, actual: Apex) -> bool:
        """Learn ``actual - predicted``; False (nothing learnt) when it is not finite."""
        e = np.array(actual.as_list()) - np.array(predicted.as_list())
        if not np.isfinite(e).all():
            return False
        self.offset = self.offset + self.gain * (e - self.offset)
        return True


@dataclass
class Ratio(Bias):
    """The mismatch as ratios of the stride length (``x - apex.x``) and the speed ``vx``
    (``actual / predicted``) and an offset in ``y`` [m] (``Bias``'s), learnt with ``gain`` (as
    ``Bias``). Over a stride shorter than 1 cm or slower than 0.05 m/s the offset form is used
    for that coordinate instead."""

    ratio_x: float = 1.0
    ratio_vx: float = 1.0

    def reset(self) -> None:
        super().reset()
        self.ratio_x = self.ratio_vx = 1.0

    def target(self, apex: Apex, target: Apex) -> Apex:
        length = target.x - apex.x
        x = apex.x + length / self.ratio_x if abs(length) >= _MIN_LENGTH else target.x - self.offset[APEX.x]
        vx = target.vx / self.ratio_vx if abs(target.vx) >= _MIN_SPEED else target.vx - self.offset[APEX.vx]
        return Apex.computed(x, target.y - self.offset[APEX.y], vx)

    def update(self, apex: Apex, predicted: Apex, actual: Apex) -> None:
        if not self._learn_offset(predicted, actual):
            return
        lo, hi = _RATIO_RANGE
        length = predicted.x - apex.x
        if abs(length) >= _MIN_LENGTH and lo <= (r := (actual.x - apex.x) / length) <= hi:
            self.ratio_x += self.gain * (r - self.ratio_x)
        if abs(predicted.vx) >= _MIN_SPEED and lo <= (r := actual.vx / predicted.vx) <= hi:
            self.ratio_vx += self.gain * (r - self.ratio_vx)


#: the estimators by name (``get_correction``)
_BY_NAME = {"none": NoCorrection, "bias": Bias, "ratio": Ratio}
CORRECTIONS = tuple(_BY_NAME)


def get_correction(correct: bool | str | Correction | None) -> Correction:
    """The estimator ``correct`` names: True the default (``Ratio``), False or None none, a name
    of ``CORRECTIONS``, or an object with ``reset``, ``target`` and ``update`` (returned as it
    is)."""
    if correct is True:
        return Ratio()
    if correct is False or correct is None:
        return NoCorrection()
    if isinstance(correct, str):
        if correct not in CORRECTIONS:
            raise ValueError(f"unknown correction {correct!r}; corrections: {', '.join(CORRECTIONS)}")
        return _BY_NAME[correct]()
    if all(callable(getattr(correct, m, None)) for m in ("reset", "target", "update")):
        return correct
    raise ValueError(f"correct must be True, False, one of {CORRECTIONS} or an object with reset, "
                     f"target and update, got {type(correct).__name__}")
