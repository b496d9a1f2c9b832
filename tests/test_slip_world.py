"""The SLIP's world for the planner (``planning.slip.world``): each stride is the exact
simulator's step over the actual ground, in the wind, and its failures are crashes with the
simulator's status; where the SLIP can be at an apex."""

import numpy as np
import pytest

from slipopt import Apex, Control, Params, Terrain, step
from slipopt.layouts import APEX
from slipopt.planning.slip.world import SlipWorld
from slipopt.studies.tracking import Scenario


def test_strides_follow_a_recorded_scenario_on_the_stairs():
    # the stairs scenario's targets are the exact steps of its recorded controls (written by
    # examples/deadbeat_scenarios.py): the world's strides must land on them, toe included
    sc = Scenario.load("stairs")
    world = SlipWorld(sc.terrain, sc.params)
    apex = np.array(sc.start.as_list())
    for target, u in zip(sc.targets, sc.controls, strict=True):
        f = world.stride(apex, np.array(u.as_list()))
        assert f.status == "ok", f.reason
        assert np.allclose(f.apex, target.as_list(), atol=1e-9, rtol=0)
        r = step(Apex.from_array(apex), u, sc.params, sc.terrain)
        assert f.x_td == pytest.approx(r.x_toe, abs=1e-12)
        assert sc.terrain.height_at(f.x_td) == pytest.approx(f.y_td, abs=1e-12)
        assert f.path.shape[1] == 2 and len(f.path) > 10
        apex = f.apex


def test_the_wind_is_the_worlds():
    a, u = Apex(0.0, 1.2, 2.5), Control(0.12, 0.92, 0.92, 500.0, 500.0)
    calm = SlipWorld("flat").stride(np.array(a.as_list()), np.array(u.as_list()))
    windy = SlipWorld("flat", wind=0.02).stride(np.array(a.as_list()), np.array(u.as_list()))
    ref = step(a, u, Params(f_wind=0.02), "flat").apex
    assert np.allclose(windy.apex, ref.as_list(), atol=1e-12, rtol=0)
    # with equal legs and one stiffness the stance stores what it returns: the apex energy
    # gains exactly the wind's work f (x' - x), and without wind nothing
    p = Params()

    def energy(ap):
        return p.m * ap[APEX.vx] ** 2 / 2 + p.m * p.g * ap[APEX.y]

    e0 = energy(np.array(a.as_list()))
    assert energy(calm.apex) == pytest.approx(e0, abs=1e-9)
    assert energy(windy.apex) - e0 == pytest.approx(0.02 * (windy.apex[APEX.x] - a.x), abs=1e-9)


@pytest.mark.parametrize("terrain,start,control,reason", [
    # a hole from 1 to 2 m under the touchdown
    ([{"x0": -5, "x1": 1, "height": 0}, {"x0": 1, "x1": 2, "height": 0, "foothold": False},
      {"x0": 2, "x1": 9, "height": 0}], (1.3, 1.2, 1.0), (0.0, 1.0, 1.0, 500.0, 500.0), "hole"),
    # a wall 0.9 m high just ahead of the toe
    ([{"x0": -5, "x1": 0.3, "height": 0}, {"x0": 0.3, "x1": 9, "height": 0.9}],
     (0.0, 1.2, 2.5), (0.3, 1.0, 1.0, 500.0, 500.0), "toe_wall"),
])
def test_a_failed_step_is_a_crash_with_the_simulators_status(terrain, start, control, reason):
    world = SlipWorld(terrain)
    f = world.stride(np.array(start), np.array(control))
    r = step(Apex(*start), Control(*control), Params(), Terrain.load(terrain))
    assert f.status == "crashed" and f.reason == reason == r.status.value
    assert f.apex is None


def test_where_the_slip_can_be_is_l0_above_the_ground():
    terr = Terrain.load("rough")
    world = SlipWorld(terr)
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(0, 10, 400), rng.uniform(0, 4, 400), rng.uniform(-1, 1, 400)])
    want = np.array([y - terr.height_at(x) >= 1.0 - 1e-9 for x, y, _ in X])
    assert (world.free(X) == want).all()
    assert 50 < want.sum() < 350
    bad, *_ = X[~want]
    with pytest.raises(ValueError, match="less than l0 above"):
        world.check_start(bad)
    with pytest.raises(ValueError, match="start"):
        world.check_start((1.0, float("nan"), 0.0))
