"""Piecewise-flat terrain: contiguous segments with a height and a foothold flag.

A segment ``[x0, x1)`` is solid below ``height``. A hole is a segment that is not a foothold
(its ``height`` is the floor of the hole). Walls are the vertical faces between neighbouring
segments of different height. Beyond the first and last segment there is nothing to stand on:
it counts as a bottomless hole.

Terrains load from TOML (``problems/terrains/*.toml``)::

    [[segment]]
    x0 = 0.0
    x1 = 0.25
    height = 0.0
    foothold = true
"""

from __future__ import annotations

import math
import os
from bisect import bisect_right
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from .quantities import POSITION_LIMIT, check_fields, check_finite, check_number, excerpt, read_toml

__all__ = ["Segment", "Terrain", "Entry", "QuadraticPath", "SOLID_TOL", "MAX_SEGMENTS"]

#: geometry tolerance [m, s]: touching a face within this is contact, not penetration
SOLID_TOL = 1e-12
#: the most segments a terrain holds (a file, a JSON line's list)
MAX_SEGMENTS = 10_000


@dataclass(frozen=True)
class Segment:
    """One flat piece of ground ``[x0, x1)`` at ``height`` [m]; ``foothold=False`` for a hole."""

    x0: float
    x1: float
    height: float
    foothold: bool = True

    def __post_init__(self) -> None:
        x0 = check_number("segment x0", self.x0)
        x1 = check_number("segment x1", self.x1)
        if math.isnan(x0) or math.isnan(x1) or not x0 < x1:
            raise ValueError(f"segment needs x0 < x1, got x0={self.x0!r}, x1={self.x1!r}")
        object.__setattr__(self, "x0", x0)
        object.__setattr__(self, "x1", x1)
        object.__setattr__(self, "height", check_finite("segment height", self.height))
        if not isinstance(self.foothold, bool):
            raise ValueError(f"segment foothold must be true or false, got {self.foothold!r}")


@dataclass(frozen=True)
class Entry:
    """Where a moving point first enters the solid ground.

    Attributes
    ----------
    t : float
        Time of entry [s] from the start of the path.
    x, y : float
        Entry point [m].
    segment : int or None
        Index of the segment entered; ``None`` beyond the terrain's ends.
    face : str
        ``"top"`` (landed on the segment's surface) or ``"wall"`` (hit its vertical face).
    """

    t: float
    x: float
    y: float
    segment: int | None
    face: str


class Terrain:
    """Contiguous piecewise-flat ground (see module docstring)."""

    def __init__(self, segments: Iterable[Segment]) -> None:
        if not isinstance(segments, (list, tuple)):
            raise ValueError(f"a terrain's segments must be a list of segment tables, got {excerpt(segments)}")
        if len(segments) > MAX_SEGMENTS:
            raise ValueError(f"terrain has {len(segments)} segments, more than the {MAX_SEGMENTS} a terrain holds")
        segs = [s if isinstance(s, Segment) else _segment(s, i) for i, s in enumerate(segments)]
        if not segs:
            raise ValueError("terrain needs at least one segment")
        for i, (a, b) in enumerate(pairwise(segs)):
            if abs(a.x1 - b.x0) > 1e-12:
                raise ValueError(
                    f"segments {i} and {i + 1} are not contiguous: x1={a.x1!r} but next x0={b.x0!r}"
                )
        self.segments: tuple[Segment, ...] = tuple(segs)
        # the segments' edges as floats: a scalar lookup by bisection costs a fraction of numpy's
        self._edge_list = [float(s.x0) for s in segs] + [float(segs[-1].x1)]

    # construction ---------------------------------------------------------------------------
    @classmethod
    def flat(cls, height: float = 0.0) -> Terrain:
        """Endless flat ground at ``height``."""
        return cls([Segment(-math.inf, math.inf, height, True)])

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Terrain:
        """Load ``[[segment]]`` tables from a TOML file."""
        data = read_toml(path, "terrain")
        if "segment" not in data:
            raise ValueError(f"terrain file {str(path)!r} has no [[segment]] tables")
        try:
            return cls(data["segment"])
        except ValueError as e:
            raise ValueError(f"terrain file {str(path)!r}: {e}") from None

    @classmethod
    def load(cls, spec: Terrain | str | os.PathLike[str] | list[Any] | None) -> Terrain:
        """A terrain from ``None`` (flat at 0), a file path, the name of a shipped terrain
        (``"steps"``: ``problems/terrains/steps.toml``), a list of segment dicts, or a Terrain.
        A path that exists wins over a name."""
        if spec is None:
            return _FLAT
        if isinstance(spec, Terrain):
            return spec
        if isinstance(spec, (str, Path)):
            path, st = _resolved(str(spec))
            # a terrain is immutable: a file read once serves every later step until it changes
            # (parsing the TOML cost more than a deadbeat solve)
            key = (str(path), st.st_mtime_ns, st.st_size)
            if key not in _LOADED:
                if len(_LOADED) >= 64:
                    _LOADED.pop(next(iter(_LOADED)))
                _LOADED[key] = cls.from_toml(path)
            return _LOADED[key]
        if isinstance(spec, list):
            return cls(spec)
        raise ValueError(f"terrain must be a file path, a terrain name or a list of segments, "
                         f"got {excerpt(spec)}")

    def shifted(self, dx: float) -> Terrain:
        """The same ground in a frame whose origin is at ``x = dx``."""
        if dx == 0:
            return self
        return Terrain([Segment(s.x0 - dx, s.x1 - dx, s.height, s.foothold) for s in self.segments])

    def merged(self) -> Terrain:
        """The same ground with every run of contiguous segments of equal height and foothold
        flag joined into one segment: what the ground *is*, however its file cuts it."""
        return self._merged

    @cached_property
    def _merged(self) -> Terrain:
        out: list[Segment] = []
        for s in self.segments:
            last = out[-1] if out else None
            if last is not None and last.height == s.height and last.foothold == s.foothold:
                out[-1] = Segment(last.x0, s.x1, s.height, s.foothold)
            else:
                out.append(s)
        return self if len(out) == len(self.segments) else Terrain(out)

    # queries --------------------------------------------------------------------------------
    def segment_index(self, x: float) -> int | None:
        """Index of the segment with ``x0 <= x < x1``, or ``None`` beyond the ends."""
        i = bisect_right(self._edge_list, float(x)) - 1
        return i if 0 <= i < len(self.segments) else None

    def height_at(self, x: float) -> float:
        """Ground height under ``x`` [m]; ``-inf`` beyond the ends."""
        i = self.segment_index(x)
        return -math.inf if i is None else self.segments[i].height

    def covered(self) -> Terrain:
        """The same ground with every hole filled up to its rim (the lower neighbour's height).

        A toe that reaches the cover of a hole has gone into the hole: this is how the
        simulator tells "came down on a hole" from "hit the hole's far wall". Made once (a
        terrain does not change), as every descent asks for it.
        """
        return self._cover

    @cached_property
    def _cover(self) -> Terrain:
        segs = list(self.segments)
        out = []
        for i, s in enumerate(segs):
            if s.foothold:
                out.append(s)
                continue
            sides = [segs[j].height for j in (i - 1, i + 1) if 0 <= j < len(segs)]
            rim = max(min(sides), s.height) if sides else s.height
            out.append(Segment(s.x0, s.x1, rim, False))
        return Terrain(out)

    @cached_property
    def lowest(self) -> float:
        """The lowest segment height [m] (a hole's floor included)."""
        return min(s.height for s in self.segments)

    @cached_property
    def footholds(self) -> tuple[np.ndarray, np.ndarray]:
        """The indices of the foothold segments and their heights [m] (made once: every
        deadbeat step on the terrain asks)."""
        feet = np.array([i for i, s in enumerate(self.segments) if s.foothold], dtype=int)
        heights = np.array([self.segments[i].height for i in feet], dtype=float)
        for a in (feet, heights):
            a.setflags(write=False)  # shared by every caller
        return feet, heights

    def is_solid(self, x: float, y: float, tol: float = SOLID_TOL) -> bool:
        """Whether the point ``(x, y)`` lies strictly inside the ground."""
        return y < self.height_at(x) - tol

    def first_entry(self, path: QuadraticPath, t_max: float) -> Entry | None:
        """First time in ``[0, t_max]`` a point moving on ``path`` enters the ground.

        Candidate times are the exact roots of the path crossing the heights and edges of the
        segments under it (``_levels_under``); the first interval between candidates whose
        middle lies in the solid starts the entry. Returns ``None`` if the path stays clear.
        """
        cand = {0.0, float(t_max)}
        heights, edges = self._levels_under(path, t_max)
        for h in heights:
            cand.update(path.crossings(1, h, t_max))
        for e in edges:
            cand.update(path.crossings(0, e, t_max))
        ts = sorted(cand)
        if self.is_solid(*path.at(0.0)):
            x, y = path.at(0.0)
            return Entry(0.0, x, y, self.segment_index(x), "wall")
        for t0, t1 in pairwise(ts):
            if t1 - t0 <= 0:
                continue
            xm, ym = path.at((t0 + t1) / 2)
            if self.is_solid(xm, ym, tol=0.0):
                x, y = path.at(t0)
                i = self.segment_index(xm)
                face = "top" if i is not None and abs(y - self.segments[i].height) <= 1e-9 else "wall"
                return Entry(t0, x, y, i, face)
        return None

    def _levels_under(self, path: QuadraticPath, t_max: float) -> tuple[Iterable[float], list[float]]:
        """The segment heights and finite edges where ``path`` can enter the ground over
        ``[0, t_max]``: only those of the segments under its x range (a quadratic's ends and
        vertex, widened by a rounding margin). They are every time solidity can change, so the
        entry is the one all the terrain's levels would give, at a fraction of the roots."""
        a0, a1, a2 = path.x
        xs = [a0, a0 + t_max * (a1 + t_max * a2)]
        if a2 != 0.0 and 0.0 < -a1 / (2 * a2) < t_max:
            xs.append(a0 - a1 * a1 / (4 * a2))
        lo, hi = min(xs), max(xs)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return self._levels
        pad = 1e-9 * (1.0 + abs(lo) + abs(hi))
        lo, hi = lo - pad, hi + pad
        edges = self._edge_list
        first = max(bisect_right(edges, lo) - 1, 0)
        last = min(bisect_right(edges, hi) - 1, len(self.segments) - 1)
        return ({self.segments[i].height for i in range(first, last + 1)},
                [e for e in edges[first:last + 2] if lo <= e <= hi and math.isfinite(e)])

    @cached_property
    def _levels(self) -> tuple[list[float], list[float]]:
        """The distinct segment heights and the finite edges: where a path can enter the
        ground (made once)."""
        return (sorted({s.height for s in self.segments}),
                [e for e in self._edge_list if math.isfinite(e)])

    def __repr__(self) -> str:
        return f"Terrain({len(self.segments)} segments)"


#: ``Terrain.load(None)``: endless flat ground at 0
_FLAT = Terrain.flat()
#: terrain files read by ``Terrain.load``, by (path, modification time, size); oldest dropped first
_LOADED: dict[tuple[str, int, int], Terrain] = {}
#: the file each spec ``Terrain.load`` was given resolved to (``resources.resolve``)
_RESOLVED: dict[str, Path] = {}


def _resolved(text: str) -> tuple[Path, os.stat_result]:
    """The file ``text`` names and its status, as ``resources.resolve`` finds it, remembered:
    a deadbeat step on a named terrain loads it, and the search costs several file-system
    calls. A remembered name is looked up again when a file of that name has appeared (a path
    that exists wins over a name) or its file is gone."""
    from .resources import resolve

    path = _RESOLVED.get(text)
    if path is not None and (str(path) == text or not os.path.exists(text)):
        try:
            return path, path.stat()
        except OSError:
            pass
    path = resolve("terrains", text)
    if len(_RESOLVED) >= 64:
        _RESOLVED.pop(next(iter(_RESOLVED)))
    _RESOLVED[text] = path
    return path, path.stat()


@dataclass(frozen=True)
class QuadraticPath:
    """A point moving as ``c0 + c1 t + c2 t^2`` in each coordinate: ``x`` and ``y`` hold
    ``(c0, c1, c2)`` [m, m/s, m/s^2]. The coefficients of a flight come from the flight map's
    own definition (``slipopt.dynamics.flight.path_coefficients``); terrain geometry only
    evaluates and intersects the polynomial."""

    x: tuple[float, float, float]
    y: tuple[float, float, float]

    def __post_init__(self) -> None:
        # Python floats (the same values): every check does its root finding on them, and
        # numpy scalars' arithmetic costs several times as much
        object.__setattr__(self, "x", tuple(map(float, self.x)))
        object.__setattr__(self, "y", tuple(map(float, self.y)))

    def at(self, t: float) -> tuple[float, float]:
        """Position at time ``t`` [s]."""
        (a0, a1, a2), (b0, b1, b2) = self.x, self.y
        return float(a0 + t * (a1 + t * a2)), float(b0 + t * (b1 + t * b2))

    def crossings(self, axis: int, level: float, t_max: float) -> list[float]:
        """Times in ``[0, t_max]`` where coordinate ``axis`` (0: x, 1: y) equals ``level``."""
        c0, c1, c2 = (self.x, self.y)[axis]
        c0 = c0 - level
        out = []
        if abs(c2) < 1e-300:
            if c1 != 0.0:
                out = [-c0 / c1]
        else:
            disc = c1 * c1 - 4 * c2 * c0
            if disc >= 0:
                # numerically stable pair of roots of c2 t^2 + c1 t + c0 = 0
                q = -(c1 + math.copysign(math.sqrt(disc), c1)) / 2
                out = [q / c2, c0 / q] if q != 0.0 else [0.0]
        return [t for t in out if 0.0 <= t <= t_max]


def _segment(s: object, i: int) -> Segment:
    """Segment ``i`` of a terrain file or a JSON list, checked field by field."""
    try:
        d = check_fields(f"segment {i}", s, ("x0", "x1", "height", "foothold"), ("x0", "x1", "height"))
        seg = Segment(**d)
        # an input's numbers within the apex's position range (ends beyond it are endless
        # ground, written inf); a terrain moved into a step's frame is not held to it
        for name, v in (("x0", seg.x0), ("x1", seg.x1), ("height", seg.height)):
            if math.isfinite(v) and abs(v) > POSITION_LIMIT:
                raise ValueError(f"{name} = {v:g} is beyond the documented range |{name}| <= "
                                 f"{POSITION_LIMIT:g} m" + (" (an endless end is inf)" if name != "height" else ""))
        return seg
    except ValueError as e:
        msg = str(e)
        raise ValueError(msg if msg.startswith(f"segment {i}") else f"segment {i}: {msg}") from None
