"""Flight paths against piecewise-flat ground, many at once: the vectorised twin of
``Terrain.first_entry`` that the domain and goal tests need (eqs. 6.1, 6.2: ``T_D`` and
``T_A`` in free space).

A path is a point moving as ``c0 + c1 t + c2 t^2`` in each coordinate (its coefficients come
from ``flight.path_coefficients``). On a rising or falling path, the lowest point over a flat
segment is where the path enters or leaves it, so a path from ``t = 0`` to ``t_end`` stays
above the ground exactly when it is above both neighbours at every segment edge it crosses
and above the segment it starts over. The margins here are those heights, in metres; every
edge a path sweeps is looked at, however many (a path is never dropped for being long).

A ``Ground`` is made from the terrain's ``merged`` segments: an edge between two segments of
one height is no edge.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...layouts import APEX
from ...terrain import SOLID_TOL, Segment, Terrain

__all__ = ["Ground", "EdgeMargin", "raised", "span_shifted"]

def raised(terrain: Terrain, lift: float) -> Terrain:
    """The virtual ground of section 6.2.1: every segment raised by ``lift`` [m] (``l0``)."""
    return Terrain([Segment(s.x0, s.x1, s.height + lift, s.foothold) for s in terrain.segments])


def span_shifted(terrain: Terrain, x0: float, x1: float, dh: float) -> Terrain:
    """The terrain with the ground over ``[x0, x1)`` ``dh`` [m] higher: the world where one
    cell's height is wrong in the map."""
    out = []
    for s in terrain.segments:
        for a, b, d in ((s.x0, min(s.x1, x0), 0.0), (max(s.x0, x0), min(s.x1, x1), dh),
                        (max(s.x0, x1), s.x1, 0.0)):
            if a < b:
                out.append(Segment(a, b, s.height + d, s.foothold))
    return Terrain(out)


class EdgeMargin(NamedTuple):
    """What ``Ground.edge_margin`` measures of each path [m]: its least ``height`` above the
    edges it crosses, and the least ``side``ways shift that would meet a corner it passes
    (``+inf`` unless asked for, or where it crosses no edge)."""

    height: np.ndarray
    side: np.ndarray


class Ground:
    """A terrain as arrays: ``edges`` (finite inner edges), the height on either side of each
    (``left``, ``right``) and the height under any ``x`` (``height``; ``-inf`` beyond the
    ends, which is a bottomless hole)."""

    def __init__(self, terrain: Terrain):
        terrain = terrain.merged()
        segs = terrain.segments
        self.terrain = terrain
        self._x0 = np.array([s.x0 for s in segs])
        self._h = np.array([s.height for s in segs])
        self._foothold = np.array([s.foothold for s in segs])
        inner = np.array([s.x0 for s in segs[1:]])
        self.edges = inner
        self.left = self._h[:-1]
        self.right = self._h[1:]
        lo, hi = segs[0].x0, segs[-1].x1
        # the ends of a finite terrain are edges down to a bottomless hole
        ends = [(lo, -np.inf, self._h[0])] if np.isfinite(lo) else []
        ends += [(hi, self._h[-1], -np.inf)] if np.isfinite(hi) else []
        if ends:
            e = np.array(ends)
            order = np.argsort(np.concatenate([self.edges, e[:, 0]]))
            self.edges = np.concatenate([self.edges, e[:, 0]])[order]
            self.left = np.concatenate([self.left, e[:, 1]])[order]
            self.right = np.concatenate([self.right, e[:, 2]])[order]
        self.top = np.maximum(self.left, self.right)
        self._lo, self._hi = lo, hi

    def segment(self, x) -> np.ndarray:
        """Index of the segment under each ``x``; ``-1`` beyond the ends."""
        x = np.asarray(x, dtype=float)
        i = np.searchsorted(self._x0, x, side="right") - 1
        return np.where((x >= self._lo) & (x < self._hi), i, -1)

    def height(self, x) -> np.ndarray:
        """Ground height under each ``x`` [m]; ``-inf`` beyond the ends."""
        i = self.segment(x)
        return np.where(i >= 0, self._h[np.maximum(i, 0)], -np.inf)

    def clear(self, X: np.ndarray, clearance: float) -> np.ndarray:
        """``(n,)`` bool: apex ``X[i]`` (``APEX``) at least ``clearance`` [m] above the ground
        under it, to ``Terrain.is_solid``'s tolerance: where a hopper can be at an apex."""
        c = APEX.columns(np.atleast_2d(X))
        return ~(c["y"] - clearance < self.height(c["x"]) - SOLID_TOL)

    def foothold(self, x) -> np.ndarray:
        """Whether each ``x`` is over a foothold segment."""
        i = self.segment(x)
        return (i >= 0) & self._foothold[np.maximum(i, 0)]

    def edge_margin(self, cx: np.ndarray, cy: np.ndarray, t_end: np.ndarray,
                    sideways: bool = False) -> EdgeMargin:
        """Least height [m] of each path above the higher side of every edge it crosses in
        ``0 < t < t_end`` (``+inf`` when it crosses none); negative: it hits a wall.

        ``cx, cy``: ``(n, 3)`` coefficients ``c0, c1, c2``; ``t_end``: ``(n,)`` [s]. With
        ``sideways``, also the least horizontal distance [m] the path could shift before it
        meets a corner it passes (the height margin over the path's slope there).
        """
        cx, cy = np.atleast_2d(cx), np.atleast_2d(cy)
        t_end = np.broadcast_to(np.asarray(t_end, dtype=float), cx.shape[:1])
        n = cx.shape[0]
        margin, side = np.full(n, np.inf), np.full(n, np.inf)
        if self.edges.size == 0 or n == 0:
            return EdgeMargin(margin, side)
        # the x-range each path sweeps: its ends and, with wind, where it turns
        x_start = cx[:, 0]
        x_stop = cx[:, 0] + t_end * (cx[:, 1] + t_end * cx[:, 2])
        with np.errstate(divide="ignore", invalid="ignore"):
            t_turn = np.where(cx[:, 2] != 0, -cx[:, 1] / (2 * cx[:, 2]), np.inf)
        turns = (t_turn > 0) & (t_turn < t_end)
        t_turn = np.where(turns, t_turn, 0.0)
        x_turn = np.where(turns, cx[:, 0] + t_turn * (cx[:, 1] + t_turn * cx[:, 2]), x_start)
        x_lo = np.minimum(np.minimum(x_start, x_stop), x_turn)
        x_hi = np.maximum(np.maximum(x_start, x_stop), x_turn)
        # every (path, edge) pair the path can meet, however many edges it sweeps
        first = np.searchsorted(self.edges, x_lo, side="left")
        count = np.searchsorted(self.edges, x_hi, side="right") - first
        path = np.repeat(np.arange(n), count)
        if path.size == 0:
            return EdgeMargin(margin, side)
        idx = first[path] + np.arange(path.size) - np.repeat(np.cumsum(count) - count, count)
        e = self.edges[idx]
        a0, a1, a2 = cx[path, 0] - e, cx[path, 1], cx[path, 2]
        b0, b1, b2 = cy[path, 0], cy[path, 1], cy[path, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            if not cx[:, 2].any():  # no wind: x is linear in t, one crossing per edge
                roots = [-a0 / a1]
            else:
                lin = np.abs(a2) < 1e-300
                disc = a1 * a1 - 4 * a2 * a0
                sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
                roots = [np.where(lin, -a0 / a1, (-a1 - sq) / (2 * a2)),
                         np.where(lin, np.nan, (-a1 + sq) / (2 * a2))]
        for t in roots:
            hit = (t > 0) & (t < t_end[path]) & np.isfinite(t)
            y = b0 + t * (b1 + t * b2)
            m = np.where(hit, y - self.top[idx], np.inf)
            np.minimum.at(margin, path, m)
            if sideways:
                with np.errstate(divide="ignore", invalid="ignore"):
                    slope = np.abs((b1 + 2 * b2 * t) / (a1 + 2 * a2 * t))
                    h = np.where(hit, m / slope, np.inf)
                np.minimum.at(side, path, np.where(np.isnan(h), np.inf, h))
        return EdgeMargin(margin, side)
