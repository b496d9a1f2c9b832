"""The plant interface (``slipopt.plants``): the ideal plant is the exact simulator, ``track``
drives any ``reset``/``stride`` object with any ``make_step`` controller, and each correction
removes a synthetic mismatch of its own form in one stride."""

import json
import math

import numpy as np
import pytest

from slipopt import Apex, Control, Params, step
from slipopt.control import Deadbeat
from slipopt.layouts import APEX
from slipopt.maps.map_step import map_step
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
    assert json.loads(json.dumps(run.to_json(), allow_nan=False))["error_stats_from_step_4"]["x"]["median"] is None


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


def test_the_ball_planner_refuses_a_plant(rough, rough_order):
    """A plant flies the SLIP's controls: the ball hopper's (its own layout) are refused by
    name, and so is a plant with the planner's own ground or wind (the plant has its own)."""
    with pytest.raises(ValueError, match="flies the SLIP's controls"):
        rough.run(rough_order, (1.0, 1.6, 1.0), plant=ExactSLIP("rough"))
    for kw in (dict(actual="rough_sensed"), dict(wind=0.02)):
        with pytest.raises(ValueError, match="its own ground"):
            rough.run(rough_order, (1.0, 1.6, 1.0), plant=ExactSLIP("rough"), **kw)


def test_slipopt_track_json_replays_on_the_exact_simulator(tmp_path, capsys):
    """``slipopt track --json`` on the exact plant: its controls, flown again by
    ``slipopt.step`` from its apexes, land on its next apexes (bit for bit: the plant is the
    reference simulator), and its errors are those apexes minus the scenario's targets."""
    from slipopt.cli import main

    assert main(["track", "--scenario", "speed_up", "--model", "momentum_vs", "--correct", "none",
                 "--out", str(tmp_path), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["completed"] and got["plant"] == "exact" and (tmp_path / "track.png").stat().st_size > 0
    apexes = [Apex(*a) for a in got["apexes"]]
    for a, u, nxt in zip(apexes, got["controls"], apexes[1:], strict=False):
        assert step(a, Control(*u)).apex == nxt
    err = np.array(got["apexes"][1:]) - np.array(got["targets"])
    assert np.array_equal(err, np.array(got["errors"]))
    assert np.max(np.abs(err)) < 1e-2  # momentum_vs's own error, a few mm at most


@pytest.mark.parametrize("argv,words", [
    (["track", "--scenario", "speed_up", "--leg-mass", "0.05"], "--plant mujoco"),
    (["track", "--scenario", "nope"], "no deadbeat named 'nope'"),
    (["track", "--scenario", "speed_up", "--correct", "kalman"], "unknown correction"),
    (["track", "--scenario", "speed_up", "--plant", "mujoco", "--leg-mass", "2"], "leg_mass"),
    (["track", "--scenario", "speed_up", "--model", "nope"], "--model"),
    (["plan", "--terrain", "rough", "--start", "1,1.6,1", "--goal", "10.6,1.7,0", "--plant", "mujoco"],
     "not the ball hopper's"),
    (["plan", "--terrain", "rough", "--start", "1,1.6,1", "--goal", "10.6,1.7,0", "--hopper", "slip",
      "--plant", "exact", "--wind", "0.02"], "--wind"),
    (["plan", "--terrain", "rough", "--start", "1,1.6,1", "--goal", "10.6,1.7,0", "--hopper", "slip",
      "--plant", "exact", "--raw"], "--raw is for --plant mujoco"),
])
def test_plant_options_are_checked_before_any_work(argv, words, tmp_path, capfd):
    from slipopt.cli import main

    assert main(argv + ["--out", str(tmp_path / "out")]) == 2
    assert words in capfd.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_leg_mass_model_shares_the_liftoff_momentum():
    """``step(..., leg_mass=mu)``: the stance is the massless leg's (the same liftoff), then the
    body flies on with ``v / (1 + mu)`` (momentum): the next apex's speed is the liftoff's
    ``vx / (1 + mu)`` and its height above the liftoff ``(vy / (1 + mu))^2 / 2g``; ``mu = 0`` is
    the default step, bit for bit; a leg mass out of [0, 0.5) is refused by name."""
    u = Control(0.3, 0.97, 0.98, 600.0, 650.0)
    a = Apex(0.0, 1.25, 3.0)
    base = step(a, u, P)
    assert step(a, u, P, leg_mass=0.0) == base
    for mu in (0.01, 0.1):
        r = step(a, u, P, leg_mass=mu)
        assert r.ok and r.liftoff == base.liftoff
        lo = r.liftoff
        assert math.isclose(r.apex.vx, lo.vx / (1 + mu), rel_tol=1e-12)
        assert math.isclose(r.apex.y - lo.y, (lo.vy / (1 + mu)) ** 2 / (2 * P.g), rel_tol=1e-12)
        assert math.isclose(r.apex.x - lo.x, lo.vx * lo.vy / (1 + mu) ** 2 / P.g, rel_tol=1e-12)
    for bad in (-0.01, 0.5, float("nan"), True):
        with pytest.raises(ValueError, match="leg_mass"):
            step(a, u, P, leg_mass=bad)
        with pytest.raises(ValueError, match="leg_mass"):
            map_step("split_vs", a, u, P, leg_mass=bad)
    # the maps take the same model: the latch on the map's own liftoff, and the exact step's
    # apex within split_vs's error (0.4 % of the control box's, here 1e-5)
    assert map_step("split_vs", a, u, P, leg_mass=0.0) == map_step("split_vs", a, u, P)
    r, e = map_step("split_vs", a, u, P, leg_mass=0.1), step(a, u, P, leg_mass=0.1)
    assert math.isclose(r.apex.vx, r.liftoff.vx / 1.1, rel_tol=1e-12)
    assert np.max(np.abs(np.array(r.apex.as_list()) - np.array(e.apex.as_list()))) <= 2e-5


def test_a_controller_that_knows_the_leg_mass_reaches_a_plant_with_it(exact_lsc):
    """``LegMassAware`` around the exact LSC controller, on the exact plant with a 5 % leg: every
    target within its 1e-4 tolerance with no correction at all (without it every stride misses
    by several cm), each ``ok`` with its prediction the leg-mass step of its control."""
    from slipopt.plants import LegMassAware

    ctrl = LegMassAware(exact_lsc, 0.05)
    raw = track(ExactSLIP(leg_mass=0.05), exact_lsc, SC.start, SC.targets[:4], correct=False)
    assert np.min(np.abs(raw.errors[:, APEX.vx])) > 0.05
    run = track(ExactSLIP(leg_mass=0.05), ctrl, SC.start, SC.targets[:4], correct=False)
    assert run.completed and set(run.solves) == {"ok"}
    assert np.max(np.abs(run.errors)) <= 1e-4
    for a, u, pred in zip(run.apexes, run.controls, run.predicted, strict=False):
        assert step(a, u, P, leg_mass=0.05).apex == pred
    with pytest.raises(ValueError, match="leg_mass"):
        LegMassAware(exact_lsc, 0.7)
    for bad, match in ((dict(solves=0), "solves"), (dict(solves=2.0), "solves"), (dict(tol=0.0), "tol")):
        with pytest.raises(ValueError, match=match):
            LegMassAware(exact_lsc, 0.05, **bad)
    # one solve is the massless answer: its leg-mass prediction misses by centimetres, so the
    # inner controller's ok is not passed on
    once = LegMassAware(exact_lsc, 0.05, solves=1).make_step(SC.start, SC.targets[0])
    assert once.status == "failed" and "misses the target" in once.message and once.control is not None


def test_a_compensated_plant_flies_as_the_slip():
    """``Compensated`` around the exact plant with a 5 % leg, with the free mode on the exact
    model planning for that leg: each control given lands where the massless SLIP's step of it
    lands (to the controller's 1e-4), though the plant alone misses by centimetres."""
    from slipopt.plants import Compensated, LegMassAware

    free = LegMassAware(Deadbeat("free", "exact").prepare(), 0.05)
    plant = Compensated(ExactSLIP(leg_mass=0.05), free, correct=False)
    a = Apex(0.0, 1.2, 3.0)
    plant.reset(a)
    raw = ExactSLIP(leg_mass=0.05)
    for u in (Control(0.3, 1.0, 1.0, 500.0, 500.0), Control(0.25, 0.97, 0.98, 700.0, 650.0)):
        want = step(a, u, P).apex
        raw.reset(a)
        assert np.max(np.abs(np.array(raw.stride(u).apex.as_list()) - np.array(want.as_list()))) > 0.02
        s = plant.stride(u)
        assert s.ok and plant.last.status == "ok"
        assert np.max(np.abs(np.array(s.apex.as_list()) - np.array(want.as_list()))) <= 1e-4
        a = s.apex


def test_the_plants_load_on_first_use():
    """``slipopt.plants`` names every export in ``__all__`` and loads each on first use: the
    planner (and with it the command line's parser) names ``Plant`` without importing a
    simulator (the parser's start-up is what a Ctrl-C test of every command races against)."""
    import subprocess
    import sys

    import slipopt.plants as plants

    assert sorted(plants.__all__) == sorted(plants._EXPORTS)
    code = ("import sys, slipopt.cli; slipopt.cli._parser(); "
            "print(sorted(m for m in sys.modules if m.startswith('slipopt.plants')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['slipopt.plants', 'slipopt.plants.base']"
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        plants.Nope  # noqa: B018 - the lookup is what is tested
