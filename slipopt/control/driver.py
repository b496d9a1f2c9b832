"""The deadbeat solver as C: the generated Functions of one problem, the configuration header
that names them for the shipped driver ``slipopt_deadbeat.c``, and the driver itself.

The driver (projected Gauss-Newton from the best points of a grid, then the status from the
solution) is written once in C and used three ways: by the Python controllers' compiled
Gauss-Newton (``GaussNewton``), by ``deadbeat_batch`` over many problems, and by the standalone
code of ``slipopt codegen``. Everything it needs to know about one mode on one map comes from
``slipopt_db_config.h``, written here from the layouts and the Functions, so that no position or
size is written by hand in C.
"""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Protocol

import casadi as ca
import numpy as np

from ..jit import compiled, rows_driver, run_rows, write_function
from ..layouts import APEX, CONTROL, EVENT, PARAMS, Layout
from ..quantities import Params
from .bounds import Bounds, nominal_stiffness
from .gauss_newton import ALPHAS, MAX_ITER, NO_DECREASE, STEP_TOL, cost_tol, gn_iterate, gn_parts, least_effort_solver
from .judge import STATIONARY, TOL
from .modes import DB_PARAM, Mode
from .problem import Problem

__all__ = ["GaussNewton", "solver_config", "SolverConfig", "GuideParts", "GUESS_ITER", "GUESS_GRID", "EXACT_WARM_MAX",
           "write_solver", "config_header", "pack_setup", "SETUP", "DRIVER",
           "HEADER", "N_STARTS", "GRID_ANGLES", "GRID_SECOND", "GN_INFO", "SOLVE_INFO"]


class Guide(Protocol):
    """What the driver needs of a guide (``guides.Guide``, which builds on this module): the
    keys of its chain, for the library's cache key, and its generated parts."""

    def chain(self) -> tuple: ...

    def parts(self) -> GuideParts: ...


_HERE = Path(__file__).resolve().parent
#: the driver's C source and its public header
DRIVER, HEADER = _HERE / "slipopt_deadbeat.c", _HERE / "slipopt_deadbeat.h"
#: grid points each solve starts Gauss-Newton from (as ``GaussNewtonSolver.solve``)
N_STARTS = 3
#: the grid of starting points (``Starts.grid``): touchdown angles inside the box, by values
#: of the mode's second control (stiffnesses geometrically)
GRID_ANGLES, GRID_SECOND = 9, 3
#: a guide map's start for a dearer map (``DB_API(guess)``): Gauss-Newton from the best point
#: of a coarse grid (angles by second controls) for at most ``GUESS_ITER`` iterations, a start
#: and not a solution (on 200 steps of ``bench_codegen``: 3 by 3 and 4 iterations took the
#: cold momentum_vs LSC solve from 20 to 14 us; the full grid and more iterations gave nothing)
GUESS_GRID, GUESS_ITER = (3, 3), 4
#: the exact problem takes a warm start only when its weighted residual is below this: the
#: guide map's answer starts it at 4e-4 to 1e-3 (its prediction error), two Jacobians (80 us
#: each in C) from the target, and a start no closer saves none of them
EXACT_WARM_MAX = 1e-4
#: what ``slipopt_db_gn_rows`` reports per row beside ``z``
GN_INFO = Layout("GN_INFO", ("iterations", "cost"))
#: what ``slipopt_db_solve_rows`` reports per row beside the control and the next apex
SOLVE_INFO = Layout("SOLVE_INFO", ("residual", "status", "iterations", "least_effort"))


@dataclass(frozen=True)
class SolverConfig:
    """What the driver is compiled for: the mode, whether the map keeps the mode's energy
    balance (``Deadbeat.consistent``), the solver's constants and the defaults
    ``slipopt_db_default_setup`` gives (params, bounds, the free mode's ``k_nom``)."""

    mode: Mode
    consistent: bool
    target_rows: int
    tol: float
    stationary: float
    max_iter: int
    step_tol: float
    cost_tol: float
    n_alphas: int
    no_decrease: float
    params: Params = Params()
    bounds: Bounds | None = None
    k_nom: float | None = None
    #: the exact model: the cold solve starts from the guide map's answer with its stance
    #: durations, and every ok is flown by the exact simulator (``slipopt_step.c``) first
    exact: bool = False


@dataclass(frozen=True)
class GuideParts:
    """A guide compiled beside a problem: the generated Functions of a cheaper problem
    (``gn_parts``), its configuration, and the prefix of its names (the Functions' and its
    driver's exports, ``{name}_driver_guess``, ...); ``guide`` its own guide."""

    name: str
    fns: dict
    cfg: SolverConfig
    guide: GuideParts | None = None


def _c(x: float) -> str:
    return repr(float(x)) if x == x and abs(x) != float("inf") else ("INFINITY" if x > 0 else "-INFINITY")


def config_header(cfg: SolverConfig, fns: dict, api: str | None = None,
                  guide: GuideParts | None = None, simulator: bool = False) -> str:
    """``slipopt_db_config.h`` for the Functions ``fns`` (``gn_parts``: ``box``, ``r``,
    ``rj``, ``update``, ``eval``, ``cost``, ``eval_light``; and ``nlp``,
    ``NLP.solve_function``, for the free mode's minimum effort). ``api``: the prefix of the
    driver's exported names when it is a guide's (``slipopt_db_`` otherwise); ``guide``: the
    guide this problem's driver starts from; ``simulator``: the exact simulator's step is
    compiled beside it (``slipopt_db_simulate``; the exact model's check of its every ok)."""
    simulator = simulator or cfg.exact
    ev = fns["eval"]
    sizes = {k: max(getattr(f, k)() for f in fns.values()) for k in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
    pr, b = cfg.params, cfg.bounds or Bounds.default(cfg.params)
    k_nom = nominal_stiffness(pr) if cfg.k_nom is None else cfg.k_nom
    lines = ["/* slipopt_db_config.h: written by slipopt.control.driver for mode "
             f"{cfg.mode.name}; do not edit */", "#ifndef SLIPOPT_DB_CONFIG_H",
             "#define SLIPOPT_DB_CONFIG_H", ""]
    if api is not None:
        lines.append(f"#define DB_API(name) {api}_##name")
    if guide is not None:
        lines.append(f"#define DB_GUIDE(name) {guide.name}_driver_##name")
    for key, f in fns.items():
        lines.append(f"int {f.name()}(const double** arg, double** res, long long int* iw, "
                     f"double* w, int mem);")
        lines.append(f"#define DB_{key.upper()} {f.name()}")
    if "nlp" in fns:  # a solver Function keeps memory: checked out per call
        name = fns["nlp"].name()
        lines += [f"int {name}_checkout(void);", f"void {name}_release(int mem);",
                  f"#define DB_NLP_CHECKOUT {name}_checkout", f"#define DB_NLP_RELEASE {name}_release"]
    lines += ["", f"#define DB_NZ {ev.size1_in(0)}", f"#define DB_NP {DB_PARAM.size}",
              f"#define DB_NU {CONTROL.size}", f"#define DB_NA {APEX.size}",
              f"#define DB_NGI {GN_INFO.size}", f"#define DB_NSI {SOLVE_INFO.size}",
              f"#define DB_NR {fns['r'].size1_out(0)}",
              f"#define DB_NT {cfg.target_rows}", f"#define DB_NG {ev.size1_out(ev.index_out('g'))}",
              f"#define DB_N_EV {ev.n_out()}"]
    lines += [f"#define DB_{k.upper()} {v}" for k, v in sizes.items()]
    lines += [f"#define DB_EV_{n} {i}" for i, n in enumerate(ev.name_out())]
    lines += [f"#define DB_CO_{n} {i}" for i, n in enumerate(fns["cost"].name_out())]
    for prefix, layout in (("P", DB_PARAM), ("U", CONTROL), ("APEX", APEX), ("GNI", GN_INFO),
                           ("SI", SOLVE_INFO)):
        lines += [f"#define DB_{prefix}_{f} {i}" for i, f in enumerate(layout.fields)]
    mode = cfg.mode
    if simulator:  # the exact simulator's step: a plant, and the check of every exact ok
        from ..exact.batch import STEP_OK
        from .settings import EXACT_VERIFY

        lines += [f"#define DB_VERIFY_TOL {_c(EXACT_VERIFY)}", f"#define DB_STEP_OK {STEP_OK}",
                  f"#define DB_EVENT_SIZE {EVENT.size}", f"#define DB_NPAR {PARAMS.size}"]
        lines += [f"#define DB_PAR_{f} {i}" for i, f in enumerate(PARAMS.fields)]
    lines += ["", f"#define DB_FREE_MODE {int(mode.least_effort)}",
              f"#define DB_HAS_GUIDE {int(guide is not None)}", f"#define DB_EXACT {int(cfg.exact)}",
              f"#define DB_VERIFY {int(cfg.exact)}", f"#define DB_HAS_STEP {int(simulator)}",
              f"#define DB_GUESS_ITER {GUESS_ITER}",
              f"#define DB_WARM_MAX {_c(EXACT_WARM_MAX if cfg.exact else float('inf'))}",
              f"#define DB_GUESS_ANGLES {GUESS_GRID[0]}", f"#define DB_GUESS_SECOND {GUESS_GRID[1]}",
              f"#define DB_HAS_NLP {int('nlp' in fns)}",
              f"#define DB_SECOND_IS_STIFFNESS {int(mode.second_is_stiffness)}",
              f"#define DB_CONSISTENT {int(cfg.consistent)}", f"#define DB_TOL {_c(cfg.tol)}",
              f"#define DB_STATIONARY {_c(cfg.stationary)}", f"#define DB_MAX_ITER {cfg.max_iter}",
              f"#define DB_STEP_TOL {_c(cfg.step_tol)}", f"#define DB_COST_TOL {_c(cfg.cost_tol)}",
              f"#define DB_N_ALPHAS {cfg.n_alphas}", f"#define DB_NO_DECREASE {_c(cfg.no_decrease)}",
              f"#define DB_N_STARTS {N_STARTS}",
              f"#define DB_GRID_ANGLES {GRID_ANGLES}", f"#define DB_GRID_SECOND {GRID_SECOND}",
              f"#define DB_DEFAULT_M {_c(pr.m)}", f"#define DB_DEFAULT_L0 {_c(pr.l0)}",
              f"#define DB_DEFAULT_G {_c(pr.g)}", f"#define DB_DEFAULT_F_WIND {_c(pr.f_wind)}",
              f"#define DB_DEFAULT_K_NOM {_c(k_nom)}",
              "#define DB_DEFAULT_ULO {" + ", ".join(_c(v) for v in b.lo) + "}",
              "#define DB_DEFAULT_UHI {" + ", ".join(_c(v) for v in b.hi) + "}",
              "", "#endif", ""]
    return "\n".join(lines)


def _generate(folder: Path, fns: dict, file: str, extra_c: str = "") -> None:
    write_function(list(fns.values()), folder, file, extra_c)


def write_solver(folder: Path, fns: dict, cfg: SolverConfig, file: str,
                 extra_c: str = "", guide: GuideParts | None = None,
                 simulator: bool = False) -> list[str]:
    """Write the Functions ``fns`` into ``folder / file`` (``jit.C_OPTIONS`` for the code
    generator, ``extra_c`` appended), the configuration header, and a copy of the driver and its
    header; each guide of the chain ``guide`` as ``slipopt_guideN.c`` (its Functions),
    ``slipopt_guideN_config.h`` and ``slipopt_guideN_driver.c`` (the driver compiled with that
    configuration); with ``simulator`` (always for the exact model, ``cfg.exact``) the exact
    simulator's step as ``slipopt_step.c``. Returns the C sources to compile."""
    folder = Path(folder)
    _generate(folder, fns, file, extra_c)
    simulator = simulator or cfg.exact
    (folder / "slipopt_db_config.h").write_text(config_header(cfg, fns, guide=guide, simulator=simulator))
    for f in (DRIVER, HEADER):
        shutil.copyfile(f, folder / f.name)
    sources = [file, DRIVER.name]
    n = 0
    while guide is not None:
        n += 1
        stem = f"slipopt_guide{n}"
        _generate(folder, guide.fns, f"{stem}.c")
        (folder / f"{stem}_config.h").write_text(
            config_header(guide.cfg, guide.fns, api=f"{guide.name}_driver", guide=guide.guide)
            .replace("SLIPOPT_DB_CONFIG_H", f"SLIPOPT_{stem.upper()}_CONFIG_H"))
        (folder / f"{stem}_driver.c").write_text(
            f"/* the deadbeat driver of guide {n} ({guide.name}): written by slipopt; do not edit */\n"
            f'#define DB_CONFIG_HEADER "{stem}_config.h"\n#include "{DRIVER.name}"\n')
        sources += [f"{stem}.c", f"{stem}_driver.c"]
        guide = guide.guide
    if simulator:
        from ..exact.batch import write_step_library

        sources += write_step_library(folder)
    return sources


#: ``slipopt_db_setup`` as a vector (the struct's fields in order): the physical parameters,
#: the free mode's nominal stiffness and the bounds ``U``
SETUP = Layout("DB_SETUP", ("m", "l0", "g", "f_wind", "k_nom")
               + tuple(f"lo_{f}" for f in CONTROL.fields) + tuple(f"hi_{f}" for f in CONTROL.fields))


def pack_setup(params: Params, bounds: Bounds, k_nom: float) -> np.ndarray:
    """The ``slipopt_db_setup`` of ``params``, ``bounds`` and ``k_nom`` (``SETUP``)."""
    v = dict(m=params.m, l0=params.l0, g=params.g, f_wind=params.f_wind, k_nom=k_nom)
    v.update({f"lo_{f}": bounds.lo[i] for i, f in enumerate(CONTROL.fields)})
    v.update({f"hi_{f}": bounds.hi[i] for i, f in enumerate(CONTROL.fields)})
    return SETUP.pack(v)


def solver_config(problem: Problem, **defaults) -> SolverConfig:
    """The C driver's configuration for ``problem`` with this module's constants;
    ``defaults`` are the standalone code's ``params``, ``bounds`` and ``k_nom``."""
    return SolverConfig(problem.mode, problem.consistent, problem.target_rows, TOL, STATIONARY,
                        MAX_ITER, STEP_TOL, cost_tol(problem.exact), len(ALPHAS), NO_DECREASE,
                        exact=problem.exact, **defaults)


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
        if self.lib is None:
            return self._solve_vm(z0, p, ulo, uhi, max_iter)
        z, info = np.empty((n, self.nz)), np.empty((n, GN_INFO.size))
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
