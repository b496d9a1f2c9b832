"""Ground cells ``R_g`` (section 6.2.2): the terrain's footholds cut into pieces of about one
cell length, from the ground's geometry rather than from how its file is written."""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from ...terrain import Terrain

__all__ = ["Cell", "cells_of", "check_plannable", "MAX_CELLS", "CELL_LENGTH"]

#: the most ground cells a planner is built on (100 m of ground in the shipped families' 0.25 m
#: cells): the policies, their graph and their build grow with the cells (the SLIP's 5,487
#: policies on rough's 44 cells take minutes from empty caches)
MAX_CELLS = 400
#: the cell length of the shipped families [m] (``check_plannable``'s default)
CELL_LENGTH = 0.25


@dataclass(frozen=True)
class Cell:
    """A ground cell ``R_g``: ``[x0, x1)`` at ``height`` [m], inside segment ``segment`` of
    the terrain's ``merged`` form (a run of equal-height footholds)."""

    index: int
    x0: float
    x1: float
    height: float
    segment: int


def cells_of(terrain: Terrain, length: float) -> tuple[Cell, ...]:
    """The terrain's footholds cut into cells of about ``length`` [m] (section 6.2.2).

    Contiguous foothold segments of one height are merged first (``Terrain.merged``), then
    each into ``round(len / length)`` equal cells (at least one): the same ground gives the
    same cells however its file is segmented.
    """
    check_plannable(terrain, length)
    out: list[Cell] = []
    for j, s in enumerate(terrain.merged().segments):
        if not s.foothold:
            continue
        edges = np.linspace(s.x0, s.x1, _count(s.x1 - s.x0, length) + 1)
        out += [Cell(len(out) + i, float(a), float(b), s.height, j)
                for i, (a, b) in enumerate(pairwise(edges))]
    return tuple(out)


def _count(span: float, length: float) -> int:
    """How many equal cells of about ``length`` a foothold of ``span`` [m] is cut into (one at
    least)."""
    return max(1, round(span / length))


def check_plannable(terrain: Terrain, length: float = CELL_LENGTH) -> int:
    """The number of cells of about ``length`` [m] the terrain's footholds make; ``ValueError``
    when there are none, when a foothold is endless, or when there are more than
    ``MAX_CELLS`` (checked before anything is built: cheap)."""
    n = 0
    for s in terrain.merged().segments:
        if not s.foothold:
            continue
        if not (math.isfinite(s.x0) and math.isfinite(s.x1)):
            raise ValueError(f"terrain segment [{s.x0}, {s.x1}) is endless: the planner needs a "
                             f"terrain with finite ends")
        n += _count(s.x1 - s.x0, length)
        if n > MAX_CELLS:
            raise ValueError(f"the terrain's footholds make more than {MAX_CELLS} cells of {length:g} m, "
                             f"the most a planner is built on (docs/conventions.md, input ranges)")
    if n == 0:
        raise ValueError("terrain has no foothold to plan on")
    return n
