"""The receding-horizon baseline (slipopt.planning.baselines.receding): its lookahead's promises
checked on the reference simulator, and its estimate of the strides to go by hand."""

import numpy as np
import pytest

from slipopt.layouts import APEX
from slipopt.planning.baselines.receding import RecedingHorizon
from slipopt.planning.core.executor import run_reactive
from slipopt.planning.core.geometry import Ground
from slipopt.planning.slip.lookahead import CRUISE, TURN, strides_to_go
from slipopt.planning.slip.world import SlipWorld
from slipopt.terrain import Segment, Terrain

GOAL = np.array([10.55, 1.6, 1.0])


@pytest.fixture(scope="module")
def receding():
    return RecedingHorizon("rough")


def test_the_receding_horizon_flies_the_three_strides_it_planned(receding):
    # from (6.6, 1.9, 1) the lookahead's cheapest pair ends where one more stride reaches the
    # goal: 3 strides. Flown on the reference simulator over the actual ground (each stride's
    # apex within the map's accuracy, 1 cm, of the target its control was solved for: the
    # targets are the lookahead's, not the goal's), the run reaches the goal in exactly 3
    start = np.array([6.6, 1.9, 1.0])
    first = receding.lookahead(start, GOAL)
    assert first is not None and first.cost == 3.0
    run = run_reactive(receding.order(GOAL), receding, SlipWorld("rough"), start, hopper="receding")
    assert (run.status, run.steps) == ("reached", 3)
    assert np.all(np.abs(run.prediction_errors) <= 0.01)
    assert not np.allclose(run.targets[0], GOAL)


def test_every_first_stride_the_lookahead_takes_has_a_second_one(receding):
    # the two-step lookahead's promise: where it offers a pair (a finite cost), the first
    # stride flown on the reference simulator ends at an apex from which a stride is confirmed
    # again. Random running states over the rough ground's first half, towards the goal
    rng = np.random.default_rng(3)
    world = SlipWorld("rough")
    X = APEX.stack(x=rng.uniform(0.2, 5.0, 12), y=rng.uniform(1.7, 2.5, 12), vx=rng.uniform(0.6, 1.8, 12))
    checked = 0
    for x in X[world.free(X)]:
        c = receding.lookahead(x, GOAL)
        if c is None or not np.isfinite(c.cost):
            continue  # no pair offered from here (the hole at 1.75 m ahead, say)
        f = world.stride(x, c.u)
        assert f.status == "ok" and f.apex is not None
        assert receding.lookahead(f.apex, GOAL) is not None, (x, f.apex)
        checked += 1
        if checked == 3:
            break
    assert checked == 3


def test_the_strides_to_go_count_the_longest_coordinate_a_turn_and_a_climb():
    flat = Ground(Terrain([Segment(-50.0, 50.0, 0.0, True)]))
    goal = np.array([10.0, 1.6, CRUISE])
    A = APEX.stack(x=[7.4, 11.0, 9.9, 7.4], y=[1.6, 1.6, 1.6, 1.6], vx=[CRUISE, CRUISE, CRUISE, CRUISE])
    n = strides_to_go(A, goal, flat, 1.0)
    # 2.6 m at 1.3 m a stride; 1 m past the goal, moving away: at least 1, and a turn; 0.1 m
    # short at 1 m/s, less than the shortest stride (0.6 m): past it and back, at least 1
    assert n[:3] == pytest.approx([2.0, 1.0 + TURN, 1.0 + TURN])
    # a 1 m wall 1 m ahead: up to 0.3 m above l0 over it from 1.6 m, 0.7 m at 0.6 m a stride
    wall = Ground(Terrain([Segment(-50.0, 8.4, 0.0, True), Segment(8.4, 50.0, 1.0, True)]))
    assert strides_to_go(A[3:], goal, wall, 1.0)[0] == pytest.approx(2.0 + 0.7 / 0.6)
