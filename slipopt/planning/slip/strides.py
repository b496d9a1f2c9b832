"""The SLIP's single strides over the cells of one terrain, with no policy: what one stance
can do from an apex on this ground, each stride confirmed by the exact step before it is offered.

- ``step_on``: the deadbeat of the families' modes in turn on their stance map
  (``deadbeat_batch`` over a cell's flat ground, within ``U(Phi)``), valid only when the exact
  step (``step_batch``) puts the toe inside the cell (half the build's margin) and every path of
  the step clears the terrain (``slip.templates``'s paths, half the build's clearance);
- ``stance_cells``: the (target, cell) pairs worth that solve, the cell a stance to a target
  would stand on (a stance is nearly symmetric);
- ``_recover_to``: the first of a list of targets, best first, that a stance reaches and a
  caller's test of the exact apex accepts, one that stays valid on a ground mapped wrong first
  (``_sure``: the cell the families' ``[robust] ground`` higher and lower; not for a stop's
  last stance and hold, whose targets are ordered nearest first, and whose second mode, TPSC,
  is tried only when no LSC stride passes: ``_first_passing``);
- ``learned``: a copy over the ground a run's stride showed (``slip.ground``), solved and flown
  over from then on;
- ``finish``: a stop's last stance to rest and its hold (grids in ``slip.stop``), under the wind
  the last stride showed (``slip.wind``).

``SlipPolicies`` builds its policies' controls and its manoeuvres (``slip.manoeuvres``) on
these; the receding-horizon baseline (``baselines.receding``) plans with them alone.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from itertools import pairwise
from typing import Any

import numpy as np

from ...control import deadbeat_batch
from ...dynamics import flight
from ...exact.batch import BatchResult, step_batch
from ...layouts import APEX, CONTROL
from ...quantities import Params
from ...symbolic import evaluate_batch
from ...terrain import Terrain
from ..core.cells import cells_of
from ..core.geometry import Ground
from ..core.protocols import Recovery, is_stop
from .families import SlipFamilies
from .ground import ground_of, runs, terrain_with
from .stop import FINISH_REACH, STOP_LEAD, STOP_REACH, STOP_TOE, finish_targets, return_targets
from .templates import ascent_zeta, descent_zeta, paths
from .wind import wind_of

__all__ = ["Strides", "RECOVERY_TARGETS", "RECOVERY_BATCH", "RESCUE_GRID"]

#: how far past a bound a toe still counts [m]: rounding
TOL = 1e-9
#: the most (target apex, cell) pairs ``_recover_to`` solves, the best ordered first, and how
#: many at a time (it stops at the first batch with a step that passes): a few first, as the
#: best target usually passes (a stop's finish and hold: the goal itself), then more at once
RECOVERY_TARGETS = 96
RECOVERY_BATCH = 24
RECOVERY_FIRST = (2, 6)


def _batches(n: int) -> list[tuple[int, int]]:
    """The ``(start, end)`` of the batches ``_recover_to`` solves ``n`` pairs in: sizes
    ``RECOVERY_FIRST``, then ``RECOVERY_BATCH`` at a time."""
    ends = np.cumsum([*RECOVERY_FIRST, *[RECOVERY_BATCH] * -(-RECOVERY_TARGETS // RECOVERY_BATCH)])
    return list(pairwise([0, *(int(e) for e in ends[ends < n]), n])) if n else []


#: the control grid of ``controls_flown``: points of ``theta_td``, and of each other control,
#: across ``U`` (41 x 3**4 = 3,321 exact steps per ground height, about 40 ms)
RESCUE_GRID = (41, 3)


def _rows(e: BatchResult, rows: np.ndarray) -> BatchResult:
    """The steps ``rows`` of a batch's result."""
    taken: dict[str, Any] = {f.name: None if getattr(e, f.name) is None else getattr(e, f.name)[rows]
                             for f in dataclasses.fields(e)}
    return dataclasses.replace(e, **taken)


class Strides:
    """The single strides of the SLIP of ``families`` (a ``SlipFamilies``, a planning file or
    ``None``: ``slip_hopper``) with ``params`` over the cells of ``terrain`` (module docstring)."""

    def __init__(self, terrain: Terrain | str, families: SlipFamilies | str | None = None,
                 params: Params | None = None):
        self.terrain = Terrain.load(terrain)
        #: the ground the strides were made on (``terrain`` is it, or it as a run learned it)
        self.map = self.terrain
        self.families = fam = (families if isinstance(families, SlipFamilies)
                               else SlipFamilies.load(families or "slip_hopper"))
        self.settings = fam.settings
        self.params = params or Params()
        self.cells = cells_of(self.terrain, fam.cell_length)
        self.ground = Ground(self.terrain)
        self.bounds = fam.control_bounds(self.params)
        #: the deadbeat's modes, tried in turn (the families')
        self.modes: tuple[str, ...] = tuple(fam.modes)
        self._x0 = np.array([c.x0 for c in self.cells])
        self._x1 = np.array([c.x1 for c in self.cells])
        self._h = np.array([c.height for c in self.cells])
        # each cell's run of level footholds (on the shipped grounds its merged segment; ground.runs):
        # where a manoeuvre's toe may land (step_on's run); learned again with the ground (_with_height)
        self._run_x0, self._run_x1 = runs(self.cells, self._h)
        self._heights = np.unique(self._h)
        #: the cells' heights the strides are solved and flown over: the map's, or as a run
        #: has learned them (``learned``)
        self.known = self._h

    def _deadbeat(self, X: np.ndarray, goal: np.ndarray, params: Params | None = None,
                  closest: bool = False, modes: tuple[str, ...] | None = None) -> np.ndarray:
        """The controls ``(n, 5)`` (``CONTROL``) of ``modes`` (default ``self.modes``: the
        families') in turn, each on the rows the ones before left, from ``X[i]`` to ``goal[i]``
        over flat ground at 0 within ``U``, under ``params`` (default the policies'); NaN where
        no mode answers ``ok`` (or, with ``closest``, where none answers ``closest`` either: the
        least-squares point, for a caller that confirms the exact step against a tolerance, as a
        wind's work on the body leaves a hop in place a residual of 1e-5 from its target)."""
        fam = self.families
        u = np.full((len(X), CONTROL.size), np.nan)
        near = np.full((len(X), CONTROL.size), np.nan)
        todo = np.arange(len(X))
        for mode in modes or self.modes:
            if todo.size == 0:
                break
            r = deadbeat_batch(mode, fam.model, X[todo], goal[todo], params=params or self.params, bounds=self.bounds)
            u[todo[r.ok]] = r.control[r.ok]
            if closest:
                c = (r.status == "closest") & ~np.isfinite(near[todo]).all(axis=1)
                near[todo[c]] = r.control[c]
            todo = todo[~r.ok]
        if closest:
            u[todo] = near[todo]
        return u

    def _lift(self, cell: np.ndarray) -> np.ndarray:
        """``(n, 3)`` (``APEX``): the heights of the cells ``cell`` as known (the map's, or as a
        run learned them), to take from apexes for a solve over their flat ground."""
        lift = np.zeros((len(cell), APEX.size))
        lift[:, APEX.y] = self.known[cell]
        return lift

    def step_on(self, X: np.ndarray, goal: np.ndarray, cell: np.ndarray, params: Params | None = None,
                closest: bool = False, run: bool = False,
                modes: tuple[str, ...] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The deadbeat control from ``X[i]`` to ``goal[i]`` over the flat ground of ``cell[i]``,
        whether it is valid there (its exact step puts the toe inside the cell, half the
        build's margin in, and every path clears the walls by half the clearance), the exact
        step's toe and its apex (``(n, 3)``, absolute heights; NaN where not valid); solved
        and flown under ``params`` (default the policies': a wind the run has shown), the
        deadbeat's ``closest`` answers taken too when asked (``_deadbeat``). With ``run`` the
        toe may land anywhere on the cell's run of equal-height footholds, half the margin
        inside its ends (a manoeuvre's stance: no domain was built on the cell; the same flat
        ground either side of a cell's edge). ``modes``: ``_deadbeat``'s."""
        n = len(X)
        pr = params or self.params
        lift = self._lift(cell)
        u = self._deadbeat(X - lift, goal - lift, pr, closest, modes)
        ok = np.isfinite(u).all(axis=1)
        x_td = np.full(n, np.nan)
        apex = np.full((n, APEX.size), np.nan)
        rows = np.flatnonzero(ok)
        if rows.size:
            ok[rows], x_td[rows], apex[rows] = self._fly(X[rows], u[rows], cell[rows], pr, run)
        return u, ok, x_td, apex

    def _fly(self, X: np.ndarray, u: np.ndarray, cell: np.ndarray, params: Params, run: bool,
             e: BatchResult | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The exact step of each control ``u[i]`` from ``X[i]`` over the flat ground of
        ``cell[i]`` (``e``: that step already flown from ``X[i]`` less the cell's height), and
        whether it is valid there (``step_on``'s rules, ``run`` as there): ``(ok, toe [m],
        apex (absolute heights; NaN where not valid))``."""
        fam = self.families
        h = self.known[cell]
        Xl = X.copy()
        Xl[:, APEX.y] -= h
        e = step_batch(Xl, u, params) if e is None else e
        toe = e.x_toe
        half = fam.margin / 2
        x0, x1 = (self._run_x0[cell], self._run_x1[cell]) if run else (self._x0[cell], self._x1[cell])
        good = e.ok & (toe >= x0 + half - TOL) & (toe <= x1 - half + TOL)
        if good.any():
            i = np.flatnonzero(good)
            px, py = paths(Xl[i], u[i], e.touchdown[i], e.bottom[i], e.liftoff[i], params)
            # ground above the cell's (walls) must stay clear; the toe meets the cell itself
            top = self.ground.height(px.ravel()).reshape(px.shape) - h[i][:, None]
            wall = np.isfinite(top) & (top > TOL)
            good[i] = np.all(~wall | (py - top >= fam.clearance / 2), axis=1)
        apex = np.full((len(X), APEX.size), np.nan)
        apex[good] = e.apex[good]
        apex[good, APEX.y] += h[good]
        return good, toe, apex

    def learned(self, start: np.ndarray, u: np.ndarray, end: np.ndarray,
                x_td: float) -> tuple[Strides, float, float | None]:
        """These strides over the ground as the stride of control ``u`` from the apex ``start``
        to the apex ``end`` (``APEX``, as measured), its toe down at ``x_td`` [m], showed it
        (``slip.ground.ground_of``): a copy whose cell under the toe is at the height learned,
        solved, flown and checked over (``known``, ``ground``, ``terrain``; the domains stay the
        map's), the height known before [m] and the one learned; ``self`` and None when the
        stride showed nothing."""
        (c,) = self._cell_at(np.array([x_td]))
        if not self._x0[c] <= x_td < self._x1[c]:  # a toe on no cell of the map (a hole there)
            return self, math.nan, None
        h = ground_of(start, u, end, float(self.known[c]), self.params, self.settings.tolerance)
        if h is None:
            return self, float(self.known[c]), None
        return self._with_height(c, h), float(self.known[c]), h

    def _with_height(self, c: int, h: float) -> Strides:
        """A copy of these strides with the cell ``c`` at ``h`` [m] (``learned``'s)."""
        view = copy.copy(self)
        view.known = self.known.copy()
        view.known[c] = h
        view._run_x0, view._run_x1 = runs(self.cells, view.known)
        view.terrain = terrain_with(self.map, self.cells, view.known)
        view.ground = Ground(view.terrain)
        return view

    def _sure(self, X: np.ndarray, u: np.ndarray, cell: np.ndarray, params: Params) -> np.ndarray:
        """Whether each stride of control ``u[i]`` from ``X`` (``(3,)``) stays valid over the run
        of ``cell[i]`` (``_fly``'s rules) with that cell's ground the families' ``ground_error``
        higher and lower than the map says; a cell a run has learned is taken as known."""
        d = self.families.ground_error
        sure = np.ones(len(u), dtype=bool)
        for c in np.unique(cell) if d > 0 else ():
            if self.known[c] != self._h[c]:
                continue
            i = np.flatnonzero(cell == c)
            for dh in (-d, d):
                h = float(self.known[c] + dh)
                # a leg that would start inside the ground raised so is a crash there (eq. 2.5's
                # fall height)
                up = evaluate_batch(flight.apex_to_touchdown(), i.size, x=X[APEX.x], y=X[APEX.y],
                                    vx=X[APEX.vx], theta_td=u[i, CONTROL.theta_td], r_td=u[i, CONTROL.r_td],
                                    y_ground=h, m=params.m, g=params.g, f_wind=params.f_wind)["drop"] > TOL
                sure[i[~up]] = False
                j = i[up & sure[i]]
                if j.size:
                    ok, _, _ = self._with_height(int(c), h)._fly(np.repeat(X[None, :], j.size, axis=0), u[j],
                                                                 cell[j], params, True)
                    sure[j] &= ok
        return sure

    def controls_flown(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every control of a grid over ``U`` (``RESCUE_GRID``) flown by the exact step from the
        apex ``X`` (``(3,)``) over each height of the ground its descent meets, kept where the
        toe lands on a run of footholds of that height and the stride is valid there (``_fly``,
        a manoeuvre's run): ``(u (k, 5), toe [m], apex (k, 3))``. No target and no deadbeat:
        the last resort of a recovery, for the states whose strides to targets, each stance
        taken as nearly symmetric (``stance_cells``), all miss their cells (over a hole)."""
        X = np.asarray(X, dtype=float).reshape(APEX.size)
        lo, hi = self.bounds.lo, self.bounds.hi
        axes = [np.linspace(lo[i], hi[i], RESCUE_GRID[0] if i == CONTROL.theta_td else RESCUE_GRID[1])
                for i in range(CONTROL.size)]
        G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, CONTROL.size)
        us, toes, apexes = [], [], []
        heights = np.unique(self.known)
        zd = descent_zeta(np.repeat(X[None, :], heights.size, axis=0), heights, self.params)
        for h in heights[zd["z"] > 0]:
            Xl = np.repeat(X[None, :], len(G), axis=0)
            Xl[:, APEX.y] -= h
            e = step_batch(Xl, G, self.params)
            c = self._cell_at(e.x_toe)
            on = np.flatnonzero(e.ok & (self.known[c] == h) & (e.x_toe >= self._run_x0[c])
                                & (e.x_toe < self._run_x1[c]))
            if on.size == 0:
                continue
            ok, toe, apex = self._fly(np.repeat(X[None, :], on.size, axis=0), G[on], c[on], self.params, True,
                                      _rows(e, on))
            us.append(G[on[ok]])
            toes.append(toe[ok])
            apexes.append(apex[ok])
        if not us:
            return np.zeros((0, CONTROL.size)), np.zeros(0), np.zeros((0, APEX.size))
        return np.vstack(us), np.concatenate(toes), np.vstack(apexes)

    def _cell_at(self, x: np.ndarray) -> np.ndarray:
        """The cell whose span begins last at or before each ``x`` [m] (the first or the last
        cell beyond the ground's ends): the cell under ``x`` where one is, which the caller
        checks against its span and height."""
        return np.clip(np.searchsorted(self._x0, x, side="right") - 1, 0, len(self.cells) - 1)

    def stance_cells(self, X: np.ndarray, targets: np.ndarray, reach: tuple[float, float] | None = None,
                     toe: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
        """The (target, cell) pairs worth a deadbeat solve from the apex ``X`` (``(3,)``, or
        ``(n, 3)``: one per target) to each of ``targets`` (``(n, 3)``, ``APEX``): for each
        height of the ground, the cell the stance would stand on, the toe near the middle of
        where the descent and the ascent cross ``l0`` over it (a stance is nearly symmetric;
        ``toe``: that fraction of the way, 1 for a stance that ends at rest over its toe), when
        the travel between them is one a stance can make (``reach`` [m]; default the bands').
        ``(t, c)``: target rows in increasing order, and their cells."""
        pr = self.params
        nc = len(self.cells)
        n = len(targets)
        if n == 0 or nc == 0:
            return np.zeros(0, int), np.zeros(0, int)
        # a band's reach is from its slice's start, and a state may be anywhere in the slice
        lo, hi = reach or (min(b.reach[0] - b.slice for b in self.families.bands),
                           max(b.reach[1] for b in self.families.bands))
        X = np.broadcast_to(np.asarray(X, dtype=float), (n, APEX.size))
        heights = np.unique(self.known)
        nh = heights.size
        # the descents and the ascents over every height of the ground in one evaluation each
        # (height-major, as ``t`` and ``c`` are ordered before the final sort)
        h = np.repeat(heights, n)
        zd = descent_zeta(np.tile(X, (nh, 1)), h, pr)
        zg = ascent_zeta(np.tile(targets, (nh, 1)), h, pr)
        d0 = zd["zeta"]
        mid = d0 + toe * (zg - d0)
        c = self._cell_at(mid)
        fits = ((zd["z"] > 0) & (self.known[c] == h) & (mid >= self._x0[c]) & (mid < self._x1[c])
                & (zg - d0 >= lo) & (zg - d0 <= hi))
        i = np.flatnonzero(fits)
        t, c = i % n, c[i]
        by = np.argsort(t, kind="stable")
        return t[by], c[by]

    def _recover_to(self, X: np.ndarray, targets: np.ndarray, policy: np.ndarray, confirm,
                    reach: tuple[float, float] | None = None, toe: float = 0.5,
                    params: Params | None = None, closest: bool = False, robust: bool = True) -> Recovery | None:
        """``recover``'s step from ``X`` to the first of ``targets`` (best first, each aimed
        into ``policy``) that one stance reaches over the cell it would stand on and whose
        exact apex ``confirm(apex, policy, target)`` accepts (``reach``, ``toe``: ``stance_cells``';
        ``params``, ``closest``: ``step_on``'s, whose toe may land on the cell's whole run); with
        ``robust``, the first that also stays valid on a ground mapped wrong (``_sure``) when one
        does."""
        t, c = self.stance_cells(X, targets, reach, toe)
        t, c = t[:RECOVERY_TARGETS], c[:RECOVERY_TARGETS]  # the best first
        if not robust:
            i, u0, toe0 = self._first_passing(X, targets[t], c, policy[t], confirm, params, closest)
            return None if i is None else Recovery(u0, targets[t[i]], int(policy[t[i]]), toe0)
        fallback: Recovery | None = None
        for a, b in _batches(t.size):
            tt, cc = t[a:b], c[a:b]
            u, ok, x_td, apex = self.step_on(np.repeat(X[None, :], tt.size, axis=0), targets[tt], cc, params,
                                             closest, run=True)
            rows = np.flatnonzero(ok)
            if rows.size == 0:
                continue
            good = rows[confirm(apex[rows], policy[tt[rows]], targets[tt[rows]])]
            if good.size == 0:
                continue
            # a stride that stays valid on a ground mapped wrong first, from any batch (a toe
            # 1 cm inside a cell before a wall hits the wall when the cell is lower than mapped);
            # else the best of the first batch with a stride that passes
            firm = good[self._sure(X, u[good], cc[good], params or self.params)] if robust else good
            pick = firm if firm.size else good
            best = pick[np.argmin(tt[pick])]
            got = Recovery(u[best], targets[tt[best]], int(policy[tt[best]]), float(x_td[best]))
            if firm.size:
                return got
            fallback = fallback or got
        return fallback

    def _first_passing(self, X: np.ndarray, targets: np.ndarray, cell: np.ndarray, policy: np.ndarray, confirm,
                       params: Params | None, closest: bool) -> tuple[int | None, np.ndarray, float]:
        """The first of the (target, cell) pairs (best first) whose ``step_on`` stride (on the
        cell's run) passes ``confirm``: its position, control and toe (None where none does),
        in batches growing from ``RECOVERY_FIRST``. The families' modes after the first are the
        batch's fallback, not each pair's: tried only when no stride of the modes before passes,
        a mode's ``closest`` answers (with ``closest``) flown beside its ``ok`` ones (a stop's
        hold: from near rest LSC cannot reach the goal itself, a rest-to-rest stance being
        symmetric, and TPSC fails it in about 250 iterations, 7-13 ms, when the next target, a
        hop in place, passes by LSC)."""
        pr = params or self.params
        n = len(targets)
        Xs = np.repeat(X[None, :], n, axis=0)
        lift = self._lift(cell)
        u = np.full((n, CONTROL.size), np.nan)
        toe = np.full(n, np.nan)
        first = n  # the first row that passed so far

        def passing(rows: np.ndarray) -> int:
            if rows.size == 0:
                return n
            ok, toe[rows], apex = self._fly(Xs[rows], u[rows], cell[rows], pr, True)
            rows, apex = rows[ok], apex[ok]
            good = rows[confirm(apex, policy[rows], targets[rows])] if rows.size else rows
            return int(good.min()) if good.size else n

        for a, b in _batches(n):
            todo = np.arange(a, b)
            for mode in self.modes:
                if first < n or todo.size == 0:
                    break
                r = deadbeat_batch(mode, self.families.model, Xs[todo] - lift[todo], targets[todo] - lift[todo],
                                   params=pr, bounds=self.bounds)
                take = r.ok | (closest & (r.status == "closest"))
                u[todo[take]] = r.control[take]
                first = min(first, passing(todo[take]))
                todo = todo[~r.ok]
            if first < n:
                return first, u[first], float(toe[first])
        return None, np.full(CONTROL.size, np.nan), math.nan

    def _goal_descent(self, X: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Where the descent from each apex of ``X`` crosses ``l0`` over the ground under the
        ``goal`` [m] (``nan`` past the ends)."""
        h = self.ground.height(np.array([goal[APEX.x]]))
        if len(X) == 0 or not np.isfinite(h).all():
            return np.full(len(X), np.nan)
        return descent_zeta(X, np.full(len(X), h[0]), self.params)["zeta"]

    def finish(self, X: np.ndarray, goal: np.ndarray,
               before: tuple[np.ndarray, np.ndarray] | None = None) -> Recovery | None:
        """The last stance of a stop: from ``X`` (``APEX``) within ``FINISH_REACH`` of a stop
        ``goal``, moving towards it or nearly at rest, a step that ends at rest within the
        run's tolerance of it (``slip.stop.finish_targets``: the goal first, then the points its
        speed may stop at inside the tolerance), solved over the cell it stands on
        (``step_on``) and confirmed by the exact step: its apex within the tolerance. Also the
        hold: from near rest, the hop in place, or a stride back towards the goal. Both are
        solved (the deadbeat's closest points too: the exact step is the judge) and confirmed
        under the wind the last stride showed (``before``: the apex it
        started from and its control, as measured; ``slip.wind.wind_of``). None when the goal
        is not a stop, the state too far, or no target passes."""
        X = np.asarray(X, dtype=float).reshape(APEX.size)
        goal = np.asarray(goal, dtype=float).reshape(APEX.size)
        ahead = goal[APEX.x] - X[APEX.x]
        tol = self.settings.tolerance
        if (not is_stop(goal) or abs(ahead) > FINISH_REACH
                or (ahead * X[APEX.vx] < 0 and abs(ahead) > tol[APEX.x])):
            return None
        if not self.cells or not self.ground.clear(X[None, :], self.params.l0)[0]:
            return None
        # confirmed where the run would say so: the exact apex within the tolerance of the goal
        zeta = self._goal_descent(X[None, :], goal)
        if not np.isfinite(zeta).all():
            return None
        pr = self.params if before is None else wind_of(*before, X, self.terrain, self.params, tol)
        targets = finish_targets(goal, tol, X, float(zeta[0]))
        if abs(X[APEX.vx]) <= tol[APEX.vx]:
            # near rest (the hold): also the strides back towards the goal
            stop_x = float(zeta[0] + sum(STOP_LEAD) / 2 * X[APEX.vx])
            targets = np.vstack([targets, return_targets(goal, tol, stop_x,
                                                         lambda a: self._goal_descent(a, goal))])
            # nearest first where the stride after would stop: a hold that only stays inside
            # the tolerance creeps to its edge, stride by stride, and cannot come back from it
            after = targets[:, APEX.x] + sum(STOP_LEAD) / 2 * targets[:, APEX.vx]
            targets = targets[np.argsort(np.abs(after - goal[APEX.x]), kind="stable")]
        return self._recover_to(X, targets, np.full(len(targets), -1),
                                lambda apex, *_: np.all(np.abs(apex - goal) <= np.asarray(tol), axis=1),
                                # nearest first, as ordered (a hold that skips to a later
                                # target creeps off the goal); the cell is learned after a hop
                                STOP_REACH, STOP_TOE, pr, closest=True, robust=False)
