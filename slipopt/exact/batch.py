"""Batch exact simulator: many apex-to-apex steps at once, on flat ground.

The whole step (descent, stance with its events, ascent) runs in one compiled library per
machine: the CasADi Functions of ``slipopt.dynamics`` and ``slipopt.exact.kernels`` generated to
C, driven row by row by ``step_rows.c`` (control flow only: each row integrates its own stance
with fixed RK8 steps until an event, then locates it exactly), on every core. Without a C
compiler the same Functions run in CasADi's virtual machine, vectorised over the rows. Results
agree with the reference simulator (``slipopt.exact.reference.step``) to about 1e-11 on apex
states (``tests/test_batch.py``, ``benchmarks/bench_exact.py``).

Scope: every step stands on flat ground at its own ``y_ground``; terrain geometry (holes,
walls) is the reference simulator's job. Failure classes produced here: NO_LIFTOFF, FALL,
BODY_COLLISION (leg collapse) and LOW_APEX.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..dynamics import flight
from ..dynamics.coordinates import polar_to_cartesian
from ..dynamics.events import STATUS_OF_EVENT, Event
from ..jit import compiled, run_rows, write_function
from ..layouts import APEX, BODY, CONTROL, EVENT, PARAMS, POLAR, STANCE_PARAM, STANCE_STATE
from ..quantities import Apex, Params, check_batch, check_rows, column
from ..results import STATUS_CODE, STATUSES, EventState, Status, StepResult
from ..symbolic import evaluate_batch, mapped
from .kernels import MAX_STEPS, STEP_SIZE, stance_chunk, stance_event, stance_setup

__all__ = ["write_step_library", "STEP_OK", "BatchResult", "step_batch", "STATUSES", "EVENT_FIELDS", "STEP_SIZE"]

#: Columns of the ``touchdown``, ``bottom`` and ``liftoff`` arrays (the ``EVENT`` layout).
EVENT_FIELDS = EVENT.fields
#: RK8 steps between looks at a subphase's time limit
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
        ok: np.ndarray = self.status == _OK
        return ok

    def statuses(self) -> list[Status]:
        return [STATUSES[i] for i in self.status]

    def result(self, i: int) -> StepResult:
        """Step ``i`` as the ``StepResult`` the reference simulator returns (without a
        message: the batch names the failure class, not its circumstances)."""
        def event(rows):
            return None if np.isnan(rows[i]).any() else EventState.from_row(rows[i])

        reached = np.isfinite(self.stance_time[i])
        return StepResult(STATUSES[self.status[i]],
                          apex=None if np.isnan(self.apex[i]).any() else Apex.computed_from(self.apex[i]),
                          touchdown=event(self.touchdown), bottom=event(self.bottom),
                          liftoff=event(self.liftoff), x_toe=float(self.x_toe[i]),
                          y_ground=None if self.y_ground is None else float(self.y_ground[i]),
                          stance_time=float(self.stance_time[i]) if reached else None,
                          t_apex=float(self.t_apex[i]) if np.isfinite(self.t_apex[i]) else None)


def step_batch(apex: ArrayLike, control: ArrayLike, params: Params = Params(), y_ground: ArrayLike = 0.0,
               clearance: float | np.ndarray | None = None) -> BatchResult:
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
    apex, control = check_batch(apex, control, params)
    n = apex.shape[0]
    yg = column("y_ground", y_ground, n)
    # not column(): the neutral-angle search passes -inf to keep every apex
    clearance = params.l0 if clearance is None else np.asarray(clearance, dtype=float)
    # every step in the frame of its apex (x = 0 there), moved back at the end
    x0 = apex[:, APEX.x].copy()
    local = apex.copy()
    local[:, APEX.x] = 0.0
    kernel = _step_kernel()
    r = kernel(local, control, yg, params) if kernel is not None else _vm_steps(local, control, yg, params)
    status, apex_next = r["status"], r["apex"]
    bad = status < 0
    check_rows("apex.y", apex[:, APEX.y], ~bad,
               "below the touchdown height y_ground + r_td cos(theta_td)")
    ascent = np.isfinite(apex_next[:, APEX.y])
    status[ascent & (apex_next[:, APEX.y] - yg < clearance)] = STATUS_CODE[Status.LOW_APEX]
    if np.any(x0 != 0):
        for rows in (r["touchdown"], r["bottom"], r["liftoff"]):
            rows[:, EVENT.x] += x0
        apex_next[:, APEX.x] += x0
        r["x_toe"] = r["x_toe"] + x0
    return BatchResult(status, apex_next, r["touchdown"], r["bottom"], r["liftoff"], r["x_toe"],
                       r["stance_time"], r["t_apex"], yg)


# --- compiled: the whole step in C ----------------------------------------------------------

#: a status the kernel writes for an apex below its touchdown height (bad input)
_BAD_APEX = -1


def _constants() -> str:
    """The ``#define``s ``step_rows.c`` reads: every layout index, event code and status, and
    the failure status of each event, all from their one definition in Python."""
    lines = []
    for lay in (APEX, CONTROL, POLAR, EVENT, STANCE_STATE, STANCE_PARAM, PARAMS):
        lines += [f"#define {lay.name}_{f.upper()} {i}" for i, f in enumerate(lay.fields)]
        lines.append(f"#define {lay.name}_SIZE {lay.size}")
    # the copies of the polar state inside event rows and kernel states start at theta
    assert EVENT.offset(POLAR, "theta") and STANCE_STATE.offset(POLAR, "theta")
    lines += [f"#define CODE_{e.name} {int(e)}" for e in Event]
    lines += [f"#define STATUS_{s.name} {STATUS_CODE[s]}" for s in STATUSES]
    lines += [f"#define BAD_APEX {_BAD_APEX}", f"#define TIME_CHECK {_CHUNK}",
              f"#define MAX_STEPS {MAX_STEPS}LL"]
    cases = "".join(f"    case CODE_{e.name}: return STATUS_{st.name};\n"
                    for e, st in STATUS_OF_EVENT.items())
    lines.append("static int slipopt_failure(int code) {\n  switch (code) {\n" + cases
                 + f"    case CODE_NONE: return STATUS_{Status.NO_LIFTOFF.name};\n"
                 "    default: return STATUS_OK;\n  }\n}\n")
    return "\n".join(lines) + "\n"


def _step_functions() -> dict:
    """The generated functions of the step library, by the prefix of their ``#define``s."""
    return {"TD": flight.touchdown_polar(), "SETUP": stance_setup(), "CHUNK": stance_chunk(1),
            "EVENT_FN": stance_event(), "P2C": polar_to_cartesian(), "ASC": flight.liftoff_to_apex()}


def _signatures(fs: dict) -> str:
    """``#define PREFIX_IN_NAME i`` and ``PREFIX_OUT_NAME i`` for every function's inputs and
    outputs: the driver places arguments by name."""
    lines = []
    for prefix, f in fs.items():
        lines += [f"#define {prefix}_IN_{n.upper()} {i}" for i, n in enumerate(f.name_in())]
        lines += [f"#define {prefix}_OUT_{n.upper()} {i}" for i, n in enumerate(f.name_out())]
    return "\n".join(lines) + "\n"


#: the status code of a step that reached its next apex (``slipopt_step_rows``)
STEP_OK = _OK


def write_step_library(folder: Path) -> list[str]:
    """Write the whole exact step as C (``slipopt_step.c`` with its header, exporting
    ``slipopt_step_rows``) into ``folder``: the batch simulator's library, and the check of
    the exact-dynamics controller's every ok (``control.driver``). Returns the sources."""
    driver = (Path(__file__).with_name("step_rows.c")).read_text()
    fs = _step_functions()
    write_function(list(fs.values()), folder, "slipopt_step.c",
                   "\n" + _constants() + _signatures(fs) + driver)
    return ["slipopt_step.c"]


def _write_step_library(folder: Path) -> dict:
    return {"sources": write_step_library(folder)}


class _StepKernel:
    """``slipopt_step_rows`` of the compiled library, called on the rows of a batch."""

    _OUT = ("touchdown", "bottom", "liftoff", "apex", "x_toe", "stance_time", "t_apex", "status")

    def __init__(self, lib):
        fn = lib.dll.slipopt_step_rows
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_void_p] * (4 + len(self._OUT)) + [ctypes.c_longlong] * 2
        self._c = fn

    _WIDTH = {"touchdown": EVENT.size, "bottom": EVENT.size, "liftoff": EVENT.size,
              "apex": APEX.size, "x_toe": 1, "stance_time": 1, "t_apex": 1, "status": 1}

    def __call__(self, apex: np.ndarray, control: np.ndarray, yg: np.ndarray,
                 params: Params) -> dict[str, np.ndarray]:
        n = apex.shape[0]
        apex, control = np.ascontiguousarray(apex), np.ascontiguousarray(control)
        yg = np.ascontiguousarray(yg, dtype=float)
        par = np.array([getattr(params, f) for f in PARAMS.fields])
        # one block for every output, each a contiguous (n, width) part of it
        widths = [self._WIDTH[k] for k in self._OUT]
        block = np.full(n * sum(widths), np.nan)
        out, ptrs, at = {}, [a.ctypes.data for a in (apex, control, yg, par)], 0
        for k, w in zip(self._OUT, widths, strict=True):
            part = block[at:at + n * w]
            out[k] = part.reshape(n, w) if w > 1 else part
            ptrs.append(part.ctypes.data)
            at += n * w
        run_rows(lambda i0, i1: self._c(*ptrs, i0, i1), n, "slipopt_step_rows")
        out["status"] = out["status"].astype(int)
        return out


@cache
def _step_kernel() -> _StepKernel | None:
    lib = compiled("slipopt_step", ("step", _CHUNK), _write_step_library, __name__, "the exact batch simulator")
    return None if lib is None else _StepKernel(lib)


# --- without a compiler: the same Functions in the virtual machine, over all rows at once ----

def _vm_steps(apex: np.ndarray, control: np.ndarray, yg: np.ndarray,
              params: Params) -> dict[str, np.ndarray]:
    """The compiled kernel's outputs, computed with CasADi's virtual machine."""
    n = apex.shape[0]
    u = CONTROL.columns(control)
    td = evaluate_batch(flight.touchdown_polar(), n, **APEX.columns(apex), theta_td=u["theta_td"],
                        r_td=u["r_td"], y_ground=yg, m=params.m, g=params.g, f_wind=params.f_wind)
    q_td, t_td, x_toe = td["q_td"], td["t_fall"], td["x_toe"]
    status = np.where(td["valid"] > 0.5, 0, _BAD_APEX)
    status[(status == 0) & (q_td[POLAR.r_dot] >= 0)] = STATUS_CODE[Status.NO_LIFTOFF]
    touchdown = _event_rows(t_td, q_td, x_toe, yg)
    bottom = np.full((n, EVENT.size), np.nan)
    liftoff = np.full((n, EVENT.size), np.nan)

    run = status == _OK
    ev_b, t_b, q_b = _stance(q_td, t_td, u["k_c"], u["r_lo"], 0, params, run)
    _fail(status, run, ev_b)
    run = status == _OK
    q_b[POLAR.r_dot] = 0.0
    bottom[run] = _event_rows(t_b, q_b, x_toe, yg)[run]
    status[run & (q_b[POLAR.r] >= u["r_lo"])] = STATUS_CODE[Status.NO_LIFTOFF]

    run = status == _OK
    ev_l, t_lo, q_lo = _stance(q_b, t_b, u["k_d"], u["r_lo"], 1, params, run)
    _fail(status, run, ev_l)
    run = status == _OK
    q_lo[POLAR.r] = np.where(run, u["r_lo"], q_lo[POLAR.r])
    lo_rows = _event_rows(t_lo, q_lo, x_toe, yg)
    liftoff[run] = lo_rows[run]

    lo = EVENT.columns(lo_rows)
    ap = evaluate_batch(flight.liftoff_to_apex(), n, **{f: lo[f] for f in BODY.fields},
                        m=params.m, g=params.g, f_wind=params.f_wind)
    ascent = run & (ap["valid"] > 0.5)
    status[run & ~ascent] = STATUS_CODE[Status.LOW_APEX]
    apex_next = np.full((n, APEX.size), np.nan)
    apex_next[ascent] = APEX.stack(x=ap["x_apex"], y=ap["y_apex"], vx=ap["vx_apex"])[ascent]
    return dict(status=status, apex=apex_next, touchdown=touchdown, bottom=bottom, liftoff=liftoff,
                x_toe=x_toe, stance_time=np.where(run, t_lo - t_td, np.nan),
                t_apex=np.where(ascent, lo["t"] + ap["t_rise"], np.nan))


def _fail(status, run, ev):
    """Mark the failure class of every step in ``run`` whose subphase ended in ``ev`` other
    than its expected event (or in none)."""
    for e, st in STATUS_OF_EVENT.items():
        status[run & (ev == int(e))] = STATUS_CODE[st]
    status[run & (ev == int(Event.NONE))] = STATUS_CODE[Status.NO_LIFTOFF]


def _event_rows(t: np.ndarray, q: np.ndarray, x_toe: np.ndarray, yg: np.ndarray) -> np.ndarray:
    """``(n, 9)`` rows in the ``EVENT`` layout from times ``t`` and polar columns ``q``."""
    n = q.shape[1]
    b = evaluate_batch(polar_to_cartesian(), n, q=q, x_toe=x_toe, y_ground=yg)
    return EVENT.stack(t=t, **{f: b[f] for f in BODY.fields}, **POLAR.unpack(q))


def _stance(q0: np.ndarray, t0: np.ndarray, k: np.ndarray, r_lo: np.ndarray, phase: int, params: Params,
            run: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate one stance subphase for the columns in ``run``; returns ``(code, t, q)``."""
    n = q0.shape[1]
    m, l0, g = params.m, params.l0, params.g
    setup = evaluate_batch(stance_setup(), n, q0=q0, k=k, t0=t0, m=m, l0=l0, g=g)
    # one row per step: the (n, rows) layout of the kernels
    S = np.zeros((n, STANCE_STATE.size))
    S[:, STANCE_STATE.offset(POLAR, "theta")] = q0.T
    S[:, STANCE_STATE.t] = t0
    P = STANCE_PARAM.stack(k=k, h=setup["h"], r_lo=r_lo, phase=np.full(n, phase),
                           m=np.full(n, m), l0=np.full(n, l0), g=np.full(n, g),
                           f_wind=np.full(n, params.f_wind))
    t_end = setup["t_end"]
    idx = np.flatnonzero(run)
    chunk = stance_chunk(_CHUNK)
    for _ in range(MAX_STEPS // _CHUNK):  # as the C loop: at most MAX_STEPS steps, then no event
        if not idx.size:
            break
        S[idx] = mapped(chunk, idx.size)(S[idx].T, P[idx].T).full().T
        idx = idx[(S[idx, STANCE_STATE.done] < 0.5) & (S[idx, STANCE_STATE.t] < t_end[idx])]
    code = np.where(run, S[:, STANCE_STATE.code], 0).astype(int)
    q = np.full((POLAR.size, n), np.nan)
    t = np.full(n, np.nan)
    hit = np.flatnonzero(code > 0)
    if hit.size:
        qe, te = mapped(stance_event(), hit.size)(S[hit].T, P[hit].T)
        q[:, hit], t[hit] = qe.full(), te.full().ravel()
    return code, t, q
