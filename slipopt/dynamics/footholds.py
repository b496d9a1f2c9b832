"""Where a step meets the terrain: the descent to a foothold, and the next apex's clearance.

Shared by every model: the descent is exact in all of them (flight is analytic), so a stance
map predicts a step from the same foothold the exact simulator finds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..quantities import Apex, Control, Params
from ..results import Status
from ..symbolic import evaluate
from ..terrain import Entry, QuadraticPath, Terrain
from . import flight

__all__ = ["Foothold", "find_foothold", "low_apex_message", "face_word"]


@dataclass(frozen=True)
class Foothold:
    """Where the descending toe meets the ground: ``status`` OK with the ground height
    ``y_ground`` of the foothold, or the descent's failure; ``t`` [s] is the time from apex to
    the contact or failure."""

    status: Status
    message: str
    t: float
    y_ground: float | None = None
    segment: int | None = None


def face_word(entry: Entry) -> str:
    """``"ground"`` for an entry through a segment's top, else ``"wall"``."""
    return "ground" if entry.face == "top" else "wall"


def find_foothold(apex: Apex, control: Control, params: Params, terrain: Terrain,
                  frame_x: float = 0.0) -> Foothold:
    """Follow the toe (placed at ``theta_td``, ``r_td``) and the body down from apex.

    Raises ``ValueError`` if the toe would start under the ground. Failures: the body hits the
    ground or a wall first (BODY_COLLISION), the toe falls past the terrain or into a hole
    (HOLE), or hits a wall (TOE_WALL). ``frame_x`` is where the frame of ``apex`` and
    ``terrain`` starts, for the positions the messages give.
    """
    p, terr = params, terrain
    d = evaluate(flight.descent(), x=apex.x, y=apex.y, vx=apex.vx, theta_td=control.theta_td,
                 r_td=control.r_td, m=p.m, g=p.g, f_wind=p.f_wind)
    body = QuadraticPath(tuple(d["body_cx"]), tuple(d["body_cy"]))
    toe = QuadraticPath(tuple(d["toe_cx"]), tuple(d["toe_cy"]))
    toe_x, toe_y = toe.at(0.0)
    if terr.is_solid(toe_x, toe_y):
        raise ValueError(
            f"apex y = {apex.y!r} is below the touchdown height: with theta_td = "
            f"{control.theta_td!r} and r_td = {control.r_td!r} the toe would start at "
            f"y = {toe_y!r}, under the ground at height {terr.height_at(toe_x)!r}"
        )
    lowest = terr.lowest
    # long enough to fall from the toe's start to a leg length below the lowest ground
    t_max = math.sqrt(2 * max(toe_y - (lowest - p.l0), 0.0) / p.g) + 1.0
    toe_hit = terr.covered().first_entry(toe, t_max)
    t_contact = toe_hit.t if toe_hit else t_max
    body_hit = terr.first_entry(body, t_contact)
    if body_hit is not None:
        return Foothold(Status.BODY_COLLISION,
                        f"body hits the {face_word(body_hit)} at x = {body_hit.x + frame_x:.6g} "
                        "in descent",
                        body_hit.t)
    if toe_hit is None:
        return Foothold(Status.HOLE, "the toe falls past the end of the terrain", t_max)
    if toe_hit.face == "wall":
        return Foothold(Status.TOE_WALL, f"toe hits a wall at x = {toe_hit.x + frame_x:.6g}, "
                                         f"y = {toe_hit.y:.6g}", toe_hit.t)
    seg = terr.segments[toe_hit.segment] if toe_hit.segment is not None else None
    if seg is None or not seg.foothold:
        return Foothold(Status.HOLE, f"toe comes down on a hole at x = {toe_hit.x + frame_x:.6g}",
                        toe_hit.t)
    return Foothold(Status.OK, "", toe_hit.t, seg.height, toe_hit.segment)


def low_apex_message(apex: Apex, terrain: Terrain, y_ground: float, clearance: float) -> str:
    """Why ``apex`` is below the leg's clearance over the ground under it (``""`` if it is not).

    The ground under the apex is the terrain's; past the terrain's ends, the stance ground
    ``y_ground``.
    """
    h = terrain.height_at(apex.x)
    h = y_ground if not math.isfinite(h) else h
    if apex.y - h >= clearance:
        return ""
    return f"next apex {apex.y - h:.6g} m above the ground, below the clearance {clearance:.6g} m"
