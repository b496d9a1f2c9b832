"""slipopt's fixed-iteration solver of a deadbeat problem: projected Gauss-Newton with
backtracking, written in SX, compiled to C and looped over rows by a small C driver.

One iteration from ``z`` (clipped into its box ``[lbz, ubz]``): the residual ``r`` and its
Jacobian ``J``; the bounds whose gradient ``J' r`` pushes outwards are held (projected Newton);
the step ``dz = -(J'J + mu diag(J'J))^-1 J' r`` on the others (with more controls than
conditions, the least-norm step ``-J' (J J' + mu)^-1 r``); the largest of the steps
``1, 1/2, ..., 1/256`` that lowers ``|r|^2 / 2`` after clipping is taken, else none. It converges
quadratically to a zero residual and to the bound-constrained least-squares minimum otherwise.
The C driver stops a row when the relative step or the cost is below its tolerance. Without a
compiler the same Functions run in CasADi's virtual machine.

The same functions are what ``slipopt codegen`` writes for robots, and what ``deadbeat_batch``
maps over many problems.
"""

from __future__ import annotations

import ctypes
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from ..jit import _ROWS_DRIVER, compiled, run_rows, write_function
from .problem import Problem

__all__ = ["gn_functions", "GaussNewton", "STEP_TOL", "COST_TOL", "MAX_ITER", "ALPHAS"]

#: stop when no control moved by more than this share of its range
STEP_TOL = 1e-15
#: or when the cost |r|^2 / 2 is below this
COST_TOL = 1e-30
#: iterations at most
MAX_ITER = 40
#: the step lengths tried, longest first
ALPHAS = tuple(0.5**i for i in range(9))
# Levenberg-Marquardt damping: only against a singular J'J
_MU = 1e-12


def _update(n: int, m: int) -> ca.Function:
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
    return ca.Function("gn_update", [z, lb, ub, r, J], [dz, ca.norm_inf(free * grad), held],
                       ["z", "lb", "ub", "r", "J"], ["dz", "pgrad", "held"], {"cse": True})


def gn_functions(problem: Problem, name: str):
    """``(iterate, evaluate, cost)``: one iteration ``(z, p, ulo, uhi) -> (z_next, cost, step,
    grad)``, the evaluation of a solution for its status, and the residual alone (for the
    grid of starting points and the order of foothold candidates). All are MX compositions of the
    problem's own Functions (its residual, Jacobian and box), so the generated C holds each of
    them once, however large the problem."""
    n, m = problem.z.numel(), problem.residual.numel()
    ins = [problem.z, problem.p, problem.ulo, problem.uhi]
    R = ca.Function(f"{name}_r", ins[:2], [problem.residual])
    box = ca.Function(f"{name}_box", [problem.p, problem.ulo, problem.uhi], [problem.lbz, problem.ubz])
    g = ca.vertcat(*[c for c, _, _ in problem.constraints]) if problem.constraints else 0 * problem.z[0]
    g_lo = ca.vertcat(*[lo for _, lo, _ in problem.constraints]) if problem.constraints else -ca.inf + 0 * problem.z[0]
    g_hi = ca.vertcat(*[hi for _, _, hi in problem.constraints]) if problem.constraints else ca.inf + 0 * problem.z[0]
    said = dict(u=problem.u, apex_next=problem.apex_next, x_toe=problem.x_toe, valid=problem.valid,
                g=g, g_lo=g_lo, g_hi=g_hi, **problem.extra)
    O = ca.Function(f"{name}_model", ins, list(said.values()), ["z", "p", "ulo", "uhi"], list(said))
    U = _update(n, m)

    z, p = ca.MX.sym("z", n), ca.MX.sym("p", problem.p.numel())
    ulo, uhi = ca.MX.sym("ulo", problem.ulo.numel()), ca.MX.sym("uhi", problem.uhi.numel())
    zs = ca.MX.sym("zs", n)
    RJ = ca.Function(f"{name}_rj", [zs, p], [R(zs, p), ca.jacobian(R(zs, p), zs)])
    lb, ub = box(p, ulo, uhi)
    span = ca.fmax(ub - lb, 1e-300)
    zc = ca.fmin(ca.fmax(z, lb), ub)
    r0, J0 = RJ(zc, p)
    dz, pgrad, held = U(zc, lb, ub, r0, J0)
    c0 = 0.5 * ca.sumsqr(r0)
    z_new, c_new = zc, c0
    for a in reversed(ALPHAS):  # the longest step that lowers the cost wins
        zt = ca.fmin(ca.fmax(zc + a * dz, lb), ub)
        ct = 0.5 * ca.sumsqr(R(zt, p))
        better = ct < c0
        z_new, c_new = ca.if_else(better, zt, z_new), ca.if_else(better, ct, c_new)
    step = ca.mmax(ca.fabs(z_new - zc) / span)
    iterate = ca.Function(f"{name}_iter", [z, p, ulo, uhi], [z_new, c_new, step, pgrad],
                          ["z", "p", "ulo", "uhi"], ["z_next", "cost", "step", "grad"])

    # the status of a solution, at the clipped point as the solver's iterates are
    at_bound = ca.logic_or(zc <= lb + 1e-9 * span, zc >= ub - 1e-9 * span)
    model = O(zc, p, ulo, uhi)
    outs = dict(zip(said, model), rnorm=ca.norm_2(r0), target_rnorm=ca.norm_2(r0[:problem.target_rows]),
                pgrad=pgrad, n_held=ca.sum1(held), n_at_bound=ca.sum1(at_bound), lbz=lb, ubz=ub)
    evaluate = ca.Function(f"{name}_eval", [z, p, ulo, uhi], list(outs.values()),
                           ["z", "p", "ulo", "uhi"], list(outs))
    cost = ca.Function(f"{name}_cost", [z, p, ulo, uhi],
                       [ca.norm_2(R(zc, p)[:problem.target_rows]), ca.norm_2(R(zc, p)), model[3],
                        model[2]],
                       ["z", "p", "ulo", "uhi"], ["target_rnorm", "rnorm", "valid", "x_toe"])
    return iterate, evaluate, cost


_GN_DRIVER = r"""
/* Gauss-Newton on rows i0 <= i < i1: z0, p, ulo, uhi row by row; z_out and info = (iterations,
   cost) row by row. */
CASADI_SYMBOL_EXPORT int {it}_solve_rows(const casadi_real* z0, const casadi_real* p,
    const casadi_real* ulo, const casadi_real* uhi, casadi_real* z_out, casadi_real* info,
    long long max_iter, double step_tol, double cost_tol, long long i0, long long i1) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  {it}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (sz_arg < 4) sz_arg = 4;
  if (sz_res < 4) sz_res = 4;
  const casadi_real** arg = malloc(sizeof(casadi_real*) * sz_arg);
  casadi_real** res = malloc(sizeof(casadi_real*) * sz_res);
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  int flag = (!arg || !res || !iw || !w) ? 2 : 0;
  for (long long i = i0; i < i1 && !flag; ++i) {{
    casadi_real z[{nz}], zn[{nz}], cost = 0, step = 0, grad = 0;
    long long it = 0;
    for (int j = 0; j < {nz}; ++j) z[j] = z0[i * {nz} + j];
    while (it < max_iter) {{
      arg[0] = z; arg[1] = p + i * {np}; arg[2] = ulo + i * {nu}; arg[3] = uhi + i * {nu};
      res[0] = zn; res[1] = &cost; res[2] = &step; res[3] = &grad;
      if ({it}(arg, res, iw, w, 0)) {{ flag = 1; break; }}
      ++it;
      for (int j = 0; j < {nz}; ++j) z[j] = zn[j];
      if (step <= step_tol || cost <= cost_tol) break;
    }}
    for (int j = 0; j < {nz}; ++j) z_out[i * {nz} + j] = z[j];
    info[2 * i] = (casadi_real) it;
    info[2 * i + 1] = cost;
  }}
  free(arg); free(res); free(iw); free(w);
  return flag;
}}
"""

_VP = ctypes.c_void_p


def _n_rows(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` (rows of one problem each) as ``n`` C-contiguous rows: one row repeated."""
    if a.shape[0] != n:
        a = np.repeat(a, n, axis=0)
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


class GaussNewton:
    """The compiled Gauss-Newton solver of one problem: ``solve`` many rows at once.

    ``build()`` returns the ``Problem``; it is called only when the library is compiled (or
    without a compiler). ``options`` name the problem in the cache key.
    """

    def __init__(self, name: str, options: tuple, build):
        self.name, self._build = name, build
        self._funcs = None

        def write(folder: Path) -> dict:
            it, ev, co = self.functions
            drv = _GN_DRIVER.format(it=it.name(), nz=it.size1_in(0), np=it.size1_in(1),
                                    nu=it.size1_in(2))
            for f in (ev, co):
                drv += _ROWS_DRIVER.format(f=f.name(), n_in=f.n_in(), n_out=f.n_out())
            write_function([it, ev, co], folder, f"{name}.c", drv)
            return {"sources": [f"{name}.c"], "it": it.name(), "ev": ev.name(), "co": co.name(),
                    "nz": it.size1_in(0), "name_out": list(ev.name_out()),
                    "rows_out": [ev.size1_out(i) for i in range(ev.n_out())]}

        self.lib = compiled(name, options, write)
        if self.lib is not None:
            meta = self.lib.meta
            self.nz, self.name_out, self.rows_out = meta["nz"], meta["name_out"], meta["rows_out"]
            fn = getattr(self.lib.dll, meta["it"] + "_solve_rows")
            fn.restype = ctypes.c_int
            fn.argtypes = [_VP] * 6 + [ctypes.c_longlong, ctypes.c_double, ctypes.c_double,
                                       ctypes.c_longlong, ctypes.c_longlong]
            self._solve_c = fn
            self._eval_c, self._cost_c = (self._rows(meta[k]) for k in ("ev", "co"))
        else:
            it, ev, _ = self.functions
            self.nz, self.name_out = it.size1_in(0), list(ev.name_out())
            self.rows_out = [ev.size1_out(i) for i in range(ev.n_out())]

    def _rows(self, fname):
        fn = getattr(self.lib.dll, fname + "_rows")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.POINTER(_VP), ctypes.POINTER(ctypes.c_longlong),
                       ctypes.POINTER(_VP), ctypes.POINTER(ctypes.c_longlong),
                       ctypes.c_longlong, ctypes.c_longlong]
        return fn

    @property
    def functions(self):
        if self._funcs is None:
            self._funcs = gn_functions(self._build(), self.name)
        return self._funcs

    @cached_property
    def compiled(self) -> bool:
        return self.lib is not None

    def solve(self, z0, p, ulo, uhi, max_iter: int = MAX_ITER):
        """Solve ``n`` problems from their starting points: returns ``(z, iterations, cost)``."""
        ins = [np.atleast_2d(np.asarray(a, dtype=float)) for a in (z0, p, ulo, uhi)]
        n = max(a.shape[0] for a in ins)
        z0, p, ulo, uhi = (_n_rows(a, n) for a in ins)
        z, info = np.empty((n, self.nz)), np.empty((n, 2))
        if self.lib is None:
            return self._solve_vm(z0, p, ulo, uhi, max_iter)
        ptrs = [a.ctypes.data for a in (z0, p, ulo, uhi, z, info)]
        run_rows(lambda i0, i1: self._solve_c(*ptrs, max_iter, STEP_TOL, COST_TOL, i0, i1), n,
                 self.name)
        return z, info[:, 0].astype(int), info[:, 1]

    def _solve_vm(self, z0, p, ulo, uhi, max_iter):
        it = self.functions[0]
        n = z0.shape[0]
        z, iters, costs = z0.copy(), np.zeros(n, dtype=int), np.zeros(n)
        for i in range(n):
            for k in range(max_iter):
                zn, c, s, _ = it(z[i], p[i], ulo[i], uhi[i])
                z[i] = np.asarray(zn).ravel()
                iters[i], costs[i] = k + 1, float(c)
                if float(s) <= STEP_TOL or float(c) <= COST_TOL:
                    break
        return z, iters, costs

    def evaluate(self, z, p, ulo, uhi) -> dict:
        """The evaluation outputs (``gn_functions``) of ``n`` solutions, one array each."""
        return self._call(1, self._eval_c if self.lib is not None else None, self.name_out,
                          self.rows_out, z, p, ulo, uhi)

    def cost(self, z, p, ulo, uhi) -> dict:
        """``target_rnorm``, ``rnorm``, ``valid`` and ``x_toe`` of ``n`` points (no Jacobian)."""
        return self._call(2, self._cost_c if self.lib is not None else None,
                          ["target_rnorm", "rnorm", "valid", "x_toe"], [1, 1, 1, 1], z, p, ulo, uhi)

    def _call(self, which, c_fn, names, rows, *inputs) -> dict:
        ins = [np.atleast_2d(np.asarray(a, dtype=float)) for a in inputs]
        n = max(a.shape[0] for a in ins)
        ins = [_n_rows(a, n) for a in ins]
        outs = [np.empty((n, r)) for r in rows]
        if c_fn is None:
            f = self.functions[which]
            for i in range(n):
                res = f(*[a[i] for a in ins])
                res = res if isinstance(res, (list, tuple)) else [res]
                for o, v in zip(outs, res):
                    o[i] = np.asarray(v).ravel()
        else:
            in_p = (_VP * 4)(*[a.ctypes.data for a in ins])
            out_p = (_VP * len(outs))(*[o.ctypes.data for o in outs])
            in_s = (ctypes.c_longlong * 4)(*[a.shape[1] for a in ins])
            out_s = (ctypes.c_longlong * len(outs))(*rows)
            run_rows(lambda i0, i1: c_fn(in_p, in_s, out_p, out_s, i0, i1), n, self.name)
        return dict(zip(names, outs))
