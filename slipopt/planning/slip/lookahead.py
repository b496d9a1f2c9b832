"""The SLIP's two-step lookahead over foothold candidates with the deadbeat, no policy: the
receding-horizon baseline's decision (``baselines.receding``), and the SLIP planner's last
recovery from a state in no ordered domain (``slip.manoeuvres``), in the style of Rutschmann,
Satzinger, Byl and Byl (2012).

From an apex ``X``, towards the global goal ``G`` (``Lookahead.lookahead``):

1. the first stride's candidates: ``G`` itself, then a grid of apexes one stride on
   (``STRIDES`` along the way the body moves, both ways when it is slow, moving away from
   the goal or against the goal's speed; ``RISES`` up or down; the speed changed by
   ``SPEED_STEPS``, or set to the goal's, to ``CRUISE`` towards it, or to rest for a turn),
   each over the cells its stance would stand on (``Strides.stance_cells``: the foothold
   candidates), solved by the deadbeat there and confirmed by the exact step
   (``Strides.step_on``: the toe on the cell, every path clear of the ground);
2. the second stride's: ``G`` from the exact apex of every first stride, and the same grid
   again from the ``BRANCHES`` that end nearest the goal (and from the one the last plan
   would take: its second stride is the first candidate after ``G`` when the apex is within
   ``WARM`` of where the last plan's first stride ended, a warm start);
3. the cost of a pair is the strides it takes (a stride that ends within the run's tolerance
   of ``G`` ends the count) plus, when it does not reach ``G``, the strides still to go from
   where it ends: 1 where a confirmed stride from there reaches ``G`` (tried within ``NEAR``
   of it; at least 2 where none does), else an estimate (``strides_to_go``). A first stride
   with no confirmed second one is taken only when none has one (it may be a dead end). The
   first stride of the cheapest pair is flown; at the next apex the lookahead is made again
   from the state itself.

Each decision is a few hundred deadbeat solves in compiled code (LSC alone, ``MODES``: TPSC
answers a few of the rows LSC leaves, at four times the cost of a row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...layouts import APEX, CONTROL
from ...quantities import Params
from ...terrain import Terrain
from ..core.geometry import Ground
from .families import SlipFamilies
from .strides import Strides

__all__ = ["Lookahead", "Choice", "strides_to_go", "MODES", "STRIDES", "RISES", "SPEED_STEPS", "CRUISE", "BRANCHES"]

#: the deadbeat's modes of the lookahead's strides, tried in turn
MODES = ("LSC",)
#: a candidate apex's distance along the way the body moves [m] (one stride's reach)
STRIDES = (0.15, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.6, 1.9)
#: its height from the apex's [m]
RISES = (-0.6, -0.3, 0.0, 0.3)
#: its speed from the apex's [m/s] (also the goal's, and ``CRUISE`` towards the goal)
SPEED_STEPS = (-0.5, -0.25, 0.0, 0.25, 0.5)
#: the speed a long way from the goal is run at [m/s], and how near the goal its own speed is
#: the one to keep [m]
CRUISE = 1.0
NEAR = 2.0
#: the first strides whose second strides are looked at (nearest the goal first)
BRANCHES = 8
#: how near the apex the last plan's first stride must have ended for its second stride to be
#: tried first [m, m, m/s] (a new run's start is not: no plan carries over)
WARM = (0.1, 0.1, 0.1)
#: what one stride can change at most, for the strides still to go [m, m, m/s]
_PER_STRIDE = (1.3, 0.6, 0.5)
#: below this speed [m/s] the body is slow: its strides are tried both ways
_SLOW = 0.5
#: how far ahead, towards the goal, the ground's highest point is climbed to [m], and how far
#: above ``l0`` over it [m] (``strides_to_go``)
CLIMB_AHEAD = 1.5
CLIMB_CLEARANCE = 0.3
#: the shortest stride at a speed, ``a + b |vx|`` [m, s], and the strides of a turn back
SHORTEST = (0.3, 0.3)
TURN = 2.0


def strides_to_go(A: np.ndarray, goal: np.ndarray, ground: Ground, l0: float) -> np.ndarray:
    """The strides from each apex of ``A`` (``(n, 3)``, ``APEX``) to ``goal``, estimated: the
    most any coordinate needs at what one stride can change of it (``_PER_STRIDE``: a lower
    bound on flat ground), plus the strides of the climb to ``CLIMB_CLEARANCE`` above the
    highest ground (``ground``) within ``CLIMB_AHEAD`` towards the goal, ``l0`` up: the
    lookahead's only sight of the ground past its two strides (a wall it would meet too low);
    and ``TURN`` strides more where the apex moves away from the goal, or the goal lies ahead
    closer than the shortest stride at the apex's speed (``SHORTEST``: it would run past), as
    it has to come back. At least one stride: an apex within the tolerance of the goal is
    counted by the lookahead itself."""
    A = np.atleast_2d(A)
    toward = np.sign(goal[APEX.x] - A[:, APEX.x])
    xs = A[:, APEX.x][:, None] + toward[:, None] * np.linspace(0.0, CLIMB_AHEAD, 13)[None, :]
    top = ground.height(xs.ravel()).reshape(xs.shape)
    top = np.where(np.isfinite(top), top, -np.inf).max(axis=1)
    climb = np.maximum(top + l0 + CLIMB_CLEARANCE - A[:, APEX.y], 0.0)
    per = np.asarray(_PER_STRIDE)
    # the speed to keep: the goal's near it, ``CRUISE`` towards it further away
    want = np.tile(goal, (len(A), 1))
    far = np.abs(goal[APEX.x] - A[:, APEX.x]) > NEAR
    want[far, APEX.vx] = toward[far] * CRUISE
    gap = np.abs(A - want) / per
    # moving away from the goal, or short of it by less than the shortest stride at its speed
    # (it would run past): a turn to come back
    left = (goal[APEX.x] - A[:, APEX.x]) * np.sign(A[:, APEX.vx])
    past = left < SHORTEST[0] + SHORTEST[1] * np.abs(A[:, APEX.vx])
    return np.maximum(gap.max(axis=1), 1.0) + climb / per[APEX.y] + TURN * past


@dataclass(frozen=True)
class Choice:
    """The lookahead's answer: the first stride's control ``u`` (``CONTROL``), the ``target``
    apex it was solved for (``APEX``), its exact toe ``x_td`` [m] and the pair's ``cost``
    [strides]."""

    u: np.ndarray
    target: np.ndarray
    x_td: float
    cost: float


class Lookahead(Strides):
    """The two-step lookahead of the SLIP of ``families`` (default ``slip_hopper``) with
    ``params`` over the cells of ``terrain`` (module docstring)."""

    def __init__(self, terrain: Terrain | str, families: SlipFamilies | str | None = None,
                 params: Params | None = None):
        super().__init__(terrain, families, params)
        #: the last plan's first stride's apex and its second stride's target, tried first at
        #: the next apex when that is within ``WARM`` of the apex (None: no plan)
        self._then: tuple[np.ndarray, np.ndarray] | None = None

    def _to_go(self, A: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return strides_to_go(A, goal, self.ground, self.params.l0)

    def candidates(self, X: np.ndarray, goal: np.ndarray, then: np.ndarray | None = None) -> np.ndarray:
        """The apexes one stride from ``X`` is tried towards (``(k, 3)``, ``APEX``): ``goal``
        first, then ``then`` (the last plan's second stride), then the grid of the module
        docstring."""
        ahead = goal[APEX.x] - X[APEX.x]
        toward = np.sign(ahead) if ahead else 1.0
        # a slow body, one moving away from the goal, or one the goal's speed is against, may
        # turn: its strides go both ways
        ways = [np.sign(X[APEX.vx]) or toward]
        if abs(X[APEX.vx]) < _SLOW or ways[0] != toward or goal[APEX.vx] * X[APEX.vx] < 0:
            ways = [toward, -toward]
        speeds = np.concatenate([X[APEX.vx] + np.asarray(SPEED_STEPS), [goal[APEX.vx], toward * CRUISE]])
        if len(ways) > 1:
            speeds = np.append(speeds, 0.0)  # a turn through rest
        speeds = np.unique(np.clip(speeds, -2.0, 2.0))
        steps = np.outer(ways, STRIDES).ravel()
        x, y, v = np.meshgrid(X[APEX.x] + steps, X[APEX.y] + np.asarray(RISES), speeds, indexing="ij")
        grid = APEX.stack(x=x.ravel(), y=y.ravel(), vx=v.ravel())
        first = goal[None, :] if then is None else np.vstack([goal, then])
        return np.vstack([first, grid[self.ground.clear(grid, self.params.l0)]])

    def _strides(self, X: np.ndarray, targets: np.ndarray, owner: np.ndarray):
        """Every (start, target) pair's confirmed stride: from ``X[owner[j]]`` to ``targets[j]``
        over each cell its stance would stand on; ``(j, u, x_td, apex)`` of the pairs that pass,
        the first cell of each target only."""
        t, c = self.stance_cells(X[owner], targets)
        if t.size == 0:
            return np.zeros(0, int), np.zeros((0, CONTROL.size)), np.zeros(0), np.zeros((0, APEX.size))
        u, ok, x_td, apex = self.step_on(X[owner[t]], targets[t], c, run=True, modes=MODES)
        rows = np.flatnonzero(ok)
        _, first = np.unique(t[rows], return_index=True)
        rows = rows[first]
        return t[rows], u[rows], x_td[rows], apex[rows]

    def lookahead(self, X: np.ndarray, goal: np.ndarray) -> Choice | None:
        """The first stride of the cheapest confirmed pair from ``X`` towards ``goal`` (module
        docstring; when no first stride has a confirmed second one, the first stride that ends
        nearest the goal), or None when no first stride is confirmed."""
        X = np.asarray(X, dtype=float).reshape(APEX.size)
        goal = np.asarray(goal, dtype=float).reshape(APEX.size)
        tol = np.asarray(self.settings.tolerance)
        then = None
        if self._then is not None and np.all(np.abs(X - self._then[0]) <= WARM):
            then = self._then[1]
        self._then = None
        T1 = self.candidates(X, goal, then)
        j1, u1, x1, A1 = self._strides(X[None, :], T1, np.zeros(len(T1), int))
        if j1.size == 0:
            return None
        near = np.all(np.abs(A1 - goal) <= tol, axis=1)
        if near.any():  # one stride to the goal: nothing to look ahead for
            k = int(np.flatnonzero(near)[0])
            return Choice(u1[k], T1[j1[k]], float(x1[k]), 1.0)
        # from every first stride the goal; from the nearest ones, and the last plan's (its
        # second stride, row 1 of T1), the whole grid
        by = np.argsort(self._to_go(A1, goal), kind="stable")
        branch = np.unique(np.concatenate([by[:BRANCHES], np.flatnonzero(j1 == 1)]))
        rest = np.setdiff1d(np.arange(len(A1)), branch)
        each = [self.candidates(A1[b], goal) for b in branch] + [goal[None, :]] * rest.size
        branch = np.concatenate([branch, rest])
        grids = np.vstack(each)
        owner = np.repeat(np.arange(branch.size), [len(g) for g in each])
        j2, _, _, A2 = self._strides(A1[branch], grids, owner)
        cost = np.zeros(0)
        if j2.size:
            reached = np.all(np.abs(A2 - goal) <= tol, axis=1)
            left = self._to_go(A2, goal)
            # the terminal cost is exact where a confirmed stride from A2 reaches the goal
            close = np.flatnonzero(~reached & (np.abs(A2[:, APEX.x] - goal[APEX.x]) <= NEAR))
            if close.size:
                j3, _, _, A3 = self._strides(A2[close], np.repeat(goal[None, :], close.size, axis=0),
                                             np.arange(close.size))
                one = np.zeros(close.size, dtype=bool)
                one[j3[np.all(np.abs(A3 - goal) <= tol, axis=1)]] = True
                # where no stride reaches it, two at least are left
                left[close] = np.where(one, 1.0, np.maximum(left[close], 2.0))
            cost = np.where(reached, 2.0, 2.0 + left)
        if cost.size == 0:
            # no first stride with a second one: the nearest first stride, as a model-predictive
            # controller with no feasible horizon applies its best first step (its next apex is
            # looked ahead from again; the run's step limit bounds it)
            k = int(by[0])
            return Choice(u1[k], T1[j1[k]], float(x1[k]), math.inf)
        i = int(np.argmin(cost))
        k = int(branch[owner[j2[i]]])
        # shifted into the next lookahead, as a receding horizon's warm start
        self._then = (A1[k], grids[j2[i]])
        return Choice(u1[k], T1[j1[k]], float(x1[k]), float(cost[i]))
