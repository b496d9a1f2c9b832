"""Terrain files, validation and the path/ground intersection."""

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipopt import Segment, Terrain
from slipopt.dynamics import flight
from slipopt.symbolic import evaluate
from slipopt.terrain import QuadraticPath

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_terrains_load():
    flat = Terrain.from_toml(ROOT / "problems/terrains/flat.toml")
    assert flat.height_at(1e6) == 0.0
    steps = Terrain.from_toml(ROOT / "problems/terrains/steps.toml")
    assert [s.foothold for s in steps.segments].count(False) == 1
    assert steps.height_at(3.5) == 0.1 and steps.height_at(100.0) == -math.inf


def _write(tmp_path, text):
    p = tmp_path / "t.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text,word", [
    ("[[segment]]\nx0 = 0.0\nx1 = 1.0\n", "height"),
    ("[[segment]]\nx0 = 1.0\nx1 = 0.0\nheight = 0\n", "x0 < x1"),
    ("[[segment]]\nx0 = 0.0\nx1 = 1.0\nheight = 0\n[[segment]]\nx0 = 1.5\nx1 = 2.0\nheight = 0\n",
     "not contiguous"),
    ("[[segment]]\nx0 = 0.0\nx1 = 1.0\nheight = 0\ncolour = 'red'\n", "colour"),
    ("[[segment]]\nx0 = 0.0\nx1 = 1.0\nheight = 0\nfoothold = 1\n", "foothold"),
    ("x0 = 1\n", "no \\[\\[segment\\]\\]"),
    ("[[segment]\n", "not valid TOML"),
])
def test_bad_terrain_files(tmp_path, text, word):
    with pytest.raises(ValueError, match=word):
        Terrain.from_toml(_write(tmp_path, text))


def test_missing_file():
    with pytest.raises(ValueError, match="does not exist"):
        Terrain.from_toml("/nonexistent/terrain.toml")


def _flight_path(x0, y0, vx0, vy0, m=1.0, g=9.81, f_wind=0.0):
    c = evaluate(flight.path_coefficients(), x0=x0, y0=y0, vx0=vx0, vy0=vy0, m=m, g=g, f_wind=f_wind)
    return QuadraticPath(tuple(c["cx"]), tuple(c["cy"]))


def test_first_entry_top_and_wall():
    terr = Terrain([Segment(-5, 1.0, 0.0), Segment(1.0, 5, 0.5)])
    # Falling straight down at x = 0.5 from y = 2: lands on top at t = sqrt(2 * 2 / g).
    e = terr.first_entry(_flight_path(0.5, 2.0, 0.0, 0.0), 10.0)
    assert e.face == "top" and e.segment == 0 and e.t == pytest.approx(math.sqrt(4 / 9.81), abs=1e-12)
    # Moving right at 1 m/s at y = 0.2 without gravity: hits the block's side at x = 1 after 0.5 s.
    e = terr.first_entry(QuadraticPath((0.5, 1.0, 0.0), (0.2, 0.0, 0.0)), 10.0)
    assert e.face == "wall" and e.t == pytest.approx(0.5, abs=1e-12) and e.segment == 1


@settings(max_examples=40, deadline=None)
@given(st.floats(-3, 3), st.floats(0, 3), st.floats(-5, 5), st.floats(-5, 5), st.floats(-1, 1),
       st.floats(0.0, 1.5))
def test_path_coefficients_are_the_ballistic_flight(x0, y0, vx0, vy0, f_wind, t):
    # The polynomial the terrain intersects is the flight map's own path, at any time.
    path = _flight_path(x0, y0, vx0, vy0, m=0.7, f_wind=f_wind)
    b = evaluate(flight.ballistic(), x0=x0, y0=y0, vx0=vx0, vy0=vy0, t=t, m=0.7, g=9.81, f_wind=f_wind)
    assert path.at(t) == pytest.approx((b["x"], b["y"]), rel=1e-12, abs=1e-12)


def test_crossing_times_are_roots():
    path = _flight_path(0.0, 1.0, 2.0, 3.0)
    for level in (0.0, 1.0, 1.4):
        for t in path.crossings(1, level, 5.0):
            assert path.at(t)[1] == pytest.approx(level, abs=1e-12)
    assert path.crossings(1, 5.0, 5.0) == []  # the apex is below 5 m


def test_covered_hole_rim():
    terr = Terrain([Segment(0, 1, 0.3), Segment(1, 2, -2.0, False), Segment(2, 3, 0.1)])
    assert terr.covered().segments[1].height == 0.1


# --- lookup at the boundaries ----------------------------------------------------------------

TWO = Terrain([Segment(0.0, 1.0, 0.0), Segment(1.0, 2.0, 0.5)])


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


def test_segments_must_meet_to_a_picometre():
    Terrain([Segment(0.0, 1.0, 0.0), Segment(1.0 + 1e-13, 2.0, 0.5)])  # rounding: accepted
    with pytest.raises(ValueError, match="not contiguous"):
        Terrain([Segment(0.0, 1.0, 0.0), Segment(1.0005, 2.0, 0.5)])  # a 0.5 mm gap


def test_first_entry_matches_a_dense_scan_of_the_path():
    """``first_entry`` looks only at the levels of the segments under the path's x range
    (``_levels_under``): on random flights over the shipped terrains (and their covers) its
    entry is where a dense scan of the path first finds it inside the ground, to the scan's
    step; a path the scan finds clear has none. Independent of the root finding: the scan
    only asks ``is_solid`` at sample points."""
    import numpy as np

    rng = np.random.default_rng(7)
    n_scan = 1201
    checked = entered = 0
    for name in ("rough", "steps", "stairs"):
        for terrain in (Terrain.load(name), Terrain.load(name).covered()):
            for _ in range(100):
                path = QuadraticPath((rng.uniform(-1, 11), rng.uniform(-4, 4), rng.uniform(-6, 6)),
                                     (rng.uniform(0.0, 1.5), rng.uniform(-3, 3), -4.905))
                t_max = rng.uniform(0.05, 1.2)
                hit = terrain.first_entry(path, t_max)
                ts = np.linspace(0.0, t_max, n_scan)
                inside = [terrain.is_solid(*path.at(t), tol=0.0) for t in ts]
                first = next((t for t, s in zip(ts, inside, strict=True) if s), None)
                checked += 1
                if first is None:
                    # clear at every sample: an entry, if any, is shorter than a step
                    assert hit is None or any(terrain.is_solid(*path.at(hit.t + f * t_max / n_scan), tol=0.0)
                                              for f in (0.25, 0.5, 0.75))
                    continue
                entered += 1
                assert hit is not None, (name, path, t_max)
                assert first - t_max / (n_scan - 1) - 1e-12 <= hit.t <= first + 1e-12
    assert entered > checked // 4  # the scan saw both kinds of path
