"""Exact SLIP stance dynamics in polar coordinates (eqs. 2.9 to 2.12, corrected).

With the potential ``m g r cos(theta)`` (spec-notes erratum 1)::

    r''     = r theta'^2 + F_s / m - g cos(theta) - (f_wind / m) sin(theta)
    theta'' = (g sin(theta) - (f_wind / m) cos(theta) - 2 r' theta') / r

``F_s = k (l0 - r)`` with ``k = k_c`` while ``r' <= 0`` and ``k_d`` after the bottom (eq. 2.12);
the phase is known to the caller, so ``k`` is an input. ``f_wind`` [N] is a constant horizontal
force on the body; its radial and tangential parts follow from ``e_r = (-sin, cos)``.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..layouts import POLAR
from ..symbolic import function, sym

__all__ = ["stance_rhs", "stance_energy", "stance_expressions"]


def stance_expressions(q, k, m, l0, g, f_wind):
    """SX expression of ``dq/dt`` for ``q`` in the ``POLAR`` layout (see module doc)."""
    p = POLAR.unpack(q)
    th, thd, r, rd = p["theta"], p["theta_dot"], p["r"], p["r_dot"]
    a_w = f_wind / m
    rdd = r * thd**2 + k * (l0 - r) / m - g * ca.cos(th) - a_w * ca.sin(th)
    thdd = (g * ca.sin(th) - a_w * ca.cos(th) - 2 * rd * thd) / r
    return POLAR.pack(theta=thd, theta_dot=thdd, r=rd, r_dot=rdd)


@cache
def stance_rhs() -> ca.Function:
    """``dq/dt`` of the stance phase [rad/s, rad/s^2, m/s, m/s^2]."""
    q = POLAR.sym("q")
    k, m, l0, g, fw = sym("k", "m", "l0", "g", "f_wind")
    return function("stance_rhs", dict(q=q, k=k, m=m, l0=l0, g=g, f_wind=fw),
                    dict(qdot=stance_expressions(q, k, m, l0, g, fw)))


@cache
def stance_energy() -> ca.Function:
    """Total energy in stance [J]: kinetic + spring ``k (l0 - r)^2 / 2`` + gravity ``m g y``.

    ``y = y_ground + r cos(theta)`` is absolute, so this equals the flight energy
    (``slipopt.dynamics.flight.energy``) plus the spring energy.
    """
    q = POLAR.sym("q")
    k, yg, m, l0, g = sym("k", "y_ground", "m", "l0", "g")
    p = POLAR.unpack(q)
    th, thd, r, rd = p["theta"], p["theta_dot"], p["r"], p["r_dot"]
    E = m * (rd**2 + (r * thd) ** 2) / 2 + k * (l0 - r) ** 2 / 2 + m * g * (yg + r * ca.cos(th))
    return function("stance_energy", dict(q=q, k=k, y_ground=yg, m=m, l0=l0, g=g), dict(E=E))
