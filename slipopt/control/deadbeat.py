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
``qrqp``), CasADi's ``nlpsol`` on the same NLP (``slipopt.control.nlp``); ``"auto"`` (the default)
runs Gauss-Newton and hands a solve to IPOPT only when a constraint the box cannot hold
(TPSC's ``k_d``, the toe's segment) is violated; the free mode starts with ``sqpmethod``.

Status, decided from the solution itself, never from a solver's own flag:

* ``ok``: the target is reached (weighted residual <= ``TOL``) or, on a model that does not
  conserve the mode's energy balance, the least-squares residual is at its unconstrained
  minimum (no bound held, stationary);
* ``infeasible``: the bounds ``U`` (or the toe's segment) keep the target out of reach, or the
  mode's controls cannot reach it at all; the control returned is the allowed one closest to
  the target in the weighted distance (a least-squares minimum);
* ``failed``: the solver found neither (it stopped short of the target and of a minimum, or
  the model left its domain).

On a terrain the controller solves once per foothold segment the toe can reach (at most
``max_candidates``, the most promising first: by the best residual of the starting grid with
the toe inside the segment) with the toe kept ``margin`` inside the segment and that
segment's height, checks the exact descent lands there and the ascent clears the terrain, and
returns the best; the result names the segment.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..dynamics import flight
from ..dynamics.footholds import find_foothold
from ..layouts import APEX, BODY, CONTROL
from ..maps.catalog import get_map
from ..model import Apex, Control, Params, check_positive, check_stiffness, excerpt
from ..steps import Status
from ..symbolic import evaluate_batch
from ..terrain import Terrain
from .bounds import Bounds, nominal_stiffness
from .c_solver import GRID_ANGLES, GRID_SECOND, N_STARTS
from .gauss_newton import STATIONARY, TOL, GaussNewton
from .modes import DB_PARAM, energy_change, get_mode
from .nlp import NLP
from .problem import EXACT_STEPS, exact_problem, map_problem

__all__ = ["Deadbeat", "DeadbeatResult", "TOL", "STATIONARY", "SOLVER_NAMES", "EXACT_GUIDE",
           "EXACT_VERIFY"]

#: the solvers a controller takes
SOLVER_NAMES = ("auto", "gauss_newton", "ipopt", "sqpmethod")
#: the map whose solution starts the exact-dynamics controller
EXACT_GUIDE = "momentum_vs"
#: how close the exact simulator must land to the target before the exact controller says
#: ``ok`` [m, m/s] (its solutions reach targets to about 1e-12; the simulators agree to 1e-11)
EXACT_VERIFY = 1e-7
_RANK = {"ok": 0, "infeasible": 1, "failed": 2}
_MIRROR = "the target's speed points the other way: no step of this hop reaches it"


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


@dataclass
class _Candidate:
    segment: int
    height: float
    toe: tuple = (-np.inf, np.inf)
    #: the best starting points of the grid for this candidate (``Deadbeat._rank``)
    starts: np.ndarray | None = None


@dataclass
class _Solution:
    status: str
    z: np.ndarray
    ev: dict
    iterations: int
    solver: str
    message: str = ""
    extra: dict = field(default_factory=dict)
    #: the exact flight cannot follow the plan on the terrain (``Deadbeat._flight_blocked``)
    blocked: bool = False

    @property
    def residual(self) -> float:
        return float(self.ev["target_rnorm"][0, 0])

    @property
    def violates(self) -> bool:
        """Whether a constraint the box cannot hold (k_d, the toe's segment) is violated."""
        return self.message.startswith("constraint")

    @property
    def key(self) -> tuple[bool, int, float]:
        """Better solutions sort first: allowed (no violated constraint, a flight that can
        follow the plan), then by status, then by residual."""
        return (self.violates or self.blocked, _RANK[self.status], self.residual)


def _toe_inside(x_toe: float, c: _Candidate | None) -> bool:
    return c is None or c.toe[0] <= x_toe <= c.toe[1]


def _start_order(cost: dict[str, np.ndarray], c: _Candidate | None) -> np.ndarray:
    """Indices of the points of ``cost`` (``GaussNewton.cost``) best first: valid points with
    the toe inside ``c``'s segment, then the other valid ones, each by target residual."""
    valid = cost["valid"][:, 0] > 0.5
    inside = np.array([_toe_inside(x, c) for x in cost["x_toe"][:, 0]], dtype=bool)
    key = np.where(valid, cost["target_rnorm"][:, 0], np.inf)
    return np.lexsort((key, ~(valid & inside)))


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
        self.mode = get_mode(mode)
        if not isinstance(model, str):
            raise ValueError(f"model must be a name, got {excerpt(model)}")
        if not isinstance(params, Params):
            raise ValueError("params must be a Params")
        if solver not in SOLVER_NAMES:
            raise ValueError(f"unknown solver {excerpt(solver)}; solvers: {', '.join(SOLVER_NAMES)}")
        self.params, self.model, self.solver, self.verbose = params, model, solver, verbose
        self.bounds = bounds if isinstance(bounds, Bounds) else Bounds.from_dict(bounds, params)
        self.bounds.check_against(params)
        self.margin = check_positive("margin", margin) if margin != 0 else 0.0
        if not isinstance(max_candidates, int) or isinstance(max_candidates, bool) or max_candidates < 1:
            raise ValueError(f"max_candidates must be a positive integer, got {excerpt(max_candidates)}")
        self.max_candidates = max_candidates
        self.k_nom = nominal_stiffness(params) if k_nom is None else check_positive("k_nom", k_nom)
        self._check_fixed_legs()
        if model == "exact":
            if options:
                raise ValueError(f"the exact model takes no options, got {sorted(options)}")
            # the map whose solution starts the exact controller (None for a map's own)
            self._guide: Deadbeat | None = Deadbeat(mode, EXACT_GUIDE, params, self.bounds, "auto",
                                                    margin, max_candidates, k_nom)
            self.consistent = True
            key = ("exact", self.mode.name, exact_steps)
            build = lambda: exact_problem(self.mode, exact_steps)  # noqa: E731 - a one-line local formula, named for its use
        else:
            method = get_map(model, **options)
            if self.mode.two_phase and not method.two_phase:
                raise ValueError(f"mode {self.mode.name} sets k_c and k_d apart: it needs a two-phase "
                                 f"model (a *_vs map or exact), not {model!r}")
            self._guide, self.consistent = None, method.energy_consistent
            key = ("map", self.mode.name) + method.key()
            build = lambda: map_problem(self.mode, method)  # noqa: E731 - a one-line local formula, named for its use
        self.consistent = self.consistent and params.f_wind == 0
        name = "slipopt_db_" + "_".join(str(k) for k in key)
        self._build, self._name = build, name
        self.gauss_newton = GaussNewton(name, key, build)
        self._nlp: NLP | None = None
        self._last: np.ndarray | None = None
        self._warm: dict | None = None

    # --- set-up ------------------------------------------------------------------------------

    def _check_fixed_legs(self) -> None:
        """TPSC keeps both legs at l0 and LSC one of them: l0 must be allowed."""
        l0, b = self.params.l0, self.bounds
        legs = {"TPSC": ("r_td", "r_lo"), "LSC": ("r_td", "r_lo")}.get(self.mode.name, ())
        for f in legs:
            i = getattr(CONTROL, f)
            if not b.lo[i] <= l0 <= b.hi[i]:
                raise ValueError(f"mode {self.mode.name} keeps {f} at l0 = {l0!r} (at least on some "
                                 f"steps), outside bounds.{f} = [{b.lo[i]!r}, {b.hi[i]!r}]")

    @property
    def nlp(self) -> NLP:
        """The mode's NLP for IPOPT and sqpmethod (built on first use)."""
        if self._nlp is None:
            self._nlp = NLP(self._build(), self.consistent, self._name, bool(self.verbose))
        return self._nlp

    def forget(self) -> None:
        """Drop the previous solve's answer, so that the next solve starts cold (from the
        grid), as every row of the C driver does."""
        self._last = None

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

        The exact-dynamics controller's ``ok`` is a promise about the exact SLIP: before it is
        returned, the exact simulator flies the control (one step of ``exact.batch.step_batch``
        on the ground of the toe's segment, about 0.1 ms) and must land within ``EXACT_VERIFY``
        of the target. An ``ok`` that does not is solved again from a cold
        start (the grid, no warm start, no guess); one that still does not is ``failed``."""
        t0 = time.perf_counter()
        terr = Terrain.load(terrain)
        res = self._make_step(apex, target, k, terr, guess)
        if self._guide is None or res.status != "ok" or res.control is None:
            return res
        miss = self._exact_miss(apex, res.control, terr, res.segment, target)
        if miss <= EXACT_VERIFY:
            return res
        self.forget()
        cold = self._make_step(apex, target, k, terr, None)
        if cold.status == "ok" and cold.control is not None:
            miss = self._exact_miss(apex, cold.control, terr, cold.segment, target)
            if miss <= EXACT_VERIFY:
                return replace(cold, iterations=res.iterations + cold.iterations,
                               solve_time_s=time.perf_counter() - t0)
        self.forget()  # a control the simulator does not confirm starts no later solve
        return replace(res, status="failed", iterations=res.iterations + cold.iterations,
                       solve_time_s=time.perf_counter() - t0,
                       message=f"the exact simulator misses the target by {miss:.3g} with the "
                               "solution's control (the solve converged to a stance the SLIP does "
                               "not take): not ok")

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
        if self.mode.name == "LLC":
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
        empty = self._empty_box(apex, target, k or 0.0, cands[0])
        if empty:
            return DeadbeatResult("infeasible", None, None, math.inf, None, 0,
                                  time.perf_counter() - t0, self.solver, empty)
        if len(cands) > 1:
            cands = self._rank(apex, target, k or 0.0, cands)
        # Gauss-Newton on every candidate first; the NLP (with the toe's segment and k_d as
        # constraints) only when no candidate is reached that way
        best: _Solution | None = None
        iters = 0
        tried: list[tuple[_Candidate, _Solution]] = []
        for final in (False, True):
            for c, sol in (((c, None) for c in cands) if not final else tried):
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
                if best is None or sol.key < best.key:
                    best = sol
                if best.status == "ok" and (self.consistent or best.residual <= TOL):
                    break  # a reached target: the most promising foothold that reaches it
            assert best is not None  # the first pass solves every candidate (there is one)
            if best.status == "ok" and (self.consistent or best.residual <= TOL or not any(
                    s.status == "failed" and self._needs_nlp(s) for _, s in tried)):
                break
        assert best is not None
        self._last = best.z.copy()
        ev = best.ev
        if best.violates:
            # the best the solvers found breaks a bound U cannot hold as a box (TPSC's k_d, the
            # toe's segment): not a control to offer
            return DeadbeatResult(best.status, None, None, best.residual, best.extra["segment"],
                                  iters, time.perf_counter() - t0, best.solver,
                                  f"no allowed control found; {best.message}")
        control = Control.from_array(ev["u"][0])
        predicted = Apex.from_array(ev["apex_next"][0]) if np.isfinite(ev["apex_next"]).all() else None
        return DeadbeatResult(best.status, control, predicted, best.residual, best.extra["segment"],
                              iters, time.perf_counter() - t0, best.solver, best.message)

    def _empty_box(self, apex: Apex, target: Apex, k: float, c: _Candidate) -> str:
        """Why no control of ``U`` keeps the mode's energy relation ("" if some does): the
        bounds its relation puts on the free controls (``Mode.box``) cross, e.g. LLC or LSC
        asked for more energy than the leg lengths allowed can store."""
        p = self._p(apex, target, k, c.height)
        box = self.gauss_newton.evaluate(np.zeros(self.gauss_newton.nz), p, self.bounds.lo, self.bounds.hi)
        lb, ub = box["lbz"][0], box["ubz"][0]
        # the mode's free controls lead z (the exact problem's stance durations follow)
        n = len(self.mode.free)
        bad = [f for f, a, b in zip(self.mode.free, lb[:n], ub[:n], strict=True)
               if not a <= b + 1e-12 * max(1, abs(b))]
        if not bad:
            return ""
        de = float(energy_change(np.asarray(p, dtype=float).ravel()))
        return (f"the bounds keep the target out of reach: the energy change dE = {de:.6g} J "
                f"needs {', '.join(bad)} outside the bounds U of mode {self.mode.name}")

    # --- footholds -----------------------------------------------------------------------------

    def _candidates(self, apex: Apex, terrain: Terrain) -> list[_Candidate]:
        """The foothold segments the toe can reach under the bounds, nearest first: for each,
        the toe positions of a grid of touchdown angles and leg lengths (eq. 2.5 at the
        segment's height) must meet it."""
        segs = terrain.segments
        if len(segs) == 1:
            return [_Candidate(0, segs[0].height)] if segs[0].foothold else []
        b, pr = self.bounds, self.params
        feet = [i for i, s in enumerate(segs) if s.foothold]
        # the toe moves smoothly with the angle and the leg (eq. 2.5): a coarse grid gives
        # each segment's reach interval to millimetres (an interior extreme is flat)
        th = np.linspace(b.lo[CONTROL.theta_td], b.hi[CONTROL.theta_td], 9)
        r = np.linspace(b.lo[CONTROL.r_td], b.hi[CONTROL.r_td], 2)
        TH, RR, SI = (a.ravel() for a in np.meshgrid(th, r, feet))
        heights = np.array([segs[i].height for i in SI])
        td = evaluate_batch(flight.apex_to_touchdown(), TH.size, x=apex.x, y=apex.y, vx=apex.vx,
                            theta_td=TH, r_td=RR, y_ground=heights, m=pr.m, g=pr.g,
                            f_wind=pr.f_wind)
        out = []
        for i in feet:
            s = segs[i]
            reach = td["x_toe"][(SI == i) & (td["valid"] > 0.5)]
            lo, hi = s.x0 + self.margin, s.x1 - self.margin
            if reach.size and reach.min() <= hi and reach.max() >= lo and lo < hi:
                middle = 0.5 * (reach.min() + reach.max())
                nearest = min(max(middle, lo), hi)
                out.append((abs(nearest - middle), _Candidate(i, s.height, (lo, hi))))
        out.sort(key=lambda t: t[0])
        return [c for _, c in out[: self.max_candidates]]

    def _rank(self, apex: Apex, target: Apex, k: float, cands: list[_Candidate]) -> list[_Candidate]:
        """The candidates, most promising first: by the smallest residual over the grid of
        starting points whose toe lands inside the candidate (the exact controller asks its
        guide map), in one evaluation of all their grids; the nearest first among equals."""
        ctrl = self._guide or self
        ps = [ctrl._p(apex, target, k, c.height) for c in cands]
        grids = [ctrl._grid(p) for p in ps]
        cost = ctrl.gauss_newton.cost(np.vstack(grids), np.vstack([np.broadcast_to(p, (len(g), p.size))
                                                          for p, g in zip(ps, grids, strict=True)]),
                             self.bounds.lo, self.bounds.hi)
        score, i0 = [], 0
        for c, g in zip(cands, grids, strict=True):
            sl = slice(i0, i0 + len(g))
            i0 += len(g)
            order = _start_order({k: v[sl] for k, v in cost.items()}, c)
            c.starts = g[order[:3]]
            first = order[0]
            inside = _toe_inside(cost["x_toe"][sl][first, 0], c) and cost["valid"][sl][first, 0] > 0.5
            score.append(float(cost["target_rnorm"][sl][first, 0]) if inside else np.inf)
        ranked = sorted(range(len(cands)), key=lambda i: (score[i], i))
        return [cands[i] for i in ranked]

    def _checked(self, apex: Apex, sol: _Solution, terrain: Terrain, c: _Candidate) -> _Solution:
        """``sol`` with its segment, demoted to ``infeasible`` when the flight is blocked."""
        if len(terrain.segments) > 1 and sol.status != "failed":
            why = self._flight_blocked(apex, sol, terrain, c)
            if why:
                sol = _Solution("infeasible" if sol.status == "ok" else sol.status, sol.z,
                                sol.ev, sol.iterations, sol.solver, why, dict(sol.extra), True)
        sol.extra["segment"] = c.segment
        return sol

    def _flight_blocked(self, apex: Apex, sol: _Solution, terrain: Terrain, c: _Candidate) -> str:
        """Why the step cannot fly as planned on ``terrain`` ("" if it can): the exact descent
        must land on segment ``c`` and the ascent from the predicted liftoff clear the ground."""
        u = Control.from_array(sol.ev["u"][0])
        try:
            u.check_against(self.params)
            fh = find_foothold(apex, u, self.params, terrain)
        except ValueError as e:
            return str(e)
        if fh.status is not Status.OK:
            return f"descent: {fh.message}"
        if fh.segment != c.segment:
            return f"the toe lands on segment {fh.segment}, not {c.segment}"
        lo = BODY.unpack(sol.ev["liftoff"][0])
        pr = self.params
        if not all(math.isfinite(v) for v in lo.values()) or lo["vy"] <= 0:
            return ""
        path = flight.flight_path(lo["x"], lo["y"], lo["vx"], lo["vy"], pr.m, pr.g, pr.f_wind)
        hit = terrain.first_entry(path, lo["vy"] / pr.g)
        return f"the body would hit the terrain at x = {hit.x:.6g} in ascent" if hit else ""

    # --- solving -----------------------------------------------------------------------------

    def _solve_at(self, apex: Apex, target: Apex, k: float, c: _Candidate, guess: np.ndarray | None,
                  fallback: bool = True) -> _Solution:
        """One candidate's solve; with ``fallback`` False the auto solver's IPOPT finish
        (``_finish``) is left to the caller."""
        p = self._p(apex, target, k, c.height)
        if self._guide is not None:  # tries its warm starts first, then solves cold itself
            sol = self._solve_exact(apex, target, k, c, p, guess)
        else:
            starts = [s for s in (guess, self._last) if s is not None]
            sol = self._solve_map(p, starts, c)
            if starts and sol.status != "ok":
                # a warm start is a speed-up only: an answer that is not ok is the cold one, so
                # that it does not depend on what was solved before
                cold = self._solve_map(p, [], c)
                cold.iterations += sol.iterations
                sol = cold
            if self.mode.name == "free" or self.solver not in ("auto", "gauss_newton"):
                return sol  # the least effort, or an explicit NLP solver's answer: final
        sol.extra["p"] = p
        return self._finish(sol, c) if fallback and self._needs_nlp(sol) else sol

    def _solve_map(self, p: np.ndarray, starts: list[np.ndarray], c: _Candidate) -> _Solution:
        """One solve on a stance map by the controller's solver, from ``starts`` and the grid."""
        if self.mode.name == "free":
            return self._solve_free(p, starts, c)
        kind = "gauss_newton" if self.solver == "auto" else self.solver
        if kind == "gauss_newton":
            return self._gauss_newton(p, starts, c)
        return self._solve_nlp(kind, p, starts, c)

    def _needs_nlp(self, sol: _Solution) -> bool:
        """Whether the auto solver hands ``sol`` on to IPOPT: a violated constraint (only the
        NLP holds TPSC's k_d and the toe's segment), a least-squares minimum Gauss-Newton
        approaches only linearly (a large residual), an exact solve short of its target, or an
        ``infeasible`` answer: projected Gauss-Newton can stop with a control on a bound short
        of a target the bounds allow, so ``infeasible`` is said only after a second solver."""
        if self.solver != "auto" or self.mode.name == "free" or "p" not in sol.extra:
            return False
        if self._guide is not None:
            return sol.status != "ok"
        return sol.status in ("failed", "infeasible") or (sol.status != "ok" and sol.violates)

    def _finish(self, sol: _Solution, c: _Candidate) -> _Solution:
        """IPOPT from ``sol``; the better of the two."""
        alt = self._with_nlp("ipopt", sol.extra["p"], [sol.z], c, sol.iterations)
        alt.extra = {k: v for k, v in sol.extra.items() if k != "p"}
        return alt if alt.key <= sol.key else (
            _Solution(sol.status, sol.z, sol.ev, alt.iterations, sol.solver, sol.message, alt.extra))

    def _solve_nlp(self, kind: str, p: np.ndarray, starts: list[np.ndarray], c: _Candidate) -> _Solution:
        # an explicit nlpsol back-end: from the warm start, then the three best of the grid
        best: _Solution | None = None
        iters = 0
        for z0 in list(starts[:1]) + list(self._best_start(p, starts, 3, c)):
            sol = self._with_nlp(kind, p, [z0], c, iters)
            iters = sol.iterations
            if best is None or sol.key < best.key:
                best = sol
            if best.status == "ok":
                break
        assert best is not None  # the grid gives at least one start
        best.iterations = iters
        return best

    def _grid(self, p: np.ndarray) -> np.ndarray:
        """Starting points over the box: ``GRID_ANGLES`` touchdown angles by ``GRID_SECOND`` values
        of the mode's other control (stiffness geometrically); in the free mode rest-length legs
        and one stiffness. ``slipopt_deadbeat.c`` makes the same grid."""
        box = self.gauss_newton.evaluate(np.zeros(self.gauss_newton.nz), p, self.bounds.lo, self.bounds.hi)
        lb, ub = box["lbz"][0], box["ubz"][0]
        th = np.linspace(lb[0], ub[0], GRID_ANGLES + 2)[1:-1]
        if self.mode.name == "free":
            l0 = self.params.l0
            ks = np.geomspace(max(lb[CONTROL.k_c], lb[CONTROL.k_d]), min(ub[CONTROL.k_c], ub[CONTROL.k_d]),
                              GRID_SECOND)
            legs = float(np.clip(l0, max(lb[CONTROL.r_td], lb[CONTROL.r_lo]),
                                 min(ub[CONTROL.r_td], ub[CONTROL.r_lo])))
            return np.array([CONTROL.pack(theta_td=a, r_td=legs, r_lo=legs, k_c=k, k_d=k)
                             for a in th for k in ks])
        if self.mode.free[1].startswith("k"):
            second = np.geomspace(max(lb[1], 1e-9), ub[1], GRID_SECOND)
        else:
            second = np.linspace(lb[1], ub[1], GRID_SECOND + 2)[1:-1]
        return np.array([[a, b] for a in th for b in second])

    def _best_start(self, p: np.ndarray, starts: list[np.ndarray], count: int = 1,
                    c: _Candidate | None = None) -> np.ndarray:
        """The ``count`` best of the grid and ``starts``: valid, the toe inside the candidate
        ``c``'s segment, then the smallest target residual; a candidate ranked by ``_rank``
        brings its grid's best points instead of the whole grid."""
        pts: np.ndarray = self._grid(p) if c is None or c.starts is None else c.starts
        if starts:
            pts = np.vstack([np.atleast_2d(s) for s in starts if np.size(s) == self.gauss_newton.nz] + [pts])
        cost = self.gauss_newton.cost(pts, p, self.bounds.lo, self.bounds.hi)
        best: np.ndarray = pts[_start_order(cost, c)[:count]]
        return best

    def _gauss_newton(self, p: np.ndarray, starts: list[np.ndarray], c: _Candidate) -> _Solution:
        ulo, uhi = self.bounds.lo, self.bounds.hi
        iters = 0
        if starts:
            z0 = np.atleast_2d(np.asarray(starts[0], dtype=float))
            if z0.shape[1] == self.gauss_newton.nz and np.isfinite(z0).all():
                z, it, _ = self.gauss_newton.solve(z0, p, ulo, uhi)
                sol = self._judge(z[0], p, c, int(it[0]), "gauss_newton")
                if sol.status == "ok":
                    return sol
                iters = sol.iterations
        # from each of the three best starts in turn: the first that reaches the target, else
        # the best (as the C driver's slipopt_db_solve)
        best: _Solution | None = None
        for z0 in self._best_start(p, starts, N_STARTS, c):
            z, it, _ = self.gauss_newton.solve(z0, p, ulo, uhi)
            sol = self._judge(z[0], p, c, int(it[0]), "gauss_newton")
            iters += sol.iterations
            if best is None or sol.key < best.key:
                best = sol
            if best.status == "ok" and not best.violates:
                break
        assert best is not None  # the grid gives at least one start
        best.iterations = iters
        return best

    def _with_nlp(self, kind: str, p: np.ndarray, starts: list[np.ndarray], c: _Candidate,
                  iters_before: int = 0) -> _Solution:
        z, it, _, lam = self.nlp.solve(kind, starts[0], p, self.bounds.lo, self.bounds.hi, c.toe,
                                       self._warm if kind == "ipopt" else None)
        if kind == "ipopt":
            self._warm = lam
        sol = self._judge(z, p, c, it, kind)
        sol.iterations += iters_before
        return sol

    def _solve_free(self, p: np.ndarray, starts: list[np.ndarray], c: _Candidate) -> _Solution:
        """Minimum effort: sqpmethod, then IPOPT; if neither reaches the target, the closest
        allowed control by Gauss-Newton on the residual alone."""
        z0 = starts[0] if starts else None
        if z0 is None or np.size(z0) != self.gauss_newton.nz:
            z0 = self._gauss_newton(p, [], c).z
        iters = 0
        kinds = ("sqpmethod", "ipopt") if self.solver in ("auto", "gauss_newton") else (self.solver,)
        for kind in kinds:
            sol = self._with_nlp(kind, p, [z0], c, iters)
            iters = sol.iterations
            if sol.status == "ok":
                return sol
        sol = self._gauss_newton(p, [z0], c)
        sol.iterations += iters
        return sol

    def _solve_exact(self, apex: Apex, target: Apex, k: float, c: _Candidate, p: np.ndarray,
                     guess: np.ndarray | None) -> _Solution:
        """Warm-started from the guide map's control and its stance durations."""
        ulo, uhi = self.bounds.lo, self.bounds.hi
        starts = [s for s in (guess, self._last) if s is not None and np.size(s) == self.gauss_newton.nz]
        iters = 0
        for z0 in starts:
            z, it, _ = self.gauss_newton.solve(np.atleast_2d(z0), p, ulo, uhi)
            sol = self._judge(z[0], p, c, int(it[0]), "gauss_newton")
            iters += sol.iterations
            if sol.status == "ok":
                return sol
        assert self._guide is not None  # the exact controller always has its guide map
        g = self._guide._solve_at(apex, target, k, c, None, fallback=False)
        t_b = float(g.ev["t_b"][0, 0])
        t_d = float(g.ev["stance_time"][0, 0]) - t_b
        z0 = np.r_[g.z, t_b, t_d]
        if self.mode.name == "free" or self.solver in ("ipopt", "sqpmethod"):
            kinds = ((self.solver,) if self.solver in ("ipopt", "sqpmethod") else ("sqpmethod", "ipopt"))
            for kind in kinds:
                sol = self._with_nlp(kind, p, [z0], c, iters + g.iterations)
                if sol.status == "ok":
                    break
            return sol
        z, it, _ = self.gauss_newton.solve(z0, p, ulo, uhi)
        sol = self._judge(z[0], p, c, int(it[0]), "gauss_newton")
        sol.iterations += iters + g.iterations
        return sol

    def _judge(self, z: np.ndarray, p: np.ndarray, c: _Candidate, iterations: int, solver: str) -> _Solution:
        """The status of a solution ``z`` (module docstring)."""
        ev = self.gauss_newton.evaluate(z, p, self.bounds.lo, self.bounds.hi)
        scalars = {k: float(v[0, 0]) for k, v in ev.items() if v.shape[1] == 1}
        finite = np.isfinite(ev["u"]).all() and np.isfinite(ev["apex_next"]).all() and np.isfinite(
            scalars["rnorm"])
        g, glo, ghi = ev["g"][0], ev["g_lo"][0], ev["g_hi"][0]
        g_ok = bool(np.all(g >= glo - 1e-9 * np.abs(glo) - 1e-12)
                    and np.all(g <= ghi + 1e-9 * np.abs(ghi) + 1e-12))
        if not finite or scalars["valid"] < 0.5:
            # a violated constraint still marks the control as not allowed
            why = "the model leaves its domain at the solution"
            broken = np.isfinite(g).all() and not g_ok
            return _Solution("failed", np.asarray(z, dtype=float), ev, iterations, solver,
                             f"constraint: k_d outside its bounds, and {why}" if broken else why)
        toe = scalars["x_toe"]
        toe_ok = c.toe[0] - 1e-12 <= toe <= c.toe[1] + 1e-12
        # a constraint on its bound holds the solution there as a held box bound does
        def tight(v, b):
            return np.isfinite(b) & (np.abs(v - b) <= 1e-9 * np.maximum(1.0, np.abs(b)))

        g_active = bool(np.any(tight(g, glo) | tight(g, ghi)))
        toe_active = bool(tight(toe, c.toe[0]) or tight(toe, c.toe[1]))
        held = scalars["n_held"] > 0 or not g_ok or not toe_ok or g_active or toe_active
        if not (g_ok and toe_ok):  # violated: only the NLP with its constraints can answer
            why = "constraint: " + ("k_d outside its bounds" if not g_ok else
                                    f"the toe at x = {toe:.6g} is outside its segment")
        elif toe_active:
            why = (f"the toe's segment (x in [{c.toe[0]:.6g}, {c.toe[1]:.6g}] with the margin) keeps "
                   "the target out of reach")
        elif g_active:
            why = "the bounds of k_d keep the target out of reach"
        else:
            why = ""
        # the mirror root: a predicted apex moving against the target's speed is never reached
        vt = float(np.asarray(p).ravel()[DB_PARAM.vx_target])
        mirror = vt != 0 and float(ev["apex_next"][0][APEX.vx]) * vt <= 0
        # the exact model's events count as part of the target: all must vanish
        reached = scalars["rnorm"] <= TOL and g_ok and toe_ok and not mirror
        if reached:
            status = "ok"
        elif self.consistent or self.mode.name == "free":
            # the target is reachable in principle (the mode fixes the energy balance the
            # model keeps, or it frees every control): short of it, bounds or a failure
            if held or scalars["n_at_bound"] > 0:
                status = "infeasible"
                why = why or "the bounds keep the target out of reach"
            elif mirror:
                status, why = "infeasible", _MIRROR
            elif scalars["pgrad"] <= STATIONARY:
                status = "infeasible"
                why = ("the mode cannot reach the target: the closest control it has lies "
                       "inside the bounds")
            else:
                status = "failed"
                why = "the solver stopped short of the target and of a least-squares minimum"
        else:
            stationary = scalars["pgrad"] <= STATIONARY
            if stationary and scalars["n_at_bound"] == 0 and not held and not mirror:
                status = "ok"
            elif held or scalars["n_at_bound"] > 0:
                status = "infeasible"
                why = why or "the least-squares minimum lies on the bounds"
            elif mirror:
                status, why = "infeasible", _MIRROR
            else:
                status = "failed"
                why = why or "the solver did not reach a least-squares minimum"
        return _Solution(status, np.asarray(z, dtype=float).ravel(), ev, iterations, solver, why)
