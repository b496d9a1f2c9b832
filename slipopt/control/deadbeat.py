"""Position-aware deadbeat control (chapter 5): the control that takes the hopper from one apex
to a chosen next apex (position, height and speed), as one solve of one NLP per step.

A ``Deadbeat`` controller is built once for a mode (``LLC``, ``LSC``, ``TPSC``, ``free``) and a
model (any stance map of ``slipopt models``, or ``"exact"``), and called per step::

    from slipopt import Apex
    from slipopt.control import Deadbeat
    ctrl = Deadbeat("LSC", "momentum_vs")
    res = ctrl.make_step(Apex(0.0, 1.2, 3.0), Apex(1.7, 1.3, 2.5))
    res.status, res.control, res.predicted, res.residual

Solvers (``solver``): ``"gauss_newton"``, slipopt's compiled fixed-iteration projected
Gauss-Newton (``slipopt.control.gauss_newton``); ``"ipopt"`` and ``"sqpmethod"`` (with
``qrqp``), CasADi's ``nlpsol`` on the same NLP (``slipopt.control.nlp``), behind one interface
(``slipopt.control.solvers``); ``"auto"`` (the default) runs Gauss-Newton and hands a solve to
IPOPT when a constraint the box cannot hold (TPSC's ``k_d``, the toe's segment, a stance rule of
the exact problem) is violated, when it stalls short of a certified minimum, and before any
``infeasible``; the free mode starts with ``sqpmethod``.

Statuses (``slipopt.control.judge``; docs/deadbeat.md, "Statuses"), decided from the solution
itself, never from a solver's own flag, each checked before it is returned: ``ok`` (the target
is reached in the model, confirmed by the model's own forward step), ``closest`` (a map that
does not keep the mode's energy balance: its certified least-squares minimum), ``infeasible``
(a certified minimum held by the bounds, the toe's segment or ``k_d``, after a second opinion;
the control returned is the allowed one closest to the target found) and ``failed``.

On a terrain the controller solves once per foothold segment the toe can reach (at most
``max_candidates``, the most promising first: by the best residual of the starting grid with
the toe inside the segment) with the toe kept ``margin`` inside the segment and that
segment's height, checks the exact descent lands there and the ascent clears the terrain, and
returns the best; the result names the segment.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..jit import RowKernel
from ..layouts import APEX, CONTROL
from ..maps.batch import TRUST, MapBatch, apex_map_batch
from ..maps.catalog import get_map
from ..quantities import Apex, Control, Params, check_stiffness
from ..results import Status
from ..terrain import Terrain
from .bounds import Bounds
from .builder import problem_spec
from .candidates import Candidate, checked, foothold_candidates
from .guides import EXACT_GUIDE
from .judge import TOL, Judge, Solution
from .modes import DB_PARAM, Mode, get_mode
from .nlp import NLP
from .problem import EXACT_STEPS, constraint_labels, forward_check
from .settings import EXACT_VERIFY, SOLVER_NAMES, Settings
from .solvers import GaussNewtonSolver, NlpSolver, Solver, Task
from .starts import Starts
from .strategy import Strategy

__all__ = ["Deadbeat", "DeadbeatResult", "SOLVER_NAMES", "EXACT_GUIDE", "EXACT_VERIFY", "Settings"]


@dataclass(frozen=True)
class DeadbeatResult:
    """The answer of one deadbeat solve.

    Attributes
    ----------
    status : str
        ``"ok"``, ``"infeasible"`` or ``"failed"`` (module docstring).
    control : Control or None
        The full control ``u`` (eq. 5.1); ``None`` only when no foothold is reachable.
    predicted : Apex or None
        The next apex the model predicts for ``control``.
    residual : float
        Weighted distance of ``predicted`` from the target (``TOL``).
    segment : int or None
        Index of the terrain segment the toe lands on.
    iterations : int
        Solver iterations (summed over the solves the step needed; the exact free mode's
        compiled sqpmethod does not report its own: ``NlpSolver``).
    solve_time_s : float
        Wall time of the step [s].
    solver : str
        Which solver produced ``control``.
    message : str
        Why, when the status is not ``ok``.
    """

    status: str
    control: Control | None
    predicted: Apex | None
    residual: float
    segment: int | None = None
    iterations: int = 0
    solve_time_s: float = 0.0
    solver: str = ""
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def as_dict(self) -> dict[str, Any]:
        """The JSON-ready answer of ``slipopt deadbeat``."""
        d = {"status": self.status,
             "control": None if self.control is None else self.control.as_dict(),
             "predicted": None if self.predicted is None else self.predicted.as_dict(),
             "residual": self.residual if math.isfinite(self.residual) else None,
             "segment": self.segment, "iterations": self.iterations,
             "solve_time_s": self.solve_time_s, "solver": self.solver}
        if self.message:
            d["message"] = self.message
        return d


def _checked_request(mode: Mode, params: Params, apex: Apex, target: Apex, k: float | None,
                     terrain: Terrain) -> float | None:
    """LLC's stiffness ``k`` checked (None for the other modes), after the request's states:
    ``ValueError`` naming what is wrong (the target's ground is checked with the footholds)."""
    if not isinstance(apex, Apex) or not isinstance(target, Apex):
        raise ValueError("apex and target must be Apex states")
    if mode.given_k(k) is not None:
        k = check_stiffness("k", k, params)
    under = terrain.height_at(apex.x)
    if apex.y <= under:  # bad input, as for a step (slipopt step answers it with an error)
        raise ValueError(f"apex.y = {apex.y:g} is at or below the ground at x = {apex.x:g} "
                         f"(height {under:g})")
    return k


def _forward_kernel(s: Settings) -> RowKernel:
    """The map's own forward check of a control (``forward_check``), compiled like the maps'
    batch kernels (on first use, cached on disk)."""
    method = get_map(s.model, **dict(s.options))
    key = method.key() + (("free_x",) if s.free_x else ())
    name = "slipopt_forward_" + "_".join(str(k) for k in key)
    return RowKernel(name, ("forward",) + key, lambda: forward_check(method, name, s.free_x), __name__,
                     what=f"the {s.model} map's forward check")


class Deadbeat:
    """A deadbeat controller for one mode on one model (module docstring).

    Parameters
    ----------
    mode : {"LLC", "LSC", "TPSC", "free"}
    model : str
        A stance map's name, or ``"exact"`` for the exact-dynamics controller.
    params : Params
    bounds : Bounds, dict or None
        The bounds ``U`` (``Bounds.from_dict``); default ``Bounds.default(params)``.
    solver : {"auto", "gauss_newton", "ipopt", "sqpmethod"}
    margin : float
        How far inside its segment the toe must land on a terrain [m].
    max_candidates : int
        Foothold segments tried per step, nearest first.
    k_nom : float, optional
        The free mode's nominal stiffness [N/m], default ``bounds.nominal_stiffness`` (500 N/m per kg).
    verbose : bool
        Let IPOPT and sqpmethod print their iterations (silent by default).
    free_x : bool
        Targets of height and speed only, the next apex's ``x`` free (``Settings.free_x``).
    **options
        Options of the stance map (``iterations``, ``bottom`` for the iterative maps).
    """

    def __init__(self, mode: str = "LSC", model: str = "momentum_vs", params: Params = Params(),
                 bounds: Bounds | dict[str, Any] | None = None, solver: str = "auto", margin: float = 0.02,
                 max_candidates: int = 4, k_nom: float | None = None, exact_steps: int = EXACT_STEPS,
                 verbose: bool = False, free_x: bool = False, **options: Any) -> None:
        self._setup(Settings(mode, model, params, bounds, solver, margin, max_candidates, k_nom,
                             exact_steps, options=tuple(options.items()), free_x=free_x), verbose)

    @classmethod
    def from_settings(cls, settings: Settings, verbose: bool = False) -> Deadbeat:
        """The controller of ``settings`` (``Settings``)."""
        if not isinstance(settings, Settings):
            raise ValueError(f"settings must be a Settings, got {type(settings).__name__}")
        ctrl = cls.__new__(cls)
        ctrl._setup(settings, verbose)
        return ctrl

    def _setup(self, s: Settings, verbose: bool) -> None:
        self.settings = s
        self.mode, self.model, self.params, self.bounds = get_mode(s.mode), s.model, s.params, s.bounds
        self.solver, self.margin, self.max_candidates, self.k_nom = s.solver, s.margin, s.max_candidates, s.k_nom
        self.verbose = bool(verbose)
        spec = problem_spec(s)
        if spec.exact:
            # the map whose solution starts the exact controller (None for a map's own)
            self._guide: Deadbeat | None = Deadbeat.from_settings(
                replace(s, model=EXACT_GUIDE, solver="auto", exact_steps=EXACT_STEPS))
        else:
            self._guide = None
        self.consistent = spec.consistent and s.params.f_wind == 0
        self._build, self._name = spec.build, spec.name
        self.gauss_newton = spec.compiled()
        labels = constraint_labels(self.mode, s.exact_steps if s.model == "exact" else None)
        self._nlp: NLP | None = None
        self._forward: Any = None
        # the problem's parts, built once: where solves start, who judges their answers, the
        # solvers, and the sequence in which they run (its guide's for the exact problem)
        self.starts = Starts(self.gauss_newton, self.bounds, self.mode, self.params)
        self.judge = Judge(self.gauss_newton, lambda: self.nlp, self.bounds, self.consistent,
                           self.mode.least_effort, labels, exact=spec.exact)
        self.gn_solver = GaussNewtonSolver(self.gauss_newton, self.bounds, self.judge, self.starts,
                                           self.consistent)
        self.solvers: dict[str, Solver] = {"gauss_newton": self.gn_solver}
        for kind in ("ipopt", "sqpmethod"):
            self.solvers[kind] = NlpSolver(kind, lambda: self.nlp, self.bounds, self.judge, self.starts,
                                           spec.least_effort if kind == "sqpmethod" and not verbose else None)
        self.strategy: Strategy = Strategy(self.mode, self.solver, self.solvers, self.starts,
                                 None if self._guide is None else self._guide.strategy)

    # --- set-up ------------------------------------------------------------------------------

    @property
    def nlp(self) -> NLP:
        """The mode's NLP for IPOPT and sqpmethod (built on first use)."""
        if self._nlp is None:
            self._nlp = NLP(self._build(), self.consistent, self._name, bool(self.verbose))
        return self._nlp

    def prepare(self) -> Deadbeat:
        """Build now what the first solves would build (the NLP and its solvers, the guide of
        the exact controller), so that no step pays for it: the compiled Gauss-Newton is
        ready from construction. Returns the controller."""
        for kind in ("ipopt", "sqpmethod"):
            self.nlp.solver(kind)
            getattr(self.solvers[kind], "kernel", None)  # a compiled call's library, loaded now
        if self._guide is not None:
            self._guide.prepare()
        return self

    def _p(self, apex: Apex, target: Apex, k: float, height: float = 0.0) -> np.ndarray:
        """The problem's parameter vector (``DB_PARAM``) with the ground at ``height`` [m]; the
        exact controller's guide has the same (its settings differ only in the model)."""
        pr = self.params
        p: np.ndarray = DB_PARAM.pack(x=apex.x, y=apex.y, vx=apex.vx, x_target=target.x,
                                      y_target=target.y, vx_target=target.vx, k=k, y_ground=height,
                                      m=pr.m, l0=pr.l0, g=pr.g, f_wind=pr.f_wind, k_nom=self.k_nom)
        return p

    @staticmethod
    def _on(p: np.ndarray, *heights: float) -> np.ndarray:
        """``p`` with the ground at each of ``heights``: one row per height."""
        rows = np.repeat(p[None, :], len(heights), axis=0)
        rows[:, DB_PARAM.y_ground] = heights
        return rows

    # --- one step ------------------------------------------------------------------------------

    def make_step(self, apex: Apex, target: Apex, k: float | None = None,
                  terrain: Terrain | str | list[Any] | None = None,
                  guess: np.ndarray | None = None) -> DeadbeatResult:
        """The control from ``apex`` to ``target`` (module docstring). ``k`` is LLC's fixed
        stiffness [N/m]; ``terrain`` a ``Terrain``, a name, a path or None (flat at 0);
        ``guess`` a starting point for the free controls (``Mode.layout``).

        An ``ok`` is a promise about the model: before it is returned, the model's own forward
        step flies the returned control and must land on the target. For the exact-dynamics
        controller that is one event-driven step of the exact simulator
        (``exact.batch.step_batch``, on the ground of the toe's segment, about 0.1 ms) within
        ``EXACT_VERIFY``; for a map, the map's forward step of the full control
        (``problem.forward_check``, with no mode relation in between) within ``TOL``. An ``ok``
        that does not is solved again from a cold start (the grid, no guess); one
        that still does not is ``failed``."""
        t0 = time.perf_counter()
        terr = Terrain.load(terrain)
        res = self._make_step(apex, target, k, terr, guess)
        if res.status != "ok" or res.control is None:
            return res
        miss = self._miss(apex, res, terr, target, k)
        if miss <= self._verify_tol:
            return res
        cold = self._make_step(apex, target, k, terr, None)
        if cold.status == "ok" and cold.control is not None:
            miss = self._miss(apex, cold, terr, target, k)
            if miss <= self._verify_tol:
                return replace(cold, iterations=res.iterations + cold.iterations,
                               solve_time_s=time.perf_counter() - t0)
        who = "the exact simulator" if self._guide is not None else f"the {self.model} map's forward step"
        return replace(res, status="failed", iterations=res.iterations + cold.iterations,
                       solve_time_s=time.perf_counter() - t0,
                       message=f"{who} misses the target by {miss:.3g} with the solution's control "
                               "(the solve converged to a point the model's step does not take): not ok")

    @property
    def _verify_tol(self) -> float:
        return self.settings.exact_verify if self._guide is not None else TOL

    def map_error(self, apex: Apex, res: DeadbeatResult, terrain: Terrain | str | list[Any] | None = None,
                  tolerance: float = TRUST) -> MapBatch:
        """The map's error estimate for the step ``res`` answered from ``apex`` (one row of
        ``apex_map_batch(..., error=True)``: ``error_position`` [m], ``error_speed`` [m/s],
        ``trusted`` at ``tolerance`` of the step): where a map cannot predict the step it
        solved, the caller refuses it (docs/maps.md, "Error estimates"). Raises ``ValueError``
        for the exact model, whose answers are the simulator's, and for a result without a
        control."""
        if self._guide is not None:
            raise ValueError("the exact model has no map error: its ok is the exact simulator's")
        if res.control is None:
            raise ValueError(f"a {res.status!r} result without a control has no step to estimate")
        seg = Terrain.load(terrain).segments[res.segment if res.segment is not None else 0]
        return apex_map_batch(self.model, [apex.as_list()], [res.control.as_list()], self.params,
                              y_ground=seg.height, error=True, tolerance=tolerance,
                              **dict(self.settings.options))

    def _miss(self, apex: Apex, res: DeadbeatResult, terrain: Terrain, target: Apex, k: float | None) -> float:
        """How far the model's own forward step of ``res.control`` lands from ``target``
        (``make_step``): for ``exact`` the largest of ``|dx|, |dy|, |dvx|`` [m, m/s], for a map
        the weighted residual (``TOL``)."""
        assert res.control is not None
        if self._guide is not None:
            return self._exact_miss(apex, res.control, terrain, res.segment, target)
        if self._forward is None:
            self._forward = _forward_kernel(self.settings)
        seg = terrain.segments[res.segment if res.segment is not None else 0]
        residual, valid = self._forward(self._p(apex, target, k or 0.0, seg.height)[None, :],
                                        np.array([res.control.as_list()]))
        return float(residual[0, 0]) if valid[0, 0] > 0.5 else math.inf

    def _exact_miss(self, apex: Apex, control: Control, terrain: Terrain, segment: int | None,
                    target: Apex) -> float:
        """How far the exact simulator lands from ``target`` with ``control`` (the largest of
        ``|dx|, |dy|, |dvx|`` [m, m/s]; inf without an apex, or with the toe off ``segment``):
        one event-driven step of the batch simulator on the ground of the segment the toe lands
        on (the flight against the terrain's walls is checked by ``_flight_blocked``)."""
        from ..exact.batch import step_batch

        seg = terrain.segments[segment if segment is not None else 0]
        br = step_batch(np.array([apex.as_list()]), np.array([control.as_list()]), self.params,
                        y_ground=seg.height, clearance=-np.inf)
        if not (br.ok[0] or br.statuses()[0] is Status.LOW_APEX) or not seg.x0 <= br.x_toe[0] < seg.x1:
            return math.inf
        got = br.apex.reshape(APEX.size)  # the one row
        return float(np.max(np.abs(got - np.array(target.as_list()))))

    def _make_step(self, apex: Apex, target: Apex, k: float | None, terrain: Terrain,
                   guess: np.ndarray | None) -> DeadbeatResult:
        t0 = time.perf_counter()
        k = _checked_request(self.mode, self.params, apex, target, k, terrain)
        cands = self._candidates(apex, terrain)
        ground = terrain.height_at(target.x)
        if not math.isfinite(ground):
            ground = max(c.height for c in cands) if cands else -math.inf
        if target.y <= ground and not self.settings.free_x:  # with a free x, no ground to be above yet
            raise ValueError(f"target.y = {target.y:g} is below the ground at x = {target.x:g} "
                             f"(height {ground:g})")
        if not cands:
            return DeadbeatResult("infeasible", None, None, math.inf, None, 0,
                                  time.perf_counter() - t0, self.solver,
                                  "no foothold segment is within reach of the leg")
        ctrl = self._guide or self
        base = self._p(apex, target, k or 0.0)
        if len(cands) > 1:
            cands = ctrl.starts.rank(self._on(base, *(c.height for c in cands)), cands)
        p0 = self._on(base, cands[0].height)[0]
        if guess is None and ctrl.solver in ("auto", "gauss_newton"):
            # the first candidate is first solved cold on the map (the exact controller's guide)
            # by its compiled driver, which the solve below finds kept; its evaluation holds
            # the box the next line asks for (an explicit NLP solver would not use the solve)
            first = ctrl.gn_solver.cold(Task(p0, cands[0]))
            if first is not None:
                ctrl.starts.remember_box(p0, first.ev["lbz"][0], first.ev["ubz"][0])
        # the mode's free controls lead z (the exact problem's stance durations follow), and
        # the exact controller's guide map has the same relation: its box is the cheaper one
        empty = ctrl.starts.empty_box(p0)
        if empty:
            return DeadbeatResult("infeasible", None, None, math.inf, None, 0,
                                  time.perf_counter() - t0, self.solver, empty)
        # Gauss-Newton on every candidate first; the NLP (with the toe's segment and k_d as
        # constraints) only when no candidate is reached that way
        best: Solution | None = None
        iters = 0
        tried: list[tuple[Candidate, Solution]] = []
        final: dict[int, Solution] = {}  # each candidate's last answer
        for second in (False, True):
            for c, sol in (((c, None) for c in cands) if not second else tried):
                if sol is None:
                    p = self._on(base, c.height)[0]
                    sol = self.strategy.solve_at(p, c, guess, fallback=False)
                    tried.append((c, sol))
                    iters += sol.iterations
                elif best is not None and self.strategy.needs_nlp(sol) and (best.status != "ok"
                                                                     or sol.status == "failed"):
                    # a constraint's NLP answer is at best infeasible: it cannot beat an ok
                    before = sol.iterations
                    sol = self.strategy.finish(sol, c)
                    iters += sol.iterations - before
                else:
                    continue
                sol = checked(apex, sol, terrain, c, self.params)
                final[c.segment] = sol
                if best is None or sol.key < best.key:
                    best = sol
                if best.status == "ok":
                    break  # a reached target: the most promising foothold that reaches it
            assert best is not None  # the first pass solves every candidate (there is one)
            if best.status == "ok" or (best.status == "closest" and not any(
                    s.status == "failed" and self.strategy.needs_nlp(s) for _, s in tried)):
                break
        assert best is not None
        ev = best.ev
        unsure = [seg for seg, s in final.items() if s.status == "failed"]
        if best.status == "infeasible" and unsure:
            # infeasible is a claim about every foothold: one whose solve failed could still
            # reach the target, so the answer cannot be certified
            best = replace(best, status="failed",
                           message=f"no foothold reached the target, and the solve on segment {unsure[0]} "
                                   f"failed ({final[unsure[0]].message}); the closest found: {best.message}")
        if best.violates:
            # the best the solvers found breaks a bound U cannot hold as a box (TPSC's k_d, the
            # toe's segment): not a control to offer
            return DeadbeatResult(best.status, None, None, best.residual, best.extra["segment"],
                                  iters, time.perf_counter() - t0, best.solver,
                                  f"no allowed control found; {best.message}")
        u = ev["u"][0]
        lo, hi = self.bounds.lo, self.bounds.hi
        inside = (u >= lo - 1e-9 * np.abs(lo)) & (u <= hi + 1e-9 * np.abs(hi))
        if self.mode.takes_k:  # LLC's stiffness is the caller's, not a control U bounds
            inside[[CONTROL.k_c, CONTROL.k_d]] = True
        if not inside.all():
            # a returned control is always within U, whatever the solver left behind
            return DeadbeatResult("failed", None, None, best.residual, best.extra["segment"], iters,
                                  time.perf_counter() - t0, best.solver,
                                  f"no allowed control found; {best.message}")
        control = Control.from_array(u)
        predicted = Apex.computed_from(ev["apex_next"][0]) if np.isfinite(ev["apex_next"]).all() else None
        return DeadbeatResult(best.status, control, predicted, best.residual, best.extra["segment"],
                              iters, time.perf_counter() - t0, best.solver, best.message)

    # --- footholds -----------------------------------------------------------------------------

    def _candidates(self, apex: Apex, terrain: Terrain) -> list[Candidate]:
        """The foothold segments the toe can reach (``candidates.foothold_candidates``)."""
        return foothold_candidates(apex, terrain, self.bounds, self.params, self.margin, self.max_candidates)
