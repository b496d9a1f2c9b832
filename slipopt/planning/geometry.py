"""Flight paths against piecewise-flat ground, many at once: the vectorised twin of
``Terrain.first_entry`` that the domain and goal tests need (eqs. 6.1, 6.2: ``T_D`` and
``T_A`` in free space).

A path is a point moving as ``c0 + c1 t + c2 t^2`` in each coordinate (its coefficients come
from ``flight.path_coefficients``). On a rising or falling path, the lowest point over a flat
segment is where the path enters or leaves it, so a path from ``t = 0`` to ``t_end`` stays
above the ground exactly when it is above both neighbours at every segment edge it crosses
and above the segment it starts over. The margins here are those heights, in metres.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..terrain import Terrain

__all__ = ["Ground", "EdgeMargin", "raised"]

#: edges a path may cross: 16 edges of 0.25 m is 4 m, more than a hop of the policies
_WINDOW = 16


def raised(terrain: Terrain, lift: float) -> Terrain:
    """The virtual ground of section 6.2.1: every segment raised by ``lift`` [m] (``l0``)."""
    from ..terrain import Segment

    return Terrain([Segment(s.x0, s.x1, s.height + lift, s.foothold) for s in terrain.segments])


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
        if self.edges.size == 0 or n == 0:
            return EdgeMargin(np.full(n, np.inf), np.full(n, np.inf))
        x_start = cx[:, 0]
        x_stop = cx[:, 0] + t_end * (cx[:, 1] + t_end * cx[:, 2])
        with np.errstate(divide="ignore", invalid="ignore"):
            t_turn = np.where(cx[:, 2] != 0, -cx[:, 1] / (2 * cx[:, 2]), np.inf)
        turns = (t_turn > 0) & (t_turn < t_end)
        t_turn = np.where(turns, t_turn, 0.0)
        x_turn = np.where(turns, cx[:, 0] + t_turn * (cx[:, 1] + t_turn * cx[:, 2]), x_start)
        x_lo = np.minimum(np.minimum(x_start, x_stop), x_turn)
        first = np.searchsorted(self.edges, x_lo, side="left")
        idx = first[:, None] + np.arange(_WINDOW)[None, :]
        ok = idx < self.edges.size
        idx = np.minimum(idx, self.edges.size - 1)
        e = self.edges[idx]
        c0 = cx[:, :1] - e
        c1 = np.broadcast_to(cx[:, 1:2], e.shape)
        c2 = np.broadcast_to(cx[:, 2:3], e.shape)
        margin = np.full(n, np.inf)
        side = np.full(n, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            if not cx[:, 2].any():  # no wind: x is linear in t, one crossing per edge
                roots = [-c0 / c1]
            else:
                lin = np.abs(c2) < 1e-300
                disc = c1 * c1 - 4 * c2 * c0
                sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
                roots = [np.where(lin, -c0 / c1, (-c1 - sq) / (2 * c2)),
                         np.where(lin, np.nan, (-c1 + sq) / (2 * c2))]
        for t in roots:
            hit = ok & (t > 0) & (t < t_end[:, None]) & np.isfinite(t)
            y = cy[:, :1] + t * (cy[:, 1:2] + t * cy[:, 2:3])
            m = np.where(hit, y - self.top[idx], np.inf)
            margin = np.minimum(margin, m.min(axis=1))
            if sideways:
                with np.errstate(divide="ignore", invalid="ignore"):
                    slope = np.abs((cy[:, 1:2] + 2 * cy[:, 2:3] * t)
                                   / (cx[:, 1:2] + 2 * cx[:, 2:3] * t))
                    h = np.where(hit, m / slope, np.inf)
                side = np.minimum(side, np.where(np.isnan(h), np.inf, h).min(axis=1))
        # a path longer than the window is refused rather than half checked
        far = ok[:, -1] & (self.edges[idx[:, -1]] < np.maximum(np.maximum(x_start, x_stop),
                                                                x_turn))
        return EdgeMargin(np.where(far, -np.inf, margin), np.where(far, -np.inf, side))
