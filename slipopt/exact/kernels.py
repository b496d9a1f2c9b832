"""Symbolic kernels of the batch stance integrator: fixed-step RK8 with exact event location.

The stance ODE (``slipopt.dynamics.stance``) is integrated with fixed steps of the 8th-order
Dormand-Prince tableau. A step whose end would cross an event surface is not taken; the state
before it is kept, and the event is then reached exactly (to integrator order) by one RK8 step
in the event function itself as independent variable (Henon's trick: ``dq/dg = f / (dg/dt)``).
The event surfaces are those of ``slipopt.dynamics.events``, linear in ``q``.

State column in the ``STANCE_STATE`` layout (the polar state, then ``t, done, code``);
parameter column in the ``STANCE_PARAM`` layout (``k, h, r_lo, phase, m, l0, g, f_wind``) with
``phase`` 0 (compression) or 1 (decompression); ``slipopt.layouts``.
"""

from __future__ import annotations

import math
from functools import cache

import casadi as ca

from ..dynamics.events import MAX_PERIODS, event_surfaces
from ..dynamics.stance import stance_expressions
from ..dynamics.tableau import rk8_step
from ..layouts import POLAR, STANCE_PARAM, STANCE_STATE
from ..symbolic import function, sym

__all__ = ["stance_setup", "stance_chunk", "stance_event", "STEP_SIZE", "MAX_STEPS"]

#: RK8 step in units of ``1 / omega_ref``, ``omega_ref = sqrt(k/m + 4 theta_dot^2 + g/l0)``.
STEP_SIZE = 0.1
#: The most RK8 steps one stance subphase may take: a subphase that has not met its event by
#: then ends with none (``no_liftoff``). Inside the documented input ranges a subphase takes at
#: most a few tens of thousands (``MAX_PERIODS`` spring periods at ``STEP_SIZE``).
MAX_STEPS = 1_000_000


def _polar(s):
    """The polar state inside a ``STANCE_STATE`` column."""
    return s[STANCE_STATE.offset(POLAR, "theta")]


@cache
def stance_setup() -> ca.Function:
    """The fixed RK8 step ``h`` [s] and the time limit ``t_end`` [s] of a stance subphase that
    starts at ``q0`` at time ``t0`` with stiffness ``k``: ``h = STEP_SIZE / omega_ref`` with
    ``omega_ref = sqrt(k/m + 4 theta_dot^2 + g/l0)`` (the spring, the leg's rotation and
    gravity), and ``MAX_PERIODS`` undamped spring periods after ``t0``."""
    q0 = POLAR.sym("q0")
    k, t0, m, l0, g = sym("k", "t0", "m", "l0", "g")
    omega_ref = ca.sqrt(k / m + 4 * q0[POLAR.theta_dot] ** 2 + g / l0)
    return function("stance_setup", dict(q0=q0, k=k, t0=t0, m=m, l0=l0, g=g),
                    dict(h=STEP_SIZE / omega_ref,
                         t_end=t0 + MAX_PERIODS * 2 * math.pi / ca.sqrt(k / m)))


@cache
def stance_chunk(steps: int) -> ca.Function:
    """``steps`` fixed RK8 steps with event detection: ``s, p -> s``."""
    s = STANCE_STATE.sym("s")
    p = STANCE_PARAM.sym("p")
    P = STANCE_PARAM.unpack(p)
    f = lambda q: stance_expressions(q, P["k"], P["m"], P["l0"], P["g"], P["f_wind"])  # noqa: E731 - a one-line local formula, named for its use
    surf = event_surfaces(P["r_lo"], P["phase"], P["l0"])
    x = s
    for _ in range(steps):
        q = _polar(x)
        t, done, code = x[STANCE_STATE.t], x[STANCE_STATE.done], x[STANCE_STATE.code]
        qn = rk8_step(f, q, P["h"])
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
        x = STANCE_STATE.pack(POLAR.unpack(ca.if_else(stop, q, qn)),
                              t=ca.if_else(stop, t, t + P["h"]), done=ca.logic_or(done > 0.5, hit),
                              code=ca.if_else(done > 0.5, code, new_code))
    return ca.Function(f"stance_chunk{steps}", [s, p], [x], ["s", "p"], ["s_next"], {"cse": True})


@cache
def stance_event() -> ca.Function:
    """Exact event state from the last state before the crossing: ``s, p -> q, t``.

    One RK8 step in ``g`` from ``g(q)`` to 0 (Henon's trick), ``g`` chosen by the state's
    ``code``.
    """
    s = STANCE_STATE.sym("s")
    p = STANCE_PARAM.sym("p")
    P = STANCE_PARAM.unpack(p)
    q, t, code = _polar(s), s[STANCE_STATE.t], s[STANCE_STATE.code]
    c = ca.SX.zeros(POLAR.size)
    d = ca.SX(0)
    for ev, cj, dj, _ in event_surfaces(P["r_lo"], P["phase"], P["l0"]):
        sel = code == int(ev)
        c = ca.if_else(sel, ca.DM(cj), c)
        d = ca.if_else(sel, dj, d)
    f = lambda q_: stance_expressions(q_, P["k"], P["m"], P["l0"], P["g"], P["f_wind"])  # noqa: E731 - a one-line local formula, named for its use

    # z = (q, t): the polar state followed by the time
    def dz_dg(z):
        fq = f(z[:POLAR.size])
        rate = ca.dot(c, fq)
        rate = ca.if_else(ca.fabs(rate) < 1e-300, 1e-300, rate)
        return ca.vertcat(fq, 1) / rate

    z = rk8_step(dz_dg, ca.vertcat(q, t), -(ca.dot(c, q) + d))
    return ca.Function("stance_event", [s, p], [z[:POLAR.size], z[POLAR.size]], ["s", "p"],
                       ["q", "t"], {"cse": True})
