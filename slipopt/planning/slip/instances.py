"""The SLIP policies on one terrain (stage 2 of ``slip.templates``' module docstring): every
template placed on every cell at every slice offset, kept where the toe lands inside the cell,
the paths clear the terrain and the goal is an apex the SLIP can be at; each instance's goal set
is the union of the lattice boxes whose eight corners are kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...layouts import APEX, FRAME
from ...quantities import Params
from ...terrain import Terrain
from ..core.cells import cells_of
from ..core.geometry import Ground
from .families import SlipFamilies
from .templates import TOL, Template, goal_of

__all__ = ["Instances", "instantiate", "BOXES", "terrain_top"]

#: ground heights looked at across a goal box's apex positions (a box spans a few cm; the
#: cells are 25 cm): its ends and between
_CLEAR_POINTS = 9


@dataclass(frozen=True)
class Instances:
    """The SLIP policies on one terrain (stage 2), parallel arrays over policies: ``cell``,
    ``band``, ``level``, ``offset`` (the slice's start from the cell's ``x0`` [m]); the goal
    sets as sorted keys ``policy * BOXES + box`` (``box`` the lattice box's index in its
    template's ``(nd - 1, nz - 1, nv - 1)`` boxes); ``nodes``, ``kept``: lattice nodes tried
    and kept over all instances (for the report)."""

    cell: np.ndarray
    band: np.ndarray
    level: np.ndarray
    offset: np.ndarray
    keys: np.ndarray
    nodes: int
    kept: int


#: a goal key's policy stride: more boxes than any template has
BOXES = 1 << 24


def terrain_top(ground: Ground, x0: np.ndarray, bin_: float, nb: int) -> np.ndarray:
    """The ground's highest point [m] over each bin ``[x0 + i bin, x0 + (i + 1) bin]`` (``(n, nb)``;
    -inf past the ends)."""
    sub = 5
    xs = x0[:, None] + bin_ * (np.arange(nb * sub + 1) / sub)[None, :]
    hs = ground.height(xs.ravel()).reshape(xs.shape)
    hs = np.where(np.isfinite(hs), hs, -np.inf)
    lo, hi = hs[:, :-1].reshape(len(x0), nb, sub), hs[:, 1:].reshape(len(x0), nb, sub)
    return np.maximum(lo.max(axis=2), hi.max(axis=2))


def _clear_boxes(b: np.ndarray, shape: tuple[int, ...], t: Template, x0: float, h: float, ground: Ground,
                 params: Params, fam: SlipFamilies) -> np.ndarray:
    """Which goal boxes ``b`` (flat indices into ``shape``) hold only apexes the SLIP can be at
    after the exact step: the box's lowest apex at least ``l0`` plus the families' height miss
    above the highest ground under any of its apexes (from its corners' least to greatest
    ``x``, the apex ``x`` being monotone in each coordinate over a box this small)."""
    i, j, k = np.unravel_index(b, shape)
    xs = []
    for di in (0, 1):
        for vi in (0, 1):
            for zi in (0, 1):
                g = goal_of(FRAME.stack(zeta=x0 + t.delta[i + di], z=t.zg[j + zi], vx=t.vg[k + vi]), h, params)
                xs.append(g[:, APEX.x])
    x = np.array(xs)
    lo, hi = x.min(axis=0), x.max(axis=0)
    pts = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, _CLEAR_POINTS)[None, :]
    top = ground.height(pts.ravel()).reshape(pts.shape).max(axis=1)
    low = h + params.l0 + t.zg[j]
    return low >= top + params.l0 + fam.miss[APEX.y]


def instantiate(templates: list[Template], fam: SlipFamilies, terrain: Terrain,
                params: Params) -> Instances:
    """Stage 2: every template on every cell of ``terrain`` at every slice offset that keeps a
    goal box (module docstring)."""
    cells = cells_of(terrain, fam.cell_length)
    ground = Ground(terrain)
    rows: list[tuple[int, int, int, float]] = []
    keys: list[np.ndarray] = []
    nodes = kept = 0
    for t in templates:
        if not t.ok.any():
            continue
        nd, nz, nv = t.ok.shape
        lo, hi = np.nanmin(t.toe_lo[t.ok]), np.nanmax(t.toe_hi[t.ok])
        for cl in cells:
            w = cl.x1 - cl.x0
            # slices overlap by half: every state is in two of a template's slices on a cell
            # (when both keep goals), the deeper one at least a quarter slice inside
            half = t.slice / 2
            k0 = math.floor((fam.margin - hi) / half)
            k1 = math.ceil((w - fam.margin - lo) / half)
            offs = half * np.arange(k0, k1 + 1)
            if offs.size == 0:
                continue
            top = terrain_top(ground, cl.x0 + offs + t.x0, t.bin, t.profile.shape[-1]) - cl.height
            for a, tp in zip(offs, top, strict=True):
                keep = t.ok & (a + t.toe_lo >= fam.margin - 1e-12) & (a + t.toe_hi <= w - fam.margin + 1e-12)
                if not keep.any():
                    continue
                idx = np.flatnonzero(keep)
                prof = t.profile.reshape(-1, t.profile.shape[-1])[idx]
                # only ground above the cell can meet a path (the toe comes down on the cell
                # itself), and only where some path passes within the clearance
                active = np.flatnonzero((tp > TOL) & (tp > np.min(prof, axis=0) - fam.clearance))
                if active.size:
                    clear = np.all(prof[:, active] - tp[active] >= fam.clearance, axis=1)
                    keep.flat[idx[~clear]] = False
                nodes += int(t.ok.sum())
                kept += int(keep.sum())
                box = (keep[:-1, :-1, :-1] & keep[1:, :-1, :-1] & keep[:-1, 1:, :-1] & keep[:-1, :-1, 1:]
                       & keep[1:, 1:, :-1] & keep[1:, :-1, 1:] & keep[:-1, 1:, 1:] & keep[1:, 1:, 1:])
                b = np.flatnonzero(box)
                if b.size:
                    b = b[_clear_boxes(b, box.shape, t, cl.x0 + a, cl.height, ground, params, fam)]
                if b.size == 0:
                    continue
                keys.append(len(rows) * BOXES + b)
                rows.append((cl.index, t.band, t.level, float(a)))
    cell, band, level, offset = (np.array(v) for v in zip(*rows, strict=True)) if rows else (np.zeros(0),) * 4
    return Instances(cell.astype(int), band.astype(int), level.astype(int), offset.astype(float),
                     np.concatenate(keys) if keys else np.zeros(0, dtype=np.int64), nodes, kept)
