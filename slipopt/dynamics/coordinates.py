"""Cartesian <-> polar transforms about the stance toe (eqs. 2.6 and 2.7).

Polar state ``q`` in the ``POLAR`` layout ``[theta, theta_dot, r, r_dot]`` (Table 2.1); the body
is at ``(x_toe - r sin(theta), y_ground + r cos(theta))`` (``leg_vector``). Unlike eq. 2.7 the toe
may sit anywhere, at any ground height.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..layouts import POLAR
from ..symbolic import function, sym

__all__ = ["leg_vector", "cartesian_to_polar", "polar_to_cartesian"]


def leg_vector(theta, r):
    """SX ``(dx, dy)`` from the toe to the body for a leg of length ``r`` [m] at angle ``theta``
    [rad] from the vertical: ``(-r sin(theta), r cos(theta))``. The one statement of the
    convention; the toe is at ``body - leg_vector``."""
    return -r * ca.sin(theta), r * ca.cos(theta)


@cache
def cartesian_to_polar() -> ca.Function:
    """``t_{c->p}`` (eq. 2.6): body ``x, y, vx, vy`` and toe ``x_toe, y_ground`` to ``q``."""
    x, y, vx, vy, xt, yg = sym("x", "y", "vx", "vy", "x_toe", "y_ground")
    dx, dy = x - xt, y - yg
    r = ca.sqrt(dx**2 + dy**2)
    q = POLAR.pack(theta=ca.atan2(-dx, dy), theta_dot=(dx * vy - dy * vx) / r**2, r=r,
                   r_dot=(dx * vx + dy * vy) / r)
    return function("cartesian_to_polar", dict(x=x, y=y, vx=vx, vy=vy, x_toe=xt, y_ground=yg),
                    dict(q=q))


@cache
def polar_to_cartesian() -> ca.Function:
    """``t_{p->c}`` (eq. 2.7): ``q`` and toe ``x_toe, y_ground`` to body ``x, y, vx, vy``."""
    q = POLAR.sym("q")
    xt, yg = sym("x_toe", "y_ground")
    p = POLAR.unpack(q)
    th, thd, r, rd = p["theta"], p["theta_dot"], p["r"], p["r_dot"]
    s, c = ca.sin(th), ca.cos(th)
    dx, dy = leg_vector(th, r)
    return function("polar_to_cartesian", dict(q=q, x_toe=xt, y_ground=yg),
                    dict(x=xt + dx, y=yg + dy, vx=-rd * s - r * c * thd,
                         vy=rd * c - r * s * thd))
