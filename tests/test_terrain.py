"""Terrain files, validation and the path/ground intersection."""

import math
from pathlib import Path

import pytest

from slipopt import Segment, Terrain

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


def test_first_entry_top_and_wall():
    terr = Terrain([Segment(-5, 1.0, 0.0), Segment(1.0, 5, 0.5)])
    # Falling straight down at x = 0.5 from y = 2: lands on top at t = sqrt(2 * 2 / g).
    e = terr.first_entry((0.5, 2.0), (0.0, 0.0), (0.0, -9.81), 10.0)
    assert e.face == "top" and e.segment == 0 and e.t == pytest.approx(math.sqrt(4 / 9.81), abs=1e-12)
    # Moving right at 1 m/s at y = 0.2: hits the block's side at x = 1 after 0.5 s.
    e = terr.first_entry((0.5, 0.2), (1.0, 0.0), (0.0, 0.0), 10.0)
    assert e.face == "wall" and e.t == pytest.approx(0.5, abs=1e-12) and e.segment == 1


def test_covered_hole_rim():
    terr = Terrain([Segment(0, 1, 0.3), Segment(1, 2, -2.0, False), Segment(2, 3, 0.1)])
    assert terr.covered().segments[1].height == 0.1
