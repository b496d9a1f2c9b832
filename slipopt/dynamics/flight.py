"""Flight phase: ballistic maps between apex, touchdown and liftoff (eqs. 2.5 and 2.8), and energy.

All maps include an optional constant horizontal force ``f_wind`` [N] (chapter 6), which makes the
horizontal motion uniformly accelerated. Eq. 2.8 is used in its corrected form (spec-notes
erratum 2): the apex is ``vy^2 / (2 g)`` above the liftoff point, not above the ground.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..layouts import POLAR
from ..symbolic import evaluate, function, sym
from ..terrain import QuadraticPath
from .coordinates import cartesian_to_polar, leg_vector

__all__ = ["energy", "ballistic", "path_coefficients", "flight_path", "descent", "apex_to_touchdown",
           "touchdown_polar", "liftoff_to_apex"]


def _ballistic(x, y, vx, vy, t, a, g):
    """SX state after ``t`` seconds of flight under accelerations ``(a, -g)``."""
    return x + vx * t + a * t**2 / 2, y + vy * t - g * t**2 / 2, vx + a * t, vy - g * t


@cache
def energy() -> ca.Function:
    """Mechanical energy of the body in flight, ``E = m (vx^2 + vy^2) / 2 + m g y`` [J].

    ``y`` is absolute height; at apex ``vy = 0`` and this is the E of eq. 5.3.
    """
    y, vx, vy, m, g = sym("y", "vx", "vy", "m", "g")
    return function("energy", dict(y=y, vx=vx, vy=vy, m=m, g=g),
                    dict(E=m * (vx**2 + vy**2) / 2 + m * g * y))


@cache
def ballistic() -> ca.Function:
    """Body state ``x, y, vx, vy`` after ``t`` [s] of flight from ``x0, y0, vx0, vy0``."""
    x, y, vx, vy, t, m, g, fw = sym("x0", "y0", "vx0", "vy0", "t", "m", "g", "f_wind")
    xt, yt, vxt, vyt = _ballistic(x, y, vx, vy, t, fw / m, g)
    return function("ballistic", dict(x0=x, y0=y, vx0=vx, vy0=vy, t=t, m=m, g=g, f_wind=fw),
                    dict(x=xt, y=yt, vx=vxt, vy=vyt))


def _coefficients(pos, t):
    """Coefficients ``(c0, c1, c2)`` of ``pos(t)``, exact for a path quadratic in ``t``: its
    value, slope and half its curvature at ``t = 0``, from the expression itself."""
    d1 = ca.jacobian(pos, t)
    d2 = ca.jacobian(d1, t)
    return [ca.substitute(e, t, 0) for e in (pos, d1, d2 / 2)]


@cache
def path_coefficients() -> ca.Function:
    """The flight path of ``ballistic`` as polynomials in ``t``: ``x(t) = cx[0] + cx[1] t +
    cx[2] t^2`` and likewise ``cy``, for root finding against terrain (``QuadraticPath``).

    Derived from ``ballistic``'s expressions, not written again.
    """
    x, y, vx, vy, t, m, g, fw = sym("x0", "y0", "vx0", "vy0", "t", "m", "g", "f_wind")
    out = ballistic().call(dict(x0=x, y0=y, vx0=vx, vy0=vy, t=t, m=m, g=g, f_wind=fw))
    cx = ca.vertcat(*_coefficients(out["x"], t))
    cy = ca.vertcat(*_coefficients(out["y"], t))
    return function("path_coefficients", dict(x0=x, y0=y, vx0=vx, vy0=vy, m=m, g=g, f_wind=fw),
                    dict(cx=cx, cy=cy))


def flight_path(x0: float, y0: float, vx0: float, vy0: float, m: float, g: float,
                f_wind: float) -> QuadraticPath:
    """The body's flight from ``x0, y0, vx0, vy0`` as a ``QuadraticPath`` (the coefficients of
    ``path_coefficients``), for intersecting with terrain."""
    pc = evaluate(path_coefficients(), x0=x0, y0=y0, vx0=vx0, vy0=vy0, m=m, g=g, f_wind=f_wind)
    return QuadraticPath(tuple(pc["cx"]), tuple(pc["cy"]))


@cache
def descent() -> ca.Function:
    """Body and toe paths of the descent from apex ``x, y, vx`` with the leg held at
    ``theta_td``, ``r_td`` (eq. 2.5 before touchdown): polynomial coefficients ``body_cx``,
    ``body_cy``, ``toe_cx``, ``toe_cy`` as in ``path_coefficients``."""
    xa, ya, vxa, th, r_td, m, g, fw = sym("x", "y", "vx", "theta_td", "r_td", "m", "g", "f_wind")
    pc = path_coefficients()
    dx, dy = leg_vector(th, r_td)
    body = pc.call(dict(x0=xa, y0=ya, vx0=vxa, vy0=0, m=m, g=g, f_wind=fw))
    toe = pc.call(dict(x0=xa - dx, y0=ya - dy, vx0=vxa, vy0=0, m=m, g=g, f_wind=fw))
    return function("descent", dict(x=xa, y=ya, vx=vxa, theta_td=th, r_td=r_td, m=m, g=g,
                                    f_wind=fw),
                    dict(body_cx=body["cx"], body_cy=body["cy"], toe_cx=toe["cx"],
                         toe_cy=toe["cy"]))


@cache
def apex_to_touchdown() -> ca.Function:
    """Apex to touchdown map ``f_{a->td}`` (eq. 2.5), onto flat ground at height ``y_ground``.

    Inputs: apex ``x, y, vx`` [m, m, m/s]; ``theta_td`` [rad], ``r_td`` [m]; ``y_ground`` [m];
    ``m, g, f_wind``. Outputs: body state at touchdown ``x_td, y_td, vx_td, vy_td``, the toe
    position ``x_toe`` and the fall time ``t_fall`` [s] from apex; ``drop`` is the fall height
    ``y - (y_ground + r_td cos(theta_td))`` (negative: the leg cannot reach, ``valid = 0``).
    """
    xa, ya, vxa, th, r_td, yg, m, g, fw = sym("x", "y", "vx", "theta_td", "r_td", "y_ground",
                                              "m", "g", "f_wind")
    dx, dy = leg_vector(th, r_td)
    drop = ya - (yg + dy)
    t = ca.sqrt(2 * ca.fmax(drop, 0) / g)
    x, y, vx, vy = _ballistic(xa, ya, vxa, 0, t, fw / m, g)
    return function(
        "apex_to_touchdown",
        dict(x=xa, y=ya, vx=vxa, theta_td=th, r_td=r_td, y_ground=yg, m=m, g=g, f_wind=fw),
        dict(x_td=x, y_td=y, vx_td=vx, vy_td=vy, x_toe=x - dx, t_fall=t,
             drop=drop, valid=drop >= 0),
    )


@cache
def touchdown_polar() -> ca.Function:
    """The touchdown of ``apex_to_touchdown`` in polar coordinates about the toe (eq. 2.6):
    the same inputs and outputs, plus ``q_td`` (``POLAR`` layout). Its angle and length are
    ``theta_td`` and ``r_td`` exactly, by construction; the rates come from eq. 2.6.

    A composition of the two Functions (MX), so that evaluating it numerically does exactly
    the arithmetic of evaluating them one after the other; called with SX it inlines both.
    """
    f = apex_to_touchdown()
    ins = {n: ca.MX.sym(n) for n in f.name_in()}
    td = f.call(ins)
    pol = POLAR.unpack(cartesian_to_polar().call(dict(
        x=td["x_td"], y=td["y_td"], vx=td["vx_td"], vy=td["vy_td"], x_toe=td["x_toe"],
        y_ground=ins["y_ground"]))["q"])
    q_td = POLAR.pack(theta=ins["theta_td"], theta_dot=pol["theta_dot"], r=ins["r_td"],
                      r_dot=pol["r_dot"])
    outs = dict(td, q_td=q_td)
    return ca.Function("touchdown_polar", list(ins.values()), list(outs.values()), list(ins),
                       list(outs))


@cache
def leg_latch() -> ca.Function:
    """The leg's mass at liftoff (slipopt's leg-mass model; the thesis's leg has none): the leg,
    of mass ``leg_mass * m`` at the foot and at rest on the ground, is latched to the body when
    it reaches ``r_lo`` and flies rigidly with it, a perfectly inelastic collision. The body's
    velocity becomes ``v / (1 + leg_mass)`` (momentum ``m v`` shared by ``m (1 + leg_mass)``);
    the kinetic energy ``leg_mass / (1 + leg_mass)`` of it is lost.

    Inputs: the body's ``vx, vy`` just before the latch [m/s], ``leg_mass`` (a share of the
    body's mass). Outputs: ``vx, vy`` just after."""
    vx, vy, mu = sym("vx", "vy", "leg_mass")
    return function("leg_latch", dict(vx=vx, vy=vy, leg_mass=mu),
                    dict(vx_after=vx / (1 + mu), vy_after=vy / (1 + mu)))


@cache
def liftoff_to_apex() -> ca.Function:
    """Liftoff to apex map ``f_{lo->a}`` (eq. 2.8, corrected by spec-notes erratum 2).

    Inputs: body state at liftoff ``x, y, vx, vy`` and ``m, g, f_wind``. Outputs: apex ``x, y, vx``
    and the rise time ``t_rise = vy / g`` [s]; ``valid = 0`` when ``vy <= 0`` (no ascent, no apex).
    """
    x, y, vx, vy, m, g, fw = sym("x", "y", "vx", "vy", "m", "g", "f_wind")
    t = ca.fmax(vy, 0) / g
    xa, ya, vxa, _ = _ballistic(x, y, vx, vy, t, fw / m, g)
    return function(
        "liftoff_to_apex",
        dict(x=x, y=y, vx=vx, vy=vy, m=m, g=g, f_wind=fw),
        dict(x_apex=xa, y_apex=ya, vx_apex=vxa, t_rise=t, valid=vy > 0),
    )
