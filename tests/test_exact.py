"""The reference exact simulator against physical facts: conservation laws, symmetry, spring
energies (eqs. 3.14, 5.3), work of the wind, and every failure class."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import apex_energy
from slipopt import Apex, Control, Params, Segment, Status, Terrain, neutral_angle, step
from slipopt.dynamics.events import Event, event_surfaces
from slipopt.layouts import POLAR

P = Params()

# Passive steps: (apex y, vx, theta_td, k, ground height).
PASSIVE = [(1.2, 3.0, 0.3, 500.0, 0.0), (1.4, 0.5, 0.05, 1000.0, 0.0), (1.1, 6.0, 0.35, 250.0, 0.0),
           (2.3, 2.0, 0.2, 800.0, 1.0), (1.3, -2.0, -0.15, 400.0, 0.0), (1.5, 2.0, 0.2, 125.0, 0.0)]


@pytest.mark.parametrize("y,vx,theta,k,h", PASSIVE)
def test_passive_step_conserves_energy(y, vx, theta, k, h):
    r = step(Apex(0.0, y, vx), Control.passive(theta, k), P, Terrain.flat(h), clearance=0.0)
    assert r.apex is not None, r.message
    E0, E1 = apex_energy(Apex(0, y, vx), P), apex_energy(r.apex, P)
    assert abs(E1 - E0) / E0 <= 1e-9


def test_stance_energy_is_conserved_at_every_event():
    # Energy measured inside stance (kinetic + spring + gravity) equals the apex energy.
    from slipopt.dynamics.stance import stance_energy
    from slipopt.symbolic import evaluate
    a = Apex(0.0, 1.3, 2.5)
    r = step(a, Control.passive(0.25, 600.0), P)
    E0 = apex_energy(a, P)
    for ev in (r.touchdown, r.bottom, r.liftoff):
        q = POLAR.pack({f: getattr(ev, f) for f in POLAR.fields})
        E = evaluate(stance_energy(), q=q, k=600.0, y_ground=0.0, m=1.0, l0=1.0, g=9.81)["E"]
        assert abs(E - E0) / E0 <= 1e-10


@pytest.mark.parametrize("y,vx,k", [(1.2, 3.0, 500.0), (1.45, 1.0, 900.0), (1.1, 5.0, 300.0)])
def test_neutral_angle_returns_to_own_apex(y, vx, k):
    a = Apex(0.0, y, vx)
    theta = neutral_angle(a, k)
    r = step(a, Control.passive(theta, k), P)
    assert r.ok
    assert abs(r.apex.y - y) <= 1e-9 and abs(r.apex.vx - vx) <= 1e-9
    # A symmetric step is a mirror image about the toe: liftoff angle = -touchdown angle,
    # and the toe sits halfway between the two apexes.
    assert abs(r.liftoff.theta + theta) <= 1e-9
    assert abs((r.apex.x + a.x) / 2 - r.x_toe) <= 1e-9


def test_precompressed_touchdown_adds_spring_energy():
    a, k, r_td = Apex(0.0, 1.3, 3.0), 700.0, 0.93
    r = step(a, Control(0.25, r_td, 1.0, k, k), P)
    assert r.ok, r.message
    dE = apex_energy(r.apex, P) - apex_energy(a, P)
    expected = k * (1.0 - r_td) ** 2 / 2  # eq. 5.3
    assert abs(dE - expected) <= 1e-9 * apex_energy(a, P)


def test_latched_liftoff_removes_spring_energy():
    a, k, r_lo = Apex(0.0, 1.4, 3.0), 700.0, 0.95
    r = step(a, Control(0.25, 1.0, r_lo, k, k), P, clearance=0.0)
    assert r.apex is not None, r.message
    dE = apex_energy(r.apex, P) - apex_energy(a, P)
    expected = -k * (1.0 - r_lo) ** 2 / 2  # eq. 5.3
    assert abs(dE - expected) <= 1e-9 * apex_energy(a, P)


def test_llc_energy_balance_with_both_leg_lengths():
    a, k, r_td, r_lo = Apex(0.0, 1.25, 2.0), 500.0, 0.9, 0.96
    r = step(a, Control(0.2, r_td, r_lo, k, k), P, clearance=0.0)
    assert r.apex is not None, r.message
    dE = apex_energy(r.apex, P) - apex_energy(a, P)
    expected = 0.5 * k * ((1 - r_td) ** 2 - (1 - r_lo) ** 2)  # eq. 5.3
    assert abs(dE - expected) <= 1e-9 * apex_energy(a, P)


@pytest.mark.parametrize("k_c,k_d", [(500.0, 1000.0), (800.0, 400.0), (300.0, 450.0)])
def test_two_phase_stiffness_changes_energy_by_eq_3_14(k_c, k_d):
    a = Apex(0.0, 1.3, 3.0)
    r = step(a, Control(0.25, 1.0, 1.0, k_c, k_d), P, clearance=0.0)
    assert r.apex is not None, r.message
    dE = apex_energy(r.apex, P) - apex_energy(a, P)
    expected = 0.5 * (k_d - k_c) * (1.0 - r.bottom.r) ** 2
    assert abs(dE - expected) <= 1e-9 * apex_energy(a, P)


def test_wind_changes_energy_by_its_work():
    # A constant horizontal force F does work F * (x_next - x_start) over the whole step.
    f = 0.3
    p = Params(f_wind=f)
    a = Apex(0.0, 1.3, 2.0)
    r = step(a, Control.passive(0.2, 500.0), p, clearance=0.0)
    assert r.apex is not None
    dE = apex_energy(r.apex, p) - apex_energy(a, p)
    assert abs(dE - f * (r.apex.x - a.x)) <= 1e-9 * apex_energy(a, p)


def test_no_wind_vertical_hop_is_exactly_vertical():
    r = step(Apex(0.0, 1.2, 0.0), Control.passive(0.0, 500.0), P)
    assert r.ok
    assert abs(r.apex.x) <= 1e-12 and abs(r.apex.vx) <= 1e-12 and abs(r.apex.y - 1.2) <= 1e-9


def test_touchdown_time_is_free_fall():
    y, theta, r_td = 1.4, 0.3, 0.95
    r = step(Apex(0.0, y, 2.0), Control(theta, r_td, 1.0, 500.0, 500.0), P, clearance=0.0)
    assert abs(r.touchdown.t - math.sqrt(2 * (y - r_td * math.cos(theta)) / 9.81)) <= 1e-12
    assert abs(r.touchdown.y - r_td * math.cos(theta)) <= 1e-12


def test_bottom_and_liftoff_events_are_on_their_surfaces():
    # The simulator sets r_dot = 0 at the bottom and r = r_lo at liftoff; what it locates is
    # the time. An independent integration (another method, from the touchdown state) must
    # find r_dot = 0 at the bottom time and r = r_lo at the liftoff time.
    from scipy.integrate import solve_ivp

    from slipopt.dynamics.stance import stance_rhs
    u = Control(0.25, 1.0, 0.97, 600.0, 900.0)
    r = step(Apex(0.0, 1.3, 2.5), u, P, clearance=0.0)
    assert r.apex is not None
    rhs = stance_rhs()

    def run(q0, k, duration):
        f = lambda _t, q: rhs(q, k, P.m, P.l0, P.g, 0.0).full().ravel()  # noqa: E731 - a one-line local formula, named for its use
        return solve_ivp(f, (0, duration), q0, method="Radau", rtol=1e-12, atol=1e-13).y[:, -1]

    td, b = r.touchdown, r.bottom
    q_b = run(POLAR.pack(theta=td.theta, theta_dot=td.theta_dot, r=td.r, r_dot=td.r_dot), u.k_c,
              b.t - td.t)
    assert abs(q_b[POLAR.r_dot]) <= 1e-8 and abs(q_b[POLAR.r] - b.r) <= 1e-10
    q_lo = run(POLAR.pack(theta=b.theta, theta_dot=b.theta_dot, r=b.r, r_dot=0.0), u.k_d,
               r.liftoff.t - b.t)
    assert abs(q_lo[POLAR.r] - 0.97) <= 1e-10 and abs(q_lo[POLAR.r_dot] - r.liftoff.r_dot) <= 1e-8


def test_dense_trajectory_is_continuous_and_ends_at_apex():
    r = step(Apex(0.0, 1.2, 3.0), Control.passive(0.3, 500.0), P, dense=True)
    tr = r.trajectory
    assert np.all(np.diff(tr.t) >= 0)
    assert set(np.unique(tr.phase)) == {0, 1, 2, 3}
    assert abs(tr.x[-1] - r.apex.x) <= 1e-12 and abs(tr.y[-1] - r.apex.y) <= 1e-12
    jumps = np.hypot(np.diff(tr.x), np.diff(tr.y))
    assert jumps.max() < 0.05  # no gap between phases


# --- failure classes, each from a constructed case ----------------------------------------

def test_hole():
    terr = Terrain([Segment(-5, 0.5, 0.0), Segment(0.5, 1.5, -1.0, foothold=False),
                    Segment(1.5, 5, 0.0)])
    r = step(Apex(0.0, 1.2, 3.0), Control.passive(0.3, 500.0), P, terr)
    assert r.status is Status.HOLE and r.touchdown is None


def test_off_the_end_of_the_terrain_is_a_hole():
    r = step(Apex(0.0, 1.2, 3.0), Control.passive(0.3, 500.0), P, Terrain([Segment(-5, 0.2, 0.0)]))
    assert r.status is Status.HOLE


def test_toe_hits_wall():
    # The toe starts at x = 0.296, y = 0.245 and falls while moving on; a 0.5 m block ahead
    # at x = 0.4 stops it on its side.
    terr = Terrain([Segment(-5, 0.4, 0.0), Segment(0.4, 5, 0.5)])
    r = step(Apex(0.0, 1.2, 3.0), Control.passive(0.3, 500.0), P, terr)
    assert r.status is Status.TOE_WALL


def test_body_hits_wall_in_ascent():
    terr = Terrain([Segment(-5, 1.3, 0.0), Segment(1.3, 5, 1.5)])
    r = step(Apex(0.0, 1.2, 3.0), Control.passive(0.3, 500.0), P, terr)
    assert r.status is Status.BODY_COLLISION and r.liftoff is not None


def test_body_hits_wall_in_stance():
    # The toe lands at x = 0.966; in decompression the body passes x = 1.0 at y = 0.955, below
    # the top of a 0.96 m block there (the toe never reaches the block).
    terr = Terrain([Segment(-5, 1.0, 0.0), Segment(1.0, 5, 0.96)])
    r = step(Apex(0.0, 1.2, 3.0), Control.passive(0.3, 500.0), P, terr)
    assert r.status is Status.BODY_COLLISION
    assert r.touchdown is not None and r.liftoff is None


def test_no_liftoff_when_latch_is_below_bottom():
    r = step(Apex(0.0, 1.2, 1.0), Control(0.05, 1.0, 0.8, 1000.0, 1000.0), P)
    assert r.status is Status.NO_LIFTOFF and r.bottom is not None and r.bottom.r > 0.8


def test_no_liftoff_when_decompression_spring_is_too_weak():
    # Decompression stiffness too small to lift the body back to the rest length.
    r = step(Apex(0.0, 1.2, 0.5), Control(0.02, 1.0, 1.0, 1000.0, 15.0), P)
    assert r.status in (Status.NO_LIFTOFF, Status.FALL)
    assert r.status is Status.NO_LIFTOFF, r.message


def test_fall_past_horizontal():
    # A soft leg placed far ahead of a slow, low body: it cannot vault over the toe and
    # collapses backwards, the leg angle passing +pi/2.
    r = step(Apex(0.0, 1.05, 0.3), Control(1.2, 1.0, 1.0, 60.0, 60.0), P)
    assert r.status is Status.FALL


def test_low_apex():
    # Next apex at x = 1.456, y = 1.144: fine over flat ground, but 0.844 m above a 0.3 m
    # block that starts at x = 1.3, less than the rest length l0 = 1 m.
    u = Control(0.3, 1.0, 0.9, 500.0, 500.0)
    ok = step(Apex(0.0, 1.2, 3.0), u, P)
    assert ok.status is Status.OK and ok.apex.y > 1.0
    terr = Terrain([Segment(-5, 1.3, 0.0), Segment(1.3, 5, 0.3)])
    r = step(Apex(0.0, 1.2, 3.0), u, P, terr)
    assert r.status is Status.LOW_APEX and r.apex == ok.apex
    high = step(Apex(0.0, 1.2, 3.0), u, P, clearance=1.2)
    assert high.status is Status.LOW_APEX


# --- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs,word", [
    (dict(m=0.0), "m"), (dict(l0=-1.0), "l0"), (dict(g=float("nan")), "g"),
    (dict(f_wind=float("inf")), "f_wind")])
def test_bad_params(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Params(**kwargs)


@pytest.mark.parametrize("u,word", [
    ((1.6, 1, 1, 500, 500), "theta_td"), ((0.1, 0.0, 1, 500, 500), "r_td"),
    ((0.1, 1, 1, -5, 500), "k_c"), ((0.1, 1, 1, 500, float("nan")), "k_d"),
    ((float("inf"), 1, 1, 500, 500), "theta_td")])
def test_bad_control(u, word):
    with pytest.raises(ValueError, match=word):
        Control(*u)


def test_leg_longer_than_rest_length():
    with pytest.raises(ValueError, match="r_lo"):
        step(Apex(0, 1.2, 1), Control(0.1, 1.0, 1.1, 500, 500), P)


def test_apex_below_touchdown_height():
    with pytest.raises(ValueError, match="below the touchdown height"):
        step(Apex(0, 0.9, 1), Control.passive(0.1, 500), P)


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 2.5), st.floats(-6, 6), st.floats(-1.2, 1.2), st.floats(50, 3000),
       st.floats(0.3, 3.0))
def test_any_valid_input_ends_in_a_status_never_nan(y, vx, theta, k, ratio):
    if y < math.cos(theta):
        with pytest.raises(ValueError, match="below the touchdown height"):
            step(Apex(0.0, y, vx), Control(theta, 1.0, 1.0, k, k * ratio), P)
        return
    r = step(Apex(0.0, y, vx), Control(theta, 1.0, 1.0, k, k * ratio), P, clearance=0.0)
    assert isinstance(r.status, Status)
    if r.apex is not None:
        assert all(math.isfinite(v) for v in r.apex.as_list())
        dE = apex_energy(r.apex, P) - apex_energy(Apex(0.0, y, vx), P)
        # eq. 3.14 holds for every completed two-phase step, passive ones included
        assert abs(dE - 0.5 * (k * ratio - k) * (1 - r.bottom.r) ** 2) <= 1e-8 * apex_energy(Apex(0, y, vx), P)


# --- the stance events where the thesis puts them ----------------------------------------------

def _g(surface, **state):
    code, c, d, _ = surface
    q = np.zeros(POLAR.size)
    for f, v in state.items():
        q[getattr(POLAR, f)] = v
    return float(np.dot(c, q) + d)


def test_event_surfaces_are_where_the_thesis_puts_them():
    s = {row[0]: row for row in event_surfaces(0.97, 1, 1.0)}
    # the leg passes the horizontal at theta = +-pi/2, crossing when g turns >= 0
    assert _g(s[Event.FALL_FWD], theta=math.pi / 2) == pytest.approx(0, abs=1e-15)
    assert _g(s[Event.FALL_FWD], theta=1.5) < 0 < _g(s[Event.FALL_FWD], theta=1.6)
    assert _g(s[Event.FALL_BWD], theta=-1.5) < 0 < _g(s[Event.FALL_BWD], theta=-1.6)
    # liftoff at r = r_lo rising; the bottom where r_dot turns positive (eq. 2.3)
    assert _g(s[Event.LIFTOFF], r=0.96) < 0 < _g(s[Event.LIFTOFF], r=0.98)
    assert _g(s[Event.BOTTOM], r_dot=-0.1) < 0 < _g(s[Event.BOTTOM], r_dot=0.1)
    assert _g(s[Event.REFOLD], r_dot=0.1) < 0 < _g(s[Event.REFOLD], r_dot=-0.1)
    # the body meets the ground at the toe below 1 % of the rest length
    assert _g(s[Event.COLLAPSE], r=0.011) < 0 < _g(s[Event.COLLAPSE], r=0.009)


@pytest.mark.parametrize("apex,u", [(Apex(0, 1.2, 3.0), Control(0.3, 1, 1, 500, 500)),
                                    (Apex(0, 1.4, 1.5), Control(0.1, 1, 1, 900, 900)),
                                    (Apex(0, 1.1, 5.0), Control(0.4, 1, 1, 2000, 2000))])
def test_the_reference_conserves_energy_to_its_documented_tolerance(apex, u):
    """A passive step (rest-length legs, one stiffness, no wind) keeps its energy: with the
    documented DOP853 tolerances (rtol = atol = 1e-12) the drift is about 2e-11 J of 16 J; at
    1e-6 it would be 4e-6 J."""
    r = step(apex, u)
    assert r.ok
    assert apex_energy(r.apex, Params()) == pytest.approx(apex_energy(apex, Params()), abs=1e-9)


def test_positive_means_above_zero():
    # the boundary of every "must be positive" field (the ranges of Params sit inside it, so it
    # is tested where it stands alone: a stiffness of the free mode's effort, a cell length)
    from slipopt.quantities import check_positive

    assert check_positive("k_nom", 1e-300) == 1e-300
    for bad in (0.0, -0.0, -1e-300):
        with pytest.raises(ValueError, match="k_nom must be positive"):
            check_positive("k_nom", bad)
