"""The foothold candidates of a deadbeat step on a terrain: which segments the toe can reach
under the bounds ``U``, how a grid of starting points ranks against one, and whether the exact
flight can follow a planned step there (the descent lands on the segment, the ascent clears the
ground).

On a terrain the controller solves once per candidate (at most ``max_candidates``, the most
promising first) with the toe kept ``margin`` inside the segment and that segment's height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dynamics import flight
from ..dynamics.footholds import find_foothold
from ..layouts import BODY, CONTROL
from ..quantities import Apex, Control, Params
from ..results import Status
from ..symbolic import evaluate_batch
from ..terrain import Terrain
from .bounds import Bounds
from .judge import Solution

__all__ = ["Candidate", "foothold_candidates", "toe_inside", "start_order", "flight_blocked", "checked"]


@dataclass
class Candidate:
    """One foothold segment: its index, its height [m] and the interval the toe must land in
    (the segment less the margin) [m]."""

    segment: int
    height: float
    toe: tuple = (-np.inf, np.inf)
    #: the best starting points of the grid for this candidate (``Starts.rank``)
    starts: np.ndarray | None = None


def toe_inside(x_toe, c: Candidate | None):
    """Whether the toe at ``x_toe`` [m] (a number or an array) lands inside ``c``'s interval."""
    return True if c is None else (c.toe[0] <= x_toe) & (x_toe <= c.toe[1])


def start_order(cost: dict[str, np.ndarray], c: Candidate | None) -> np.ndarray:
    """Indices of the points of ``cost`` (``GaussNewton.cost``) best first: valid points with
    the toe inside ``c``'s segment, then the other valid ones, each by target residual."""
    valid = cost["valid"][:, 0] > 0.5
    inside = toe_inside(cost["x_toe"][:, 0], c)
    key = np.where(valid, cost["target_rnorm"][:, 0], np.inf)
    return np.lexsort((key, ~(valid & inside)))


def foothold_candidates(apex: Apex, terrain: Terrain, bounds: Bounds, params: Params, margin: float,
                        max_candidates: int) -> list[Candidate]:
    """The foothold segments the toe can reach under the bounds, nearest first: for each, the
    toe positions of a grid of touchdown angles and leg lengths (eq. 2.5 at the segment's
    height) must meet it, ``margin`` [m] inside its ends."""
    segs = terrain.segments
    if len(segs) == 1:
        return [Candidate(0, segs[0].height)] if segs[0].foothold else []
    b, pr = bounds, params
    feet = np.array([i for i, s in enumerate(segs) if s.foothold], dtype=int)
    if not feet.size:
        return []
    # the toe moves smoothly with the angle and the leg (eq. 2.5): a coarse grid gives each
    # segment's reach interval to millimetres (an interior extreme is flat); one row of the
    # grid per foothold segment
    th = np.linspace(b.lo[CONTROL.theta_td], b.hi[CONTROL.theta_td], 9)
    r = np.array([b.lo[CONTROL.r_td], b.hi[CONTROL.r_td]])
    per = th.size * r.size
    heights = np.array([s.height for s in segs])[feet]
    td = evaluate_batch(flight.apex_to_touchdown(), feet.size * per, x=apex.x, y=apex.y, vx=apex.vx,
                        theta_td=np.tile(np.repeat(th, r.size), feet.size),
                        r_td=np.tile(r, th.size * feet.size), y_ground=np.repeat(heights, per),
                        m=pr.m, g=pr.g, f_wind=pr.f_wind)
    x = td["x_toe"].reshape(feet.size, per)
    valid = td["valid"].reshape(feet.size, per) > 0.5
    reach_lo = np.where(valid, x, np.inf).min(axis=1)
    reach_hi = np.where(valid, x, -np.inf).max(axis=1)
    out = []
    for j, i in enumerate(feet):
        s = segs[i]
        lo, hi = s.x0 + margin, s.x1 - margin
        if valid[j].any() and reach_lo[j] <= hi and reach_hi[j] >= lo and lo < hi:
            middle = 0.5 * (reach_lo[j] + reach_hi[j])
            nearest = min(max(middle, lo), hi)
            out.append((abs(nearest - middle), Candidate(int(i), s.height, (lo, hi))))
    out.sort(key=lambda t: t[0])
    return [c for _, c in out[:max_candidates]]


def flight_blocked(apex: Apex, u_row: np.ndarray, liftoff_row: np.ndarray, terrain: Terrain,
                   c: Candidate, params: Params) -> str:
    """Why a step cannot fly as planned on ``terrain`` ("" if it can): with the control
    ``u_row`` (``CONTROL`` layout) the exact descent must land on segment ``c``, and the ascent
    from the predicted liftoff ``liftoff_row`` (``BODY`` layout) clear the ground."""
    u = Control.from_array(u_row)
    try:
        u.check_against(params)
        fh = find_foothold(apex, u, params, terrain)
    except ValueError as e:
        return str(e)
    if fh.status is not Status.OK:
        return f"descent: {fh.message}"
    if fh.segment != c.segment:
        return f"the toe lands on segment {fh.segment}, not {c.segment}"
    lo = BODY.unpack(liftoff_row)
    if not all(math.isfinite(v) for v in lo.values()) or lo["vy"] <= 0:
        return ""
    path = flight.flight_path(lo["x"], lo["y"], lo["vx"], lo["vy"], params.m, params.g, params.f_wind)
    hit = terrain.first_entry(path, lo["vy"] / params.g)
    return f"the body would hit the terrain at x = {hit.x:.6g} in ascent" if hit else ""


def checked(apex: Apex, sol: Solution, terrain: Terrain, c: Candidate, params: Params) -> Solution:
    """``sol`` with its segment, demoted to ``infeasible`` when the flight is blocked
    (``flight_blocked``)."""
    if len(terrain.segments) > 1 and sol.status != "failed":
        why = flight_blocked(apex, sol.ev["u"][0], sol.ev["liftoff"][0], terrain, c, params)
        if why:
            sol = Solution("infeasible" if sol.status == "ok" else sol.status, sol.z,
                           sol.ev, sol.iterations, sol.solver, why, dict(sol.extra), True)
    sol.extra["segment"] = c.segment
    return sol
