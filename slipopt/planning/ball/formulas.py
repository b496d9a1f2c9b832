"""The ball hopper of section 6.2.1 (the "controllable ball"): ballistic flight, an instantaneous
bounce on a virtual ground ``l0`` above the segment it lands on (eq. 6.3), and its one-step
deadbeat inverse ``u = F_a^-1(X_n, X_g)``.

Conventions (``docs/planning.md``): slipopt's ``x`` forward, ``y`` up, apex ``(x, y, vx)`` with
absolute heights; the thesis's ``(y, z, ydot)``. The control is ``BALL_CONTROL``:
``dx`` [m], the lift-off point's shift from the touchdown point; ``theta`` [rad], the tilt of
the virtual bounce surface; ``k`` [-], the gain on the velocity's normal component.

Eq. 6.3 read with spec-notes erratum 7: ``A`` acts on ``[x, y, vx, vy]``; its velocity block is
``I - (1 + k) n n^T`` with the bounce surface's normal ``n = (-sin(theta), cos(theta))`` (the
tangential velocity is kept, the normal one reversed and scaled by ``k``), and with ``B`` the
body lifts off at ``(x_td + dx, y_td)``.

Every formula is one SX Function; the flight parts are ``slipopt.dynamics.flight``'s, the
descent onto and the ascent from the virtual ground the planner's frame
(``planning.core.frame``: a body on a vertical "leg" of length ``l0``, which both hoppers use).
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ...dynamics import flight
from ...symbolic import function, sym
from ..core.frame import liftoff_for_goal, touchdown

__all__ = ["stance", "apex_map", "gain_terms", "reflection_inverse", "inverse", "goal_gain"]


@cache
def stance() -> ca.Function:
    """The touchdown-to-liftoff map of eq. 6.3, ``X_lo = A X_td + B``.

    Inputs: touchdown ``x_td, y_td, vx_td, vy_td`` [m, m/s] and the control ``dx, theta, k``.
    Outputs: ``x_lo, y_lo, vx_lo, vy_lo``.
    """
    x, y, vx, vy, dx, th, k = sym("x_td", "y_td", "vx_td", "vy_td", "dx", "theta", "k")
    s, c = ca.sin(th), ca.cos(th)
    a = ca.vertcat(ca.horzcat(1 - (1 + k) * s**2, 0.5 * (1 + k) * ca.sin(2 * th)),
                   ca.horzcat(0.5 * (1 + k) * ca.sin(2 * th), 1 - (1 + k) * c**2))
    v_lo = a @ ca.vertcat(vx, vy)
    return function("ball_stance", dict(x_td=x, y_td=y, vx_td=vx, vy_td=vy, dx=dx, theta=th, k=k),
                    dict(x_lo=x + dx, y_lo=y, vx_lo=v_lo[0], vy_lo=v_lo[1]))


@cache
def apex_map() -> ca.Function:
    """The apex return map ``F_a(X_n, u)`` of the ball hopper landing on a flat segment at
    ``y_ground`` [m]: flight (eq. 2.5), bounce (eq. 6.3), flight (eq. 2.8).

    Outputs: the next apex ``x_apex, y_apex, vx_apex``; the touchdown ``x_td, vx_td, vy_td``
    and lift-off ``x_lo, y_lo, vx_lo, vy_lo``; ``t_fall`` and ``t_rise`` [s]; ``valid`` (the
    apex is above the virtual ground and the ball leaves it upwards).
    """
    x, y, vx, dx, th, k, yg, m, g, l0, fw = sym("x", "y", "vx", "dx", "theta", "k", "y_ground",
                                                "m", "g", "l0", "f_wind")
    td = touchdown(x, y, vx, yg, m, g, l0, fw)
    lo = stance().call(dict(x_td=td["x_td"], y_td=td["y_td"], vx_td=td["vx_td"],
                            vy_td=td["vy_td"], dx=dx, theta=th, k=k))
    ap = flight.liftoff_to_apex().call(dict(x=lo["x_lo"], y=lo["y_lo"], vx=lo["vx_lo"],
                                            vy=lo["vy_lo"], m=m, g=g, f_wind=fw))
    return function(
        "ball_apex_map",
        dict(x=x, y=y, vx=vx, dx=dx, theta=th, k=k, y_ground=yg, m=m, g=g, l0=l0, f_wind=fw),
        dict(x_apex=ap["x_apex"], y_apex=ap["y_apex"], vx_apex=ap["vx_apex"], x_td=td["x_td"],
             vx_td=td["vx_td"], vy_td=td["vy_td"], x_lo=lo["x_lo"], y_lo=lo["y_lo"],
             vx_lo=lo["vx_lo"], vy_lo=lo["vy_lo"], t_fall=td["t_fall"], t_rise=ap["t_rise"],
             valid=ca.logic_and(td["valid"], ap["valid"])))


@cache
def gain_terms() -> ca.Function:
    """The gain ``k`` of the bounce that turns touchdown velocity ``a`` into lift-off velocity
    ``b``, as ``k = N / D`` (inverting eq. 6.3's velocity block).

    With the tangential component kept and the normal one scaled by ``-k``,
    ``|b|^2 - |a|^2 = (k^2 - 1) (a.n)^2`` and ``b - a`` is along ``n``; so
    ``N = |b|^2 - a.b`` and ``D = |a|^2 - a.b`` (``D > 0``: the ball comes at the surface).
    """
    ax, ay, bx, by = sym("vx_td", "vy_td", "vx_lo", "vy_lo")
    ab = ax * bx + ay * by
    return function("ball_gain_terms", dict(vx_td=ax, vy_td=ay, vx_lo=bx, vy_lo=by),
                    dict(N=bx**2 + by**2 - ab, D=ax**2 + ay**2 - ab))


@cache
def reflection_inverse() -> ca.Function:
    """The bounce control ``theta, k`` that maps touchdown velocity ``vx_td, vy_td`` onto
    lift-off velocity ``vx_lo, vy_lo`` (eq. 6.3 inverted): the surface's normal is along
    ``b - a``, ``theta = atan2(-(bx - ax), by - ay)``, ``k = N / D`` (``gain_terms``).
    ``D`` is returned: ``D <= 0`` has no bounce."""
    ax, ay, bx, by = sym("vx_td", "vy_td", "vx_lo", "vy_lo")
    t = gain_terms().call(dict(vx_td=ax, vy_td=ay, vx_lo=bx, vy_lo=by))
    th = ca.atan2(-(bx - ax), by - ay)
    return function("ball_reflection_inverse", dict(vx_td=ax, vy_td=ay, vx_lo=bx, vy_lo=by),
                    dict(theta=th, k=t["N"] / t["D"], D=t["D"]))


@cache
def inverse() -> ca.Function:
    """The one-step deadbeat inverse ``u = F_a^-1(X_n, X_g)`` (section 6.2.1) for a landing on
    the flat segment at ``y_ground``: the control ``dx, theta, k`` that takes apex ``x, y, vx``
    to apex ``x_g, y_g, vx_g`` exactly, unique when it exists.

    Outputs also ``x_td`` (the touchdown, fixed by the apex alone), ``D`` (``> 0``: the ball
    comes at the bounce surface) and ``valid`` (both apexes above the virtual ground).
    """
    x, y, vx, xg, yg_, vxg, yg, m, g, l0, fw = sym("x", "y", "vx", "x_g", "y_g", "vx_g",
                                                   "y_ground", "m", "g", "l0", "f_wind")
    td = touchdown(x, y, vx, yg, m, g, l0, fw)
    lo = liftoff_for_goal().call(dict(x_g=xg, y_g=yg_, vx_g=vxg, y_ground=yg, m=m, g=g, l0=l0,
                                      f_wind=fw))
    r = reflection_inverse().call(dict(vx_td=td["vx_td"], vy_td=td["vy_td"], vx_lo=lo["vx_lo"],
                                       vy_lo=lo["vy_lo"]))
    return function(
        "ball_inverse",
        dict(x=x, y=y, vx=vx, x_g=xg, y_g=yg_, vx_g=vxg, y_ground=yg, m=m, g=g, l0=l0, f_wind=fw),
        dict(dx=lo["x_lo"] - td["x_td"], theta=r["theta"], k=r["k"], x_td=td["x_td"], D=r["D"],
             valid=ca.logic_and(td["drop"] > 0, lo["valid"])))


def _isotropic_minimiser(q, a):
    """The minimiser of ``q(a) = c |a|^2 + l.a + q0`` (``c > 0``), from ``q`` itself: its
    gradient ``l`` and curvature ``2 c`` at ``a = 0``."""
    grad = ca.substitute(ca.gradient(q, a), a, ca.DM.zeros(a.shape))
    curv = ca.substitute(ca.hessian(q, a)[0][0, 0], a, ca.DM.zeros(a.shape))
    return -grad / curv


@cache
def goal_gain() -> ca.Function:
    """Whether one lift-off velocity ``b = (vx_lo, vy_lo)`` is reachable with a gain in
    ``[k_min, k_max]`` from *every* touchdown velocity ``a`` of the box
    ``[vx_min, vx_max] x [vy_min, vy_max]`` (the eq. 6.2 condition on the velocity).

    With ``N, D`` of ``gain_terms``, ``k in [k_min, k_max]`` and ``D > 0`` is
    ``N - k_min D >= 0``, ``k_max D - N >= 0`` and ``D > 0``. The first is concave in ``a``
    (``k_min > 0``): its minimum over the box is at a corner. The other two are isotropic
    convex quadratics: their minimum over the box is at the clamp of their free minimiser.
    Outputs the three minima ``low``, ``high``, ``approach``: the box is reachable all through
    exactly when ``low >= 0``, ``high >= 0`` and ``approach > 0``.
    """
    bx, by, x0, x1, y0, y1, kmin, kmax = sym("vx_lo", "vy_lo", "vx_min", "vx_max", "vy_min",
                                             "vy_max", "k_min", "k_max")
    a = ca.SX.sym("a", 2)
    t = gain_terms().call(dict(vx_td=a[0], vy_td=a[1], vx_lo=bx, vy_lo=by))
    low = t["N"] - kmin * t["D"]
    high = kmax * t["D"] - t["N"]

    def at(expr, ax, ay):
        return ca.substitute(expr, a, ca.vertcat(ax, ay))

    def clamped(expr):
        am = _isotropic_minimiser(expr, a)
        return at(expr, ca.fmin(ca.fmax(am[0], x0), x1), ca.fmin(ca.fmax(am[1], y0), y1))

    corners = [at(low, ax, ay) for ax in (x0, x1) for ay in (y0, y1)]
    return function(
        "ball_goal_gain",
        dict(vx_lo=bx, vy_lo=by, vx_min=x0, vx_max=x1, vy_min=y0, vy_max=y1, k_min=kmin,
             k_max=kmax),
        dict(low=ca.fmin(ca.fmin(corners[0], corners[1]), ca.fmin(corners[2], corners[3])),
             high=clamped(high), approach=clamped(t["D"])))
