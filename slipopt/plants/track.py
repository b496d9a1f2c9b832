"""A controller on a plant through a sequence of apex targets (``track``), with a
model-mismatch correction between strides (``correction``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..layouts import APEX
from ..quantities import Apex, Control
from .base import Plant, PlantStride, check_controller, check_plant
from .correction import Correction, get_correction

__all__ = ["Track", "track"]


@dataclass(frozen=True)
class Track:
    """A closed-loop run (``track``).

    Attributes
    ----------
    apexes : tuple of Apex
        The start, then the apex each completed stride reached.
    targets, asked : tuple of Apex
        Each step's target, and what the controller was asked for after the correction.
    controls : tuple of Control
        The control applied at each stride.
    predicted : tuple of Apex or None
        The controller's prediction of each stride's apex (for what it was asked).
    statuses : tuple of str
        Each step's end: the plant's stride status (``"ok"``, ``"fall"``, ...), or
        ``"no_control"`` when the controller offered none (the run stops at the first that is
        not ``ok``).
    solves : tuple of str
        The controller's status of each step (``"ok"``, ``"infeasible"``, ...).
    errors : ndarray
        ``(n, 3)``, one row per completed stride in the ``APEX`` layout: the plant's apex minus
        the target [m, m, m/s].
    strides : tuple of PlantStride
        What the plant reported (its trajectories, toes).
    """

    apexes: tuple[Apex, ...]
    targets: tuple[Apex, ...]
    asked: tuple[Apex, ...]
    controls: tuple[Control, ...]
    predicted: tuple[Apex | None, ...]
    statuses: tuple[str, ...]
    solves: tuple[str, ...]
    errors: np.ndarray
    strides: tuple[PlantStride, ...]

    @property
    def completed(self) -> bool:
        """Every target's stride made and ``ok``."""
        return len(self.statuses) == len(self.targets) and all(s == "ok" for s in self.statuses)

    def to_json(self) -> dict:
        """The run as JSON-ready lists: apexes, targets, asked, controls (``CONTROL`` order),
        statuses, solves, errors (``APEX`` order) and each stride's toe."""
        return {"completed": self.completed, "steps": len(self.strides),
                "statuses": list(self.statuses), "solves": list(self.solves),
                "apexes": [a.as_list() for a in self.apexes], "targets": [t.as_list() for t in self.targets],
                "asked": [a.as_list() for a in self.asked], "controls": [u.as_list() for u in self.controls],
                "errors": self.errors.tolist(), "x_toe": [s.x_toe for s in self.strides],
                # no stride from the fourth on: null, not NaN (which JSON does not have)
                "error_stats_from_step_4": {f: {k: v if np.isfinite(v) else None for k, v in d.items()}
                                            for f, d in self.error_stats(first=3).items()}}

    def error_stats(self, first: int = 0) -> dict[str, dict[str, float]]:
        """The median and the largest ``|error|`` of each apex coordinate over the strides from
        ``first`` (0-based) on: ``{"x": {"median": ..., "max": ...}, ...}`` [m, m/s]; NaN over no
        stride."""
        e = np.abs(self.errors[first:])
        return {f: {"median": float(np.median(e[:, i])) if len(e) else float("nan"),
                    "max": float(np.max(e[:, i])) if len(e) else float("nan")}
                for i, f in enumerate(APEX.fields)}


def _apex(value: Any, what: str) -> Apex:
    if isinstance(value, Apex):
        return value
    try:
        return Apex.from_array(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what} must be an Apex or (x, y, vx), got {value!r}: {e}") from None


def track(plant: Plant, controller: Any, start: Apex, targets: Sequence[Apex],
          correct: bool | str | Correction | None = True, k: float | None = None,
          terrain: Any = None) -> Track:
    """Run ``controller`` on ``plant`` from ``start`` through ``targets``: at each apex the
    controller's ``make_step(apex, asked, k=k, terrain=terrain)`` for the target the correction
    asks for, its control applied by ``plant.stride``, the correction updated from the
    controller's prediction and the plant's apex. Stops at the first stride that is not ``ok``
    or the first step without a control.

    ``plant``: any object with ``reset(apex)`` and ``stride(control) -> PlantStride``;
    ``controller``: any object with ``make_step`` returning ``status``, ``control`` and
    ``predicted`` (``slipopt.Deadbeat``); ``correct``: ``get_correction`` (True: ``Ratio``);
    ``k``: LLC's stiffness [N/m]; ``terrain``: the ground the controller plans on (default the
    plant's ``terrain``, if it has one)."""
    check_plant(plant)
    check_controller(controller)
    start = _apex(start, "start")
    targets = [_apex(t, f"targets[{i}]") for i, t in enumerate(targets)]
    corr = get_correction(correct)
    corr.reset()
    if callable(getattr(controller, "reset", None)):
        controller.reset()  # a controller that keeps a run's state (LegMassAware with swing)
    terrain = getattr(plant, "terrain", None) if terrain is None else terrain
    plant.reset(start)
    apex = start
    apexes, asked, controls, predicted, statuses, solves, errors, strides = [start], [], [], [], [], [], [], []
    for target in targets:
        ask = corr.target(apex, target)
        res = controller.make_step(apex, ask, k=k, terrain=terrain)
        asked.append(ask)
        solves.append(str(res.status))
        if res.control is None:
            statuses.append("no_control")
            break
        s = plant.stride(res.control)
        if not isinstance(s, PlantStride):
            raise ValueError(f"plant.stride must return a PlantStride, got {type(s).__name__}")
        controls.append(res.control)
        predicted.append(res.predicted)
        strides.append(s)
        statuses.append(s.status)
        if not s.ok or s.apex is None:
            break
        errors.append(np.array(s.apex.as_list()) - np.array(target.as_list()))
        if res.predicted is not None:
            corr.update(apex, res.predicted, s.apex)
        apex = s.apex
        apexes.append(apex)
    return Track(tuple(apexes), tuple(targets), tuple(asked), tuple(controls), tuple(predicted),
                 tuple(statuses), tuple(solves), np.array(errors).reshape(-1, APEX.size), tuple(strides))
