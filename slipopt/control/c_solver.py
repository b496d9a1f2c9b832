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

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..jit import write_function
from ..layouts import APEX, CONTROL, EVENT, PARAMS, Layout
from ..quantities import Params
from .bounds import Bounds, nominal_stiffness
from .modes import DB_PARAM, Mode

__all__ = ["SolverConfig", "GuideParts", "GUESS_ITER", "GUESS_GRID", "EXACT_WARM_MAX",
           "write_solver", "config_header", "pack_setup", "SETUP", "DRIVER",
           "HEADER", "N_STARTS", "GRID_ANGLES", "GRID_SECOND", "GN_INFO", "SOLVE_INFO"]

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
    lines = ["/* slipopt_db_config.h: written by slipopt.control.c_solver for mode "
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
