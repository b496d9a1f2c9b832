"""Batch exact simulator: many apex-to-apex steps at once, on flat ground.

The flight maps are the CasADi Functions of ``slipopt.flight`` evaluated through ``Function.map``;
stance runs the compiled kernels of ``slipopt.exact.kernels`` (fixed-step RK8, exact event
location) column by column in C. Results agree with the reference simulator
(``slipopt.exact.reference.step``) to about 1e-11 on apex states (``tests/test_batch.py``,
``benchmarks/bench_exact.py``).

Scope: every step stands on flat ground at its own ``y_ground``; terrain geometry (holes,
walls) is the reference simulator's job. Failure classes produced here: NO_LIFTOFF, FALL,
BODY_COLLISION (leg collapse) and LOW_APEX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import flight
from ..codegen import BlockFunction
from ..coordinates import cartesian_to_polar, polar_to_cartesian
from ..model import Params, check_batch, check_rows, column
from ..symbolic import evaluate_batch
from .kernels import N_PARAM, N_STATE, Event, stance_chunk, stance_event
from .reference import MAX_PERIODS, STATUS_OF_EVENT
from .results import Status

__all__ = ["BatchResult", "step_batch", "STATUSES", "EVENT_FIELDS", "STEP_SIZE"]

#: Status of each code in ``BatchResult.status``.
STATUSES = tuple(Status)
#: Columns of the ``touchdown``, ``bottom`` and ``liftoff`` arrays (as ``EventState``).
EVENT_FIELDS = ("t", "x", "y", "vx", "vy", "theta", "theta_dot", "r", "r_dot")
#: RK8 step in units of ``1 / omega_ref``, ``omega_ref = sqrt(k/m + 4 theta_dot^2 + g/l0)``.
STEP_SIZE = 0.1
_CHUNK = 8
_CODE = {s: i for i, s in enumerate(STATUSES)}


@dataclass(frozen=True)
class BatchResult:
    """Results of ``n`` steps; arrays have ``n`` rows.

    Attributes
    ----------
    status : ndarray of int, (n,)
        Index into ``STATUSES`` (0 is ``Status.OK``); see ``statuses()``.
    apex : ndarray, (n, 3)
        Next apex ``x, y, vx``; NaN where the status says there is none (no ascent or an
        earlier failure).
    touchdown, bottom, liftoff : ndarray, (n, 9)
        Event states, columns ``EVENT_FIELDS``; NaN for events not reached.
    x_toe : ndarray, (n,)
        Stance toe position [m].
    stance_time, t_apex : ndarray, (n,)
        Liftoff minus touchdown time, and time to the next apex [s]; NaN where not reached.
    """

    status: np.ndarray
    apex: np.ndarray
    touchdown: np.ndarray
    bottom: np.ndarray
    liftoff: np.ndarray
    x_toe: np.ndarray
    stance_time: np.ndarray
    t_apex: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the steps that completed."""
        return self.status == _CODE[Status.OK]

    def statuses(self) -> list[Status]:
        return [STATUSES[i] for i in self.status]


@lru_cache(maxsize=None)
def _kernels():
    return (BlockFunction(stance_chunk(_CHUNK), "slipopt_stance_chunk", block=256),
            BlockFunction(stance_event(), "slipopt_stance_event", block=256))


def step_batch(apex, control, params: Params = Params(), y_ground=0.0,
               clearance: float | None = None) -> BatchResult:
    """Simulate ``n`` exact SLIP steps at once on flat ground.

    Parameters
    ----------
    apex : array_like, (n, 3)
        Apex states ``x, y, vx`` [m, m, m/s].
    control : array_like, (n, 5)
        Controls ``theta_td, r_td, r_lo, k_c, k_d`` (eq. 5.1).
    params : Params
        Shared ``m, l0, g, f_wind``.
    y_ground : float or array_like, (n,)
        Ground height under each step [m].
    clearance : float, optional
        Minimum next-apex height above the ground [m], default ``l0``; below: LOW_APEX.
    """
    apex, control, (x, y, vx, th, r_td, r_lo, k_c, k_d) = check_batch(apex, control, params.l0)
    n = apex.shape[0]
    yg = column("y_ground", y_ground, n)
    m, l0, g, fw = params.m, params.l0, params.g, params.f_wind
    # not check_finite: the neutral-angle search passes -inf to keep every apex
    clearance = l0 if clearance is None else float(clearance)

    td = evaluate_batch(flight.apex_to_touchdown(), n, x=x, y=y, vx=vx, theta_td=th, r_td=r_td,
                        y_ground=yg, m=m, g=g, f_wind=fw)
    check_rows("apex.y", y, td["valid"] > 0.5, "below the touchdown height y_ground + r_td cos(theta_td)")
    q_td = evaluate_batch(cartesian_to_polar(), n, x=td["x_td"], y=td["y_td"], vx=td["vx_td"],
                          vy=td["vy_td"], x_toe=td["x_toe"], y_ground=yg)["q"]
    q_td[0], q_td[2] = th, r_td  # exact by construction
    t_td = td["t_fall"]

    status = np.zeros(n, dtype=int)
    nan = np.full((n, len(EVENT_FIELDS)), np.nan)
    touchdown, bottom, liftoff = _event_rows(np.vstack([t_td, q_td]), td["x_toe"], yg), nan.copy(), nan.copy()
    status[q_td[3] >= 0] = _CODE[Status.NO_LIFTOFF]

    # compression (k_c) to the bottom, then decompression (k_d) to liftoff
    run = status == 0
    ev_b, t_b, q_b = _stance(q_td, t_td, k_c, r_lo, 0, params, run)
    _fail(status, run, ev_b, Event.BOTTOM)
    run = status == 0
    q_b[3] = 0.0
    bottom[run] = _event_rows(np.vstack([t_b, q_b]), td["x_toe"], yg)[run]
    short = run & (q_b[2] >= r_lo)
    status[short] = _CODE[Status.NO_LIFTOFF]
    run = status == 0
    ev_l, t_lo, q_lo = _stance(q_b, t_b, k_d, r_lo, 1, params, run)
    _fail(status, run, ev_l, Event.LIFTOFF)
    run = status == 0
    q_lo[2] = np.where(run, r_lo, q_lo[2])
    lo_rows = _event_rows(np.vstack([t_lo, q_lo]), td["x_toe"], yg)
    liftoff[run] = lo_rows[run]

    ap = evaluate_batch(flight.liftoff_to_apex(), n, x=lo_rows[:, 1], y=lo_rows[:, 2],
                        vx=lo_rows[:, 3], vy=lo_rows[:, 4], m=m, g=g, f_wind=fw)
    ascent = run & (ap["valid"] > 0.5)
    status[run & ~ascent] = _CODE[Status.LOW_APEX]
    apex_next = np.full((n, 3), np.nan)
    apex_next[ascent] = np.column_stack([ap["x_apex"], ap["y_apex"], ap["vx_apex"]])[ascent]
    status[ascent & (apex_next[:, 1] - yg < clearance)] = _CODE[Status.LOW_APEX]
    stance_time = np.where(run, t_lo - t_td, np.nan)
    t_apex = np.where(ascent, t_lo + ap["t_rise"], np.nan)
    return BatchResult(status, apex_next, touchdown, bottom, liftoff, td["x_toe"], stance_time,
                       t_apex)


def _fail(status, run, ev, expected):
    for e, st in STATUS_OF_EVENT.items():
        status[run & (ev == int(e))] = _CODE[st]
    status[run & (ev == int(Event.NONE))] = _CODE[Status.NO_LIFTOFF]


def _event_rows(tq, x_toe, yg):
    n = tq.shape[1]
    b = evaluate_batch(polar_to_cartesian(), n, q=tq[1:], x_toe=x_toe, y_ground=yg)
    return np.column_stack([tq[0], b["x"], b["y"], b["vx"], b["vy"], *tq[1:]])


def _stance(q0, t0, k, r_lo, phase, params: Params, run):
    """Integrate one stance subphase for the columns in ``run``; returns ``(code, t, q)``."""
    chunk, event = _kernels()
    n = q0.shape[1]
    m, l0, g = params.m, params.l0, params.g
    omega_ref = np.sqrt(k / m + 4 * q0[1] ** 2 + g / l0)
    # one row per step: the (n, rows) layout the compiled kernels read in place
    S = np.zeros((n, N_STATE))
    S[:, :4], S[:, 4] = q0.T, t0
    P = np.zeros((n, N_PARAM))
    P[:, 0], P[:, 1], P[:, 2], P[:, 3] = k, STEP_SIZE / omega_ref, r_lo, phase
    P[:, 4], P[:, 5], P[:, 6], P[:, 7] = m, l0, g, params.f_wind
    t_end = t0 + MAX_PERIODS * 2 * math.pi / np.sqrt(k / m)
    idx = np.flatnonzero(run)
    while idx.size:
        (S[idx],) = chunk(S[idx], P[idx])
        idx = idx[(S[idx, 5] < 0.5) & (S[idx, 4] < t_end[idx])]
    code = np.where(run, S[:, 6], 0).astype(int)
    q = np.full((4, n), np.nan)
    t = np.full(n, np.nan)
    hit = np.flatnonzero(code > 0)
    if hit.size:
        qe, te = event(S[hit], P[hit])
        q[:, hit], t[hit] = qe.T, te.ravel()
    return code, t, q
