"""Many deadbeat problems at once, in compiled code: ``deadbeat_batch`` (for the planner's
domains and goal sets, and for studies of where a controller reaches).

Each row is solved by the C driver of ``slipopt.control.driver``, the same code the Python
controller's Gauss-Newton runs and ``slipopt codegen`` ships: the three best points of the
controller's grid, projected Gauss-Newton from each in turn until one reaches the target, and
the status from the solution (``judge.Judge`` on flat ground). The rows are spread over the
machine's cores; ``start`` warm-starts each row from a control (the previous step's, say), the
cold solve following only where that does not reach the target. What the batch does not do,
the single solve can: terrains (the ground is flat
at height 0), the exact model, the free mode's least effort (sqpmethod, one solve at a time),
and IPOPT's rescue of a solve Gauss-Newton cannot finish (a row the controller's ``auto`` solver
would hand to IPOPT is ``failed`` here). Where both report ``ok`` their controls agree to 1e-8.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..jit import RowKernel
from ..layouts import APEX, CONTROL
from ..quantities import Apex, Params, check_positive
from .bounds import Bounds
from .builder import problem_spec
from .controllers import controller
from .deadbeat import Deadbeat
from .driver import GaussNewton, pack_setup
from .judge import STATUSES
from .modes import DB_PARAM, get_mode
from .settings import Settings

__all__ = ["deadbeat_batch", "DeadbeatBatch", "STATUSES"]

# the driver's status codes index judge.STATUSES (db_judge's codes, by value)


@dataclass(frozen=True)
class DeadbeatBatch:
    """The answers of ``n`` deadbeat solves.

    Attributes
    ----------
    status : numpy.ndarray of str, (n,)
        ``"ok"``, ``"closest"``, ``"infeasible"`` or ``"failed"`` per row (``slipopt.control.deadbeat``).
    control : numpy.ndarray, (n, 5)
        The controls, ``CONTROL`` layout; NaN in an ``infeasible`` row where no control of
        ``U`` keeps the mode's energy relation (``Deadbeat`` answers None there).
    predicted : numpy.ndarray, (n, 3)
        The next apexes the map predicts for them, ``APEX`` layout.
    residual : numpy.ndarray, (n,)
        Weighted distances of the predictions from the targets (``TOL``).
    iterations : numpy.ndarray of int, (n,)
        Gauss-Newton iterations per row.
    """

    status: np.ndarray
    control: np.ndarray
    predicted: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> np.ndarray:
        """Which rows reached their targets."""
        ok: np.ndarray = self.status == "ok"
        return ok

    def counts(self) -> dict[str, int]:
        """How many rows have each status."""
        return {s: int(np.sum(self.status == s)) for s in STATUSES}


def _rows(name: str, a: ArrayLike) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1 and a.size == APEX.size:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != APEX.size:
        raise ValueError(f"{name} must be an (n, 3) array of apexes (x, y, vx), got shape {a.shape}")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name}[{i}] = {a[i].tolist()} is not finite")
    return np.ascontiguousarray(a)


_SOLVERS: dict[tuple[Any, ...], GaussNewton] = {}


def _solver(settings: Settings) -> GaussNewton:
    """The compiled solver of ``settings``' problem (``builder.problem_spec``), loaded once per
    problem (its key: the mode, the map and its options): the batch needs the driver, not a
    controller, and bounds and parameters are the driver's inputs."""
    spec = problem_spec(settings)
    if spec.key not in _SOLVERS:
        _SOLVERS[spec.key] = spec.compiled()
    return _SOLVERS[spec.key]


@cache
def _free_of(mode_name: str) -> RowKernel:
    """``(u, p) -> z``: a mode's free controls of full controls (``Mode.free_of``), compiled
    over rows (a warm start per row of a batch)."""
    def build() -> ca.Function:
        mode = get_mode(mode_name)
        u, p = CONTROL.sym("u"), DB_PARAM.sym("p")
        return ca.Function(f"slipopt_free_of_{mode_name}", [u, p], [mode.free_of(CONTROL.unpack(u), p)],
                           ["u", "p"], ["z"])
    return RowKernel(f"slipopt_free_of_{mode_name}", ("free_of", mode_name), build, __name__)


def _starts(settings: Settings, start: Any, n: int, kk: np.ndarray) -> np.ndarray:
    """The warm starts ``(n, nz)`` of the controls ``start`` (``(n, 5)``, ``CONTROL`` layout,
    or a ``DeadbeatBatch``: its controls); a row with NaN is solved cold."""
    u = start.control if isinstance(start, DeadbeatBatch) else np.asarray(start, dtype=float)
    if u.ndim == 1 and u.size == CONTROL.size:
        u = u[None, :]
    if u.ndim != 2 or u.shape[1] != CONTROL.size or u.shape[0] not in (1, n):
        raise ValueError(f"start must be an ({n}, 5) array of controls (theta_td, r_td, r_lo, k_c, k_d) "
                         f"or a DeadbeatBatch of {n} rows, got shape {u.shape}")
    u = np.broadcast_to(u, (n, CONTROL.size))
    pr = settings.params
    p = DB_PARAM.stack(x=np.zeros(n), y=np.ones(n), vx=np.zeros(n), x_target=np.zeros(n),
                       y_target=np.ones(n), vx_target=np.zeros(n), k=kk, y_ground=np.zeros(n),
                       m=np.full(n, pr.m), l0=np.full(n, pr.l0), g=np.full(n, pr.g),
                       f_wind=np.full(n, pr.f_wind), k_nom=np.full(n, settings.k_nom))
    (z,) = _free_of(settings.mode)(np.ascontiguousarray(u), p)
    return np.ascontiguousarray(z)


def deadbeat_batch(mode: str, model: str, apex: ArrayLike, target: ArrayLike, k: ArrayLike | None = None,
                   params: Params = Params(), bounds: Bounds | dict[str, Any] | None = None,
                   k_nom: float | None = None, start: Any = None, **options: Any) -> DeadbeatBatch:
    """Solve ``n`` deadbeat problems of ``mode`` on the stance map ``model`` on flat ground:
    from ``apex[i]`` to ``target[i]`` (``(n, 3)`` arrays, ``APEX`` layout; one row is broadcast
    against the other). ``k`` is LLC's fixed stiffness [N/m], a number or ``(n,)``; ``params``,
    ``bounds``, ``k_nom`` and the map's ``options`` are those of ``Deadbeat``.

    ``start``: warm starts, one control per row (``(n, 5)``, ``CONTROL`` layout, or the
    ``DeadbeatBatch`` of a batch before, e.g. the previous step of ``n`` runs): each row is
    solved first from its start, and cold only if that does not reach the target with an
    allowed control (``slipopt_db_solve_warm``); a row with NaN is solved cold. Where the
    solution is unique the answers are the cold ones (to 1e-8).

    Without a C compiler the rows are solved one by one by ``Deadbeat.make_step`` (after the
    compiler's warning), with the same statuses and much more slowly."""
    if model == "exact":
        raise ValueError("deadbeat_batch solves on the stance maps; the exact model is "
                         "Deadbeat(mode, 'exact').make_step, one step at a time")
    if get_mode(mode).least_effort:
        raise ValueError("deadbeat_batch covers LLC, LSC and TPSC: the free mode's least effort "
                         "needs sqpmethod, whose generated code is not re-entrant (one at a time: "
                         "Deadbeat('free', ...).make_step, or slipopt codegen --mode free)")
    # Gauss-Newton alone, as in C (no IPOPT rescue): the settings of the fallback's controller
    settings = Settings(mode, model, params, bounds, "gauss_newton", k_nom=k_nom, options=tuple(options.items()))
    gn = _solver(settings)
    a, t = _rows("apex", apex), _rows("target", target)
    n = max(len(a), len(t))
    if len(a) != len(t) and 1 not in (len(a), len(t)):
        raise ValueError(f"apex has {len(a)} rows and target {len(t)}: give as many, or one")
    a, t = (np.ascontiguousarray(np.broadcast_to(x, (n, APEX.size))) for x in (a, t))
    if get_mode(mode).given_k(k) is not None:
        kk = np.broadcast_to(np.asarray(k, dtype=float), (n,))
        for v in kk[~(np.isfinite(kk) & (kk > 0))][:1]:
            check_positive("k", float(v))
    else:
        kk = np.zeros(n)
    low = t[:, APEX.y] <= 0
    if low.any():
        i = int(np.argmax(low))
        raise ValueError(f"target[{i}].y = {t[i, APEX.y]!r} is not above the ground (height 0)")
    z0 = None if start is None else _starts(settings, start, n, kk)
    if not gn.compiled:
        warnings.warn("slipopt: deadbeat_batch without compiled code solves row by row in Python",
                      RuntimeWarning, stacklevel=2)
        return _loop(controller(settings), a, t, kk, z0)
    u, nxt, res, st, it = gn.solve_deadbeat(a, t, kk, pack_setup(settings.params, settings.bounds,
                                                                  settings.k_nom), z0)
    return DeadbeatBatch(np.array(STATUSES, dtype=object)[st].astype(str), u, nxt, res, it)


def _loop(ctrl: Deadbeat, a: np.ndarray, t: np.ndarray, kk: np.ndarray, z0: np.ndarray | None) -> DeadbeatBatch:
    n = len(a)
    status, u, nxt = np.empty(n, dtype="<U10"), np.full((n, CONTROL.size), np.nan), np.full((n, APEX.size), np.nan)
    res, it = np.full(n, np.nan), np.zeros(n, dtype=int)
    for i in range(n):
        guess = None if z0 is None or not np.isfinite(z0[i]).all() else z0[i]
        r = ctrl.make_step(Apex(*a[i]), Apex(*t[i]), k=float(kk[i]) if ctrl.mode.takes_k else None, guess=guess)
        status[i], res[i], it[i] = r.status, r.residual if math.isfinite(r.residual) else np.nan, r.iterations
        if r.control is not None:
            u[i] = r.control.as_list()
        if r.predicted is not None:
            nxt[i] = r.predicted.as_list()
    return DeadbeatBatch(status, u, nxt, res, it)
