"""Symbolic kernels of the batch stance integrator: fixed-step RK8 with exact event location.

The stance ODE (``slipopt.stance.dynamics``) is integrated with fixed steps of the 8th-order
Dormand-Prince tableau. A step whose end would cross an event surface is not taken; the state
before it is kept, and the event is then reached exactly (to integrator order) by one RK8 step
in the event function itself as independent variable (Henon's trick: ``dq/dg = f / (dg/dt)``).
All event surfaces are linear in ``q``: ``g = c . q + d``, crossing when ``g`` turns >= 0.

State column ``s = [theta, theta_dot, r, r_dot, t, done, code]``; parameter column
``p = [k, h, r_lo, phase, m, l0, g, f_wind]`` with ``phase`` 0 (compression) or 1 (decompression).
"""

from __future__ import annotations

import math
from enum import IntEnum
from functools import lru_cache

import casadi as ca

from ..stance.dynamics import stance_expressions
from .tableau import A, B

__all__ = ["Event", "N_STATE", "N_PARAM", "stance_chunk", "stance_event", "event_surfaces"]

N_STATE = 7
N_PARAM = 8
# Below this leg length [l0] the body is taken to have hit the ground at the toe.
COLLAPSE = 0.01


class Event(IntEnum):
    """Event codes of a stance subphase (0: none yet)."""

    NONE = 0
    BOTTOM = 1      # r_dot = 0 rising, compression ends (eq. 2.3)
    LIFTOFF = 2     # r = r_lo rising, decompression ends (eq. 2.4)
    REFOLD = 3      # r_dot = 0 falling in decompression: the leg stops short of r_lo
    FALL_FWD = 4    # theta = +pi/2
    FALL_BWD = 5    # theta = -pi/2
    COLLAPSE = 6    # r = COLLAPSE * l0


def event_surfaces(r_lo, phase, l0):
    """Rows ``(code, c, d, active)`` of every event surface ``g = c . q + d``."""
    comp = 1 - phase
    return [
        (Event.BOTTOM, [0, 0, 0, 1], 0, comp),
        (Event.LIFTOFF, [0, 0, 1, 0], -r_lo, phase),
        (Event.REFOLD, [0, 0, 0, -1], 0, phase),
        (Event.FALL_FWD, [1, 0, 0, 0], -math.pi / 2, 1),
        (Event.FALL_BWD, [-1, 0, 0, 0], -math.pi / 2, 1),
        (Event.COLLAPSE, [0, 0, -1, 0], COLLAPSE * l0, 1),
    ]


def _rk8(f, y, h):
    ks = []
    for a_row in A:
        yi = y
        for a, kj in zip(a_row, ks):
            if a != 0.0:
                yi = yi + h * a * kj
        ks.append(f(yi))
    return y + h * sum(b * kj for b, kj in zip(B, ks) if b != 0.0)


def _unpack(p):
    return {n: p[i] for i, n in enumerate(("k", "h", "r_lo", "phase", "m", "l0", "g", "f_wind"))}


@lru_cache(maxsize=None)
def stance_chunk(steps: int) -> ca.Function:
    """``steps`` fixed RK8 steps with event detection: ``s, p -> s``."""
    s = ca.SX.sym("s", N_STATE)
    p = ca.SX.sym("p", N_PARAM)
    P = _unpack(p)
    f = lambda q: stance_expressions(q, P["k"], P["m"], P["l0"], P["g"], P["f_wind"])  # noqa: E731
    surf = event_surfaces(P["r_lo"], P["phase"], P["l0"])
    x = s
    for _ in range(steps):
        q, t, done, code = x[:4], x[4], x[5], x[6]
        qn = _rk8(f, q, P["h"])
        hit = 0
        new_code = 0
        best = 2.0
        for ev, c, d, active in surf:
            c = ca.DM(c)
            g0 = ca.dot(c, q) + d
            g1 = ca.dot(c, qn) + d
            crossed = ca.logic_and(active > 0.5, g1 >= 0)
            frac = ca.if_else(crossed, g0 / ca.fmin(g0 - g1, -1e-300), 2.0)
            new_code = ca.if_else(frac < best, int(ev), new_code)
            best = ca.fmin(best, frac)
            hit = ca.logic_or(hit, crossed)
        stop = ca.logic_or(done > 0.5, hit)
        x = ca.vertcat(ca.if_else(stop, q, qn), ca.if_else(stop, t, t + P["h"]),
                       ca.logic_or(done > 0.5, hit), ca.if_else(done > 0.5, code, new_code))
    return ca.Function(f"stance_chunk{steps}", [s, p], [x], ["s", "p"], ["s_next"], {"cse": True})


@lru_cache(maxsize=None)
def stance_event() -> ca.Function:
    """Exact event state from the last state before the crossing: ``s, p -> q, t``.

    One RK8 step in ``g`` from ``g(q)`` to 0 (Henon's trick), ``g`` chosen by ``s[6]`` (the code).
    """
    s = ca.SX.sym("s", N_STATE)
    p = ca.SX.sym("p", N_PARAM)
    P = _unpack(p)
    q, t, code = s[:4], s[4], s[6]
    c = ca.SX.zeros(4)
    d = 0
    for ev, cj, dj, _ in event_surfaces(P["r_lo"], P["phase"], P["l0"]):
        sel = code == int(ev)
        c = ca.if_else(sel, ca.DM(cj), c)
        d = ca.if_else(sel, dj, d)
    f = lambda q_: stance_expressions(q_, P["k"], P["m"], P["l0"], P["g"], P["f_wind"])  # noqa: E731

    def dz_dg(z):
        fq = f(z[:4])
        rate = ca.dot(c, fq)
        rate = ca.if_else(ca.fabs(rate) < 1e-300, 1e-300, rate)
        return ca.vertcat(fq, 1) / rate

    z = _rk8(dz_dg, ca.vertcat(q, t), -(ca.dot(c, q) + d))
    return ca.Function("stance_event", [s, p], [z[:4], z[4]], ["s", "p"], ["q", "t"], {"cse": True})
