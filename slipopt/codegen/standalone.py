"""Standalone C for robots (``slipopt codegen``): one stance map's Functions with their Jacobians,
one mode's deadbeat solver, two programs, a benchmark, a Makefile and a README.

What is written into the output folder:

====================  =========================================================================
``slipopt_map.c/h``   the apex return map (eq. 5.1), its stance parts (``td_to_bottom``,
                      ``bottom_to_lo``, ``td_to_lo``) and flight parts (``apex_to_touchdown``,
                      ``liftoff_to_apex``), each with ``NAME_jac``
``slipopt_db.c/h``    the deadbeat problem's Functions (``gn_parts``)
``slipopt_db_config.h``  their names, sizes and layouts for the driver (``c_solver``)
``slipopt_deadbeat.c/h``  the driver: ``slipopt_db_solve`` (the same code the Python
                      controllers and ``deadbeat_batch`` run)
``main.c``            ``./deadbeat``: lines of numbers in, controls and statuses out
``apex_map_main.c``   ``./apex_map``: the map as a program
``bench.c``           ``./bench``: medians per call of the map and the solver
``Makefile``, ``README.md``
====================  =========================================================================

Which CasADi solvers generate self-contained C (docs/codegen.md): SX Functions and slipopt's
Gauss-Newton driver (every mode); ``nlpsol("sqpmethod")`` with ``qrqp`` generates libm-only C as
well, and gives the free mode its least effort, judged by the driver (its own success flag is
not a status); IPOPT's generated code calls libipopt and cannot run without it.
"""

from __future__ import annotations

import string
from importlib import metadata
from pathlib import Path

import casadi as ca

from ..control.bounds import Bounds
from ..control.c_solver import GRID_ANGLES, GRID_SECOND, write_solver
from ..control.deadbeat import Deadbeat
from ..control.gauss_newton import gn_parts, solver_config
from ..control.modes import DB_PARAM
from ..control.modes import MODES as _MODES
from ..dynamics import flight
from ..layouts import CONTROL
from ..maps.functions import functions
from ..model import Params
from .export import CEntry, write_c

__all__ = ["generate", "map_entries", "FILES", "MODES"]

#: the modes the standalone solver covers (the free mode by generated sqpmethod)
MODES = tuple(_MODES)
_TEMPLATES = Path(__file__).resolve().parent / "templates"
#: the files ``generate`` writes, apart from the generated C and headers
FILES = ("main.c", "apex_map_main.c", "bench.c", "Makefile", "README.md")


def _ours(path: Path) -> bool:
    """Whether ``path`` is a file an earlier ``slipopt codegen`` wrote (its first lines say so)."""
    try:
        with open(path, "rb") as f:
            return b"slipopt" in f.read(256)
    except OSError:
        return False


def _version() -> str:
    try:
        return metadata.version("slipopt")
    except metadata.PackageNotFoundError:
        return "(not installed)"


def _jacobian(f: ca.Function) -> ca.Function:
    """``NAME_jac``: the inputs of ``f`` to the Jacobian of all its outputs but ``valid``
    (stacked in order) with respect to all its inputs (stacked in order)."""
    ins = f.sx_in()
    outs = f.call(ins)
    y = ca.vertcat(*[o for o, n in zip(outs, f.name_out(), strict=True) if n != "valid"])
    x = ca.vertcat(*ins)
    return ca.Function(f"{f.name()}_jac", ins, [ca.densify(ca.jacobian(y, x))], f.name_in(),
                       ["jac"], {"cse": True})


def map_entries(model: str, **options) -> list[ca.Function]:
    """The map's Functions as written to ``slipopt_map.c``: each part, then its Jacobian."""
    F = functions(model, **options)
    parts = [F.apex_map, F.td_to_bottom, F.bottom_to_lo, F.td_to_lo]
    for g in (flight.apex_to_touchdown(), flight.liftoff_to_apex()):
        # the flight parts are shared by every map: named for this one so that two maps link
        parts.append(ca.Function(f"{model}_{g.name()}", g.sx_in(), g.call(g.sx_in()), g.name_in(),
                                 g.name_out(), {"cse": True}))
    return [h for f in parts for h in (f, _jacobian(f))]


def _table(fns: list[ca.Function]) -> str:
    def io(f, which):
        names = f.name_in() if which == "in" else f.name_out()
        sizes = [f.size_in(i) if which == "in" else f.size_out(i) for i in range(len(names))]
        return ", ".join(n if s == (1, 1) else f"{n}[{s[0]}{'' if s[1] == 1 else f'x{s[1]}'}]"
                         for n, s in zip(names, sizes, strict=True))
    return "\n".join(f"| `{f.name()}` | {io(f, 'in')} | {io(f, 'out')} |" for f in fns)


def generate(model: str, mode: str = "LSC", out=".", params: Params = Params(), bounds=None,
             k_nom: float | None = None, **options) -> list[Path]:
    """Write the standalone C of ``mode`` on the stance map ``model`` into ``out`` (module
    docstring); ``params``, ``bounds`` (``Bounds.from_dict``) and ``k_nom`` are the defaults
    compiled in (``slipopt_db_default_setup``). Returns the written paths."""
    if model == "exact":
        raise ValueError("codegen writes the stance maps' controllers; the exact model's "
                         "controller starts from a map's solution and is not generated")
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; codegen covers the modes {', '.join(MODES)}")
    bounds = bounds if isinstance(bounds, Bounds) else Bounds.from_dict(bounds, params)
    # the controller checks the mode against the map and the bounds against the mode
    ctrl = Deadbeat(mode, model, params, bounds, "gauss_newton", k_nom=k_nom, **options)
    if not str(out):
        raise ValueError("--out is empty: name the folder to write into")
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"cannot write into --out {str(out)!r}: {e.strerror or e}") from None
    if not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is not a folder")
    foreign = [n for n in FILES if (out / n).exists() and not _ours(out / n)]
    if foreign:
        raise ValueError(f"--out {str(out)!r} holds {', '.join(foreign)}, which slipopt did not "
                         "write: choose another folder, or remove them")
    maps = map_entries(model, **options)
    written = write_c([CEntry(f, "slipopt_map") for f in maps], out)
    problem = ctrl.gauss_newton.problem
    prefix = f"slipopt_db_{mode}_{model}"
    parts = gn_parts(problem, prefix)
    least_effort = ctrl.mode.least_effort
    if least_effort:  # the least effort: sqpmethod with qrqp, generated (libm only)
        parts["nlp"] = ctrl.nlp.solve_function("sqpmethod", f"{prefix}_nlp")
    cfg = solver_config(problem, params=params, bounds=bounds, k_nom=ctrl.k_nom)
    write_solver(out, parts, cfg, "slipopt_db.c")
    written += [out / n for n in ("slipopt_db.c", "slipopt_db.h", "slipopt_db_config.h",
                                  "slipopt_deadbeat.c", "slipopt_deadbeat.h")]
    llc = ctrl.mode.takes_k
    # a line of the program: the apex and the target (and LLC's stiffness), as DB_PARAM begins
    fields = DB_PARAM.fields[:DB_PARAM.k + (1 if llc else 0)]
    sw = max(f.sz_w() for f in parts.values())
    values = dict(model=model, mode=mode, n_in=len(fields), in_fields=" ".join(fields),
                  apex_map=maps[0].name(), version=_version(), casadi=ca.__version__,
                  example="0 1.2 3 1.7 1.3 2.5" + (" 500" if llc else ""),
                  m=params.m, l0=params.l0, g=params.g, f_wind=params.f_wind,
                  k_arg="500.0" if llc else "0.0", max_iter=cfg.max_iter, tol=cfg.tol,
                  grid=GRID_ANGLES * GRID_SECOND,
                  free_step=("then the least effort by the generated sqpmethod from there,"
                             if least_effort else ""),
                  reentrant=("it is not re-entrant: the generated sqpmethod keeps its memory in a "
                             "static pool, so one solve runs at a time" if least_effort else
                             "it is re-entrant"),
                  stack_kb=max(1, round(8 * (sw + 64) / 1024)),
                  bounds_table="\n".join(f"| `{f}` | {bounds.lo[i]:g} | {bounds.hi[i]:g} |"
                                         for i, f in enumerate(CONTROL.fields)),
                  functions_table=_table(maps))
    for name in FILES:
        text = string.Template((_TEMPLATES / name).read_text()).substitute(values)
        (out / name).write_text(text)
        written.append(out / name)
    return written
