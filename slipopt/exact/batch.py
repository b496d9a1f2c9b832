"""Batch exact simulator: many apex-to-apex steps at once, on flat ground.

The flight maps are the CasADi Functions of ``slipopt.dynamics.flight`` evaluated through
``Function.map``; stance runs the compiled kernels of ``slipopt.exact.kernels`` (fixed-step RK8,
exact event location) column by column in C. Results agree with the reference simulator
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

from ..dynamics import flight
from ..dynamics.coordinates import polar_to_cartesian
from ..dynamics.events import MAX_PERIODS, STATUS_OF_EVENT, Event
from ..jit import BlockFunction
from ..layouts import APEX, BODY, CONTROL, EVENT, POLAR, STANCE_PARAM, STANCE_STATE
from ..model import Apex, Params, check_batch, check_rows, column
from ..steps import STATUS_CODE, STATUSES, EventState, Status, StepResult
from ..symbolic import evaluate_batch
from .kernels import stance_chunk, stance_event

__all__ = ["BatchResult", "step_batch", "STATUSES", "EVENT_FIELDS", "STEP_SIZE"]

#: Columns of the ``touchdown``, ``bottom`` and ``liftoff`` arrays (the ``EVENT`` layout).
EVENT_FIELDS = EVENT.fields
#: RK8 step in units of ``1 / omega_ref``, ``omega_ref = sqrt(k/m + 4 theta_dot^2 + g/l0)``.
STEP_SIZE = 0.1
_CHUNK = 8
_OK = STATUS_CODE[Status.OK]


@dataclass(frozen=True)
class BatchResult:
    """Results of ``n`` steps; arrays have ``n`` rows.

    Attributes
    ----------
    status : ndarray of int, (n,)
        Index into ``STATUSES`` (0 is ``Status.OK``); see ``statuses()``.
    apex : ndarray, (n, 3)
        Next apex (``APEX`` layout); NaN where the status says there is none (no ascent or an
        earlier failure).
    touchdown, bottom, liftoff : ndarray, (n, 9)
        Event states (``EVENT`` layout); NaN for events not reached.
    x_toe : ndarray, (n,)
        Stance toe position [m].
    stance_time, t_apex : ndarray, (n,)
        Liftoff minus touchdown time, and time to the next apex [s]; NaN where not reached.
    y_ground : ndarray, (n,)
        Ground height under each step [m].
    """

    status: np.ndarray
    apex: np.ndarray
    touchdown: np.ndarray
    bottom: np.ndarray
    liftoff: np.ndarray
    x_toe: np.ndarray
    stance_time: np.ndarray
    t_apex: np.ndarray
    y_ground: np.ndarray | None = None

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the steps that completed."""
        return self.status == _OK

    def statuses(self) -> list[Status]:
        return [STATUSES[i] for i in self.status]

    def result(self, i: int) -> StepResult:
        """Step ``i`` as the ``StepResult`` the reference simulator returns (without a
        message: the batch names the failure class, not its circumstances)."""
        def event(rows):
            return None if np.isnan(rows[i]).any() else EventState.from_row(rows[i])

        reached = np.isfinite(self.stance_time[i])
        return StepResult(STATUSES[self.status[i]],
                          apex=None if np.isnan(self.apex[i]).any() else Apex.from_array(self.apex[i]),
                          touchdown=event(self.touchdown), bottom=event(self.bottom),
                          liftoff=event(self.liftoff), x_toe=float(self.x_toe[i]),
                          y_ground=None if self.y_ground is None else float(self.y_ground[i]),
                          stance_time=float(self.stance_time[i]) if reached else None,
                          t_apex=float(self.t_apex[i]) if np.isfinite(self.t_apex[i]) else None)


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
        Apex states (``APEX`` layout: ``x, y, vx`` [m, m, m/s]).
    control : array_like, (n, 5)
        Controls (``CONTROL`` layout: ``theta_td, r_td, r_lo, k_c, k_d``, eq. 5.1).
    params : Params
        Shared ``m, l0, g, f_wind``.
    y_ground : float or array_like, (n,)
        Ground height under each step [m].
    clearance : float or array_like, (n,), optional
        Minimum next-apex height above the ground [m], default ``l0``; below: LOW_APEX.

    Every step is computed in the frame of its own apex, so its result does not depend on
    where along x it happens.
    """
    apex, control = check_batch(apex, control, params.l0)
    n = apex.shape[0]
    yg = column("y_ground", y_ground, n)
    # not column(): the neutral-angle search passes -inf to keep every apex
    clearance = np.broadcast_to(np.asarray(params.l0 if clearance is None else clearance,
                                           dtype=float), (n,))
    u = CONTROL.columns(control)
    # every step in the frame of its apex (x = 0 there), moved back at the end
    x0 = apex[:, APEX.x].copy()
    local = apex.copy()
    local[:, APEX.x] = 0.0
    td = _touchdown(local, u, yg, params)
    q_td, t_td, x_toe = td["q_td"], td["t_fall"], td["x_toe"]

    status = np.zeros(n, dtype=int)
    status[q_td[POLAR.r_dot] >= 0] = STATUS_CODE[Status.NO_LIFTOFF]
    touchdown = _event_rows(t_td, q_td, x_toe, yg)
    bottom = np.full((n, EVENT.size), np.nan)
    liftoff = np.full((n, EVENT.size), np.nan)

    # compression (k_c) to the bottom (eq. 2.3)
    run = status == _OK
    ev_b, t_b, q_b = _stance(q_td, t_td, u["k_c"], u["r_lo"], 0, params, run)
    _fail(status, run, ev_b)
    run = status == _OK
    q_b[POLAR.r_dot] = 0.0
    bottom[run] = _event_rows(t_b, q_b, x_toe, yg)[run]
    status[run & (q_b[POLAR.r] >= u["r_lo"])] = STATUS_CODE[Status.NO_LIFTOFF]

    # decompression (k_d) to liftoff (eq. 2.4)
    run = status == _OK
    ev_l, t_lo, q_lo = _stance(q_b, t_b, u["k_d"], u["r_lo"], 1, params, run)
    _fail(status, run, ev_l)
    run = status == _OK
    q_lo[POLAR.r] = np.where(run, u["r_lo"], q_lo[POLAR.r])
    lo_rows = _event_rows(t_lo, q_lo, x_toe, yg)
    liftoff[run] = lo_rows[run]

    apex_next, t_apex = _ascent(lo_rows, run, status, yg, clearance, params)
    stance_time = np.where(run, t_lo - t_td, np.nan)
    if np.any(x0 != 0):
        for rows in (touchdown, bottom, liftoff):
            rows[:, EVENT.x] += x0
        apex_next[:, APEX.x] += x0
        x_toe = x_toe + x0
    return BatchResult(status, apex_next, touchdown, bottom, liftoff, x_toe, stance_time, t_apex, yg)


def _touchdown(apex, u, yg, params: Params) -> dict:
    """The descent of every step (eq. 2.5) and its polar touchdown state (``q_td``, one column
    per step); ``ValueError`` for an apex below its touchdown height."""
    n = apex.shape[0]
    a = APEX.columns(apex)
    td = evaluate_batch(flight.touchdown_polar(), n, **a, theta_td=u["theta_td"], r_td=u["r_td"],
                        y_ground=yg, m=params.m, g=params.g, f_wind=params.f_wind)
    check_rows("apex.y", a["y"], td["valid"] > 0.5,
               "below the touchdown height y_ground + r_td cos(theta_td)")
    return td


def _ascent(lo_rows, run, status, yg, clearance, params: Params):
    """Liftoff to apex (eq. 2.8, corrected) for the steps in ``run``; marks LOW_APEX in
    ``status``; returns the next apex rows and their times."""
    n = lo_rows.shape[0]
    lo = EVENT.columns(lo_rows)
    ap = evaluate_batch(flight.liftoff_to_apex(), n, **{f: lo[f] for f in BODY.fields},
                        m=params.m, g=params.g, f_wind=params.f_wind)
    ascent = run & (ap["valid"] > 0.5)
    status[run & ~ascent] = STATUS_CODE[Status.LOW_APEX]
    apex_next = np.full((n, APEX.size), np.nan)
    apex_next[ascent] = APEX.stack(x=ap["x_apex"], y=ap["y_apex"], vx=ap["vx_apex"])[ascent]
    status[ascent & (apex_next[:, APEX.y] - yg < clearance)] = STATUS_CODE[Status.LOW_APEX]
    t_apex = np.where(ascent, lo["t"] + ap["t_rise"], np.nan)
    return apex_next, t_apex


def _fail(status, run, ev):
    """Mark the failure class of every step in ``run`` whose subphase ended in ``ev`` other
    than its expected event (or in none)."""
    for e, st in STATUS_OF_EVENT.items():
        status[run & (ev == int(e))] = STATUS_CODE[st]
    status[run & (ev == int(Event.NONE))] = STATUS_CODE[Status.NO_LIFTOFF]


def _event_rows(t, q, x_toe, yg):
    """``(n, 9)`` rows in the ``EVENT`` layout from times ``t`` and polar columns ``q``."""
    n = q.shape[1]
    b = evaluate_batch(polar_to_cartesian(), n, q=q, x_toe=x_toe, y_ground=yg)
    return EVENT.stack(t=t, **{f: b[f] for f in BODY.fields}, **POLAR.unpack(q))


def _stance(q0, t0, k, r_lo, phase, params: Params, run):
    """Integrate one stance subphase for the columns in ``run``; returns ``(code, t, q)``."""
    chunk, event = _kernels()
    n = q0.shape[1]
    m, l0, g = params.m, params.l0, params.g
    omega_ref = np.sqrt(k / m + 4 * q0[POLAR.theta_dot] ** 2 + g / l0)
    # one row per step: the (n, rows) layout the compiled kernels read in place
    S = np.zeros((n, STANCE_STATE.size))
    S[:, STANCE_STATE.offset(POLAR, "theta")] = q0.T
    S[:, STANCE_STATE.t] = t0
    P = STANCE_PARAM.stack(k=k, h=STEP_SIZE / omega_ref, r_lo=r_lo, phase=np.full(n, phase),
                           m=np.full(n, m), l0=np.full(n, l0), g=np.full(n, g),
                           f_wind=np.full(n, params.f_wind))
    t_end = t0 + MAX_PERIODS * 2 * math.pi / np.sqrt(k / m)
    idx = np.flatnonzero(run)
    while idx.size:
        (S[idx],) = chunk(S[idx], P[idx])
        idx = idx[(S[idx, STANCE_STATE.done] < 0.5) & (S[idx, STANCE_STATE.t] < t_end[idx])]
    code = np.where(run, S[:, STANCE_STATE.code], 0).astype(int)
    q = np.full((POLAR.size, n), np.nan)
    t = np.full(n, np.nan)
    hit = np.flatnonzero(code > 0)
    if hit.size:
        qe, te = event(S[hit], P[hit])
        q[:, hit], t[hit] = qe.T, te.ravel()
    return code, t, q
