"""The events that end a stance subphase of the exact SLIP, and event states.

Stance ends at the bottom (``r_dot = 0`` rising, eq. 2.3), at liftoff (``r = r_lo`` rising,
eq. 2.4), or in a failure: the leg stops short of ``r_lo``, passes the horizontal, or
collapses. Every surface is linear in the polar state, ``g(q) = c . q + d``, and is crossed when
``g`` turns ``>= 0``; both exact simulators (``slipopt.exact``) locate the same surfaces.
"""

from __future__ import annotations

import math
from enum import IntEnum

from ..layouts import POLAR
from ..results import EventState, Status
from ..symbolic import evaluate
from .coordinates import polar_to_cartesian

__all__ = ["Event", "COLLAPSE", "MAX_PERIODS", "STATUS_OF_EVENT", "event_surfaces",
           "event_state"]

#: Below this leg length [l0] the body is taken to have hit the ground at the toe.
COLLAPSE = 0.01
#: Longest stance subphase integrated before giving up, in undamped spring periods.
MAX_PERIODS = 20.0


class Event(IntEnum):
    """Event codes of a stance subphase (0: none yet)."""

    NONE = 0
    BOTTOM = 1      # r_dot = 0 rising, compression ends (eq. 2.3)
    LIFTOFF = 2     # r = r_lo rising, decompression ends (eq. 2.4)
    REFOLD = 3      # r_dot = 0 falling in decompression: the leg stops short of r_lo
    FALL_FWD = 4    # theta = +pi/2
    FALL_BWD = 5    # theta = -pi/2
    COLLAPSE = 6    # r = COLLAPSE * l0


#: The failure class of each terminal stance event other than bottom and liftoff.
STATUS_OF_EVENT = {Event.FALL_FWD: Status.FALL, Event.FALL_BWD: Status.FALL,
                   Event.COLLAPSE: Status.BODY_COLLISION, Event.REFOLD: Status.NO_LIFTOFF}


def _along(field: str, sign: float = 1.0) -> list[float]:
    """``c`` of a surface that measures ``sign * q[field]``."""
    c = [0.0] * POLAR.size
    c[getattr(POLAR, field)] = sign
    return c


def event_surfaces(r_lo, phase, l0):
    """Rows ``(code, c, d, active)`` of every event surface ``g = c . q + d``; ``phase`` is 0
    in compression and 1 in decompression (numbers or SX)."""
    comp = 1 - phase
    return [
        (Event.BOTTOM, _along("r_dot"), 0, comp),
        (Event.LIFTOFF, _along("r"), -r_lo, phase),
        (Event.REFOLD, _along("r_dot", -1.0), 0, phase),
        (Event.FALL_FWD, _along("theta"), -math.pi / 2, 1),
        (Event.FALL_BWD, _along("theta", -1.0), -math.pi / 2, 1),
        (Event.COLLAPSE, _along("r", -1.0), COLLAPSE * l0, 1),
    ]


def event_state(t: float, q, x_toe: float, y_ground: float) -> EventState:
    """The ``EventState`` at time ``t`` [s] of polar state ``q`` about a toe at
    ``(x_toe, y_ground)`` (eq. 2.7 for the body's position and velocity)."""
    b = evaluate(polar_to_cartesian(), q=q, x_toe=x_toe, y_ground=y_ground)
    return EventState(float(t), b["x"], b["y"], b["vx"], b["vy"],
                      **{f: float(v) for f, v in POLAR.unpack(q).items()})
