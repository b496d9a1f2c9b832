"""The plant interface (``slipopt.plants``): the ideal plant is the exact simulator, ``track``
drives any ``reset``/``stride`` object with any ``make_step`` controller, and each correction
removes a synthetic mismatch of its own form in one stride."""

import math

import numpy as np
import pytest

from slipopt import Apex, Control, Params, step
from slipopt.control import Deadbeat
from slipopt.layouts import APEX
from slipopt.plants import Bias, ExactSLIP, NoCorrection, PlantStride, Ratio, get_correction, track
from slipopt.studies.tracking import Scenario

P = Params()
SC = Scenario.load("speed_up")


@pytest.fixture(scope="module")
def exact_lsc():
    return Deadbeat("LSC", "exact").prepare()


class Mismatched:
    """A plant written here: the exact SLIP whose every apex is moved by ``offset`` and whose
    stride length and speed are scaled by ``scale`` (a model error of a known form)."""

    def __init__(self, offset=(0.0, 0.0, 0.0), scale=1.0):
        self.inner, self.offset, self.scale = ExactSLIP(), np.array(offset), scale
        self.terrain = None

    def reset(self, apex):
        self.apex = apex
        self.inner.reset(apex)

    def stride(self, control):
        s = self.inner.stride(control)
        if not s.ok:
            return s
        a = s.apex
        moved = Apex.computed(self.apex.x + self.scale * (a.x - self.apex.x) + self.offset[APEX.x],
                              a.y + self.offset[APEX.y], self.scale * a.vx + self.offset[APEX.vx])
        self.apex = moved
        self.inner.reset(moved)
        return PlantStride("ok", moved, x_toe=s.x_toe)


def test_the_ideal_plant_is_the_exact_simulator():
    """ExactSLIP's strides are ``slipopt.step``'s, one after the other, bit for bit; a fall is a
    status with no apex, and the plant then needs a reset."""
    u = Control(0.25, 1.0, 1.0, 500.0, 500.0)
    plant = ExactSLIP(record=True)
    a = Apex(0.0, 1.2, 3.0)
    plant.reset(a)
    for _ in range(2):
        ref = step(a, u, P, dense=True)
        got = plant.stride(u)
        assert got.ok and got.apex == ref.apex and got.x_toe == ref.x_toe
        assert np.array_equal(got.trajectory.x, ref.trajectory.x)
        a = ref.apex
    steep = Control(1.2, 1.0, 1.0, 500.0, 500.0)  # a leg far ahead: the body stops and falls back
    fall = plant.stride(steep)
    assert not fall.ok and fall.apex is None and fall.status == step(a, steep).status.value
    with pytest.raises(ValueError, match="reset"):
        plant.stride(u)


def test_a_stride_has_an_apex_exactly_when_it_is_ok():
    with pytest.raises(ValueError, match="apex exactly when"):
        PlantStride("ok", None)
    with pytest.raises(ValueError, match="apex exactly when"):
        PlantStride("fall", Apex(0.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="status must be one of"):
        PlantStride("crashed", None)


def test_tracking_on_the_ideal_plant_reaches_every_target(exact_lsc):
    """The exact controller on the exact plant: every target to 1e-9 (the controller's own
    check is 1e-7; its answers land at 1e-11), whatever the correction, as it learns nothing."""
    for correct in (False, True):
        run = track(ExactSLIP(), exact_lsc, SC.start, SC.targets[:4], correct=correct)
        assert run.completed and run.statuses == ("ok",) * 4 and set(run.solves) == {"ok"}
        assert np.max(np.abs(run.errors)) <= 1e-9
        asked = np.array([a.as_list() for a in run.asked])
        assert np.max(np.abs(asked - np.array([t.as_list() for t in SC.targets[:4]]))) <= (1e-9 if correct else 0.0)


@pytest.mark.parametrize("correction,plant", [
    (Bias(), Mismatched(offset=(0.012, -0.004, 0.03))),
    (Ratio(), Mismatched(scale=0.97)),
])
def test_a_correction_removes_its_mismatch_in_one_stride(exact_lsc, correction, plant):
    """A constant mismatch of the estimator's form: without a correction every stride misses by
    it (an offset: the offset itself; a scale: 3 % of the stride and of the speed); with it,
    from the second stride on the targets are reached to 1e-8."""
    raw = track(plant, exact_lsc, SC.start, SC.targets[:4], correct=NoCorrection())
    assert raw.completed
    assert np.min(np.abs(raw.errors[:, APEX.vx])) > 0.02
    run = track(plant, exact_lsc, SC.start, SC.targets[:4], correct=correction)
    assert run.completed
    assert np.max(np.abs(run.errors[0] - raw.errors[0])) <= 1e-9  # nothing learnt before the first stride
    assert np.max(np.abs(run.errors[1:])) <= 1e-8
    stats = run.error_stats(first=1)
    assert all(stats[f]["max"] <= 1e-8 for f in APEX.fields)


def test_track_refuses_what_is_not_a_plant_or_a_controller(exact_lsc):
    with pytest.raises(ValueError, match="plant must have"):
        track(object(), exact_lsc, SC.start, SC.targets[:1])
    with pytest.raises(ValueError, match="controller must have"):
        track(ExactSLIP(), object(), SC.start, SC.targets[:1])
    with pytest.raises(ValueError, match="targets\\[0\\]"):
        track(ExactSLIP(), exact_lsc, SC.start, ["nope"])


def test_a_step_without_a_control_ends_the_run(exact_lsc):
    """A target no control reaches: the controller's status is kept and the plant not driven."""
    far = Apex(SC.targets[0].x + 50.0, SC.targets[0].y, SC.targets[0].vx)
    run = track(ExactSLIP(), exact_lsc, SC.start, [far, SC.targets[1]], correct=False)
    assert run.statuses == ("no_control",) and run.solves[0] in ("infeasible", "failed")
    assert run.controls == () and not run.completed and len(run.apexes) == 1


def test_get_correction_names_and_refusals():
    assert isinstance(get_correction(True), Ratio) and isinstance(get_correction("bias"), Bias)
    assert isinstance(get_correction(None), NoCorrection) and isinstance(get_correction(False), NoCorrection)
    mine = Bias(gain=0.5)
    assert get_correction(mine) is mine
    with pytest.raises(ValueError, match="unknown correction 'kalman'"):
        get_correction("kalman")
    with pytest.raises(ValueError, match="correct must be"):
        get_correction(3)
    with pytest.raises(ValueError, match="gain must be in"):
        Bias(gain=0.0)
    assert math.isclose(Ratio().target(Apex(0, 1.2, 3.0), Apex(1.0, 1.2, 3.0)).x, 1.0)
