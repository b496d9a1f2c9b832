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
from collections.abc import Iterator
from dataclasses import dataclass, replace
from itertools import chain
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
from .c_solver import GRID_ANGLES, GRID_SECOND, N_STARTS
from .candidates import Candidate, flight_blocked, foothold_candidates, start_order, toe_inside
from .gauss_newton import STATIONARY, TOL
from .guides import EXACT_GUIDE
from .judge import Solution, judge
from .modes import DB_PARAM, energy_change, get_mode
from .nlp import NLP
from .problem import EXACT_STEPS, constraint_labels, forward_check
from .settings import EXACT_VERIFY, SOLVER_NAMES, Settings
from .solvers import GaussNewtonSolver, NlpSolver, Solver, Task, in_turn

__all__ = ["Deadbeat", "DeadbeatResult", "TOL", "STATIONARY", "SOLVER_NAMES", "EXACT_GUIDE",
           "EXACT_VERIFY", "Settings"]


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
        Solver iterations (summed over the solves the step needed).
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


def _with_durations(g: Solution) -> np.ndarray:
    """A start of the exact problem from a guide map's answer ``g``: its free controls, then the
    compression and decompression durations the map predicts [s]."""
    t_b = float(g.ev["t_b"][0, 0])
    z0: np.ndarray = np.r_[g.z, t_b, float(g.ev["stance_time"][0, 0]) - t_b]
    return z0


def _geomspace(lo: float, hi: float, n: int) -> np.ndarray:
    """``numpy.geomspace(lo, hi, n)`` for ``0 < lo``, ``0 < hi`` and ``n >= 2`` by the C
    driver's operations (``db_geomspace``, libm's ``pow``: numpy's vectorised power can differ
    in the last bit), in a tenth of numpy's time: the grid is made on every solve."""
    a = math.log10(lo)
    step = (math.log10(hi) - a) / (n - 1)
    return np.array([lo] + [10.0 ** (b * step + a) for b in range(1, n - 1)] + [hi])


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
    **options
        Options of the stance map (``iterations``, ``bottom`` for the iterative maps).
    """

    def __init__(self, mode: str = "LSC", model: str = "momentum_vs", params: Params = Params(),
                 bounds: Bounds | dict[str, Any] | None = None, solver: str = "auto", margin: float = 0.02,
                 max_candidates: int = 4, k_nom: float | None = None, exact_steps: int = EXACT_STEPS,
                 verbose: bool = False, **options: Any) -> None:
        self._setup(Settings(mode, model, params, bounds, solver, margin, max_candidates, k_nom,
                             exact_steps, options=tuple(options.items())), verbose)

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
        self._labels = constraint_labels(self.mode, s.exact_steps if s.model == "exact" else None)
        self._nlp: NLP | None = None
        self._box_memo: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self._forward: Any = None
        self._gn_solver = GaussNewtonSolver(self.gauss_newton, self.bounds, self._judge_task, self._best_for,
                                            self.consistent)
        self.solvers: dict[str, Solver] = {"gauss_newton": self._gn_solver}
        for kind in ("ipopt", "sqpmethod"):
            self.solvers[kind] = NlpSolver(kind, lambda: self.nlp, self.bounds, self._judge_task, self._best_for)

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
        if self._guide is not None:
            self._guide.prepare()
        return self

    def _p(self, apex: Apex, target: Apex, k: float, height: float) -> np.ndarray:
        pr = self.params
        p: np.ndarray = DB_PARAM.pack(x=apex.x, y=apex.y, vx=apex.vx, x_target=target.x,
                                      y_target=target.y, vx_target=target.vx, k=k, y_ground=height,
                                      m=pr.m, l0=pr.l0, g=pr.g, f_wind=pr.f_wind, k_nom=self.k_nom)
        return p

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
            method = get_map(self.model, **dict(self.settings.options))
            name = "slipopt_forward_" + "_".join(str(k) for k in method.key())
            # compiled like the maps' batch kernels (on first use, cached on disk)
            self._forward = RowKernel(name, ("forward",) + method.key(), lambda: forward_check(method, name),
                                      __name__, what=f"the {self.model} map's forward check")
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
        if not isinstance(apex, Apex) or not isinstance(target, Apex):
            raise ValueError("apex and target must be Apex states")
        if self.mode.takes_k:
            if k is None:
                raise ValueError("mode LLC needs the leg stiffness k [N/m]")
            k = check_stiffness("k", k, self.params)
        elif k is not None:
            raise ValueError(f"k is LLC's fixed stiffness; mode {self.mode.name} chooses its own")
        under = terrain.height_at(apex.x)
        if apex.y <= under:  # bad input, as for a step (slipopt step answers it with an error)
            raise ValueError(f"apex.y = {apex.y:g} is at or below the ground at x = {apex.x:g} "
                             f"(height {under:g})")
        cands = self._candidates(apex, terrain)
        ground = terrain.height_at(target.x)
        if not math.isfinite(ground):
            ground = max(c.height for c in cands) if cands else -math.inf
        if target.y <= ground:
            raise ValueError(f"target.y = {target.y:g} is below the ground at x = {target.x:g} "
                             f"(height {ground:g})")
        if not cands:
            return DeadbeatResult("infeasible", None, None, math.inf, None, 0,
                                  time.perf_counter() - t0, self.solver,
                                  "no foothold segment is within reach of the leg")
        if len(cands) > 1:
            cands = self._rank(apex, target, k or 0.0, cands)
        ctrl = self._guide or self
        if guess is None and ctrl.solver in ("auto", "gauss_newton"):
            # the first candidate is first solved cold on the map (the exact controller's guide)
            # by its compiled driver, which the solve below finds kept; its evaluation holds
            # the box the next line asks for (an explicit NLP solver would not use the solve)
            p0 = ctrl._p(apex, target, k or 0.0, cands[0].height)
            first = ctrl._gn_solver.cold(Task(p0, cands[0]))
            if first is not None:
                ctrl._box_memo = (p0.tobytes(), first.ev["lbz"][0], first.ev["ubz"][0])
        empty = self._empty_box(apex, target, k or 0.0, cands[0])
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
                    sol = self._solve_at(apex, target, k or 0.0, c, guess, fallback=False)
                    tried.append((c, sol))
                    iters += sol.iterations
                elif best is not None and self._needs_nlp(sol) and (best.status != "ok"
                                                                     or sol.status == "failed"):
                    # a constraint's NLP answer is at best infeasible: it cannot beat an ok
                    before = sol.iterations
                    sol = self._finish(sol, c)
                    iters += sol.iterations - before
                else:
                    continue
                sol = self._checked(apex, sol, terrain, c)
                final[c.segment] = sol
                if best is None or sol.key < best.key:
                    best = sol
                if best.status == "ok":
                    break  # a reached target: the most promising foothold that reaches it
            assert best is not None  # the first pass solves every candidate (there is one)
            if best.status == "ok" or (best.status == "closest" and not any(
                    s.status == "failed" and self._needs_nlp(s) for _, s in tried)):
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

    def _empty_box(self, apex: Apex, target: Apex, k: float, c: Candidate) -> str:
        """Why no control of ``U`` keeps the mode's energy relation ("" if some does): the
        bounds its relation puts on the free controls (``Mode.box``) cross, e.g. LLC or LSC
        asked for more energy than the leg lengths allowed can store."""
        # the mode's free controls lead z (the exact problem's stance durations follow), and
        # the exact controller's guide map has the same relation: its box is the cheaper one
        ctrl = self._guide or self
        p = ctrl._p(apex, target, k, c.height)
        lb, ub = ctrl._box(p)
        n = len(self.mode.free)
        bad = [f for f, a, b in zip(self.mode.free, lb[:n], ub[:n], strict=True)
               if not a <= b + 1e-12 * max(1, abs(b))]
        if not bad:
            return ""
        de = float(energy_change(np.asarray(p, dtype=float).ravel()))
        return (f"the bounds keep the target out of reach: the energy change dE = {de:.6g} J "
                f"needs {', '.join(bad)} outside the bounds U of mode {self.mode.name}")

    # --- footholds -----------------------------------------------------------------------------

    def _candidates(self, apex: Apex, terrain: Terrain) -> list[Candidate]:
        """The foothold segments the toe can reach (``candidates.foothold_candidates``)."""
        return foothold_candidates(apex, terrain, self.bounds, self.params, self.margin, self.max_candidates)

    def _rank(self, apex: Apex, target: Apex, k: float, cands: list[Candidate]) -> list[Candidate]:
        """The candidates, most promising first: by the smallest residual over the grid of
        starting points whose toe lands inside the candidate (the exact controller asks its
        guide map), in one evaluation of all their grids; the nearest first among equals."""
        ctrl = self._guide or self
        gn, lo, hi = ctrl.gauss_newton, self.bounds.lo, self.bounds.hi
        P = np.vstack([ctrl._p(apex, target, k, c.height) for c in cands])
        if gn.compiled:
            # the same rule in C (slipopt_db_rank); each candidate's best starts are then taken
            # from its full grid when a solve in Python needs them (_best_start)
            promise = gn.rank(P, np.array([c.toe for c in cands]), lo, hi)
            return [cands[i] for i in sorted(range(len(cands)), key=lambda i: (promise[i], i))]
        box = gn.evaluate(np.zeros((len(cands), gn.nz)), P, lo, hi)  # every candidate's box at once
        grids = [ctrl._grid_in(box["lbz"][i], box["ubz"][i]) for i in range(len(cands))]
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

    def _checked(self, apex: Apex, sol: Solution, terrain: Terrain, c: Candidate) -> Solution:
        """``sol`` with its segment, demoted to ``infeasible`` when the flight is blocked."""
        if len(terrain.segments) > 1 and sol.status != "failed":
            why = self._flight_blocked(apex, sol, terrain, c)
            if why:
                sol = Solution("infeasible" if sol.status == "ok" else sol.status, sol.z,
                                sol.ev, sol.iterations, sol.solver, why, dict(sol.extra), True)
        sol.extra["segment"] = c.segment
        return sol

    def _flight_blocked(self, apex: Apex, sol: Solution, terrain: Terrain, c: Candidate) -> str:
        """Why the step cannot fly as planned (``candidates.flight_blocked``)."""
        return flight_blocked(apex, sol.ev["u"][0], sol.ev["liftoff"][0], terrain, c, self.params)

    # --- solving -----------------------------------------------------------------------------

    def _solve_at(self, apex: Apex, target: Apex, k: float, c: Candidate, guess: np.ndarray | None,
                  fallback: bool = True) -> Solution:
        """One candidate's solve; with ``fallback`` False the auto solver's IPOPT finish
        (``_finish``) is left to the caller."""
        p = self._p(apex, target, k, c.height)
        if self._guide is not None:  # tries the guess first, then solves from the guide map
            sol = self._solve_exact(apex, target, k, c, p, guess)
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
            if sol.status in ("infeasible", "failed") and not self.mode.least_effort and self.solver in (
                    "auto", "gauss_newton"):
                # a minimum on a bound of the box can be a local one (the problem is not
                # convex): a second opinion from a start moved off the bounds
                gn = self.solvers["gauss_newton"]
                for z1 in self._inward(sol.z, p):
                    alt = gn.polish(Task(p, c), z1)
                    alt.iterations += sol.iterations
                    sol = alt if alt.key < sol.key else replace(sol, iterations=alt.iterations)
            if self.mode.least_effort or self.solver not in ("auto", "gauss_newton"):
                return sol  # the least effort, or an explicit NLP solver's answer: final
        sol.extra["p"] = p
        return self._finish(sol, c) if fallback and self._needs_nlp(sol) else sol

    def _solve_map(self, p: np.ndarray, starts: list[np.ndarray], c: Candidate) -> Solution:
        """One solve on a stance map by the controller's solver, from ``starts`` and the grid."""
        if self.mode.least_effort:
            return self._solve_free(p, starts, c)
        kind = "gauss_newton" if self.solver == "auto" else self.solver
        if kind == "gauss_newton":
            return self._gauss_newton(p, starts, c)
        return self._solve_nlp(kind, p, starts, c)

    def _needs_nlp(self, sol: Solution) -> bool:
        """Whether the auto solver hands ``sol`` on to IPOPT: a violated constraint (only the
        NLP holds TPSC's k_d and the toe's segment), a least-squares minimum Gauss-Newton
        approaches only linearly (a large residual), an exact solve short of its target, or an
        ``infeasible`` answer: projected Gauss-Newton can stop with a control on a bound short
        of a target the bounds allow, so ``infeasible`` is said only after a second solver."""
        if self.solver != "auto" or self.mode.least_effort or "p" not in sol.extra:
            return False
        if self._guide is not None:
            return sol.status != "ok"
        return sol.status in ("failed", "infeasible") or (sol.status != "ok" and sol.violates)

    def _finish(self, sol: Solution, c: Candidate) -> Solution:
        """IPOPT from ``sol``; the better of the two."""
        alt = self._with_nlp("ipopt", sol.extra["p"], [sol.z], c, sol.iterations)
        alt.extra = {k: v for k, v in sol.extra.items() if k != "p"}
        return alt if alt.key <= sol.key else (
            Solution(sol.status, sol.z, sol.ev, alt.iterations, sol.solver, sol.message, alt.extra))

    def _solve_nlp(self, kind: str, p: np.ndarray, starts: list[np.ndarray], c: Candidate) -> Solution:
        """An explicit nlpsol back-end: from the guess, then the three best of the grid."""
        return self.solvers[kind].solve(Task(p, c), starts)

    def _box(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bounds ``(lbz, ubz)`` of the free controls at the parameters ``p`` (``Mode.box``);
        the last one is kept, as a step asks for it twice."""
        key = np.asarray(p, dtype=float).tobytes()
        if self._box_memo is None or self._box_memo[0] != key:
            box = self.gauss_newton.evaluate(np.zeros(self.gauss_newton.nz), p, self.bounds.lo, self.bounds.hi)
            self._box_memo = (key, box["lbz"][0], box["ubz"][0])
        return self._box_memo[1], self._box_memo[2]

    def _grid(self, p: np.ndarray) -> np.ndarray:
        """Starting points over the box: ``GRID_ANGLES`` touchdown angles by ``GRID_SECOND`` values
        of the mode's other control (stiffness geometrically); in the free mode rest-length legs
        and one stiffness. ``slipopt_deadbeat.c`` makes the same grid."""
        return self._grid_in(*self._box(p))

    def _grid_in(self, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
        """``_grid`` in the box ``[lb, ub]``."""
        th = np.linspace(lb[0], ub[0], GRID_ANGLES + 2)[1:-1]
        if self.mode.least_effort:
            l0 = self.params.l0
            ks = _geomspace(max(lb[CONTROL.k_c], lb[CONTROL.k_d]), min(ub[CONTROL.k_c], ub[CONTROL.k_d]),
                            GRID_SECOND)
            legs = float(np.clip(l0, max(lb[CONTROL.r_td], lb[CONTROL.r_lo]),
                                 min(ub[CONTROL.r_td], ub[CONTROL.r_lo])))
            return np.array([CONTROL.pack(theta_td=a, r_td=legs, r_lo=legs, k_c=k, k_d=k)
                             for a in th for k in ks])
        if self.mode.second_is_stiffness:
            second = _geomspace(max(lb[1], 1e-9), ub[1], GRID_SECOND)
        else:
            second = np.linspace(lb[1], ub[1], GRID_SECOND + 2)[1:-1]
        # every angle with every second value, the angle the outer loop (as the C driver)
        return np.column_stack([np.repeat(th, GRID_SECOND), np.tile(second, GRID_ANGLES)])

    def _best_start(self, p: np.ndarray, starts: list[np.ndarray], count: int = 1,
                    c: Candidate | None = None, full: bool = False) -> np.ndarray:
        """The ``count`` best of the grid and ``starts``: valid, the toe inside the candidate
        ``c``'s segment, then the smallest target residual; a candidate ranked by ``_rank``
        brings its grid's best points instead of the whole grid (unless ``full``)."""
        pts: np.ndarray = self._grid(p) if c is None or c.starts is None or full else c.starts
        if starts:
            pts = np.vstack([np.atleast_2d(s) for s in starts if np.size(s) == self.gauss_newton.nz] + [pts])
        cost = self.gauss_newton.cost(pts, p, self.bounds.lo, self.bounds.hi)
        best: np.ndarray = pts[start_order(cost, c)[:count]]
        return best

    def _gauss_newton(self, p: np.ndarray, starts: list[np.ndarray], c: Candidate) -> Solution:
        return self.solvers["gauss_newton"].solve(Task(p, c), starts)

    def _with_nlp(self, kind: str, p: np.ndarray, starts: list[np.ndarray], c: Candidate,
                  iters_before: int = 0) -> Solution:
        sol = self.solvers[kind].polish(Task(p, c), starts[0])
        sol.iterations += iters_before
        return sol

    def _solve_free(self, p: np.ndarray, starts: list[np.ndarray], c: Candidate) -> Solution:
        """Minimum effort: sqpmethod, then IPOPT, from Gauss-Newton's answer, then IPOPT from
        the grid's best points; if none reaches the target, the closest allowed control by
        Gauss-Newton on the residual alone."""
        z0 = starts[0] if starts else None
        tried = False
        if z0 is None or np.size(z0) != self.gauss_newton.nz:
            first = self._gn_solver.cold(Task(p, c))  # the compiled driver's, if there is one
            if first is not None:
                if first.solver == "sqpmethod" and first.status == "ok":
                    return first  # its least effort
                tried = self.gauss_newton.least_effort
            else:
                first = self._gauss_newton(p, [], c)
            z0 = first.z
        iters = 0
        kinds = ("sqpmethod", "ipopt") if self.solver in ("auto", "gauss_newton") else (self.solver,)
        if tried and self.solver == "auto":
            # the generated sqpmethod ran from this very start and did not reach the target:
            # CasADi's would repeat its iterations
            kinds = ("ipopt",)
        for kind in kinds:
            sol = self._with_nlp(kind, p, [z0], c, iters)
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
        sol = self._gauss_newton(p, [z0], c)
        sol.iterations += iters
        return sol

    def _solve_exact(self, apex: Apex, target: Apex, k: float, c: Candidate, p: np.ndarray,
                     guess: np.ndarray | None) -> Solution:
        """Started from the guide map's control and its stance durations."""
        gn, task = self.solvers["gauss_newton"], Task(p, c)
        starts = [guess] if guess is not None and np.size(guess) == self.gauss_newton.nz else []
        iters = 0
        for z0 in starts:
            sol = gn.polish(task, z0)
            iters += sol.iterations
            if sol.status == "ok":
                return sol
        assert self._guide is not None  # the exact controller always has its guide map
        if not starts and not self.mode.least_effort and self.solver in ("auto", "gauss_newton"):
            # the C driver's whole exact solve (slipopt_deadbeat.c, db_exact_stage): the guide's
            # answer, then the same further starts as below, in the same order, every ok flown
            # by the exact simulator; its answer stands, and one that is not ok goes on to IPOPT
            # (_finish) as the sequence below would hand over its own
            first = self._gn_solver.cold(task)
            if first is not None:
                return first
        g = self._guide._solve_at(apex, target, k, c, None, fallback=False)
        z0 = _with_durations(g)
        if self.mode.least_effort or self.solver in ("ipopt", "sqpmethod"):
            kinds = ((self.solver,) if self.solver in ("ipopt", "sqpmethod") else ("sqpmethod", "ipopt"))
            for kind in kinds:
                sol = self._with_nlp(kind, p, [z0], c, iters + g.iterations)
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
            more = chain(self._inward(z0, p), [sol.z], self._guide_starts(p, c))
            best, n = in_turn(gn.polish, task, more, lambda s: s.status == "ok", sol)
            assert best is not None
            sol, iters = best, iters + n
        sol.iterations = iters
        return sol

    def _guide_starts(self, p: np.ndarray, c: Candidate) -> Iterator[np.ndarray]:
        """More starts for the exact problem, made on demand: the guide map's solutions from
        each of its grid's best points in turn, with their stance durations (the guide's own
        answer can be a root of the map whose stance the exact problem cannot follow)."""
        assert self._guide is not None
        guide = self._guide.solvers["gauss_newton"]
        for z_map in self._guide._best_start(p, [], 2 * N_STARTS, c, True):
            z0 = _with_durations(guide.polish(Task(p, c), z_map))
            if np.isfinite(z0).all() and z0[-2] > 0 and z0[-1] > 0:
                yield z0

    def _inward(self, z: np.ndarray, p: np.ndarray) -> list[np.ndarray]:
        """``z`` with every control that sits on a bound of its box moved a tenth of its span
        inside (none when no control is on a bound)."""
        lb, ub = self._box(p)
        span = ub - lb
        low, high = z <= lb + 1e-9 * span, z >= ub - 1e-9 * span
        if not (low.any() or high.any()):
            return []
        return [np.where(low, lb + 0.1 * span, np.where(high, ub - 0.1 * span, z))]

    def _best_for(self, task: Task, starts: list, count: int, full: bool = False) -> np.ndarray:
        return self._best_start(task.p, starts, count, task.candidate, full)

    def _judge_task(self, z: np.ndarray, task: Task, iterations: int, solver: str,
                    lam: dict | None, ev: dict | None = None) -> Solution:
        return self._judge(z, task.p, task.candidate, iterations, solver, lam, ev)

    def _judge(self, z: np.ndarray, p: np.ndarray, c: Candidate, iterations: int, solver: str,
               lam: dict | None = None, ev: dict | None = None) -> Solution:
        """The status of a solution ``z`` (``judge.judge``); ``lam`` the NLP's multipliers of an
        IPOPT or sqpmethod answer, which certify it (``NLP.certify``); ``ev`` the evaluation at
        ``z`` when the solver made it already (``GaussNewton.solve_cold``)."""
        if ev is None and self._guide is not None:
            # the exact problem's Jacobian is the dearest part of its evaluation, and a reached
            # target's status needs none (only a certificate reads it)
            ev = self.gauss_newton.evaluate(z, p, self.bounds.lo, self.bounds.hi, light=True)
            if not float(ev["rnorm"][0, 0]) <= TOL:
                ev = None
        if ev is None:
            ev = self.gauss_newton.evaluate(z, p, self.bounds.lo, self.bounds.hi)
        zz = np.asarray(z, dtype=float).ravel()

        def certify() -> tuple[bool, bool]:
            return self.nlp.certify(zz, p, self.bounds.lo, self.bounds.hi, lam or {}, c.toe)

        return judge(ev, zz, p, c.toe, consistent=self.consistent, least_effort=self.mode.least_effort,
                     labels=self._labels, iterations=iterations, solver=solver,
                     certify=certify if lam is not None else None)
