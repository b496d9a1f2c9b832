"""The solvers of a deadbeat problem behind one interface: ``solve(task, starts) -> Solution``
(from the given starts, then the best points of the grid) and ``polish(task, z0) -> Solution``
(one solve from one point). Gauss-Newton is slipopt's compiled fixed-iteration solver
(``gauss_newton``); IPOPT and sqpmethod are CasADi's ``nlpsol`` on the same problem (``nlp``).
Each answer is judged by the controller's ``judge`` (``slipopt.control.judge``), an NLP answer
with its multipliers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from ..jit import RowKernel
from .bounds import Bounds
from .candidates import Candidate
from .driver import GRID_ANGLES, GRID_SECOND, N_STARTS, GaussNewton
from .judge import MIRROR, Judge, Solution
from .nlp import NLP
from .starts import Starts

#: the starting grid's points (``Starts.grid``)
GRID_SIZE = GRID_ANGLES * GRID_SECOND

__all__ = ["Task", "Solver", "GaussNewtonSolver", "NlpSolver", "in_turn"]


@dataclass(frozen=True)
class Task:
    """One problem: the parameters ``p`` (``DB_PARAM``) and the foothold candidate."""

    p: np.ndarray
    candidate: Candidate


class Solver(Protocol):
    name: str

    def solve(self, task: Task, starts: list[np.ndarray]) -> Solution: ...

    def polish(self, task: Task, z0: np.ndarray) -> Solution: ...


def in_turn(polish: Callable[[Task, np.ndarray], Solution], task: Task, points: Iterable[np.ndarray],
            done: Callable[[Solution], bool], best: Solution | None = None) -> tuple[Solution | None, int]:
    """Solve from each of ``points`` in turn (``polish``), keeping the best answer
    (``Solution.key``; ``best`` an answer already in hand) and stopping once ``done(best)``:
    ``(best, the iterations of the solves made)``. ``points`` may be a generator: a point is
    made only when it is tried."""
    iters = 0
    for z0 in points:
        sol = polish(task, z0)
        iters += sol.iterations
        if best is None or sol.key < best.key:
            best = sol
        if done(best):
            break
    return best, iters


def _unsure(sol: Solution) -> bool:
    """Whether ``sol`` says nothing about the target: failed, or a mirror root (a root of the
    problem whose speed has the other sign: another start can find the right one)."""
    return sol.status == "failed" or sol.message == MIRROR


def _final(sol: Solution) -> bool:
    """Whether the starts in turn stop at ``sol``: the target reached, or the certified
    least-squares minimum of a map that does not keep the energy (``closest``: the grid's
    order, not the history, says which start it came from), with an allowed control."""
    return sol.status in ("ok", "closest") and not sol.violates


class GaussNewtonSolver:
    """Projected Gauss-Newton (``gauss_newton``): from the first start alone if it reaches the
    target (a caller's guess), else from each of the ``N_STARTS`` best starts in turn, the first
    that reaches the target or the best (as the C driver's ``slipopt_db_solve``).

    With ``consistent`` given (a map's problem; ``Deadbeat.consistent``) and the library
    compiled, a solve without starts is the C driver's whole cold solve
    (``GaussNewton.solve_cold``: these starts in turn, then the start off the bounds of
    ``Starts.inward``), whose point is judged here like any other."""

    name = "gauss_newton"

    def __init__(self, gn: GaussNewton, bounds: Bounds, judge: Judge, best: Starts,
                 consistent: bool | None = None) -> None:
        self.gn, self.bounds, self.judge, self.best = gn, bounds, judge, best
        self.consistent = consistent
        self._memo: tuple[tuple, Solution] | None = None

    def polish(self, task: Task, z0: np.ndarray) -> Solution:
        z, it, _ = self.gn.solve(np.atleast_2d(z0), task.p, self.bounds.lo, self.bounds.hi)
        return self.judge(z[0], task, int(it[0]), self.name, None)

    def cold(self, task: Task) -> Solution | None:
        """The C driver's cold solve, judged; None where there is no compiled driver to ask.
        The last one is kept (a copy is returned): a step asks for its first candidate's
        before the solve proper (``Deadbeat._make_step``)."""
        if self.consistent is None or not self.gn.compiled:
            return None
        key = (task.p.tobytes(), task.candidate.toe)
        if self._memo is None or self._memo[0] != key:
            z, info, ev = self.gn.solve_cold(task.p, task.candidate.toe, self.bounds.lo,
                                             self.bounds.hi, self.consistent)
            who = "sqpmethod" if info["least_effort"] else self.name
            self._memo = (key, self.judge(z, task, info["iterations"], who, None, ev))
        return replace(self._memo[1], extra=dict(self._memo[1].extra))

    def solve(self, task: Task, starts: list[np.ndarray]) -> Solution:
        iters = 0
        if not starts:
            sol = self.cold(task)
            if sol is not None:
                # whatever its status: the driver made the starts below, in the same order, with
                # the same generated code, and stopped where they would (its db_judge is this
                # judge's twin); then the start off the bounds the controller makes next
                return sol
        if starts:
            z0 = np.atleast_2d(np.asarray(starts[0], dtype=float))
            if z0.shape[1] == self.gn.nz and np.isfinite(z0).all():
                sol = self.polish(task, z0)
                if sol.status == "ok":
                    return sol
                iters = sol.iterations
        first = list(self.best(task, starts, N_STARTS))
        best, n = in_turn(self.polish, task, first, _final)
        iters += n
        assert best is not None  # the grid gives at least one start
        if _unsure(best):
            # no start of the three reached anything certified (they left the model's domain,
            # or broke k_d): the rest of the grid, best first, until one does (bounded by the
            # grid's size; the C driver does the same)
            rest = (z0 for z0 in self.best(task, [], GRID_SIZE, True)
                    if not any(np.array_equal(z0, t) for t in first))
            best, n = in_turn(self.polish, task, rest, lambda sol: not _unsure(sol), best)
            iters += n
        assert best is not None
        best.iterations = iters
        return best


class NlpSolver:
    """IPOPT or sqpmethod on the problem's NLP (``nlp``): from the first start, then the three
    best of the grid, the first that reaches the target or the best.

    ``compiled``, where given, makes the same solver's compiled call on first use
    (``ProblemSpec.least_effort``, the exact free mode's sqpmethod): a solve from one point is
    then that call, its answer judged as any other; without a compiler, CasADi's own (the
    controller passes none when ``verbose``: CasADi's prints its iterations). The compiled call
    does not say its iterations: its answers count none."""

    def __init__(self, kind: str, nlp: Callable[[], NLP], bounds: Bounds, judge: Judge, best: Starts,
                 compiled: Callable[[], RowKernel | None] | None = None) -> None:
        self.name, self._nlp, self.bounds, self.judge, self.best = kind, nlp, bounds, judge, best
        self._make = compiled
        self._kernel: RowKernel | None = None

    @property
    def kernel(self) -> RowKernel | None:
        """The compiled call (made on first use), or None."""
        if self._make is not None:
            self._kernel, self._make = self._make(), None
        return self._kernel if self._kernel is not None and self._kernel.compiled else None

    def polish(self, task: Task, z0: np.ndarray) -> Solution:
        kernel = self.kernel
        if kernel is not None:
            # the call clips z0 into the box itself, as NLP.solve does
            (z,) = kernel(np.asarray(z0, dtype=float).reshape(1, -1), task.p, self.bounds.lo, self.bounds.hi,
                          np.asarray(task.candidate.toe, dtype=float))
            return self.judge(z[0], task, 0, self.name, None)
        z, it, _, lam = self._nlp().solve(self.name, z0, task.p, self.bounds.lo, self.bounds.hi,
                                          task.candidate.toe)
        return self.judge(z, task, it, self.name, lam)

    def solve(self, task: Task, starts: list[np.ndarray]) -> Solution:
        best, iters = in_turn(self.polish, task, list(starts[:1]) + list(self.best(task, starts, 3)), _final)
        assert best is not None  # the grid gives at least one start
        best.iterations = iters
        return best
