"""The reference exact simulator: one apex-to-apex step of the hybrid SLIP on any terrain.

Flight is analytic (``slipopt.dynamics.flight``); stance is integrated by
``scipy.integrate.solve_ivp`` (DOP853, ``rtol = atol = 1e-12``) on the CasADi stance dynamics,
with terminal events on the same event surfaces as the batch integrator
(``slipopt.dynamics.events``). Physical failures come back as a ``StepResult`` with a status; bad
input raises ``ValueError``.

A step runs descent -> touchdown -> compression (``k_c``) -> bottom -> decompression (``k_d``)
-> liftoff -> ascent -> apex; each phase below is one function, and ``_Record`` collects the
events reached and, on request, the dense trajectory.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ..dynamics import flight
from ..dynamics.coordinates import polar_to_cartesian
from ..dynamics.events import MAX_PERIODS, STATUS_OF_EVENT, Event, event_state, event_surfaces
from ..dynamics.footholds import face_word, find_foothold, low_apex_message
from ..dynamics.stance import stance_rhs
from ..layouts import BODY, POLAR
from ..quantities import Apex, Control, Params, check_leg_mass, clearance_of
from ..results import NO_ASCENT, EventState, Status, StepResult, Trajectory
from ..symbolic import evaluate, evaluate_batch
from ..terrain import Terrain

__all__ = ["step"]

# phase codes of the dense trajectory (``Trajectory.phase``)
_DESCENT, _COMPRESSION, _DECOMPRESSION, _ASCENT = 0, 1, 2, 3
_EVENT_WORDS = {Event.FALL_FWD: "the leg angle passes +pi/2",
                Event.FALL_BWD: "the leg angle passes -pi/2",
                Event.COLLAPSE: "the body hits the ground or a wall",
                Event.REFOLD: "the leg stops extending before reaching r_lo"}


def step(apex: Apex, control: Control, params: Params = Params(),
         terrain: Terrain | str | list[Any] | None = None, *,
         dense: bool = False, clearance: float | None = None,
         rtol: float = 1e-12, atol: float = 1e-12, leg_mass: float = 0.0) -> StepResult:
    """Simulate one step of the exact SLIP from ``apex`` with control ``u`` (eq. 5.1).

    Parameters
    ----------
    apex : Apex
        Starting apex ``(x, y, vx)``, absolute coordinates [m, m, m/s].
    control : Control
        ``u = [theta_td, r_td, r_lo, k_c, k_d]``; the leg is placed at ``theta_td`` at apex.
    params : Params
        ``m, l0, g`` and the horizontal wind force ``f_wind`` [N].
    terrain : Terrain, path, list of segments or None
        Ground; flat at height 0 by default.
    dense : bool
        Also return the body trajectory (``StepResult.trajectory``).
    clearance : float, optional
        Minimum height of the next apex above the ground under it [m]; default ``l0``
        (room to swing a rest-length leg vertically). Below it the status is ``LOW_APEX``.
    leg_mass : float
        A leg of this mass (a share of ``m``, in [0, 0.5)) latched to the body at liftoff
        (``flight.leg_latch``): the body flies on with its velocity divided by ``1 +
        leg_mass``. 0 (the default) is the thesis's massless leg. ``liftoff`` is the state
        before the latch.

    Returns
    -------
    StepResult
    """
    terrain = Terrain.load(terrain)
    if not isinstance(apex, Apex) or not isinstance(control, Control):
        raise ValueError("apex must be an Apex and control a Control")
    control.check_against(params)
    clearance = clearance_of(clearance, params)
    leg_mass = check_leg_mass(leg_mass)
    rec = _Record(dense, params)
    # in the frame of the starting apex: no digits are lost to a large x
    local = Apex(0.0, apex.y, apex.vx)
    return _run(local, control, params, terrain.shifted(apex.x), clearance, rec,
                (rtol, atol), apex.x, leg_mass).translated(apex.x)


class _Record:
    """What one step has reached so far: its events and, when ``dense``, trajectory pieces."""

    def __init__(self, dense: bool, params: Params) -> None:
        self.dense, self.p = dense, params
        self.events: dict[str, Any] = {}
        self.pieces: list[tuple[np.ndarray, ...]] = []  # (t, x, y, phase) arrays

    def result(self, status: Status, message: str = "", **kw: Any) -> StepResult:
        traj = None
        if self.dense and self.pieces:
            t, x, y, ph = (np.concatenate(z) for z in zip(*self.pieces, strict=True))
            traj = Trajectory(t, x, y, ph.astype(int))
        return StepResult(status, message, trajectory=traj, **self.events, **kw)

    def flight(self, body: dict[str, float], t0: float, duration: float, phase: int) -> None:
        """A flight piece from the ``BODY`` state ``body`` at time ``t0``."""
        if not self.dense or duration <= 0:
            return
        t = np.linspace(0.0, duration, 64)
        p = self.p
        b = evaluate_batch(flight.ballistic(), t.size, **{f + "0": body[f] for f in BODY.fields},
                           t=t, m=p.m, g=p.g, f_wind=p.f_wind)
        self.pieces.append((t0 + t, b["x"], b["y"], np.full(t.size, phase)))

    def stance(self, sol: Any, t0: float, t1: float, phase: int, x_toe: float, yg: float) -> None:
        """A stance piece of the dense solution ``sol`` over ``[0, t1]`` after ``t0``."""
        if not self.dense or t1 <= 0:
            return
        ts = np.linspace(0.0, t1, 128)
        b = evaluate_batch(polar_to_cartesian(), ts.size, q=sol(ts), x_toe=x_toe, y_ground=yg)
        self.pieces.append((t0 + ts, b["x"], b["y"], np.full(ts.size, phase)))


def _run(a: Apex, u: Control, p: Params, terr: Terrain, clearance: float, rec: _Record,
         tol: tuple[float, float], frame_x: float, leg_mass: float = 0.0) -> StepResult:
    """The step from ``a`` in the frame that starts at ``x = frame_x`` (messages give world x)."""
    fh = find_foothold(a, u, p, terr, frame_x)
    rec.flight(dict(x=a.x, y=a.y, vx=a.vx, vy=0.0), 0.0, fh.t, _DESCENT)
    if fh.status is not Status.OK:
        return rec.result(fh.status, fh.message)
    yg = fh.y_ground
    assert yg is not None  # a descent that ends OK has found its foothold

    td = evaluate(flight.touchdown_polar(), x=a.x, y=a.y, vx=a.vx, theta_td=u.theta_td,
                  r_td=u.r_td, y_ground=yg, m=p.m, g=p.g, f_wind=p.f_wind)
    x_toe, t_td, q_td = td["x_toe"], td["t_fall"], td["q_td"]
    rec.events["touchdown"] = event_state(t_td, q_td, x_toe, yg)
    base = dict(x_toe=x_toe, y_ground=yg)
    if q_td[POLAR.r_dot] >= 0:
        return rec.result(Status.NO_LIFTOFF, "the leg is not compressing at touchdown "
                                             "(r_dot >= 0)", **base)
    stance = _Stance(u, p, terr, x_toe, yg, rec, tol)

    # compression with k_c until the bottom (r_dot = 0), eq. 2.3
    ev, t_b, q_b = stance.subphase(q_td, t_td, u.k_c, 0)
    if ev is not Event.BOTTOM:
        return _stance_failure(rec, ev, "compression", base)
    q_b[POLAR.r_dot] = 0.0
    rec.events["bottom"] = event_state(t_b, q_b, x_toe, yg)
    if q_b[POLAR.r] >= u.r_lo:
        return rec.result(Status.NO_LIFTOFF,
                          f"the leg compresses only to r_b = {q_b[POLAR.r]:.6g}, never below "
                          f"r_lo = {u.r_lo!r}, so it cannot re-extend to it", **base)

    # decompression with k_d until liftoff (r = r_lo), eq. 2.4
    ev, t_lo, q_lo = stance.subphase(q_b, t_b, u.k_d, 1)
    if ev is not Event.LIFTOFF:
        return _stance_failure(rec, ev, "decompression", base)
    q_lo[POLAR.r] = u.r_lo
    lo = event_state(t_lo, q_lo, x_toe, yg)
    rec.events["liftoff"] = lo
    base["stance_time"] = float(t_lo - t_td)
    return _ascent(lo, p, terr, yg, clearance, rec, base, frame_x, leg_mass)


def _ascent(lo: EventState, p: Params, terr: Terrain, yg: float, clearance: float, rec: _Record,
            base: dict[str, Any], frame_x: float, leg_mass: float = 0.0) -> StepResult:
    """Liftoff to the next apex (eq. 2.8, corrected), with the body checked against the terrain;
    with a ``leg_mass``, from the velocity after the leg's latch (``flight.leg_latch``)."""
    if lo.vy <= 0:
        return rec.result(Status.LOW_APEX, NO_ASCENT, **base)
    body = {f: getattr(lo, f) for f in BODY.fields}
    if leg_mass:
        after = evaluate(flight.leg_latch(), vx=body["vx"], vy=body["vy"], leg_mass=leg_mass)
        body.update(vx=after["vx_after"], vy=after["vy_after"])
    ap = evaluate(flight.liftoff_to_apex(), **body, m=p.m, g=p.g, f_wind=p.f_wind)
    path = flight.flight_path(body["x"], body["y"], body["vx"], body["vy"], p.m, p.g, p.f_wind)
    body_hit = terr.first_entry(path, ap["t_rise"])
    rec.flight(body, lo.t, body_hit.t if body_hit else ap["t_rise"], _ASCENT)
    if body_hit is not None:
        return rec.result(Status.BODY_COLLISION,
                          f"body hits the {face_word(body_hit)} at x = "
                          f"{body_hit.x + frame_x:.6g} in ascent",
                          **base)
    nxt = Apex.computed(ap["x_apex"], ap["y_apex"], ap["vx_apex"])
    base.update(apex=nxt, t_apex=float(lo.t + ap["t_rise"]))
    low = low_apex_message(nxt, terr, yg, clearance)
    return rec.result(Status.LOW_APEX, low, **base) if low else rec.result(Status.OK, **base)


def _stance_failure(rec: _Record, ev: Event | None, phase_name: str, base: dict[str, Any]) -> StepResult:
    if ev is None:
        return rec.result(Status.NO_LIFTOFF, f"no event within {MAX_PERIODS:g} spring "
                                             f"periods of {phase_name}", **base)
    return rec.result(STATUS_OF_EVENT[ev], f"{_EVENT_WORDS[ev]} during {phase_name}", **base)


class _Surface:
    """One event surface ``c . q + d = 0`` as ``solve_ivp`` takes it: terminal, crossed
    upwards, and named by its ``Event`` code."""

    terminal = True
    direction = 1.0

    def __init__(self, code: int, c: np.ndarray, d: float) -> None:
        self.code, self.c, self.d = code, c, d

    def __call__(self, _t: float, q: np.ndarray) -> float:
        return float(self.c @ q + self.d)


class _Stance:
    """Integrates the stance subphases of one step about its toe ``(x_toe, yg)``."""

    def __init__(self, u: Control, p: Params, terr: Terrain, x_toe: float, yg: float, rec: _Record,
                 tol: tuple[float, float]) -> None:
        self.u, self.p, self.terr, self.x_toe, self.yg, self.rec = u, p, terr, x_toe, yg, rec
        self.rtol, self.atol = tol

    def subphase(self, q0, t0, k, phase):
        """Integrate one stance subphase; returns ``(event, t, q)`` of the terminal event
        (``event`` None when none fired within ``MAX_PERIODS``)."""
        p = self.p
        rhs = stance_rhs()

        def f(_t, q):
            return rhs(q, k, p.m, p.l0, p.g, p.f_wind).full().ravel()

        events = [_Surface(code, np.asarray(c, dtype=float), d)
                  for code, c, d, active in event_surfaces(self.u.r_lo, phase, p.l0) if active]
        t_end = MAX_PERIODS * 2 * math.pi / math.sqrt(k / p.m)
        sol = solve_ivp(f, (0.0, t_end), np.asarray(q0, dtype=float), method="DOP853",
                        rtol=self.rtol, atol=self.atol, events=events, dense_output=True)
        assert sol.t_events is not None and sol.y_events is not None  # asked for by events=
        fired = [(te[0], e.code, ye[0])
                 for te, ye, e in zip(sol.t_events, sol.y_events, events, strict=True) if len(te)]
        first = min(fired, key=lambda z: z[0]) if fired else None
        t_stop = first[0] if first is not None else sol.t[-1]
        piece = _COMPRESSION + phase
        collision = self._collision(sol.sol, t_stop)
        if collision is not None:
            t_c, q_c = collision
            self.rec.stance(sol.sol, t0, t_c, piece, self.x_toe, self.yg)
            return Event.COLLAPSE, t0 + t_c, q_c
        self.rec.stance(sol.sol, t0, t_stop, piece, self.x_toe, self.yg)
        if first is None:
            return None, t0 + sol.t[-1], sol.y[:, -1]
        t_ev, code, q_ev = first
        return Event(code), t0 + t_ev, np.array(q_ev)

    def _collision(self, sol, t_stop):
        """First time the body enters the ground (a wall beside the toe), by dense sampling
        and bisection on the dense solution."""
        if len(self.terr.segments) == 1 or t_stop <= 0:
            return None
        ts = np.linspace(0.0, t_stop, 257)
        solid = self._solid(sol(ts))
        if not solid.any():
            return None
        i = int(np.argmax(solid))
        lo, hi = ts[max(i - 1, 0)], ts[i]
        for _ in range(60):
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if self._solid(sol(np.array([mid])))[0] else (mid, hi)
        return hi, sol(hi)

    def _solid(self, Q):
        b = evaluate_batch(polar_to_cartesian(), Q.shape[1], q=Q, x_toe=self.x_toe,
                           y_ground=self.yg)
        return np.array([self.terr.is_solid(x, y) for x, y in zip(b["x"], b["y"], strict=True)])
