"""The ground a SLIP stride showed: the height of the cell the toe came down on under which the
exact step of the control flown from the apex measured before it ends at the apex measured
after it.

The planner's map may be wrong by up to ``[robust] ground`` (0.1 m on the shipped families).
A stride onto a cell mapped 8 cm low touches down early, and its apex lands about 6 cm from
its target: the last stride to a goal point misses the goal's tolerance, and every later try
over the same cell would miss it the same way. A robot feels where its foot met the ground;
the apexes say it too. The estimate is a few Gauss-Newton steps on the cell's height from the
exact step (``exact.batch.step_batch`` over flat ground at that height), kept only when it
explains all but ``FIT`` of the miss and lies within ``LIMIT`` of the map: a miss the ground
cannot explain (a wind, which ``slip.wind`` fits) is left alone.

``terrain_with`` is the map with the heights learned: the ground the strides are solved and
flown over, and checked against, from then on (``Strides.learned``); ``runs`` its runs of
level footholds, where a toe may land off its own cell: a cell mapped 6 cm high between two
level ones and learned level joins them (a hop in place 5 mm past its old edge stands on it),
and one learned off its run's height leaves it.
"""

from __future__ import annotations

import numpy as np

from ...exact.batch import step_batch
from ...layouts import APEX
from ...quantities import Params
from ...terrain import Segment, Terrain
from ..core.cells import Cell
from .wind import newton_step

__all__ = ["ground_of", "terrain_with", "runs", "LIMIT", "FLOOR", "FIT", "LEVEL"]

#: the farthest a learned height may be from the map's [m]: twice the error the families'
#: plans are built to absorb
LIMIT = 0.2
#: the scaled miss below which a stride shows nothing (the stance map's own error is
#: millimetres, under a tenth of the tolerance)
FLOOR = 0.1
#: the share of the miss the fitted height may leave: a ground mapped wrong is explained by its
#: height to 1e-9 (the flights are exact), a 0.02 N wind's miss at a hop in place only to 6-34 %
#: (``rough``'s stop at 2.7 m), which a looser bound took for the ground and lost the hold
FIT = 0.01
#: neighbouring footholds whose heights differ by at most this [m] are one run: a stride cannot
#: tell them apart (a ground 2 mm off misses by about 1 mm at the apex, test_slip_ground; 5 mm,
#: in proportion, by about 2.5 mm: below ``FLOOR``), and a toe that lands on the other ends its
#: stride that near its target; the shipped grounds' smallest step is 4 cm. A sensed copy of
#: ``stairs_run`` maps two cells 3 mm low, which as edges of their own left the high stop
#: (3.762, 2.525, 0) no hold 12 mm past one
LEVEL = 0.005
#: the finite-difference step on the height [m], the Gauss-Newton steps at most, and the step
#: after which the fit is done [m]
_STEP = 1e-4
_ITERATIONS = 5
_DONE = 1e-5


def ground_of(start: np.ndarray, u: np.ndarray, end: np.ndarray, height: float, params: Params,
              scale: tuple[float, float, float]) -> float | None:
    """The height [m] of the flat ground under which the exact step of the control ``u``
    (``CONTROL``) from the apex ``start`` ends nearest the apex ``end`` (both ``APEX``, absolute
    heights, as measured), starting from the map's ``height``, the miss in each coordinate over
    ``scale`` [m, m, m/s]; None when the stride showed nothing (its miss within ``FLOOR``), no
    step ends there, the height is beyond ``LIMIT`` of the map's or it leaves more than
    ``FIT`` of the miss (module docstring)."""
    x = np.asarray(start, dtype=float).reshape(APEX.size)
    c = np.asarray(u, dtype=float).reshape(-1)
    b = np.asarray(end, dtype=float).reshape(APEX.size)
    s = np.asarray(scale, dtype=float)
    if not (np.isfinite(x).all() and np.isfinite(c).all() and np.isfinite(b).all() and np.isfinite(height)):
        return None

    def miss(h: float) -> np.ndarray | None:
        """The scaled miss of the exact step over flat ground at ``h`` [m]; None where it fails."""
        lift = np.zeros(APEX.size)
        lift[APEX.y] = h
        e = step_batch((x - lift)[None, :], c[None, :], params)
        if not e.ok[0]:
            return None
        (apex,) = e.apex
        return (apex + lift - b) / s

    e0 = miss(height)
    if e0 is None or np.linalg.norm(e0) <= FLOOR:
        return None
    h, e = float(height), e0
    for _ in range(_ITERATIONS):
        nh = newton_step(miss, h, e, _STEP)
        if nh is None or abs(nh - height) > LIMIT:
            return None
        got = miss(nh)
        if got is None:
            return None
        h, e, done = nh, got, abs(nh - h) <= _DONE
        if done:
            break
    return h if np.linalg.norm(e) <= FIT * np.linalg.norm(e0) else None


def terrain_with(terrain: Terrain, cells: tuple[Cell, ...], heights: np.ndarray) -> Terrain:
    """``terrain`` with each foothold cell of ``cells`` at ``heights[i]`` [m] (its holes as
    they are): the map as a run has learned it."""
    merged = terrain.merged().segments
    segs: list[Segment] = []
    for j, s in enumerate(merged):
        own = [(c, float(h)) for c, h in zip(cells, heights, strict=True) if c.segment == j]
        if not s.foothold or not own:
            segs.append(s)
            continue
        segs += [Segment(c.x0, c.x1, h, True) for c, h in own]
    return Terrain(segs)


def runs(cells: tuple[Cell, ...], heights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where each cell's run of level footholds begins and ends [m] (``(n,)`` each): the
    contiguous cells (in order, as ``cells_of`` gives them) at ``heights[i]`` within ``LEVEL`` of
    their neighbour's (module docstring); on a map's own heights, its ``merged`` segments."""
    h = np.asarray(heights, dtype=float)
    x0, x1 = np.empty(len(cells)), np.empty(len(cells))
    i = 0
    while i < len(cells):
        j = i
        while (j + 1 < len(cells) and abs(cells[j + 1].x0 - cells[j].x1) <= 1e-12
               and abs(h[j + 1] - h[j]) <= LEVEL):
            j += 1
        x0[i:j + 1], x1[i:j + 1] = cells[i].x0, cells[j].x1
        i = j + 1
    return x0, x1
