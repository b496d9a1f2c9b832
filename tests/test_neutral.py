"""Neutral touchdown angles: scalar against batch, definitions, symmetry of the problem."""

import numpy as np
import pytest

from slipopt import Apex, Control, neutral_angle, neutral_angle_batch, step


def test_batch_neutral_angle_equals_scalar():
    y, vx, k = np.array([1.2, 1.4, 1.1]), np.array([3.0, 1.0, 5.0]), np.array([500., 900., 300.])
    batch = neutral_angle_batch(y, vx, k)
    scalar = [neutral_angle(Apex(0, a, b), c) for a, b, c in zip(y, vx, k, strict=True)]
    assert np.abs(batch - scalar).max() <= 1e-10


def test_mirror_speed_mirrors_angle_and_vertical_hop_is_zero():
    assert neutral_angle(Apex(0, 1.3, -2.0), 700) == pytest.approx(-neutral_angle(Apex(0, 1.3, 2.0), 700), abs=1e-12)
    assert neutral_angle(Apex(0, 1.3, 0.0), 700) == 0.0
    assert neutral_angle_batch(1.3, -2.0, 700) == pytest.approx(-neutral_angle_batch(1.3, 2.0, 700), abs=1e-12)


def test_vertical_bottom_definition():
    # With k_c = k_d both definitions agree (a symmetric step is vertical at the bottom).
    a = Apex(0, 1.25, 2.5)
    assert neutral_angle(a, 600, definition="vertical_bottom") == pytest.approx(neutral_angle(a, 600), abs=1e-9)
    th = neutral_angle(a, 600, 1200, definition="vertical_bottom")
    r = step(a, Control(th, 1, 1, 600, 1200), clearance=0)
    assert abs(r.bottom.theta) <= 1e-9
    assert np.isclose(neutral_angle_batch(1.25, 2.5, 600, 1200, definition="vertical_bottom"), th, atol=1e-10)


def test_unknown_definition():
    with pytest.raises(ValueError, match="definition"):
        neutral_angle(Apex(0, 1.2, 1.0), 500, definition="level")
