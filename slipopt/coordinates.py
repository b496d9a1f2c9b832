"""Cartesian <-> polar transforms about the stance toe (eqs. 2.6 and 2.7).

Polar state ``q = [theta, theta_dot, r, r_dot]`` (Table 2.1); the body is at
``(x_toe - r sin(theta), y_ground + r cos(theta))``. Unlike eq. 2.7 the toe may sit anywhere,
at any ground height.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from .symbolic import function, sym

__all__ = ["cartesian_to_polar", "polar_to_cartesian"]


@lru_cache(maxsize=None)
def cartesian_to_polar() -> ca.Function:
    """``t_{c->p}`` (eq. 2.6): body ``x, y, vx, vy`` and toe ``x_toe, y_ground`` to ``q``."""
    x, y, vx, vy, xt, yg = sym("x", "y", "vx", "vy", "x_toe", "y_ground")
    dx, dy = x - xt, y - yg
    r = ca.sqrt(dx**2 + dy**2)
    q = ca.vertcat(ca.atan2(-dx, dy), (dx * vy - dy * vx) / r**2, r, (dx * vx + dy * vy) / r)
    return function("cartesian_to_polar", dict(x=x, y=y, vx=vx, vy=vy, x_toe=xt, y_ground=yg),
                    dict(q=q))


@lru_cache(maxsize=None)
def polar_to_cartesian() -> ca.Function:
    """``t_{p->c}`` (eq. 2.7): ``q`` and toe ``x_toe, y_ground`` to body ``x, y, vx, vy``."""
    q = ca.SX.sym("q", 4)
    xt, yg = sym("x_toe", "y_ground")
    th, thd, r, rd = q[0], q[1], q[2], q[3]
    s, c = ca.sin(th), ca.cos(th)
    return function("polar_to_cartesian", dict(q=q, x_toe=xt, y_ground=yg),
                    dict(x=xt - r * s, y=yg + r * c, vx=-rd * s - r * c * thd,
                         vy=rd * c - r * s * thd))
