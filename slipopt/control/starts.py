"""Where a deadbeat solve starts: the grid over the box of the mode's free controls, its best
points for a foothold candidate, the candidates ranked by their grids, the start moved off the
bounds that gives a second opinion, and the exact problem's start from a guide map's answer.

``slipopt_deadbeat.c`` makes the same grid (``db_grid``) and the same order (``db_rank``) in C:
the constants ``GRID_ANGLES``, ``GRID_SECOND`` and ``N_STARTS`` are the C driver's
(``driver``), and ``geomspace`` computes as its ``db_geomspace`` does.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..layouts import CONTROL
from ..quantities import Params
from .bounds import Bounds
from .candidates import Candidate, start_order, toe_inside
from .driver import GRID_ANGLES, GRID_SECOND
from .judge import Solution
from .modes import Mode, energy_change

__all__ = ["Starts", "geomspace", "with_durations"]


def geomspace(lo: float, hi: float, n: int) -> np.ndarray:
    """``numpy.geomspace(lo, hi, n)`` for ``0 < lo``, ``0 < hi`` and ``n >= 2`` by the C
    driver's operations (``db_geomspace``, libm's ``pow``: numpy's vectorised power can differ
    in the last bit), in a tenth of numpy's time: the grid is made on every solve."""
    a = math.log10(lo)
    step = (math.log10(hi) - a) / (n - 1)
    return np.array([lo] + [10.0 ** (b * step + a) for b in range(1, n - 1)] + [hi])


def with_durations(g: Solution) -> np.ndarray:
    """A start of the exact problem from a guide map's answer ``g``: its free controls, then the
    compression and decompression durations the map predicts [s]."""
    t_b = float(g.ev["t_b"][0, 0])
    z0: np.ndarray = np.r_[g.z, t_b, float(g.ev["stance_time"][0, 0]) - t_b]
    return z0


class Starts:
    """The starting points of one problem (``GaussNewton`` ``gauss_newton``) of ``mode`` under
    ``bounds``. As a solver's ``Starts`` callable, ``starts(task, given, count[, full])`` gives
    the ``count`` best points (``best``)."""

    def __init__(self, gauss_newton: Any, bounds: Bounds, mode: Mode, params: Params) -> None:
        self.gauss_newton, self.bounds, self.mode, self.params = gauss_newton, bounds, mode, params
        self._memo: tuple[bytes, np.ndarray, np.ndarray] | None = None

    def box(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bounds ``(lbz, ubz)`` of the free controls at the parameters ``p`` (``Mode.box``);
        the last one is kept, as a step asks for it twice."""
        key = np.asarray(p, dtype=float).tobytes()
        if self._memo is None or self._memo[0] != key:
            gn = self.gauss_newton
            box = gn.evaluate(np.zeros(gn.nz), p, self.bounds.lo, self.bounds.hi)
            self._memo = (key, box["lbz"][0], box["ubz"][0])
        return self._memo[1], self._memo[2]

    def remember_box(self, p: np.ndarray, lbz: np.ndarray, ubz: np.ndarray) -> None:
        """Keep the box at ``p`` that an evaluation made already (a cold solve's)."""
        self._memo = (np.asarray(p, dtype=float).tobytes(), lbz, ubz)

    def grid(self, p: np.ndarray) -> np.ndarray:
        """Starting points over the box: ``GRID_ANGLES`` touchdown angles by ``GRID_SECOND`` values
        of the mode's other control (stiffness geometrically); in the free mode rest-length legs
        and one stiffness. ``slipopt_deadbeat.c`` makes the same grid."""
        return self.grid_in(*self.box(p))

    def grid_in(self, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
        """``grid`` in the box ``[lb, ub]``."""
        th = np.linspace(lb[0], ub[0], GRID_ANGLES + 2)[1:-1]
        if self.mode.least_effort:
            l0 = self.params.l0
            ks = geomspace(max(lb[CONTROL.k_c], lb[CONTROL.k_d]), min(ub[CONTROL.k_c], ub[CONTROL.k_d]),
                           GRID_SECOND)
            legs = float(np.clip(l0, max(lb[CONTROL.r_td], lb[CONTROL.r_lo]),
                                 min(ub[CONTROL.r_td], ub[CONTROL.r_lo])))
            return np.array([CONTROL.pack(theta_td=a, r_td=legs, r_lo=legs, k_c=k, k_d=k)
                             for a in th for k in ks])
        if self.mode.second_is_stiffness:
            second = geomspace(max(lb[1], 1e-9), ub[1], GRID_SECOND)
        else:
            second = np.linspace(lb[1], ub[1], GRID_SECOND + 2)[1:-1]
        # every angle with every second value, the angle the outer loop (as the C driver)
        return np.column_stack([np.repeat(th, GRID_SECOND), np.tile(second, GRID_ANGLES)])

    def best(self, p: np.ndarray, given: list[np.ndarray], count: int = 1,
             c: Candidate | None = None, full: bool = False) -> np.ndarray:
        """The ``count`` best of the grid and ``given``: valid, the toe inside the candidate
        ``c``'s segment, then the smallest target residual; a candidate ranked by ``rank``
        brings its grid's best points instead of the whole grid (unless ``full``)."""
        gn = self.gauss_newton
        pts: np.ndarray = self.grid(p) if c is None or c.starts is None or full else c.starts
        if given:
            pts = np.vstack([np.atleast_2d(s) for s in given if np.size(s) == gn.nz] + [pts])
        cost = gn.cost(pts, p, self.bounds.lo, self.bounds.hi)
        chosen: np.ndarray = pts[start_order(cost, c)[:count]]
        return chosen

    def __call__(self, task: Any, given: list, count: int, full: bool = False) -> np.ndarray:
        return self.best(task.p, given, count, task.candidate, full)

    def empty_box(self, p: np.ndarray) -> str:
        """Why no control of ``U`` keeps the mode's energy relation at ``p`` ("" if some does):
        the bounds its relation puts on the free controls (``Mode.box``) cross, e.g. LLC or LSC
        asked for more energy than the leg lengths allowed can store."""
        lb, ub = self.box(p)
        n = len(self.mode.free)
        bad = [f for f, a, b in zip(self.mode.free, lb[:n], ub[:n], strict=True)
               if not a <= b + 1e-12 * max(1, abs(b))]
        if not bad:
            return ""
        de = float(energy_change(np.asarray(p, dtype=float).ravel()))
        return (f"the bounds keep the target out of reach: the energy change dE = {de:.6g} J "
                f"needs {', '.join(bad)} outside the bounds U of mode {self.mode.name}")

    def inward(self, z: np.ndarray, p: np.ndarray) -> list[np.ndarray]:
        """``z`` with every control that sits on a bound of its box moved a tenth of its span
        inside (none when no control is on a bound)."""
        lb, ub = self.box(p)
        span = ub - lb
        low, high = z <= lb + 1e-9 * span, z >= ub - 1e-9 * span
        if not (low.any() or high.any()):
            return []
        return [np.where(low, lb + 0.1 * span, np.where(high, ub - 0.1 * span, z))]

    def rank(self, P: np.ndarray, cands: list[Candidate]) -> list[Candidate]:
        """The candidates (their parameters the rows of ``P``), most promising first: by the
        smallest residual over the grid of starting points whose toe lands inside the
        candidate, in one evaluation of all their grids; the nearest first among equals."""
        gn, lo, hi = self.gauss_newton, self.bounds.lo, self.bounds.hi
        if gn.compiled:
            # the same rule in C (slipopt_db_rank); each candidate's best starts are then taken
            # from its full grid when a solve in Python needs them (best)
            promise = gn.rank(P, np.array([c.toe for c in cands]), lo, hi)
            return [cands[i] for i in sorted(range(len(cands)), key=lambda i: (promise[i], i))]
        box = gn.evaluate(np.zeros((len(cands), gn.nz)), P, lo, hi)  # every candidate's box at once
        grids = [self.grid_in(box["lbz"][i], box["ubz"][i]) for i in range(len(cands))]
        sizes = [len(g) for g in grids]
        cost = gn.cost(np.vstack(grids), np.repeat(P, sizes, axis=0), lo, hi)
        score, i0 = [], 0
        for c, g in zip(cands, grids, strict=True):
            sl = slice(i0, i0 + len(g))
            i0 += len(g)
            order = start_order({k: v[sl] for k, v in cost.items()}, c)
            c.starts = g[order[:3]]
            first = order[0]
            inside = toe_inside(cost["x_toe"][sl][first, 0], c) and cost["valid"][sl][first, 0] > 0.5
            score.append(float(cost["target_rnorm"][sl][first, 0]) if inside else np.inf)
        ranked = sorted(range(len(cands)), key=lambda i: (score[i], i))
        return [cands[i] for i in ranked]
