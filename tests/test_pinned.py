"""Facts the mutation campaign (docs/testing.md, ``python tools/mutation.py``) found unguarded:
hand-computed values of single formulas, boundaries, documented defaults, and the batch
simulator in the stiff, two-phase, short-leg corner of its inputs. Each test names the mutant
it was written against."""

import inspect
import io
import json
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipopt import Apex, Control, Segment, Terrain, step, step_batch
from slipopt.accuracy.metrics import pe_ap, pe_lov
from slipopt.accuracy.run import MAX_SAMPLES, check_size
from slipopt.accuracy.study import load_study
from slipopt.dynamics import flight
from slipopt.dynamics.events import COLLAPSE, Event, event_surfaces
from slipopt.jsonl import decode_line, run_lines
from slipopt.layouts import POLAR
from slipopt.maps.catalog import get_map
from slipopt.maps import apex_map_batch
from slipopt.maps.common import Guard, _linearised
from slipopt.symbolic import evaluate
from helpers import random_steps

TWO = Terrain([Segment(0.0, 1.0, 0.0), Segment(1.0, 2.0, 0.5)])


# --- terrain lookup (terrain-segment-boundary, terrain-beyond-ends) ---------------------------

def test_a_boundary_belongs_to_the_segment_it_starts():
    assert TWO.segment_index(0.0) == 0 and TWO.height_at(0.0) == 0.0
    assert TWO.segment_index(1.0) == 1 and TWO.height_at(1.0) == 0.5
    assert TWO.segment_index(math.nextafter(1.0, 0.0)) == 0
    assert TWO.segment_index(2.0) is None and TWO.height_at(2.0) == -math.inf
    assert TWO.height_at(-1e-9) == -math.inf


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 3.0, allow_nan=False))
def test_lookup_agrees_with_a_scan_of_the_segments(x):
    # the definition, segment by segment: x0 <= x < x1
    want = next((i for i, s in enumerate(TWO.segments) if s.x0 <= x < s.x1), None)
    assert TWO.segment_index(x) == want
    assert TWO.height_at(x) == (-math.inf if want is None else TWO.segments[want].height)


# --- the error measures (metrics-pe-ap-origin, metrics-pe-lov-normaliser) --------------------

def test_pe_ap_on_a_worked_example():
    # toe at x = 1: exact apex (2, 1) is (1, 1) in the toe's frame, |.| = sqrt(2); the prediction
    # misses by 0.1 in height: 100 * 0.1 / sqrt(2) = 7.0711 % (about the origin it would be 4.47 %)
    assert pe_ap([[2.0, 1.0, 3.0]], [[2.0, 1.1, 3.0]], x_toe=1.0)[0] == pytest.approx(
        100 * 0.1 / math.sqrt(2), rel=1e-12)
    # the ground's height is the frame's origin too
    assert pe_ap([[2.0, 1.5, 3.0]], [[2.0, 1.6, 3.0]], x_toe=1.0, y_ground=0.5)[0] == pytest.approx(
        100 * 0.1 / math.sqrt(2), rel=1e-12)


def test_pe_lov_on_a_worked_example():
    # exact (3, 4), |.| = 5; predicted (3, 5): 100 * 1 / 5 = 20 % (by the prediction's norm: 17.1 %)
    assert pe_lov([[3.0, 4.0]], [[3.0, 5.0]])[0] == pytest.approx(20.0, rel=1e-12)


# --- JSON and API defaults (json-r-lo-default, json-k-d-default) -----------------------------

def test_control_defaults_are_the_rest_length_and_one_stiffness():
    u = Control.from_dict({"theta_td": 0.3, "k_c": 700.0, "r_td": 0.95})
    assert (u.r_td, u.r_lo, u.k_c, u.k_d) == (0.95, 1.0, 700.0, 700.0)
    assert Control.from_dict({"theta_td": 0.3, "k_c": 700.0, "r_td": 1.1}, l0=1.2).r_lo == 1.2


def test_a_json_step_without_r_lo_lifts_off_at_rest_length():
    line = json.dumps({"model": "exact", "apex": {"x": 0, "y": 1.2, "vx": 3},
                       "control": {"theta_td": 0.3, "k_c": 500, "r_td": 0.95}})
    out = io.StringIO()
    run_lines([line], out)
    ans = json.loads(out.getvalue())
    assert ans["status"] == "ok"
    assert ans["liftoff"]["r"] == pytest.approx(1.0, abs=1e-9)  # the liftoff event r = r_lo = l0
    assert ans["touchdown"]["r"] == pytest.approx(0.95, abs=1e-12)


# --- flight with wind (flight-wind-acceleration) ----------------------------------------------

def test_wind_accelerates_by_force_over_mass():
    # x(t) = x0 + vx t + (f / m) t^2 / 2 by hand: 0.5 + 0.5 * 0.25 / 2 = 0.5625
    b = evaluate(flight.ballistic(), x0=0.0, y0=2.0, vx0=1.0, vy0=0.0, t=0.5, m=2.0, g=9.81,
                 f_wind=1.0)
    assert b["x"] == pytest.approx(0.5625, rel=1e-14)
    assert b["vx"] == pytest.approx(1.25, rel=1e-14)
    assert b["y"] == pytest.approx(2.0 - 9.81 * 0.125, rel=1e-14)


# --- the maps' domain guard (maps-guard-sqrt-domain) -------------------------------------------

def test_the_guard_marks_a_negative_root_invalid():
    x = ca.SX.sym("x")
    g = Guard()
    root = g.sqrt(x)
    f = ca.Function("f", [x], [root, g.valid])
    assert [float(f(v)[1]) for v in (-0.5, -1e-12, 0.0, 0.5)] == [0.0, 0.0, 1.0, 1.0]
    assert float(f(-0.5)[0]) == 0.0  # clipped, finite: the flag says it is meaningless
    h = Guard()
    fa = ca.Function("fa", [x], [h.asin(x), h.valid])
    assert [float(fa(v)[1]) for v in (-1.0001, -1.0, 1.0, 1.0001)] == [0.0, 1.0, 1.0, 0.0]


# --- the stance events (events-*) --------------------------------------------------------------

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
    assert COLLAPSE == 0.01
    assert _g(s[Event.COLLAPSE], r=0.011) < 0 < _g(s[Event.COLLAPSE], r=0.009)


# --- documented defaults (exact-reference-tolerance, maps-schwind-iterations-default,
#     study-validity-default, study-count-zero, study-size-limit) -------------------------------

def test_documented_defaults():
    # README / docs: DOP853 at rtol = atol = 1e-12; Schwind's n = 10 as the thesis
    sig = inspect.signature(step).parameters
    assert sig["rtol"].default == 1e-12 and sig["atol"].default == 1e-12
    assert get_map("schwind").iterations == 10
    assert MAX_SAMPLES == 5_000_000


def _study(tmp_path, grid, extra=""):
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\n[grid]\n' + grid + extra)
    return f


GRID = ('apex_height = {start = 1.1, stop = 1.5, count = 2}\nspeed = {start = 1, stop = 5, count = 2}\n'
        'k_c = {start = 300, stop = 900, count = 2}\nrel_angle = {values = [0.0]}\n')


def test_a_study_without_validity_takes_table_3_1s_limits(tmp_path):
    s = load_study(_study(tmp_path, GRID))
    assert (s.min_apex_height, s.max_compression) == (1.0, 0.25)


def test_a_grid_axis_needs_at_least_one_point(tmp_path):
    with pytest.raises(ValueError, match="positive integer"):
        load_study(_study(tmp_path, GRID.replace("count = 2}\nk_c", "count = 0}\nk_c")))


def test_the_size_limit_is_five_million_samples(tmp_path):
    big = GRID.replace("speed = {start = 1, stop = 5, count = 2}",
                       "speed = {start = 1, stop = 5, count = 1001}").replace(
        "k_c = {start = 300, stop = 900, count = 2}", "k_c = {start = 300, stop = 900, count = 2500}")
    s = load_study(_study(tmp_path, big))
    assert s.size == 2 * 1001 * 2500 == 5_005_000
    with pytest.raises(ValueError, match="more than the limit of 5,000,000"):
        check_size(s)


# --- the batch simulator in its stiff corner (exact-rk-step-doubled) --------------------------

def test_batch_matches_reference_with_stiff_two_phase_short_legs():
    """k from 125 to 3000 N/m, k_d / k_c from 0.5 to 2, precompressed legs: where a step size
    error shows first. Measured 1.6e-11 on these 34 steps; with the RK8 step doubled, 1.7e-7."""
    apex, ctrl = random_steps(40, seed=21, legs=True, k=(125.0, 3000.0), k_ratio=(0.5, 2.0))
    br = step_batch(apex, ctrl)
    worst, n = 0.0, 0
    for i in range(len(apex)):
        ref = step(Apex.from_array(apex[i]), Control.from_array(ctrl[i]))
        if ref.ok:
            n += 1
            worst = max(worst, float(np.abs(br.apex[i] - ref.apex.as_list()).max()))
    assert n >= 30
    assert worst <= 1e-9


# --- Geyer's linearisation (maps-linearised-frequency) ----------------------------------------

def test_geyer_linearisation_by_hand_and_as_the_limit_of_the_general_one():
    """Eq. 2.16: w_hat^2 = k/m + 3 omega^2 and a = (omega^2 - g/l0) / w_hat^2. By hand for
    k/m = 400, omega = 2, g = 9.81, l0 = 1: w_hat = sqrt(412), a = -5.81 / 412. And the
    linearisation about any leg length r_lin is Geyer's at r_lin = l0."""
    w, a = (float(v) for v in _linearised(2.0, 400.0, 1.0, 1.0, 9.81))
    assert w == pytest.approx(math.sqrt(412.0), rel=1e-15)
    assert a == pytest.approx(-5.81 / 412.0, rel=1e-14)
    for omega, k, m, l0 in ((2.0, 400.0, 1.0, 1.0), (0.7, 9000.0, 80.0, 1.1)):
        w0, a0 = (float(v) for v in _linearised(omega, k, m, l0, 9.81))
        w1, a1 = (float(v) for v in _linearised(omega, k, m, l0, 9.81, r_lin=l0))
        assert w0 == pytest.approx(w1, rel=1e-14) and a0 == pytest.approx(a1, rel=1e-12, abs=1e-15)


# --- the maps' accuracy, pinned (maps-momentum-nodes, maps-momentum-trapezoid,
#     maps-gravity-correction-*, maps-linearised-frequency) ------------------------------------

MEASURED_PE_AP = {"momentum": 0.0599, "gravity": 2.291, "geyer": 5.795}


@pytest.mark.parametrize("name", sorted(MEASURED_PE_AP))
def test_map_accuracy_is_pinned_just_above_its_measured_value(name):
    """Mean PE_ap [%] over 300 seeded steps (rest-length legs, k_d = k_c, 1 to 5 m/s) against
    the batch simulator, at most 10 % above the value measured when this test was written: a
    formula change that worsens a map by that much fails (momentum with 2 nodes instead of 3
    gives 0.081 %). An improvement passes, and should lower the pin."""
    apex, ctrl = random_steps(300, seed=5, k_ratio=(1.0, 1.0), speed=(1.0, 5.0))
    ex = step_batch(apex, ctrl)
    mp = apex_map_batch(name, apex, ctrl)
    ok = ex.ok & mp.valid.astype(bool)
    assert ok.sum() >= 200
    e = pe_ap(ex.apex[ok], mp.apex[ok], ex.x_toe[ok], ex.y_ground[ok])
    assert np.mean(e) <= 1.10 * MEASURED_PE_AP[name]
    assert np.mean(e) >= 0.5 * MEASURED_PE_AP[name]  # and not suddenly far better: a broken test


# --- interface limits (terrain-contiguity-tolerance, json-depth-boundary, json-line-limit) ----

def test_segments_must_meet_to_a_picometre():
    Terrain([Segment(0.0, 1.0, 0.0), Segment(1.0 + 1e-13, 2.0, 0.5)])  # rounding: accepted
    with pytest.raises(ValueError, match="not contiguous"):
        Terrain([Segment(0.0, 1.0, 0.0), Segment(1.0005, 2.0, 0.5)])  # a 0.5 mm gap


def test_json_depth_limit_is_exactly_32_levels():
    nested = []
    for _ in range(31):
        nested = [nested]
    assert decode_line("[" * 32 + "]" * 32) == nested
    with pytest.raises(ValueError, match="deeper than 32 levels"):
        decode_line("[" * 33 + "]" * 33)
    # brackets inside strings do not count
    assert decode_line(json.dumps({"a": "[" * 40})) == {"a": "[" * 40}


@pytest.mark.parametrize("kind", [bytes, str])
def test_json_line_limit_is_exactly_one_mebibyte(kind):
    body = '{"a": "' + "x" * ((1 << 20) - 9) + '"}'
    assert len(body) == 1 << 20
    assert decode_line(kind(body, "ascii") if kind is bytes else body) == {"a": "x" * ((1 << 20) - 9)}
    longer = body[:-2] + 'x"}'
    with pytest.raises(ValueError, match="longer than 1048576 bytes"):
        decode_line(kind(longer, "ascii") if kind is bytes else longer)
