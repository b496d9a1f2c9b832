"""How one foothold candidate's deadbeat problem is solved: which solver runs from which start,
and who gives a second opinion before anything but ``ok`` is said (``Deadbeat``'s module
docstring, "Solvers").

A ``Strategy`` is given the problem's solvers (``solvers``: Gauss-Newton, IPOPT, sqpmethod, each
judged by the problem's ``Judge``), its ``Starts`` and, for the exact problem, the strategy of
the guide map whose answers start it (``guides``). The sequences:

* a map's problem: Gauss-Newton, cold (the compiled driver's whole solve) or from a guess, then
  a start moved off the bounds, then IPOPT where a constraint the box cannot hold is violated
  or before an ``infeasible`` (``needs_nlp``, ``finish``);
* the free mode (least effort): sqpmethod, then IPOPT, from Gauss-Newton's answer, then IPOPT
  from the grid's best points, else the closest allowed control by Gauss-Newton;
* the exact problem: the guess, else the compiled exact solve, else the guide's answer with its
  stance durations, starts off the bounds, a restart, and the guide's further solutions.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import chain
from typing import TYPE_CHECKING

import numpy as np

from .candidates import Candidate
from .driver import N_STARTS
from .judge import Solution
from .modes import Mode
from .solvers import GaussNewtonSolver, Solver, Task, in_turn
from .starts import Starts, with_durations

if TYPE_CHECKING:
    from collections.abc import Iterator

__all__ = ["Strategy"]


class Strategy:
    """The solve sequence of one problem of ``mode`` with the controller's ``solver`` choice
    (``"auto"``, ``"gauss_newton"``, ``"ipopt"``, ``"sqpmethod"``); ``guide`` is the guide map's
    strategy for the exact problem, None for a map's own."""

    def __init__(self, mode: Mode, solver: str, solvers: dict[str, Solver], starts: Starts,
                 guide: Strategy | None = None) -> None:
        self.mode, self.solver, self.solvers, self.starts, self.guide = mode, solver, solvers, starts, guide
        gn = solvers["gauss_newton"]
        assert isinstance(gn, GaussNewtonSolver)
        self.gn: GaussNewtonSolver = gn

    @property
    def _own(self) -> bool:
        """Whether the Gauss-Newton sequences run (auto or an explicit Gauss-Newton)."""
        return self.solver in ("auto", "gauss_newton")

    def solve_at(self, p: np.ndarray, c: Candidate, guess: np.ndarray | None,
                 fallback: bool = True) -> Solution:
        """One candidate's solve at the parameters ``p``; with ``fallback`` False the auto
        solver's IPOPT finish (``finish``) is left to the caller."""
        if self.guide is not None:  # tries the guess first, then solves from the guide map
            sol = self._solve_exact(p, c, guess)
        else:
            # a map's solve starts cold (the compiled driver's whole solve costs no more than a
            # polish from the previous answer), so that its answer does not depend on what was
            # solved before; a guess is tried first, and an answer from it that is not ok is
            # the cold one
            starts = [] if guess is None else [guess]
            sol = self._solve_map(p, starts, c)
            if starts and sol.status != "ok":
                cold = self._solve_map(p, [], c)
                cold.iterations += sol.iterations
                sol = cold
            if sol.status in ("infeasible", "failed") and not self.mode.least_effort and self._own:
                # a minimum on a bound of the box can be a local one (the problem is not
                # convex): a second opinion from a start moved off the bounds
                for z1 in self.starts.inward(sol.z, p):
                    alt = self.gn.polish(Task(p, c), z1)
                    alt.iterations += sol.iterations
                    sol = alt if alt.key < sol.key else replace(sol, iterations=alt.iterations)
            if self.mode.least_effort or not self._own:
                return sol  # the least effort, or an explicit NLP solver's answer: final
        sol.extra["p"] = p
        return self.finish(sol, c) if fallback and self.needs_nlp(sol) else sol

    def _solve_map(self, p: np.ndarray, starts: list[np.ndarray], c: Candidate) -> Solution:
        """One solve on a stance map by the controller's solver, from ``starts`` and the grid."""
        if self.mode.least_effort:
            return self._solve_free(p, starts, c)
        kind = "gauss_newton" if self.solver == "auto" else self.solver
        return self.solvers[kind].solve(Task(p, c), starts)

    def needs_nlp(self, sol: Solution) -> bool:
        """Whether the auto solver hands ``sol`` on to IPOPT: a violated constraint (only the
        NLP holds TPSC's k_d and the toe's segment), a least-squares minimum Gauss-Newton
        approaches only linearly (a large residual), an exact solve short of its target, or an
        ``infeasible`` answer: projected Gauss-Newton can stop with a control on a bound short
        of a target the bounds allow, so ``infeasible`` is said only after a second solver."""
        if self.solver != "auto" or self.mode.least_effort or "p" not in sol.extra:
            return False
        if self.guide is not None:
            return sol.status != "ok"
        return sol.status in ("failed", "infeasible") or (sol.status != "ok" and sol.violates)

    def finish(self, sol: Solution, c: Candidate) -> Solution:
        """IPOPT from ``sol``; the better of the two."""
        alt = self._with_nlp("ipopt", sol.extra["p"], sol.z, c, sol.iterations)
        alt.extra = {k: v for k, v in sol.extra.items() if k != "p"}
        return alt if alt.key <= sol.key else (
            Solution(sol.status, sol.z, sol.ev, alt.iterations, sol.solver, sol.message, alt.extra))

    def _with_nlp(self, kind: str, p: np.ndarray, z0: np.ndarray, c: Candidate,
                  iters_before: int = 0) -> Solution:
        sol = self.solvers[kind].polish(Task(p, c), z0)
        sol.iterations += iters_before
        return sol

    def _solve_free(self, p: np.ndarray, starts: list[np.ndarray], c: Candidate) -> Solution:
        """Minimum effort: sqpmethod, then IPOPT, from Gauss-Newton's answer, then IPOPT from
        the grid's best points; if none reaches the target, the closest allowed control by
        Gauss-Newton on the residual alone."""
        z0 = starts[0] if starts else None
        tried = False
        if z0 is None or np.size(z0) != self.gn.gn.nz:
            first = self.gn.cold(Task(p, c))  # the compiled driver's, if there is one
            if first is not None:
                if first.solver == "sqpmethod" and first.status == "ok":
                    return first  # its least effort
                tried = self.gn.gn.least_effort
            else:
                first = self.gn.solve(Task(p, c), [])
            z0 = first.z
        iters = 0
        kinds = ("sqpmethod", "ipopt") if self._own else (self.solver,)
        if tried and self.solver == "auto":
            # the generated sqpmethod ran from this very start and did not reach the target:
            # CasADi's would repeat its iterations
            kinds = ("ipopt",)
        for kind in kinds:
            sol = self._with_nlp(kind, p, z0, c, iters)
            iters = sol.iterations
            if sol.status == "ok":
                return sol
        if self.solver == "auto":
            # Gauss-Newton's answer can be a poor start (every point of the grid left the map's
            # domain on a soft-spring step): IPOPT from the grid's own best points
            sol = self.solvers["ipopt"].solve(Task(p, c), [])
            sol.iterations += iters
            iters = sol.iterations
            if sol.status == "ok":
                return sol
        sol = self.gn.solve(Task(p, c), [z0])
        sol.iterations += iters
        return sol

    def _solve_exact(self, p: np.ndarray, c: Candidate, guess: np.ndarray | None) -> Solution:
        """Started from the guide map's control and its stance durations."""
        assert self.guide is not None  # the exact problem always has its guide map
        gn, task = self.gn, Task(p, c)
        starts = [guess] if guess is not None and np.size(guess) == gn.gn.nz else []
        iters = 0
        for z0 in starts:
            sol = gn.polish(task, z0)
            iters += sol.iterations
            if sol.status == "ok":
                return sol
        if not starts and not self.mode.least_effort and self._own:
            # the C driver's whole exact solve (slipopt_deadbeat.c, db_exact_stage): the guide's
            # answer, then the same further starts as below, in the same order, every ok flown
            # by the exact simulator; its answer stands, and one that is not ok goes on to IPOPT
            # (finish) as the sequence below would hand over its own
            first = gn.cold(task)
            if first is not None:
                return first
        g = self.guide.solve_at(p, c, None, fallback=False)
        z0 = with_durations(g)
        if self.mode.least_effort or self.solver in ("ipopt", "sqpmethod"):
            kinds = ((self.solver,) if self.solver in ("ipopt", "sqpmethod") else ("sqpmethod", "ipopt"))
            for kind in kinds:
                sol = self._with_nlp(kind, p, z0, c, iters + g.iterations)
                if sol.status == "ok":
                    break
            return sol
        sol = gn.polish(task, z0)
        iters += g.iterations + sol.iterations
        # the exact problem is not convex: a start on a bound of the map's box can hold
        # Gauss-Newton in a local minimum there, and an ill-conditioned one can stall short of
        # the target; starts moved off the bounds, and a restart from where it stopped, give a
        # second and a third opinion before anything but ok is said
        if sol.status != "ok":
            # lazily: the guide's further solves are made only when the earlier starts fail
            more = chain(self.starts.inward(z0, p), [sol.z], self._guide_starts(p, c))
            best, n = in_turn(gn.polish, task, more, lambda s: s.status == "ok", sol)
            assert best is not None
            sol, iters = best, iters + n
        sol.iterations = iters
        return sol

    def _guide_starts(self, p: np.ndarray, c: Candidate) -> Iterator[np.ndarray]:
        """More starts for the exact problem, made on demand: the guide map's solutions from
        each of its grid's best points in turn, with their stance durations (the guide's own
        answer can be a root of the map whose stance the exact problem cannot follow)."""
        assert self.guide is not None
        guide = self.guide.gn
        for z_map in self.guide.starts.best(p, [], 2 * N_STARTS, c, True):
            z0 = with_durations(guide.polish(Task(p, c), z_map))
            if np.isfinite(z0).all() and z0[-2] > 0 and z0[-1] > 0:
                yield z0
