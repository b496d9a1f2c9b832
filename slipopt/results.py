"""The step vocabulary: how one apex-to-apex step ends and what it reached.

Shared by every model (the exact simulators in ``slipopt.exact`` and the stance maps in
``slipopt.maps``), so that neither supplies types to the other. ``Status`` names the outcome,
``EventState`` one event's state (the ``EVENT`` layout of ``slipopt.layouts``), ``StepResult``
the whole step; batch results store statuses as codes, indices into ``STATUSES``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .layouts import EVENT
from .quantities import Apex

__all__ = ["Status", "STATUSES", "STATUS_CODE", "NO_ASCENT", "EventState", "Trajectory",
           "StepResult"]


class Status(StrEnum):
    """How a step ended. Every value but ``OK`` is a physical failure, reported, not raised."""

    OK = "ok"
    HOLE = "hole"                      # the toe comes down on a hole or beyond the terrain
    TOE_WALL = "toe_wall"              # the toe hits a wall before touching down
    BODY_COLLISION = "body_collision"  # the body hits the ground or a wall (or the leg collapses)
    NO_LIFTOFF = "no_liftoff"          # the leg never re-extends to r_lo
    FALL = "fall"                      # the leg angle passes +-pi/2 in stance
    LOW_APEX = "low_apex"              # next apex below the leg's clearance (or no ascent at all)
    INVALID = "invalid"                # an analytic map left its domain (maps only, never exact)


#: Why a step that lifts off without rising has no apex (a LOW_APEX with no apex).
NO_ASCENT = "no ascent after liftoff (vy <= 0)"

#: Every status, in the order of the integer codes batch results store.
STATUSES: tuple[Status, ...] = tuple(Status)
#: The integer code of each status (``STATUSES[STATUS_CODE[s]] is s``).
STATUS_CODE: dict[Status, int] = {s: i for i, s in enumerate(STATUSES)}


@dataclass(frozen=True)
class EventState:
    """Body state at an event of the step.

    Attributes
    ----------
    t : float
        Time since the starting apex [s].
    x, y, vx, vy : float
        Body position [m] (absolute) and velocity [m/s].
    theta, theta_dot, r, r_dot : float
        Leg angle [rad] and rate [rad/s], leg length [m] and rate [m/s] about the stance toe.
    """

    t: float
    x: float
    y: float
    vx: float
    vy: float
    theta: float
    theta_dot: float
    r: float
    r_dot: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_row(cls, row: ArrayLike) -> EventState:
        """From a vector in the ``EVENT`` layout (a row of a batch result)."""
        return cls(**{f: float(v) for f, v in EVENT.unpack(row).items()})

    def as_list(self) -> list[float]:
        """The state in the ``EVENT`` layout."""
        return [getattr(self, f) for f in EVENT.fields]

    def translated(self, dx: float) -> EventState:
        """The same state ``dx`` further along x."""
        return replace(self, x=self.x + dx)


@dataclass(frozen=True)
class Trajectory:
    """Dense body trajectory of a step, for plots: arrays of equal length.

    ``phase`` is 0 descent, 1 compression, 2 decompression, 3 ascent.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True)
class StepResult:
    """One apex-to-apex step of the exact SLIP.

    Attributes
    ----------
    status : Status
        ``Status.OK`` or the failure class.
    message : str
        What happened, in words (empty when ``status`` is OK).
    apex : Apex or None
        The next apex; present for OK and LOW_APEX (when there is an ascent).
    touchdown, bottom, liftoff : EventState or None
        Event states reached before the step ended.
    x_toe, y_ground : float or None
        Stance toe position and the height of the ground it stands on [m].
    stance_time : float or None
        Liftoff time minus touchdown time [s].
    t_apex : float or None
        Time from the starting apex to the next [s].
    trajectory : Trajectory or None
        Dense body trajectory when asked for.
    """

    status: Status
    message: str = ""
    apex: Apex | None = None
    touchdown: EventState | None = None
    bottom: EventState | None = None
    liftoff: EventState | None = None
    x_toe: float | None = None
    y_ground: float | None = None
    stance_time: float | None = None
    t_apex: float | None = None
    trajectory: Trajectory | None = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def translated(self, dx: float) -> StepResult:
        """The same step ``dx`` further along x: every step is computed in the frame of its
        starting apex and moved back, so its physics does not depend on where it happens."""
        if dx == 0:
            return self
        moved = {name: getattr(self, name).translated(dx) for name in ("touchdown", "bottom", "liftoff")
                 if getattr(self, name) is not None}
        if self.apex is not None:
            moved["apex"] = Apex.computed(self.apex.x + dx, self.apex.y, self.apex.vx)
        if self.x_toe is not None:
            moved["x_toe"] = self.x_toe + dx
        if self.trajectory is not None:
            moved["trajectory"] = replace(self.trajectory, x=self.trajectory.x + dx)
        return replace(self, **moved)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (no trajectory): the output line of ``slipopt step``."""
        d: dict[str, Any] = {"status": self.status.value}
        if self.message:
            d["message"] = self.message
        if self.apex is not None:
            d["apex"] = self.apex.as_dict()
        for name in ("touchdown", "bottom", "liftoff"):
            ev = getattr(self, name)
            if ev is not None:
                d[name] = ev.as_dict()
        for name in ("x_toe", "y_ground", "stance_time", "t_apex"):
            v = getattr(self, name)
            if v is not None:
                d[name] = v
        return d
