"""The plant interface: ``reset(apex)`` then ``stride(control)`` per step (``Plant``), and what a
stride reports (``PlantStride``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from ..quantities import Apex, Control
from ..results import Status, Trajectory

__all__ = ["Plant", "PlantStride", "check_plant", "check_controller"]


@dataclass(frozen=True)
class PlantStride:
    """One apex-to-apex stride of a plant.

    Attributes
    ----------
    status : str
        ``"ok"`` or the failure, as the simulator's statuses (``slipopt.Status``: ``"fall"``,
        ``"hole"``, ``"no_liftoff"``, ...).
    apex : Apex or None
        The next apex (absolute [m, m, m/s]); None on a failure.
    message : str
        What happened, in words (empty when ``ok``).
    x_toe : float or None
        Where the toe stood in stance [m].
    trajectory : Trajectory or None
        The body's recorded path over the stride, when the plant records one.
    """

    status: str
    apex: Apex | None
    message: str = ""
    x_toe: float | None = None
    trajectory: Trajectory | None = None

    def __post_init__(self) -> None:
        if self.status not in {s.value for s in Status}:
            raise ValueError(f"status must be one of {[s.value for s in Status]}, got {self.status!r}")
        if (self.status == Status.OK) != (self.apex is not None):
            raise ValueError(f"a stride has an apex exactly when it is ok (status {self.status!r}, "
                             f"apex {self.apex})")

    @property
    def ok(self) -> bool:
        return self.status == Status.OK


@runtime_checkable
class Plant(Protocol):
    """What ``track`` (and the planner) drive: the plant keeps its own state between strides."""

    def reset(self, apex: Apex) -> None:
        """Start from ``apex`` (absolute [m, m, m/s]; vertical speed 0)."""

    def stride(self, control: Control) -> PlantStride:
        """Apply ``control`` (eq. 5.1) from the current apex to the next."""


def check_plant(plant: Any) -> Plant:
    """``plant`` if it has ``reset`` and ``stride`` (any object with them is a plant);
    ``ValueError`` naming the one it lacks otherwise."""
    for name in ("reset", "stride"):
        if not callable(getattr(plant, name, None)):
            raise ValueError(f"plant must have reset(apex) and stride(control); {type(plant).__name__} has no {name}")
    return plant


def check_controller(controller: Any) -> Any:
    """``controller`` if it has ``make_step`` (a ``Deadbeat`` or one like it); ``ValueError``
    otherwise."""
    if not callable(getattr(controller, "make_step", None)):
        raise ValueError(f"controller must have make_step(apex, target, ...); {type(controller).__name__} has none")
    return controller
