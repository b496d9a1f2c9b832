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
from functools import lru_cache

import casadi as ca
import numpy as np

from ..dynamics import flight
from ..dynamics.footholds import find_foothold
from ..jit import RowKernel
from ..layouts import BODY, CONTROL, REACH_APEX, REACH_POINT
from ..quantities import Apex, Control, Params
from ..results import Status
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


def _reach_function() -> ca.Function:
    """The toe's touchdown position of ``apex_to_touchdown`` (eq. 2.5) and whether the leg
    reaches, as a function of a ``REACH_APEX`` column and a ``REACH_POINT`` column."""
    f = flight.apex_to_touchdown()
    shared, point = REACH_APEX.sym("apex"), REACH_POINT.sym("point")
    td = f.call(dict(REACH_APEX.unpack(shared), **REACH_POINT.unpack(point)))
    return ca.Function("slipopt_toe_reach", [shared, point], [td["x_toe"], td["valid"]],
                       ["apex", "point"], ["x_toe", "valid"])


@lru_cache(maxsize=1)
def _reach_kernel() -> RowKernel:
    # compiled (cached on disk): the grid is evaluated once per deadbeat step on a terrain
    return RowKernel("slipopt_toe_reach", ("toe_reach",), _reach_function, __name__, shared=("apex",),
                     what="the deadbeat's toe-reach grid")


@lru_cache(maxsize=64)
def _reach_grid(th_lo: float, r_lo: float, th_hi: float, r_hi: float, heights: tuple[float, ...]) -> np.ndarray:
    """The points (``REACH_POINT`` rows) of ``foothold_candidates``' grid: for each foothold
    height in turn, the touchdown angles by the leg lengths (made once per bounds and terrain)."""
    # the toe moves smoothly with the angle and the leg (eq. 2.5): a coarse grid gives each
    # segment's reach interval to millimetres (an interior extreme is flat)
    th = np.linspace(th_lo, th_hi, 9)
    r = np.array([r_lo, r_hi])
    per = th.size * r.size
    grid = REACH_POINT.stack(theta_td=np.tile(np.repeat(th, r.size), len(heights)),
                             r_td=np.tile(r, th.size * len(heights)), y_ground=np.repeat(heights, per))
    grid.setflags(write=False)  # shared by every later call
    return grid


def foothold_candidates(apex: Apex, terrain: Terrain, bounds: Bounds, params: Params, margin: float,
                        max_candidates: int) -> list[Candidate]:
    """The foothold segments the toe can reach under the bounds, nearest first: for each, the
    toe positions of a grid of touchdown angles and leg lengths (eq. 2.5 at the segment's
    height) must meet it, ``margin`` [m] inside its ends."""
    segs = terrain.segments
    if len(segs) == 1:
        return [Candidate(0, segs[0].height)] if segs[0].foothold else []
    pr, u_lo, u_hi = params, bounds.lo, bounds.hi
    feet, heights = terrain.footholds
    if not feet.size:
        return []
    grid = _reach_grid(float(u_lo[CONTROL.theta_td]), float(u_lo[CONTROL.r_td]), float(u_hi[CONTROL.theta_td]),
                       float(u_hi[CONTROL.r_td]), tuple(heights.tolist()))
    x_toe, ok = _reach_kernel()(REACH_APEX.pack(x=apex.x, y=apex.y, vx=apex.vx, m=pr.m, g=pr.g, f_wind=pr.f_wind),
                                grid)
    x = x_toe.reshape(feet.size, -1)
    valid = ok.reshape(feet.size, -1) > 0.5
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
