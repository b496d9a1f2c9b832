"""The reference exact simulator: one apex-to-apex step of the hybrid SLIP on any terrain.

Flight is analytic (``slipopt.flight``); stance is integrated by ``scipy.integrate.solve_ivp``
(DOP853, ``rtol = atol = 1e-12``) on the CasADi stance dynamics, with terminal events on the
same event surfaces as the batch integrator (``slipopt.exact.kernels.event_surfaces``).
Physical failures come back as a ``StepResult`` with a status; bad input raises ``ValueError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .. import flight
from ..coordinates import cartesian_to_polar, polar_to_cartesian
from ..model import Apex, Control, Params, check_finite
from ..stance.dynamics import stance_rhs
from ..symbolic import evaluate, evaluate_batch
from ..terrain import Terrain
from .kernels import Event, event_surfaces
from .results import EventState, Status, StepResult, Trajectory

__all__ = ["step", "find_foothold", "Foothold", "low_apex_message"]

#: Longest stance subphase integrated before giving up, in undamped spring periods.
MAX_PERIODS = 20.0
#: The failure class of each terminal stance event other than bottom and liftoff.
STATUS_OF_EVENT = {Event.FALL_FWD: Status.FALL, Event.FALL_BWD: Status.FALL,
                    Event.COLLAPSE: Status.BODY_COLLISION, Event.REFOLD: Status.NO_LIFTOFF}


def step(apex: Apex, control: Control, params: Params = Params(), terrain=None, *,
         dense: bool = False, clearance: float | None = None,
         rtol: float = 1e-12, atol: float = 1e-12) -> StepResult:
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

    Returns
    -------
    StepResult
    """
    terrain = Terrain.load(terrain)
    if not isinstance(apex, Apex) or not isinstance(control, Control):
        raise ValueError("apex must be an Apex and control a Control")
    control.check_against(params)
    clearance = params.l0 if clearance is None else check_finite("clearance", clearance)
    sim = _Step(apex, control, params, terrain, dense, rtol, atol)
    return sim.run(clearance)


@dataclass(frozen=True)
class Foothold:
    """Where the descending toe meets the ground: ``status`` OK with the ground height
    ``y_ground`` of the foothold, or the descent's failure; ``t`` [s] is the time from apex to
    the contact or failure."""

    status: Status
    message: str
    t: float
    y_ground: float | None = None


def find_foothold(apex: Apex, control: Control, params: Params, terrain: Terrain) -> Foothold:
    """Follow the toe (placed at ``theta_td``, ``r_td``) and the body down from apex.

    Raises ``ValueError`` if the toe would start under the ground. Failures: the body hits the
    ground or a wall first (BODY_COLLISION), the toe falls past the terrain or into a hole
    (HOLE), or hits a wall (TOE_WALL).
    """
    a, u, p, terr = apex, control, params, terrain
    toe0 = (a.x + u.r_td * math.sin(u.theta_td), a.y - u.r_td * math.cos(u.theta_td))
    if terr.is_solid(*toe0):
        raise ValueError(
            f"apex y = {a.y!r} is below the touchdown height: with theta_td = {u.theta_td!r} "
            f"and r_td = {u.r_td!r} the toe would start at y = {toe0[1]!r}, under the ground "
            f"at height {terr.height_at(toe0[0])!r}"
        )
    finite = [s.height for s in terr.segments]
    t_max = math.sqrt(2 * max(toe0[1] - (min(finite) - p.l0), 0.0) / p.g) + 1.0
    acc = (p.f_wind / p.m, -p.g)
    toe_hit = terr.covered().first_entry(toe0, (a.vx, 0.0), acc, t_max)
    t_contact = toe_hit.t if toe_hit else t_max
    body_hit = terr.first_entry((a.x, a.y), (a.vx, 0.0), acc, t_contact)
    if body_hit is not None:
        return Foothold(Status.BODY_COLLISION,
                        f"body hits the {_face(body_hit)} at x = {body_hit.x:.6g} in descent",
                        body_hit.t)
    if toe_hit is None:
        return Foothold(Status.HOLE, "the toe falls past the end of the terrain", t_max)
    if toe_hit.face == "wall":
        return Foothold(Status.TOE_WALL, f"toe hits a wall at x = {toe_hit.x:.6g}, "
                                         f"y = {toe_hit.y:.6g}", toe_hit.t)
    seg = terr.segments[toe_hit.segment] if toe_hit.segment is not None else None
    if seg is None or not seg.foothold:
        return Foothold(Status.HOLE, f"toe comes down on a hole at x = {toe_hit.x:.6g}", toe_hit.t)
    return Foothold(Status.OK, "", toe_hit.t, seg.height)


def low_apex_message(apex: Apex, terrain: Terrain, y_ground: float, clearance: float) -> str:
    """Why ``apex`` is below the leg's clearance over the ground under it (``""`` if it is not).

    The ground under the apex is the terrain's; past the terrain's ends, the stance ground
    ``y_ground``.
    """
    h = terrain.height_at(apex.x)
    h = y_ground if not math.isfinite(h) else h
    if apex.y - h >= clearance:
        return ""
    return f"next apex {apex.y - h:.6g} m above the ground, below the clearance {clearance:.6g} m"


class _Step:
    """The state of one step being simulated (internal)."""

    def __init__(self, apex, control, params, terrain, dense, rtol, atol):
        self.apex, self.u, self.p, self.terrain = apex, control, params, terrain
        self.dense, self.rtol, self.atol = dense, rtol, atol
        self.a_w = params.f_wind / params.m
        self.events: dict = {}
        self.pieces: list = []  # (t, x, y, phase) arrays of the dense trajectory

    def result(self, status, message="", **kw):
        traj = None
        if self.dense and self.pieces:
            t, x, y, ph = (np.concatenate(z) for z in zip(*self.pieces))
            traj = Trajectory(t, x, y, ph.astype(int))
        return StepResult(status, message, trajectory=traj, **self.events, **kw)

    def flight_piece(self, state, t0, duration, phase):
        if not self.dense or duration <= 0:
            return
        t = np.linspace(0.0, duration, 64)
        p = self.p
        b = evaluate_batch(flight.ballistic(), t.size, x0=state[0], y0=state[1], vx0=state[2],
                           vy0=state[3], t=t, m=p.m, g=p.g, f_wind=p.f_wind)
        self.pieces.append((t0 + t, b["x"], b["y"], np.full(t.size, phase)))

    # phases ---------------------------------------------------------------------------------
    def run(self, clearance):
        a, u, p, terr = self.apex, self.u, self.p, self.terrain
        fh = find_foothold(a, u, p, terr)
        self.flight_piece((a.x, a.y, a.vx, 0.0), 0.0, fh.t, 0)
        if fh.status is not Status.OK:
            return self.result(fh.status, fh.message)
        yg = fh.y_ground

        td = evaluate(flight.apex_to_touchdown(), x=a.x, y=a.y, vx=a.vx, theta_td=u.theta_td,
                      r_td=u.r_td, y_ground=yg, m=p.m, g=p.g, f_wind=p.f_wind)
        x_toe, t_td = td["x_toe"], td["t_fall"]
        q_td = evaluate(cartesian_to_polar(), x=td["x_td"], y=td["y_td"], vx=td["vx_td"], vy=td["vy_td"],
                        x_toe=x_toe, y_ground=yg)["q"]
        q_td[0], q_td[2] = u.theta_td, u.r_td  # exact by construction; drop the rounding
        self.events["touchdown"] = self.event_state(t_td, q_td, x_toe, yg)
        base = dict(x_toe=x_toe, y_ground=yg)
        if q_td[3] >= 0:
            return self.result(Status.NO_LIFTOFF, "the leg is not compressing at touchdown "
                                                   "(r_dot >= 0)", **base)

        # Compression with k_c until the bottom (r_dot = 0), eq. 2.3.
        ev, t_b, q_b = self.stance(q_td, t_td, u.k_c, 0, x_toe, yg)
        if ev is not Event.BOTTOM:
            return self.stance_failure(ev, "compression", base)
        q_b[3] = 0.0
        self.events["bottom"] = self.event_state(t_b, q_b, x_toe, yg)
        if q_b[2] >= u.r_lo:
            return self.result(Status.NO_LIFTOFF,
                               f"the leg compresses only to r_b = {q_b[2]:.6g}, never below "
                               f"r_lo = {u.r_lo!r}, so it cannot re-extend to it", **base)

        # Decompression with k_d until liftoff (r = r_lo), eq. 2.4.
        ev, t_lo, q_lo = self.stance(q_b, t_b, u.k_d, 1, x_toe, yg)
        if ev is not Event.LIFTOFF:
            return self.stance_failure(ev, "decompression", base)
        q_lo[2] = u.r_lo
        lo = self.event_state(t_lo, q_lo, x_toe, yg)
        self.events["liftoff"] = lo
        base["stance_time"] = float(t_lo - t_td)
        if lo.vy <= 0:
            return self.result(Status.LOW_APEX, "no ascent after liftoff (vy <= 0)", **base)

        # Ascent to the next apex (eq. 2.8, corrected).
        ap = evaluate(flight.liftoff_to_apex(), x=lo.x, y=lo.y, vx=lo.vx, vy=lo.vy, m=p.m,
                      g=p.g, f_wind=p.f_wind)
        body_hit = terr.first_entry((lo.x, lo.y), (lo.vx, lo.vy), (self.a_w, -p.g), ap["t_rise"])
        self.flight_piece((lo.x, lo.y, lo.vx, lo.vy), t_lo,
                          body_hit.t if body_hit else ap["t_rise"], 3)
        if body_hit is not None:
            return self.result(Status.BODY_COLLISION,
                               f"body hits the {_face(body_hit)} at x = {body_hit.x:.6g} in ascent",
                               **base)
        nxt = Apex(ap["x_apex"], ap["y_apex"], ap["vx_apex"])
        base.update(apex=nxt, t_apex=float(t_lo + ap["t_rise"]))
        low = low_apex_message(nxt, terr, yg, clearance)
        return self.result(Status.LOW_APEX, low, **base) if low else self.result(Status.OK, **base)

    def stance(self, q0, t0, k, phase, x_toe, yg):
        """Integrate one stance subphase; returns ``(event, t, q)`` of the terminal event."""
        p, u = self.p, self.u
        rhs = stance_rhs()

        def f(_t, q):
            return rhs(q, k, p.m, p.l0, p.g, p.f_wind).full().ravel()

        events = []
        for code, c, d, active in event_surfaces(u.r_lo, phase, p.l0):
            if not active:
                continue
            c = np.asarray(c, dtype=float)
            fun = (lambda c_, d_: (lambda _t, q: float(c_ @ q + d_)))(c, d)
            fun.terminal, fun.direction, fun.code = True, 1.0, code
            events.append(fun)
        t_end = MAX_PERIODS * 2 * math.pi / math.sqrt(k / p.m)
        sol = solve_ivp(f, (0.0, t_end), np.asarray(q0, dtype=float), method="DOP853",
                        rtol=self.rtol, atol=self.atol, events=events, dense_output=True)
        fired = [(te[0], e.code, ye[0]) for te, ye, e in zip(sol.t_events, sol.y_events, events)
                 if len(te)]
        first = min(fired, key=lambda z: z[0]) if fired else None
        t_stop = first[0] if fired else sol.t[-1]
        collision = self.stance_collision(sol.sol, t_stop, x_toe, yg)
        if collision is not None:
            t_c, q_c = collision
            self.stance_piece(sol.sol, t0, t_c, phase, x_toe, yg)
            return Event.COLLAPSE, t0 + t_c, q_c
        self.stance_piece(sol.sol, t0, t_stop, phase, x_toe, yg)
        if first is None:
            return None, t0 + sol.t[-1], sol.y[:, -1]
        t_ev, code, q_ev = first
        return Event(code), t0 + t_ev, np.array(q_ev)

    def stance_collision(self, sol, t_stop, x_toe, yg):
        """First time the body enters the ground (a wall beside the toe), by dense sampling."""
        if len(self.terrain.segments) == 1 or t_stop <= 0:
            return None
        ts = np.linspace(0.0, t_stop, 257)
        solid = self._solid(sol(ts), x_toe, yg)
        if not solid.any():
            return None
        i = int(np.argmax(solid))
        lo, hi = ts[max(i - 1, 0)], ts[i]
        g = lambda t: 0.5 - float(self._solid(sol(np.array([t])), x_toe, yg)[0])  # noqa: E731
        for _ in range(60):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
        return hi, sol(hi)

    def _solid(self, Q, x_toe, yg):
        b = evaluate_batch(polar_to_cartesian(), Q.shape[1], q=Q, x_toe=x_toe, y_ground=yg)
        return np.array([self.terrain.is_solid(x, y) for x, y in zip(b["x"], b["y"])])

    def stance_piece(self, sol, t0, t1, phase, x_toe, yg):
        if not self.dense or t1 <= 0:
            return
        ts = np.linspace(0.0, t1, 128)
        b = evaluate_batch(polar_to_cartesian(), ts.size, q=sol(ts), x_toe=x_toe, y_ground=yg)
        self.pieces.append((t0 + ts, b["x"], b["y"], np.full(ts.size, phase + 1)))

    def stance_failure(self, ev, phase_name, base):
        if ev is None:
            return self.result(Status.NO_LIFTOFF, f"no event within {MAX_PERIODS:g} spring "
                                                   f"periods of {phase_name}", **base)
        status = STATUS_OF_EVENT[ev]
        words = {Event.FALL_FWD: "the leg angle passes +pi/2", Event.FALL_BWD:
                 "the leg angle passes -pi/2", Event.COLLAPSE: "the body hits the ground or a wall",
                 Event.REFOLD: "the leg stops extending before reaching r_lo"}[ev]
        return self.result(status, f"{words} during {phase_name}", **base)

    def event_state(self, t, q, x_toe, yg) -> EventState:
        b = evaluate(polar_to_cartesian(), q=q, x_toe=x_toe, y_ground=yg)
        return EventState(float(t), b["x"], b["y"], b["vx"], b["vy"], *map(float, q))


def _face(entry) -> str:
    return "ground" if entry.face == "top" else "wall"
