"""Flight maps and coordinate transforms (eqs. 2.5 to 2.8): round trips, energy, derivatives."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipopt.dynamics import flight
from slipopt.dynamics.coordinates import cartesian_to_polar, polar_to_cartesian
from slipopt.symbolic import evaluate

angles = st.floats(-1.5, 1.5)
rates = st.floats(-20, 20)


@settings(max_examples=60, deadline=None)
@given(angles, rates, st.floats(0.2, 1.0), rates, st.floats(-3, 3), st.floats(-1, 1))
def test_polar_cartesian_round_trip(th, thd, r, rd, x_toe, yg):
    b = evaluate(polar_to_cartesian(), q=[th, thd, r, rd], x_toe=x_toe, y_ground=yg)
    q = evaluate(cartesian_to_polar(), x=b["x"], y=b["y"], vx=b["vx"], vy=b["vy"], x_toe=x_toe,
                 y_ground=yg)["q"]
    assert np.allclose(q, [th, thd, r, rd], rtol=1e-12, atol=1e-11)
    # speed is the same in both coordinates: vx^2 + vy^2 = r_dot^2 + r^2 theta_dot^2
    assert math.isclose(b["vx"] ** 2 + b["vy"] ** 2, rd**2 + (r * thd) ** 2, rel_tol=1e-12, abs_tol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 3.0), st.floats(-5, 5), st.floats(-0.6, 0.6), st.floats(0.8, 1.0))
def test_fall_then_rise_returns_to_apex(y, vx, th, r_td):
    td = evaluate(flight.apex_to_touchdown(), x=0.0, y=y, vx=vx, theta_td=th, r_td=r_td,
                  y_ground=0.0, m=1.0, g=9.81, f_wind=0.0)
    # Reverse the velocity and rise: time reversal of ballistic flight lands back on the apex.
    ap = evaluate(flight.liftoff_to_apex(), x=td["x_td"], y=td["y_td"], vx=-td["vx_td"],
                  vy=-td["vy_td"], m=1.0, g=9.81, f_wind=0.0)
    assert math.isclose(ap["y_apex"], y, rel_tol=1e-12)
    assert math.isclose(ap["x_apex"], 0.0, abs_tol=1e-12)
    E = lambda yy, u, v: evaluate(flight.energy(), y=yy, vx=u, vy=v, m=1, g=9.81)["E"]  # noqa: E731 - a one-line local formula, named for its use
    assert math.isclose(E(y, vx, 0), E(td["y_td"], td["vx_td"], td["vy_td"]), rel_tol=1e-13)


def test_apex_height_includes_liftoff_height():
    # spec-notes erratum 2: the apex is vy^2 / 2g above the liftoff point, not the ground
    ap = evaluate(flight.liftoff_to_apex(), x=1.0, y=0.9, vx=2.0, vy=3.0, m=1, g=9.81, f_wind=0)
    assert math.isclose(ap["y_apex"], 0.9 + 9 / (2 * 9.81), rel_tol=1e-14)
    assert math.isclose(ap["x_apex"], 1.0 + 2 * 3 / 9.81, rel_tol=1e-14)
    assert ap["valid"] == 1
    down = evaluate(flight.liftoff_to_apex(), x=1.0, y=0.9, vx=2.0, vy=-1.0, m=1, g=9.81, f_wind=0)
    assert down["valid"] == 0


def test_touchdown_map_derivative_matches_finite_differences():
    f = flight.apex_to_touchdown()
    args = dict(x=0.0, y=1.3, vx=2.0, theta_td=0.25, r_td=0.97, y_ground=0.1, m=1.0, g=9.81, f_wind=0.2)
    jac = f.factory("J", f.name_in(), ["jac:x_toe:theta_td", "jac:x_toe:y"])
    J = jac.call({k: ca.DM(v) for k, v in args.items()})
    h = 1e-6
    for name, key in (("theta_td", "jac_x_toe_theta_td"), ("y", "jac_x_toe_y")):
        hi = dict(args, **{name: args[name] + h})
        lo = dict(args, **{name: args[name] - h})
        fd = (evaluate(f, **hi)["x_toe"] - evaluate(f, **lo)["x_toe"]) / (2 * h)
        assert math.isclose(float(J[key]), fd, rel_tol=1e-7)


def test_wind_accelerates_by_force_over_mass():
    # x(t) = x0 + vx t + (f / m) t^2 / 2 by hand: 0.5 + 0.5 * 0.25 / 2 = 0.5625
    b = evaluate(flight.ballistic(), x0=0.0, y0=2.0, vx0=1.0, vy0=0.0, t=0.5, m=2.0, g=9.81,
                 f_wind=1.0)
    assert b["x"] == pytest.approx(0.5625, rel=1e-14)
    assert b["vx"] == pytest.approx(1.25, rel=1e-14)
    assert b["y"] == pytest.approx(2.0 - 9.81 * 0.125, rel=1e-14)
