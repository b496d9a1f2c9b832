"""slipopt's fixed-iteration solver of a deadbeat problem: projected Gauss-Newton with
backtracking, its step written in SX, its loop in C (``slipopt_deadbeat.c``).

One iteration from ``z`` (clipped into its box ``[lbz, ubz]``): the residual ``r`` and its
Jacobian ``J``; the bounds whose gradient ``J' r`` pushes outwards are held (projected Newton);
the step ``dz = -(J'J + mu diag(J'J))^-1 J' r`` on the others (with more controls than
conditions, the least-norm step ``-J' (J J' + mu)^-1 r``); the largest of the steps
``1, 1/2, ..., 1/256`` that lowers ``|r|^2 / 2`` after clipping is taken, else none. It converges
quadratically to a zero residual and to the bound-constrained least-squares minimum otherwise.
A row stops when the relative step or the cost is below its tolerance. Without a compiler the
same Functions run in CasADi's virtual machine (``gn_iterate``).

The compiled library of one problem holds the generated Functions and the C driver
(``slipopt.control.c_solver``): Gauss-Newton over rows for the Python controllers, whole
deadbeat solves over rows for ``deadbeat_batch``; ``slipopt codegen`` writes the same files for
robots.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from ..jit import compiled, rows_driver, run_rows
from ..layouts import APEX, CONTROL
from .c_solver import GN_INFO, SOLVE_INFO, GuideParts, SolverConfig, write_solver
from .judge import STATIONARY, TOL
from .nlp import NLP
from .problem import Problem

__all__ = ["gn_parts", "gn_iterate", "gn_functions", "solver_config", "GaussNewton", "Guide",
           "stationarity", "STEP_TOL", "COST_TOL", "EXACT_COST_TOL", "MAX_ITER", "ALPHAS",
           "NO_DECREASE", "cost_tol", "least_effort_solver"]

#: stop when no control moved by more than this share of its range
STEP_TOL = 1e-15
#: or when the cost |r|^2 / 2 is below this: a residual of 1e-12, three decades inside TOL (a
#: picometre; from 1e-13 it saved one Jacobian in three on the cold momentum_vs solve)
COST_TOL = 0.5 * 1e-12**2
#: the exact problem's: a residual of 1e-11, what its RK8 integration resolves (``EXACT_STEPS``),
#: a hundredth of TOL: the iterations after it only shuffle digits below the integration's
#: error, at 80 us a Jacobian in C
EXACT_COST_TOL = 0.5 * 1e-11**2
#: iterations at most
MAX_ITER = 40
#: the step lengths tried, longest first
ALPHAS = tuple(0.5**i for i in range(9))
#: no step is tried when the linearised residual promises a decrease of the cost below this
#: share of it (a few roundings of a double): the point is a least-squares minimum already
NO_DECREASE = 1e-15
# Levenberg-Marquardt damping: only against a singular J'J
_MU = 1e-12


def _update(n: int, m: int, name: str = "gn_update") -> ca.Function:
    """The projected Gauss-Newton step at ``z`` in ``[lb, ub]`` from the residual ``r`` (``m``)
    and its Jacobian ``J`` (``m x n``): ``(dz, projected gradient norm, held)``."""
    z, lb, ub = (ca.SX.sym(s, n) for s in ("z", "lb", "ub"))
    r, J = ca.SX.sym("r", m), ca.SX.sym("J", m, n)
    span = ca.fmax(ub - lb, 1e-300)
    grad = ca.mtimes(J.T, r)
    H = ca.mtimes(J.T, J)
    eps = 1e-12 * span
    held = ca.logic_or(ca.logic_and(z <= lb + eps, grad > 0), ca.logic_and(z >= ub - eps, grad < 0))
    free = 1 - held
    D = ca.diag(free)
    if m >= n:  # normal equations on the free controls
        Hf = ca.mtimes(ca.mtimes(D, H), D) + ca.diag(held) + _MU * ca.diag(free * (ca.diag(H) + 1e-30))
        dz = -ca.solve(Hf, free * grad)
    else:  # more controls than conditions (the free mode): the least-norm step, in units of
        # each control's range (so that no control is preferred for its units)
        S = ca.diag(span)
        Jf = ca.mtimes(ca.mtimes(J, D), S)
        JJ = ca.mtimes(Jf, Jf.T)
        JJ = JJ + (_MU * ca.trace(JJ) / m + 1e-300) * ca.SX.eye(m)
        dz = -ca.mtimes(S, ca.mtimes(Jf.T, ca.solve(JJ, r)))
    return ca.Function(name, [z, lb, ub, r, J], [dz, ca.norm_inf(free * grad), held],
                       ["z", "lb", "ub", "r", "J"], ["dz", "pgrad", "held"], {"cse": True})


def stationarity(r, J, held):
    """How far ``z`` is from a least-squares minimum, free of units and of the residual's size:
    the largest cosine, over the controls not held on a bound, between the residual ``r`` and
    the control's column of ``J`` (``|J_i' r| / (|J_i| |r|)``). At a minimum every free column
    is orthogonal to ``r`` (0); short of one the cosine stays finite however small ``r`` is (an
    absolute gradient ``J' r`` is small near any small residual, converged or not)."""
    cols = ca.sqrt(ca.sum1(J * J)).T
    grad = ca.mtimes(J.T, r)
    return ca.mmax((1 - held) * ca.fabs(grad) / (cols * ca.norm_2(r) + 1e-300))


def gn_parts(problem: Problem, name: str) -> dict:
    """The Functions the C driver (``slipopt_deadbeat.c``) calls, by its names for them:

    ``box(p, ulo, uhi) -> (lbz, ubz)``, ``r(z, p) -> r``, ``rj(z, p) -> (r, J)``,
    ``update(z, lb, ub, r, J) -> (dz, pgrad, held)`` (``_update``), ``eval(z, p, ulo, uhi)``
    (the status of a solution: the control, the prediction, the residuals, the bounds held) and
    ``cost(z, p, ulo, uhi) -> (target_rnorm, rnorm, valid, x_toe)`` (no Jacobian: the grid of
    starting points and the order of foothold candidates). ``eval`` and ``cost`` clip ``z`` into
    its box, as the solver's iterates are."""
    n = problem.z.numel()
    ins = [problem.z, problem.p, problem.ulo, problem.uhi]
    res = problem.residual
    # every output dense: the C driver and the row drivers read plain column-major arrays (a
    # structural zero of the Jacobian would otherwise shift the entries after it)
    D = ca.densify
    R = ca.Function(f"{name}_r", ins[:2], [D(res)], ["z", "p"], ["r"], {"cse": True})
    RJ = ca.Function(f"{name}_rj", ins[:2], [D(res), D(ca.jacobian(res, problem.z))], ["z", "p"],
                     ["r", "J"], {"cse": True})
    box = ca.Function(f"{name}_box", [problem.p, problem.ulo, problem.uhi], [D(problem.lbz), D(problem.ubz)],
                      ["p", "ulo", "uhi"], ["lbz", "ubz"])
    cons = problem.constraints
    zero = 0 * problem.z[0]
    g = ca.vertcat(*[c for c, _, _ in cons]) if cons else zero
    g_lo = ca.vertcat(*[lo for _, lo, _ in cons]) if cons else -ca.inf + zero
    g_hi = ca.vertcat(*[hi for _, _, hi in cons]) if cons else ca.inf + zero
    said = dict(u=problem.u, apex_next=problem.apex_next, x_toe=problem.x_toe, valid=problem.valid,
                g=g, g_lo=g_lo, g_hi=g_hi, **problem.extra)
    model_fn = ca.Function(f"{name}_model", ins, list(said.values()), ["z", "p", "ulo", "uhi"],
                           list(said))
    U = _update(n, res.numel(), f"{name}_update")

    z, p = ca.MX.sym("z", n), ca.MX.sym("p", problem.p.numel())
    ulo, uhi = ca.MX.sym("ulo", problem.ulo.numel()), ca.MX.sym("uhi", problem.uhi.numel())
    lb, ub = box(p, ulo, uhi)
    span = ca.fmax(ub - lb, 1e-300)
    zc = ca.fmin(ca.fmax(z, lb), ub)
    r0, J0 = RJ(zc, p)
    _, _, held = U(zc, lb, ub, r0, J0)
    # the status of a solution, at the clipped point as the solver's iterates are
    at_bound = ca.logic_or(zc <= lb + 1e-9 * span, zc >= ub - 1e-9 * span)
    model = model_fn(zc, p, ulo, uhi)
    outs = dict(zip(said, model, strict=True), rnorm=ca.norm_2(r0), target_rnorm=ca.norm_2(r0[:problem.target_rows]),
                stationarity=stationarity(r0, J0, held), n_held=ca.sum1(held),
                n_at_bound=ca.sum1(at_bound), lbz=lb, ubz=ub)
    evaluate = ca.Function(f"{name}_eval", [z, p, ulo, uhi], [D(v) for v in outs.values()],
                           ["z", "p", "ulo", "uhi"], list(outs))
    # the model's outputs and the residual from one graph: the exact problem's stance is then
    # integrated once for both
    both = ca.Function(f"{name}_both", ins, list(said.values()) + [D(res)], ["z", "p", "ulo", "uhi"],
                       list(said) + ["r"])
    *model_l, rc = both(zc, p, ulo, uhi)
    # the same outputs without the Jacobian (stationarity and the bounds held are NaN): all a
    # reached target's status needs, at a fraction of the exact problem's cost
    nan = ca.DM.nan()
    light = dict(outs, **dict(zip(said, model_l, strict=True)), rnorm=ca.norm_2(rc),
                 target_rnorm=ca.norm_2(rc[:problem.target_rows]), stationarity=nan, n_held=nan)
    evaluate_light = ca.Function(f"{name}_eval_light", [z, p, ulo, uhi], [D(v) for v in light.values()],
                                 ["z", "p", "ulo", "uhi"], list(light))
    cost = ca.Function(f"{name}_cost", [z, p, ulo, uhi],
                       [D(v) for v in (ca.norm_2(rc[:problem.target_rows]), ca.norm_2(rc), model_l[3], model_l[2])],
                       ["z", "p", "ulo", "uhi"], ["target_rnorm", "rnorm", "valid", "x_toe"])
    if isinstance(problem.z, ca.SX):  # a map: one SX graph each, the map evaluated once in it
        evaluate, cost, evaluate_light = _fused(evaluate), _fused(cost), _fused(evaluate_light)
    return dict(box=box, r=R, rj=RJ, update=U, eval=evaluate, cost=cost, eval_light=evaluate_light)


def _fused(f: ca.Function) -> ca.Function:
    """``f`` (a composition of SX Functions) as one SX Function with common subexpressions
    merged: the calls that each evaluate the map at the same point share one evaluation."""
    e = f.expand()
    ins = e.sx_in()
    return ca.Function(f.name(), ins, e.call(ins), f.name_in(), f.name_out(), {"cse": True})


def gn_iterate(parts: dict, name: str) -> ca.Function:
    """One iteration ``(z, p, ulo, uhi) -> (z_next, cost, step, grad)`` as one Function of the
    parts: the C driver's loop body, for CasADi's virtual machine (no compiler). The longest
    step that lowers the cost wins, as in C."""
    R, RJ, box, U = parts["r"], parts["rj"], parts["box"], parts["update"]
    z, p = ca.MX.sym("z", R.size1_in(0)), ca.MX.sym("p", R.size1_in(1))
    ulo, uhi = ca.MX.sym("ulo", box.size1_in(1)), ca.MX.sym("uhi", box.size1_in(2))
    lb, ub = box(p, ulo, uhi)
    span = ca.fmax(ub - lb, 1e-300)
    zc = ca.fmin(ca.fmax(z, lb), ub)
    r0, J0 = RJ(zc, p)
    dz, pgrad, _ = U(zc, lb, ub, r0, J0)
    c0 = 0.5 * ca.sumsqr(r0)
    # the decrease the linearised residual promises; below the cost's rounding no step is tried
    jd = ca.mtimes(J0, dz)
    pred = -ca.dot(r0, jd) - 0.5 * ca.sumsqr(jd)
    worth = pred > NO_DECREASE * c0
    z_new, c_new = zc, c0
    for a in reversed(ALPHAS):
        zt = ca.fmin(ca.fmax(zc + a * dz, lb), ub)
        ct = 0.5 * ca.sumsqr(R(zt, p))
        better = ca.logic_and(worth, ct < c0)
        z_new, c_new = ca.if_else(better, zt, z_new), ca.if_else(better, ct, c_new)
    step = ca.mmax(ca.fabs(z_new - zc) / span)
    return ca.Function(f"{name}_iter", [z, p, ulo, uhi], [z_new, c_new, step, pgrad],
                       ["z", "p", "ulo", "uhi"], ["z_next", "cost", "step", "grad"])


def gn_functions(problem: Problem, name: str):
    """``(iterate, evaluate, cost)`` of ``problem`` (``gn_iterate``, ``gn_parts``)."""
    parts = gn_parts(problem, name)
    return gn_iterate(parts, name), parts["eval"], parts["cost"]


def least_effort_solver(problem: Problem, name: str) -> ca.Function:
    """The free mode's least effort on ``problem`` as one generated Function: ``sqpmethod`` with
    ``qrqp`` (``NLP.solve_function``), libm only, for the C driver to finish a solve with."""
    return NLP(problem, problem.consistent, name).solve_function("sqpmethod", f"{name}_nlp")


def cost_tol(exact: bool) -> float:
    """Where Gauss-Newton stops on the cost: ``EXACT_COST_TOL`` on the exact problem, else
    ``COST_TOL``."""
    return EXACT_COST_TOL if exact else COST_TOL


def solver_config(problem: Problem, **defaults) -> SolverConfig:
    """The C driver's configuration for ``problem`` with this module's constants;
    ``defaults`` are the standalone code's ``params``, ``bounds`` and ``k_nom``."""
    return SolverConfig(problem.mode, problem.consistent, problem.target_rows, TOL, STATIONARY,
                        MAX_ITER, STEP_TOL, cost_tol(problem.exact), len(ALPHAS), NO_DECREASE,
                        exact=problem.exact, **defaults)


@dataclass(frozen=True)
class Guide:
    """A cheaper problem whose solution starts a deadbeat problem's cold solve in C (its driver
    is ``slipopt_deadbeat.c`` compiled again with its own configuration, ``c_solver.write_solver``):
    ``name`` the prefix of its names, ``key`` what identifies its definition (in the cache key
    of the library that holds it), ``build`` its ``Problem`` (called only when C is written),
    ``guide`` its own guide; ``full``: the guide's whole solve is used (the exact problem's
    guide), the free mode's least effort included. ``control.guides`` says which problem guides
    which."""

    name: str
    key: tuple
    build: Callable[[], Problem]
    guide: Guide | None = None
    full: bool = False

    def chain(self) -> tuple:
        """The keys of this guide and of the guides below it."""
        return (self.key, self.full) + (self.guide.chain() if self.guide is not None else ())

    def parts(self) -> GuideParts:
        """The generated Functions and configuration of the chain, for ``write_solver``."""
        problem = self.build()
        fns = gn_parts(problem, self.name)
        if self.full and problem.mode.least_effort:
            fns["nlp"] = least_effort_solver(problem, self.name)
        return GuideParts(self.name, fns, solver_config(problem),
                          None if self.guide is None else self.guide.parts())


_VP = ctypes.c_void_p


def _outputs(names, rows, n: int):
    """Room for ``n`` rows of outputs of ``rows`` rows each, in one buffer (each output its own
    block): ``({name: (n, rows) view}, C array of the blocks' addresses)``. A numpy array's
    address costs a microsecond to fetch, and this is on every solve's path."""
    ends = np.cumsum([0] + [n * r for r in rows])
    buf = np.empty(int(ends[-1]))
    base = buf.ctypes.data
    views = {k: buf[a:b].reshape(n, r) for k, a, b, r in zip(names, ends[:-1], ends[1:], rows, strict=True)}
    return views, (_VP * len(rows))(*[base + 8 * int(a) for a in ends[:-1]])


def _n_rows(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` (rows of one problem each) as ``n`` C-contiguous rows: one row repeated."""
    if a.shape[0] != n:
        a = np.repeat(a, n, axis=0)
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


class GaussNewton:
    """The compiled Gauss-Newton solver of one problem: ``solve`` many rows at once, and whole
    deadbeat solves over rows (``solve_deadbeat``).

    ``build()`` returns the ``Problem``; it is called only when the library is compiled (or
    without a compiler). ``options`` name the problem in the cache key; ``guide`` the cheaper
    problem compiled beside it, whose solution starts the driver's cold solve (``Guide``);
    ``module`` the module ``build`` runs in and ``what`` what it is (``jit.compiled``);
    ``exact``: the exact model's problem (``cost_tol``).
    """

    def __init__(self, name: str, options: tuple, build, module: str, guide: Guide | None = None,
                 exact: bool = False, what: str | None = None):
        self.name, self._build = name, build
        self.cost_tol = cost_tol(exact)
        self._funcs: tuple | None = None
        self._parts: dict | None = None
        self._problem: Problem | None = None

        def write(folder: Path) -> dict:
            parts = dict(self.parts)
            if self.problem.mode.least_effort and isinstance(self.problem.z, ca.SX):
                # a map's free mode: the driver finishes with the least effort by the generated
                # sqpmethod, as slipopt codegen's code does
                parts["nlp"] = least_effort_solver(self.problem, name)
            ev, co, evl = parts["eval"], parts["cost"], parts["eval_light"]
            sources = write_solver(folder, parts, solver_config(self.problem), f"{name}.c",
                                   rows_driver(ev) + rows_driver(co) + rows_driver(evl),
                                   None if guide is None else guide.parts())
            return {"sources": sources, "ev": ev.name(), "co": co.name(), "evl": evl.name(),
                    "least_effort": "nlp" in parts, "nz": ev.size1_in(0),
                    "name_out": list(ev.name_out()),
                    "rows_out": [ev.size1_out(i) for i in range(ev.n_out())]}

        self.lib = compiled(name, options + (("guides",) + guide.chain() if guide else ()), write, module, what)
        if self.lib is not None:
            meta = self.lib.meta
            self.nz, self.name_out, self.rows_out = meta["nz"], meta["name_out"], meta["rows_out"]
            fn = self.lib.dll.slipopt_db_gn_rows
            fn.restype = ctypes.c_int
            fn.argtypes = [_VP] * 6 + [ctypes.c_longlong, ctypes.c_double, ctypes.c_double,
                                       ctypes.c_longlong, ctypes.c_longlong]
            self._solve_c = fn
            fn = self.lib.dll.slipopt_db_solve_rows
            fn.restype = ctypes.c_int
            fn.argtypes = [_VP] * 8 + [ctypes.c_longlong, ctypes.c_longlong]
            self._deadbeat_c = fn
            fn = self.lib.dll.slipopt_db_solve_one
            fn.restype = ctypes.c_int
            fn.argtypes = [_VP] * 4 + [ctypes.c_longlong, _VP, _VP, ctypes.POINTER(_VP)]
            self._task_c = fn
            rank = getattr(self.lib.dll, "slipopt_db_rank", None)  # none on the exact problem
            if rank is not None:
                rank.restype = ctypes.c_int
                rank.argtypes = [_VP] * 4 + [ctypes.c_longlong, _VP]
            self._rank_c = rank
            self._eval_c, self._cost_c, self._light_c = (self._rows(meta[k]) for k in ("ev", "co", "evl"))
        else:
            ev = self.parts["eval"]
            self.nz, self.name_out = ev.size1_in(0), list(ev.name_out())
            self.rows_out = [ev.size1_out(i) for i in range(ev.n_out())]

    def _rows(self, fname):
        fn = getattr(self.lib.dll, fname + "_rows")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.POINTER(_VP), ctypes.POINTER(ctypes.c_longlong),
                       ctypes.POINTER(_VP), ctypes.POINTER(ctypes.c_longlong),
                       ctypes.c_longlong, ctypes.c_longlong]
        return fn

    @property
    def problem(self) -> Problem:
        if self._problem is None:
            self._problem = self._build()
        return self._problem

    @property
    def parts(self) -> dict:
        """The Functions of ``gn_parts`` (built on first use)."""
        if self._parts is None:
            self._parts = gn_parts(self.problem, self.name)
        return self._parts

    @property
    def functions(self):
        """``(iterate, evaluate, cost, light evaluation)`` (``gn_functions``, ``gn_parts``)."""
        if self._funcs is None:
            self._funcs = (gn_iterate(self.parts, self.name), self.parts["eval"], self.parts["cost"],
                           self.parts["eval_light"])
        return self._funcs

    @cached_property
    def compiled(self) -> bool:
        return self.lib is not None

    @property
    def least_effort(self) -> bool:
        """Whether the compiled driver ends a cold solve with the generated sqpmethod (a map's
        free mode, ``solve_cold``)."""
        return self.lib is not None and bool(self.lib.meta.get("least_effort"))

    def solve(self, z0, p, ulo, uhi, max_iter: int = MAX_ITER):
        """Solve ``n`` problems from their starting points: returns ``(z, iterations, cost)``."""
        ins = [np.atleast_2d(np.asarray(a, dtype=float)) for a in (z0, p, ulo, uhi)]
        n = max(a.shape[0] for a in ins)
        z0, p, ulo, uhi = (_n_rows(a, n) for a in ins)
        z, info = np.empty((n, self.nz)), np.empty((n, GN_INFO.size))
        if self.lib is None:
            return self._solve_vm(z0, p, ulo, uhi, max_iter)
        ptrs = [a.ctypes.data for a in (z0, p, ulo, uhi, z, info)]
        tol = self.cost_tol
        run_rows(lambda i0, i1: self._solve_c(*ptrs, max_iter, STEP_TOL, tol, i0, i1), n,
                 self.name)
        return z, info[:, GN_INFO.iterations].astype(int), info[:, GN_INFO.cost]

    def _solve_vm(self, z0, p, ulo, uhi, max_iter):
        it = self.functions[0]
        n = z0.shape[0]
        z, iters, costs = z0.copy(), np.zeros(n, dtype=int), np.zeros(n)
        for i in range(n):
            for k in range(max_iter):
                zn, c, s, _ = it(z[i], p[i], ulo[i], uhi[i])
                z[i] = np.asarray(zn).ravel()
                iters[i], costs[i] = k + 1, float(c)
                if float(s) <= STEP_TOL or float(c) <= self.cost_tol:
                    break
        return z, iters, costs

    def evaluate(self, z, p, ulo, uhi, light: bool = False) -> dict:
        """The evaluation outputs (``gn_functions``) of ``n`` solutions, one array each;
        ``light``: without the Jacobian (``stationarity`` and ``n_held`` NaN)."""
        if light:
            return self._call(3, self._light_c if self.lib is not None else None, self.name_out,
                              self.rows_out, z, p, ulo, uhi)
        return self._call(1, self._eval_c if self.lib is not None else None, self.name_out,
                          self.rows_out, z, p, ulo, uhi)

    def cost(self, z, p, ulo, uhi) -> dict:
        """``target_rnorm``, ``rnorm``, ``valid`` and ``x_toe`` of ``n`` points (no Jacobian)."""
        return self._call(2, self._cost_c if self.lib is not None else None,
                          ["target_rnorm", "rnorm", "valid", "x_toe"], [1, 1, 1, 1], z, p, ulo, uhi)

    def _call(self, which, c_fn, names, rows, *inputs) -> dict:
        ins = [np.atleast_2d(np.asarray(a, dtype=float)) for a in inputs]
        n = max(a.shape[0] for a in ins)
        outs, out_p = _outputs(names, rows, n)
        if c_fn is None:
            ins = [_n_rows(a, n) for a in ins]
            f = self.functions[which]
            for i in range(n):
                res = f(*[a[i] for a in ins])
                res = res if isinstance(res, (list, tuple)) else [res]
                for o, v in zip(outs.values(), res, strict=True):
                    o[i] = np.asarray(v).ravel()
        else:
            # a one-row input is shared by every row (stride 0), not repeated: the call costs
            # more in Python than in C, and this is on every solve's path
            ins = [a if a.flags.c_contiguous else np.ascontiguousarray(a) for a in ins]
            in_p = (_VP * 4)(*[a.ctypes.data for a in ins])
            in_s = (ctypes.c_longlong * 4)(*[a.shape[1] if a.shape[0] == n else 0 for a in ins])
            out_s = self._out_strides[which]
            run_rows(lambda i0, i1: c_fn(in_p, in_s, out_p, out_s, i0, i1), n, self.name)
        return outs

    @cached_property
    def _out_strides(self) -> dict:
        full = (ctypes.c_longlong * len(self.rows_out))(*self.rows_out)
        return {1: full, 2: (ctypes.c_longlong * 4)(1, 1, 1, 1), 3: full}

    def solve_deadbeat(self, apex, target, k, setup: np.ndarray, start=None):
        """``n`` deadbeat solves on flat ground by the C driver (``slipopt_db_solve``):
        ``apex``, ``target`` ``(n, 3)``, ``k`` ``(n,)``, ``setup`` the packed
        ``slipopt_db_setup`` (``SETUP`` layout); ``start`` ``(n, nz)`` warm starts of the free
        variables (a row with NaN: cold) or None. Returns ``(u (n, 5), apex_next (n, 3),
        residual (n,), status (n,) int, iterations (n,) int)``."""
        apex, target = (np.ascontiguousarray(a, dtype=float).reshape(-1, APEX.size)
                        for a in (apex, target))
        n = apex.shape[0]
        k = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=float), (n,)))
        setup = np.ascontiguousarray(setup, dtype=float)
        u, nxt = np.empty((n, CONTROL.size)), np.empty((n, APEX.size))
        info = np.empty((n, SOLVE_INFO.size))
        if start is not None:
            start = np.ascontiguousarray(start, dtype=float).reshape(n, self.nz)
        ptrs = [a.ctypes.data for a in (setup, apex, target, k)] + [
            None if start is None else start.ctypes.data] + [a.ctypes.data for a in (u, nxt, info)]
        run_rows(lambda i0, i1: self._deadbeat_c(*ptrs, i0, i1), n, self.name)
        si = SOLVE_INFO.columns(info)
        return u, nxt, si["residual"], si["status"].astype(int), si["iterations"].astype(int)

    def solve_cold(self, p, toe, ulo, uhi, consistent: bool) -> tuple[np.ndarray, dict, dict]:
        """One whole deadbeat solve of the parameters ``p`` (``DB_PARAM``) by the C driver,
        cold (``slipopt_db_solve``: the grid, Gauss-Newton from its best starts in turn, the
        second opinion off the bounds; in the free mode then the generated sqpmethod), with
        the toe kept in ``toe`` [m]; needs the compiled library. Returns ``(z, info,
        evaluation)``: ``info`` the ``SOLVE_INFO`` fields (the status code indexes
        ``judge.STATUSES``), the evaluation ``evaluate`` at ``z`` (from the same call)."""
        p, ulo, uhi, toe = (np.ascontiguousarray(a, dtype=float) for a in (p, ulo, uhi, toe))
        z, info = np.empty(self.nz), np.empty(SOLVE_INFO.size)
        ev, out_p = _outputs(self.name_out, self.rows_out, 1)
        flag = self._task_c(p.ctypes.data, ulo.ctypes.data, uhi.ctypes.data, toe.ctypes.data,
                            int(consistent), z.ctypes.data, info.ctypes.data, out_p)
        if flag:
            raise RuntimeError(f"{self.name}: the C driver's solve failed in generated code (flag {flag})")
        return z, {k: int(v) if k != "residual" else float(v) for k, v in SOLVE_INFO.unpack(info).items()}, ev

    def rank(self, p, toe, ulo, uhi) -> np.ndarray:
        """The promise of each foothold candidate (``slipopt_db_rank``): for each row of ``p``
        (``DB_PARAM``, one per candidate) with the toe kept in the row of ``toe`` [m], the
        target residual of its grid's best point if that point is valid with the toe inside,
        else inf. Needs the compiled library."""
        p, toe = (np.ascontiguousarray(np.atleast_2d(a), dtype=float) for a in (p, toe))
        ulo, uhi = (np.ascontiguousarray(a, dtype=float) for a in (ulo, uhi))
        score = np.empty(p.shape[0])
        if self._rank_c is None:
            raise ValueError(f"{self.name}: the exact problem has no grid to rank candidates by "
                             "(its guide map ranks them)")
        if self._rank_c(p.ctypes.data, ulo.ctypes.data, uhi.ctypes.data, toe.ctypes.data,
                        p.shape[0], score.ctypes.data):
            raise RuntimeError(f"{self.name}: ranking the candidates failed in generated code")
        return score
