"""The planner's frame, which every hopper shares (sections 6.2, 6.3): a hop seen as a body
on a vertical "leg" of length ``l0`` over the segment below, so that a cell's states are
measured where the body crosses the virtual ground ``y_ground + l0``: on the way down
(``descent``: the touchdown point ``zeta`` of the domain's tests) and on the way up
(``liftoff_for_goal``: where the ascent to a goal apex leaves it). Every formula is one SX
Function built from ``slipopt.dynamics.flight``'s (``theta_td = 0``, ``r_td = l0``).
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ...dynamics import flight
from ...symbolic import function, sym

__all__ = ["touchdown", "descent", "liftoff_for_goal"]


def touchdown(x, y, vx, y_ground, m, g, l0, fw):
    """The ball's touchdown on the virtual ground ``y_ground + l0`` (eq. 2.5 with a vertical
    leg of length ``l0``): ``apex_to_touchdown``'s outputs."""
    return flight.apex_to_touchdown().call(dict(x=x, y=y, vx=vx, theta_td=0, r_td=l0,
                                                y_ground=y_ground, m=m, g=g, f_wind=fw))


@cache
def descent() -> ca.Function:
    """The ball's fall from apex ``x, y, vx`` onto the virtual ground of a segment at
    ``y_ground``: ``x_td``, ``t_fall`` and ``drop`` (the fall height; ``<= 0``: it is not
    above) of ``apex_to_touchdown``, and the path's coefficients ``cx, cy`` of
    ``path_coefficients``, in one evaluation."""
    x, y, vx, yg, m, g, l0, fw = sym("x", "y", "vx", "y_ground", "m", "g", "l0", "f_wind")
    td = touchdown(x, y, vx, yg, m, g, l0, fw)
    pc = flight.path_coefficients().call(dict(x0=x, y0=y, vx0=vx, vy0=0, m=m, g=g, f_wind=fw))
    return function("ball_descent", dict(x=x, y=y, vx=vx, y_ground=yg, m=m, g=g, l0=l0, f_wind=fw),
                    dict(x_td=td["x_td"], t_fall=td["t_fall"], drop=td["drop"], cx=pc["cx"],
                         cy=pc["cy"]))


@cache
def liftoff_for_goal() -> ca.Function:
    """The lift-off state that rises to the apex ``x_g, y_g, vx_g`` from the virtual ground
    ``y_ground + l0``: the ballistic flight (``flight.ballistic``) run back from the apex for
    the rise time ``t_rise = sqrt(2 (y_g - y_ground - l0) / g)`` [s]. Outputs ``x_lo, vx_lo,
    vy_lo, t_rise``; ``valid = 0`` when the apex is not above the virtual ground."""
    xg, yg_, vxg, yg, m, g, l0, fw = sym("x_g", "y_g", "vx_g", "y_ground", "m", "g", "l0",
                                         "f_wind")
    rise = yg_ - (yg + l0)
    t = ca.sqrt(2 * ca.fmax(rise, 0) / g)
    back = flight.ballistic().call(dict(x0=xg, y0=yg_, vx0=vxg, vy0=0, t=-t, m=m, g=g,
                                        f_wind=fw))
    return function("ball_liftoff_for_goal",
                    dict(x_g=xg, y_g=yg_, vx_g=vxg, y_ground=yg, m=m, g=g, l0=l0, f_wind=fw),
                    dict(x_lo=back["x"], vx_lo=back["vx"], vy_lo=back["vy"], t_rise=t,
                         valid=rise > 0))
