"""Apex-sequence tracking (section 5.3): the shipped scenarios must be reachable by the controls
recorded in them, the exact controller must recover those controls and track every scenario
on the exact simulator, and the written results must say what the runs did."""

import json

import numpy as np
import pytest

from helpers import controller
from slipopt import Apex, step
from slipopt.control import Deadbeat
from slipopt.resources import names
from slipopt.studies.figures import write_tracking
from slipopt.studies.tracking import Scenario, track

SCENARIOS = names("deadbeat")


def test_the_five_scenarios_of_section_5_3_are_shipped():
    assert set(SCENARIOS) >= {"symmetric", "speed_up", "slow_down", "height", "stairs"}


@pytest.mark.parametrize("name", SCENARIOS)
def test_each_target_is_the_exact_step_of_its_recorded_control(name):
    # the scenario generator's claim, checked by the reference simulator alone (DOP853 at
    # 1e-12: its steps repeat to ~1e-12)
    sc = Scenario.load(name)
    prev = sc.start
    for target, u in zip(sc.targets, sc.controls, strict=True):
        reached = step(prev, u, sc.params, sc.terrain)
        assert reached.ok, reached.message
        assert np.allclose(reached.apex.as_list(), target.as_list(), atol=1e-9, rtol=0)
        prev = target


@pytest.mark.parametrize("name", ["speed_up", "height"])
def test_the_exact_llc_controller_recovers_the_recorded_controls(name):
    # the recorded controls are LLC controls with k = 500 inside the bounds; position and speed
    # pin LLC's two unknowns, so the exact controller must find those very controls
    sc = Scenario.load(name)
    ctrl = Deadbeat("LLC", "exact", sc.params)
    prev = sc.start
    for target, u in list(zip(sc.targets, sc.controls, strict=True))[:4]:
        res = ctrl.make_step(prev, target, k=sc.k, terrain=sc.terrain)
        assert res.status == "ok", res.message
        assert np.allclose(res.control.as_list(), u.as_list(), atol=1e-8, rtol=1e-9)
        prev = target


@pytest.mark.parametrize("mode", ["LSC", "TPSC"])
def test_exact_tracking_on_the_stairs_reaches_every_target_on_its_foothold(mode):
    sc = Scenario.load("stairs")
    run = track(sc, mode, "exact")
    assert run.completed and run.statuses() == {"ok": len(sc.targets)}
    heights = set()
    for s in run.steps:
        assert max(abs(v) for v in s.error.values()) <= 1e-7  # on the exact simulator
        seg = sc.terrain.segments[s.result.segment]
        assert seg.foothold and seg.x0 < s.x_toe < seg.x1 and s.y_ground == seg.height
        heights.add(seg.height)
    assert heights == {0.0, 0.1, 0.2, 0.3}  # up every stair and down again


def test_slipopts_map_tracks_far_closer_than_the_thesiss():
    # docs/deadbeat.md: momentum_vs misses the targets 40 to 100 times less than gravity_vs;
    # a factor 10 on the worst step is the claim tested
    sc = Scenario.load("slow_down")
    ours, thesis = (track(sc, "LSC", m, dense=False) for m in ("momentum_vs", "gravity_vs"))
    for f in ("x", "y", "vx"):
        assert ours.max_error(f) * 10 < thesis.max_error(f)


def test_written_results_match_the_runs(tmp_path):
    sc = Scenario.load("symmetric")
    sc = Scenario(sc.name, sc.description, sc.terrain, sc.start, sc.targets[:2], sc.k, sc.controls[:2])
    runs = [track(sc, "LSC", "momentum_vs"), track(sc, "LLC", "exact")]
    paths = write_tracking([sc], runs, tmp_path)
    assert {p.name for p in paths} == {"symmetric.png", "errors.png", "tracking.md", "overview.md",
                                       "tracking.json"}
    data = json.loads((tmp_path / "tracking.json").read_text())
    for run, d in zip(runs, data, strict=True):
        errs = [abs(s["achieved"]["x"] - s["target"]["x"]) for s in d["steps"]]
        assert d["max_err_x"] == pytest.approx(max(errs), rel=1e-12, abs=1e-18)
        assert d["max_err_x"] == pytest.approx(run.max_error("x"), rel=1e-12, abs=1e-18)
    table = (tmp_path / "tracking.md").read_text().splitlines()
    assert len(table) == 2 + len(runs) and "| symmetric | LLC | exact | 2/2 |" in table[3]


@pytest.mark.parametrize("text,word", [
    ('k = 500.0\n[start]\nx = 0.0\ny = 1.2\nvx = 2.5\n', "missing field(s) ['target']"),
    ('k = 500.0\ntarget = []\n[start]\nx = 0.0\ny = 1.2\nvx = 2.5\n', "at least one apex"),
    ('k = -1.0\n[start]\nx = 0.0\ny = 1.2\nvx = 2.5\n[[target]]\nx = 1.0\ny = 1.2\nvx = 2.5\n',
     "positive stiffness"),
    ('k = 500.0\n[start]\nx = 0.0\ny = 1.2\nvx = 2.5\n[[target]]\nx = 1.0\ny = 1.2\nspeed = 2.5\n',
     "unknown field(s) ['speed']"),
    ('k = 500.0\n[start]\nx = 0.0\ny = "1.2"\nvx = 2.5\n[[target]]\nx = 1.0\ny = 1.2\nvx = 2.5\n',
     "start.y must be a number"),
    ('k = 500.0\nterrain = "nowhere"\n[start]\nx = 0.0\ny = 1.2\nvx = 2.5\n[[target]]\nx = 1.0\n'
     'y = 1.2\nvx = 2.5\n', "no terrain named 'nowhere'"),
])
def test_a_broken_scenario_file_is_refused_by_name(tmp_path, text, word):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as e:
        Scenario.load(str(path))
    assert word in str(e.value)


def test_track_refuses_a_controller_of_another_mode():
    sc = Scenario.load("symmetric")
    with pytest.raises(ValueError, match="not LLC on exact"):
        track(sc, "LLC", "exact", controller=controller("LSC", "momentum_vs"))
    with pytest.raises(ValueError, match="must be a Scenario"):
        track("symmetric", "LSC", "momentum_vs")
    assert Scenario.load("symmetric").start == Apex(0.0, 1.2, 2.5)
