"""The SLIP hopper's policies (planning/slip_*.py): the composition guarantee of its numerical
domains and goal sets, checked with the exact simulator on the rough ground; the prepares graph's
witnesses; a reactive run to a goal on the rough ground; the JSON's controls replayed; the
build's cache and its Dask path; the families file's checks.

The policies are the cut-down families ``slip_hopper_quick`` (6 of the 32 templates), built once
per session (about 40 s from an empty cache, then read from it)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from helpers import run_cli
from slipopt import Apex, Control, Params
from slipopt.exact.reference import step
from slipopt.layouts import APEX, CONTROL, FRAME
from slipopt.planning.core.graph import PreparesGraph, plan
from slipopt.planning.core.montecarlo import sample_box
from slipopt.planning.planner import Planner
from slipopt.planning.slip.families import SlipFamilies
from slipopt.planning.slip.policies import SlipPolicies
from slipopt.planning.slip.templates import Template, goal_of, mirrored, solve_template, state_of
from slipopt.planning.slip.world import SlipWorld
from slipopt.terrain import Terrain

QUICK = "slip_hopper_quick"
#: a goal apex over the flat finish that the quick families' order reaches from the start
GOAL = (10.259, 1.975, 1.45)
#: a stop (hopping in place) over the flat finish, reached from the same order's starts
STOP = (10.4, 1.9, 0.0)
#: a goal half a metre from the ground's start, ordered by a few policies on its first cells
THIN = (0.522, 1.575, 1.05)


@pytest.fixture(scope="module")
def policies():
    # from an empty cache the suite's longest build, which the other worker waits for on the
    # templates' lock: solved in two processes (the same templates: test_dask_build_equals_local)
    return SlipPolicies("rough", QUICK, workers=2)


@pytest.fixture(scope="module")
def graph(policies):
    return PreparesGraph.build(policies)


def test_a_second_planner_on_the_same_ground_builds_nothing(policies, graph, monkeypatch, tmp_path):
    # a first set on an empty planner cache builds its instances (from the cached templates)
    # and keeps them; a second on the same ground and families reads them, and neither the
    # templates nor the instances are made; the same for the graph and a goal's goal policies
    from slipopt.planning.core import graph as core_graph
    from slipopt.planning.slip import policies as slip_policies

    def no_build(*a, **k):
        raise AssertionError("built again")

    monkeypatch.setenv("SLIPOPT_PLANS", str(tmp_path))
    first = SlipPolicies("rough", QUICK)
    goal = np.array(GOAL)
    hits = first.goal_policies(goal)
    # the first graph with cache=True builds (here: hands over the fixture's, built without
    # the cache, to save a second build) and keeps it
    built = []
    monkeypatch.setattr(core_graph.PreparesGraph, "_build",
                        classmethod(lambda cls, p, t0, turns: built.append(p) or graph))
    g1 = PreparesGraph.build(first, cache=True)
    assert built == [first]
    for f in ("build", "instantiate", "goal_reached"):
        monkeypatch.setattr(slip_policies, f, no_build)
    monkeypatch.setattr(core_graph.PreparesGraph, "_build", no_build)
    again = SlipPolicies("rough", QUICK)
    assert not first.cached and again.cached and again.cache_key == first.cache_key == policies.cache_key
    for f in ("cell_of", "band", "level", "offset", "keys", "_origin", "_boxes_along"):
        assert np.array_equal(getattr(again, f), getattr(policies, f)), f
    g2 = PreparesGraph.build(again, cache=True)
    assert not g1.cached and g2.cached
    # read back, it equals the fixture's graph, built without the cache
    for f in PreparesGraph._ARRAYS:
        assert np.array_equal(getattr(g2, f), getattr(graph, f)), f
    assert np.array_equal(again.goal_policies(goal), hits) and hits.size
    # the same ground 1 mm higher on one segment is another key
    moved = Terrain([s if i != 3 else type(s)(s.x0, s.x1, s.height + 1e-3, s.foothold)
                     for i, s in enumerate(Terrain.load("rough").segments)])
    with pytest.raises(AssertionError, match="built again"):
        SlipPolicies(moved, QUICK)


def _random_goal(pol, p, rng):
    """A point drawn uniformly inside a random goal box of policy ``p``, and that box's
    corners of least and of greatest coordinates (just inside)."""
    lo, hi = pol.goal_boxes(p)
    i = rng.integers(len(lo))
    cell = pol.cells[pol.cell_of[p]]
    out = []
    for f in (rng.uniform(size=3), np.full(3, 1e-6), np.full(3, 1 - 1e-6)):
        (g,) = goal_of(lo[i] + f * (hi[i] - lo[i]), cell.height, pol.params)
        out.append(g)
    return out


def test_guarantee_on_random_and_boundary_samples(policies):
    # eq. 6.1/6.2 as built: from every state of a domain (random ones and the slice's corners)
    # to every point of the goal set (random ones and a box's corner), the policy's control is
    # valid, and the exact reference simulator over the actual rough ground flies it without a
    # crash, with the toe on the policy's cell, to the goal within the families' miss (the
    # build's bound on the map's error there; split_vs is within 0.1 mm)
    pol, fam = policies, policies.families
    world = SlipWorld("rough")
    rng = np.random.default_rng(7)
    worst = np.zeros(3)
    pairs = 0
    for p in rng.choice(pol.size, 12, replace=False):
        cell = pol.cells[pol.cell_of[p]]
        band, level = fam.bands[pol.band[p]], fam.levels[pol.level[p]]
        # two random states and the slice's lowest and highest corners
        fz, fh, fv = np.vstack([rng.uniform(size=(2, 3)), np.zeros(3), np.ones(3)]).T
        X = state_of(FRAME.stack(zeta=cell.x0 + pol.offset[p] + fz * band.slice,
                                 z=level.z[0] + fh * (level.z[1] - level.z[0]),
                                 vx=band.vx[0] + fv * (band.vx[1] - band.vx[0])), cell.height, pol.params)
        m = pol.domain(X)
        assert set(m.point[m.policy == p]) == set(range(len(X)))
        for G in _random_goal(pol, p, rng):
            assert pol.in_goal(G[None], [p])[0]
            for x in X:
                c = pol.control(x[None], G[None], [p])
                assert c.ok[0], (pol.names[p], x, G)
                (u,) = c.u
                f = world.stride(x, u)
                assert f.status == "ok", (pol.names[p], x, G, f.reason)
                assert cell.x0 <= f.x_td < cell.x1
                worst = np.maximum(worst, np.abs(f.apex - G))
                pairs += 1
    assert pairs == 12 * 3 * 4
    assert np.all(worst <= np.asarray(fam.miss)), worst


def test_goal_policies_by_the_point_test_reach_the_goal(policies, graph):
    # Table 6.2's goal policies: those of a goal box holding the goal, and those eq. 6.2 solved
    # at the goal itself adds (slip_goal). From every corner of such a policy's domain and from
    # random states in it, the control to the goal is valid, and the exact reference simulator
    # over the actual rough ground lands the toe on the policy's cell and ends within the
    # families' miss of the goal
    pol, fam = policies, policies.families
    goal = np.array([10.55, 1.6, 1.0])
    box = np.flatnonzero(pol.in_goal(np.repeat(goal[None], pol.size, axis=0), np.arange(pol.size)))
    found = pol.goal_policies(goal)
    assert set(box) <= set(found)
    added = np.setdiff1d(found, box)
    assert added.size >= 1  # the box test alone misses it (f3/top/+0mm@36 with the quick families)
    world = SlipWorld("rough")
    rng = np.random.default_rng(11)
    worst = np.zeros(3)
    for p in added:
        cell = pol.cells[pol.cell_of[p]]
        band, level = fam.bands[pol.band[p]], fam.levels[pol.level[p]]
        corners = np.array(np.meshgrid(*[[0.0, 1.0]] * 3, indexing="ij")).reshape(3, -1).T
        fz, fh, fv = np.vstack([corners, rng.uniform(size=(4, 3))]).T
        X = state_of(FRAME.stack(zeta=cell.x0 + pol.offset[p] + fz * band.slice,
                                 z=level.z[0] + fh * (level.z[1] - level.z[0]),
                                 vx=band.vx[0] + fv * (band.vx[1] - band.vx[0])), cell.height, pol.params)
        for x in X:
            c = pol.control(x[None], goal[None], [p])
            assert c.ok[0], (pol.names[p], x)
            (u,) = c.u
            f = world.stride(x, u)
            assert f.status == "ok", (pol.names[p], x, f.reason)
            assert cell.x0 + fam.margin / 2 <= f.x_td <= cell.x1 - fam.margin / 2
            worst = np.maximum(worst, np.abs(f.apex - goal))
    assert np.all(worst <= np.asarray(fam.miss)), worst
    # and Table 6.2 starts from all of them
    o = plan(graph, goal)
    assert set(o.policy[o.priority == 0]) == set(found)


def test_witnesses(policies, graph):
    # every edge's witness lies in its source's goal set and deep in its target's domain
    pol, g = policies, graph
    assert g.size > 1000
    assert pol.in_goal(g.witness, g.source).all()
    m = pol.domain(g.witness)
    depth = {(int(a), int(b)): d for a, b, d in zip(m.point, m.policy, m.depth, strict=True)}
    got = np.array([depth.get((i, int(t)), -1.0) for i, t in enumerate(g.target)])
    assert np.all(got >= pol.settings.min_depth - 1e-12)
    assert np.allclose(got, np.maximum(g.depth, got)) and np.all(g.depth <= got + 1e-12)


def test_reactive_run_reaches_the_goal_on_rough_ground(policies, graph):
    order = plan(graph, GOAL)
    assert len(order) > 100
    world = SlipWorld("rough")
    starts = sample_box(order, policies, 3, seed=0, x=(0.0, 2.0), world=world).starts
    terrain = Terrain.load("rough")
    for s in starts:
        from slipopt.planning.core.executor import run_reactive

        r = run_reactive(order, policies, world, s, hopper="slip")
        assert r.status == "reached", (s, r.status, r.reason)
        # each stride's prediction error, the map's alone on the true ground: within the
        # families' miss, the build's bound on it (every target is in its policy's goal set)
        assert len(r.targets) == r.steps
        assert np.all(np.abs(r.prediction_errors) <= np.asarray(policies.families.miss)), \
            np.abs(r.prediction_errors).max(axis=0)
        assert np.all(np.abs(r.end.as_list() - np.array(GOAL)) <= policies.settings.tolerance)
        assert r.steps >= 5  # it crossed the holes and the walls on its way
        # every foothold on solid ground, inside the cell its policy landed on
        for x_td, name in zip(r.footholds, r.policies, strict=True):
            i = terrain.segment_index(x_td)
            assert i is not None and terrain.segments[i].foothold
            cell = policies.cells[int(name.rsplit("@", 1)[1])]
            assert cell.x0 <= x_td < cell.x1


def test_a_plant_world_flies_the_runs_of_the_slips_world(policies, graph):
    """The executor's strides flown by a plant (``PlantWorld`` over ``plants.ExactSLIP``, which
    keeps its own state between strides) give the runs of the SLIP's own world, apex for apex
    (both are the reference simulator): the plant is reset once, at the start."""
    from slipopt.planning.core.executor import run_reactive
    from slipopt.planning.core.plant_world import PlantWorld
    from slipopt.plants import ExactSLIP

    order = plan(graph, GOAL)
    world = SlipWorld("rough")
    resets = []

    class Counted(ExactSLIP):
        def reset(self, apex):
            resets.append(apex)
            super().reset(apex)

    for s in sample_box(order, policies, 2, seed=3, x=(0.0, 2.0), world=world).starts:
        resets.clear()
        ref = run_reactive(order, policies, world, s, hopper="slip")
        got = run_reactive(order, policies, PlantWorld(Counted("rough")), s, hopper="slip")
        assert (got.status, got.reason) == (ref.status, ref.reason) == ("reached", "goal")
        assert np.array_equal(got.apexes, ref.apexes) and got.footholds == ref.footholds
        assert len(resets) == 1


def test_json_controls_replay_on_the_exact_simulator(tmp_path):
    start = "0.082,1.937,1.594"
    out = subprocess.run([sys.executable, "-m", "slipopt", "plan", "--terrain", "rough", "--hopper", "slip",
                          "--families", QUICK, "--start", start, "--goal", ",".join(map(str, GOAL)),
                          "--json", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    obj = json.loads(out.stdout)
    assert obj["hopper"] == "slip" and obj["status"] == "reached"
    assert len(obj["controls"]) == obj["steps"] and set(obj["controls"][0]) == set(CONTROL.fields)
    apex = Apex(*map(float, start.split(",")))
    for u, nxt in zip(obj["controls"], obj["apexes"][1:], strict=True):
        r = step(apex, Control(**u), Params(), "rough")
        assert r.apex is not None
        assert np.allclose(r.apex.as_list(), [nxt[f] for f in APEX.fields], rtol=0, atol=1e-9)
        apex = r.apex


MIRRORED = {
    "cell_length": 0.25, "modes": ["LSC"],
    "build": {"z_g": [0.2, 0.5], "vx_g": [-1.6, 1.6], "reach_z": [0.1, 0.1], "reach_v": 0.2},
    "band": [{"name": "f", "vx": [1.2, 1.4], "slice": 0.05, "reach": [0.2, 0.5]},
             {"name": "b", "mirror": "f"}],
    "level": [{"name": "mid", "z": [0.3, 0.4]}]}


def test_templates_are_mirror_images():
    # the dynamics are symmetric under x -> -x: a backward band solved is its forward band's
    # template mirrored (the same nodes reached, the toe's range and the paths mirrored about
    # the slice), an independent check of the whole stage 1 (deadbeat, exact step, lattice)
    # and of `mirrored`, which the build uses instead of solving a mirrored band
    fam = SlipFamilies.from_dict(MIRRORED)
    assert fam.bands[1].vx == (-1.4, -1.2) and np.allclose(fam.bands[1].reach, (-0.45, -0.15))
    f, b = (solve_template(fam, Params(), i, 0) for i in (0, 1))
    m = mirrored(f, 1)
    assert f.ok.sum() > 20 and m.band == 1 and m.solves == 0 < b.solves
    for ax in ("delta", "zg", "vg"):
        assert np.allclose(getattr(m, ax), getattr(b, ax), rtol=0, atol=1e-12), ax
    assert np.array_equal(m.ok, b.ok)
    # the mirrored solves are the same to rounding (measured: 1e-15 m on the toes and misses)
    for f_ in ("toe_lo", "toe_hi", "miss"):
        assert np.allclose(getattr(m, f_)[b.ok], getattr(b, f_)[b.ok], rtol=0, atol=1e-12), f_
    # the profile's bins lie elsewhere along the ground; each node's lowest path is the same
    # (kept as float32: 1e-7 m), and so is where along the ground its paths pass (to a bin)
    assert np.allclose(m.profile[b.ok].min(axis=-1), b.profile[b.ok].min(axis=-1), rtol=0, atol=1e-6)
    def span(t):  # from the first bin a path passes over to the end of the last [m]
        seen = np.isfinite(t.profile[b.ok])
        return np.array([t.x0 + t.bin * seen.argmax(axis=-1),
                         t.x0 + t.bin * (seen.shape[-1] - seen[..., ::-1].argmax(axis=-1))])

    assert np.all(np.abs(span(m) - span(b)) <= b.bin + 1e-12)


def test_dask_build_equals_local(tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster

    from slipopt.planning.slip import templates as slip_templates

    fam = SlipFamilies.from_dict({
        "cell_length": 0.25, "modes": ["LSC"],
        "build": {"z_g": [0.2, 0.5], "vx_g": [1.0, 1.6], "reach_z": [0.1, 0.1], "reach_v": 0.2},
        "band": [{"name": "f", "vx": [1.2, 1.4], "slice": 0.05, "reach": [0.2, 0.5]}],
        "level": [{"name": "mid", "z": [0.3, 0.4]}]})
    monkeypatch.setenv("SLIPOPT_TEMPLATES", str(tmp_path / "local"))
    local = slip_templates.build(fam, Params())
    monkeypatch.setenv("SLIPOPT_TEMPLATES", str(tmp_path / "dask"))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        remote = slip_templates.build(fam, Params(), scheduler=cl.scheduler_address)
    assert len(local) == len(remote) == 1
    for f in ("ok", "toe_lo", "toe_hi", "profile"):
        assert np.array_equal(getattr(local[0], f), getattr(remote[0], f), equal_nan=True), f
    # and the second build reads the cache instead of solving
    again = slip_templates.build(fam, Params())
    assert np.array_equal(again[0].ok, remote[0].ok)
    # in worker processes (``slipopt plan``'s default, one per core), the same arrays
    monkeypatch.setenv("SLIPOPT_TEMPLATES", str(tmp_path / "processes"))
    pooled = slip_templates.build(fam, Params(), workers=2)
    for f in ("ok", "toe_lo", "toe_hi", "profile"):
        assert np.array_equal(getattr(local[0], f), getattr(pooled[0], f), equal_nan=True), f
    with pytest.raises(ValueError, match="workers must be a whole number"):
        Planner("rough", hopper="slip", workers=0)  # before anything is built


def test_a_mirrored_band_is_mirrored_not_solved(tmp_path, monkeypatch):
    from slipopt.planning.slip import templates as slip_templates

    monkeypatch.setenv("SLIPOPT_TEMPLATES", str(tmp_path))
    fam = SlipFamilies.from_dict(MIRRORED)
    solved = []
    real = slip_templates.solve_template
    monkeypatch.setattr(slip_templates, "solve_template", lambda f, p, band, level: solved.append(band) or
                        real(f, p, band, level))
    f, b = slip_templates.build(fam, Params())
    assert solved == [0] and len(list(tmp_path.glob("*.npz"))) == 1
    m = mirrored(f, 1)
    for name in Template.__dataclass_fields__:
        assert np.array_equal(np.asarray(getattr(b, name)), np.asarray(getattr(m, name)), equal_nan=True), name


def test_two_builds_at_once_solve_each_template_once(tmp_path, monkeypatch):
    """Two builds of the same families at once (the suite's two workers, two planners) take
    turns: every template is solved once between them, and the second reads what the first
    wrote (solves stubbed: 0.2 s each, long enough for the second to arrive mid-build)."""
    import threading
    import time

    from slipopt.planning.slip import templates as slip_templates

    monkeypatch.setenv("SLIPOPT_TEMPLATES", str(tmp_path))
    fam = SlipFamilies.load(QUICK)
    solved = []

    def fake(f, p, band, level):
        solved.append((band, level))
        time.sleep(0.2)
        return {"band": np.array(band), "level": np.array(level)}

    monkeypatch.setattr(slip_templates, "_solve_job", fake)
    monkeypatch.setattr(slip_templates, "_from_arrays", lambda d: (int(d["band"]), int(d["level"])))
    monkeypatch.setattr(slip_templates, "mirrored", lambda t, band: (band, t[1]))
    got = []
    builds = [threading.Thread(target=lambda: got.append(slip_templates.build(fam, Params()))) for _ in range(2)]
    for b in builds:
        b.start()
        time.sleep(0.1)
    for b in builds:
        b.join(timeout=60)
    own = [k for k in fam.templates if fam.bands[k[0]].mirror is None]
    assert sorted(solved) == sorted(own) and len(own) >= 2
    assert got[0] == got[1] == list(fam.templates)


@pytest.mark.parametrize("change, words", [
    ({"band": [{"name": "x", "vx": [-0.5, 0.5], "slice": 0.05, "reach": [0, 1]}]}, "crosses 0"),
    ({"band": [{"name": "x", "vx": [0.5, 1.0], "slice": 0.03, "reach": [0, 1]}]}, "multiple"),
    ({"modes": ["LLC"]}, "LSC and TPSC"),
    ({"level": [{"name": "a", "z": [0.1, 0.5]}, {"name": "b", "z": [0.4, 0.8]}]}, "overlap"),
    ({"margin": 0.2}, "margin"),
    ({"bounds": {"k": [100, 1e9]}}, "k"),
    ({"band": [{"name": "b", "mirror": "g"}]}, "no band with its own"),
    ({"band": [{"name": "f", "vx": [0.5, 1.0], "slice": 0.05, "reach": [0, 1]},
               {"name": "b", "mirror": "f", "slice": 0.05}]}, "give none of them"),
    ({"band": [{"name": "f", "vx": [0.5, 1.0], "slice": 0.05}]}, "needs reach"),
    ({"band": [{"name": "f", "vx": [0.5, 1.0], "slice": 0.05, "reach": [0, 1]}, {"name": "f", "mirror": "f"}]},
     "names must differ"),
    ({"band": [{"name": "f", "vx": [0.5, 1.0], "slice": 0.05, "reach": [0, 1]}, {"name": "b", "mirror": "f"}],
      "build": {"vx_g": [-1.0, 2.0]}}, "vx_g symmetric"),
    ({"band": [{"name": "f", "vx": [0.5, 1.0], "slice": 0.05, "reach": [0, 1]}, {"name": "b", "mirror": "f"}],
      "bounds": {"theta_td": [-0.5, 1.0]}}, "theta_td's bounds symmetric"),
])
def test_families_file_checks(change, words):
    base = {"cell_length": 0.25,
            "band": [{"name": "f", "vx": [0.5, 1.0], "slice": 0.05, "reach": [0, 1]}],
            "level": [{"name": "a", "z": [0.1, 0.5]}]}
    with pytest.raises(ValueError, match=words):
        SlipFamilies.from_dict({**base, **change})


def _on_foothold(terrain, x):
    i = terrain.segment_index(x)
    return i is not None and terrain.segments[i].foothold


def test_ball_on_slip_flies_a_goal_the_slip_can_reach(policies):
    # the baseline's control: from the middle of a SLIP domain to a point of that policy's goal
    # set, the baseline's single-step deadbeat answers ok, and the exact stride reaches the goal
    # (within the families' miss) with the toe on a foothold of the ground
    from slipopt.planning.baselines.ball_on_slip import BallOnSlip

    base = BallOnSlip("rough", slip=QUICK)
    pol, fam = policies, policies.families
    world = SlipWorld("rough")
    rng = np.random.default_rng(5)
    for p in rng.choice(pol.size, 2, replace=False):
        x = pol.middles[p]
        goal, *_ = _random_goal(pol, p, rng)
        c = base.control(x[None], goal[None], base.policies_of(pol.cell_of[p])[:1])
        assert c.ok.all(), (pol.names[p], x, goal)
        (u,) = c.u
        f = world.stride(x, u)
        assert f.status == "ok" and _on_foothold(pol.terrain, f.x_td)
        assert np.all(np.abs(f.apex - goal) <= np.asarray(fam.miss))


def test_ball_on_slip_tracks_a_goal_no_stride_reaches_with_its_closest_stride(policies):
    # a ball goal 2 m ahead of a SLIP at 1-2 m/s: no stride reaches it (the deadbeat answers
    # infeasible, and the baseline asked for ok offers nothing); tracking, it flies the closest
    # stride the deadbeat found, whose exact step (the reference simulator over the actual
    # ground) ends where the map said, within the map's accuracy (1 cm), on a foothold, and
    # forward of the start by at least a metre
    from slipopt.planning.baselines.ball_on_slip import BallOnSlip

    pol = policies
    rng = np.random.default_rng(5)
    p = int(rng.choice(pol.size))
    x = pol.middles[p]
    goal = x + APEX.pack(x=2.0, y=0.0, vx=0.0)
    ball = BallOnSlip("rough", slip=QUICK).policies_of(pol.cell_of[p])[:1]
    strict = BallOnSlip("rough", slip=QUICK, track=False).control(x[None], goal[None], ball)
    assert not strict.ok.any()
    base = BallOnSlip("rough", slip=QUICK)
    (r,) = [c.make_step(Apex(*x), Apex(*goal), terrain=base.terrain) for c in base._controllers[:1]]
    assert r.status == "infeasible" and r.predicted is not None
    c = base.control(x[None], goal[None], ball)
    assert c.ok.all()
    (u,) = c.u
    assert np.allclose(u, r.control.as_list())
    e = step(Apex(*x), Control.from_array(u), Params(), "rough")
    assert e.apex is not None and _on_foothold(pol.terrain, e.x_toe)
    assert np.all(np.abs(np.array(e.apex.as_list()) - r.predicted.as_list()) <= 0.01)
    assert e.apex.x - x[APEX.x] >= 1.0


def test_a_pair_that_misses_by_more_than_the_families_allow_is_not_a_pair():
    """The build counts a (state, goal) pair only where the exact step of its deadbeat control
    lands within the families' miss (``solve_pairs``): the map's ok is not enough. Families that
    allow a thousandth of the shipped miss (5 um, 5 um, 10 um/s) ask for less than split_vs's
    error over a stride (up to about 20 um here): the pairs the map reaches but the SLIP misses
    by more are refused, and every pair kept lands within the miss on the exact reference
    simulator."""
    import dataclasses

    from slipopt.exact.batch import step_batch
    from slipopt.planning.slip.templates import samples, solve_pairs

    shipped = SlipFamilies.load(QUICK)
    fam = dataclasses.replace(shipped, miss=tuple(m / 1000 for m in shipped.miss))
    P = Params()
    band, level = fam.templates[-1]
    X = state_of(samples(fam, band, level), 0.0, P)  # the 27 states of a slice
    n = len(X)
    rng = np.random.default_rng(3)
    # goals the SLIP reaches: the exact next apexes of LSC-like controls inside U
    k = rng.uniform(300, 900, n)
    U = CONTROL.stack(theta_td=0.06 * X[:, APEX.vx] + rng.uniform(0.0, 0.08, n), r_td=np.ones(n),
                      r_lo=rng.uniform(0.95, 1.0, n), k_c=k, k_d=k)
    flown = step_batch(X, U, P)
    assert flown.ok.all()
    G = flown.apex
    u, _, _ = solve_pairs(fam, P, X, G, None, fam.modes)
    kept = np.isfinite(u).all(axis=1)
    assert 3 <= kept.sum() <= n - 3  # the case: pairs on both sides of the miss
    tol = np.asarray(fam.miss)
    for i in np.flatnonzero(kept):
        r = step(Apex(*X[i]), Control.from_array(u[i]))
        # (the reference and the batch simulator agree to 1e-10)
        assert np.all(np.abs(np.array(r.apex.as_list()) - G[i]) <= tol + 1e-10)


def test_a_control_whose_toe_misses_its_cell_is_not_offered(policies):
    """``SlipPolicies.control`` keeps a control only where the exact step's toe lands on the
    policy's cell, half the families' margin inside both ends: from states moved back and
    forward out of a domain's slice, the deadbeat still finds controls to the policy's goal
    set, and every one whose toe lands off either end is refused."""
    from slipopt.exact.batch import step_batch

    pol, fam = policies, policies.families
    rng = np.random.default_rng(11)
    half, refused, kept = fam.margin / 2, {"before": 0, "after": 0}, 0
    for p in rng.choice(pol.size, 16, replace=False):
        cell = pol.cells[pol.cell_of[p]]
        band, level = fam.bands[pol.band[p]], fam.levels[pol.level[p]]
        zeta = cell.x0 + pol.offset[p] + np.linspace(-0.6, band.slice + 0.6, 25)
        X = state_of(FRAME.stack(zeta=zeta, z=np.full(zeta.size, np.mean(level.z)),
                                 vx=np.full(zeta.size, np.mean(band.vx))), cell.height, pol.params)
        (G, _, _) = _random_goal(pol, p, rng)
        c = pol.control(X, np.repeat(G[None], len(X), axis=0), np.full(len(X), p))
        solved = np.isfinite(c.u).all(axis=1)
        lift = np.zeros(3)
        lift[1] = cell.height
        toe = np.full(len(X), np.nan)
        toe[solved] = step_batch(X[solved] - lift, c.u[solved], pol.params).x_toe  # independent
        assert np.allclose(toe[solved], c.x_td[solved], rtol=0, atol=1e-12)
        before, after = solved & (toe < cell.x0 + half), solved & (toe > cell.x1 - half)
        assert not c.ok[before | after].any()
        refused["before"] += int(before.sum())
        refused["after"] += int(after.sum())
        kept += int(c.ok.sum())
    # (from ahead of the slice the goal is seldom reachable at all: few or no "after" cases)
    assert refused["before"] > 0 and kept > 0, (refused, kept)


def test_a_manoeuvres_toe_may_land_past_its_cells_edge_on_the_same_flat_ground(policies):
    # stances to rest whose toe lands 2-4 mm either side of the edge at 10.25 m between two
    # cells of the flat finish: a policy's control (the toe half the margin, 10 mm, inside its
    # cell) refuses them on both cells; a manoeuvre's (run) keeps them on either, and the
    # reference simulator over the rough ground flies the control to the same toe and apex
    (first,) = [c for c in policies.cells if c.x0 == 10.0]
    x1 = first.x1
    cells = [first.index, first.index + 1]
    assert policies.cells[cells[1]].height == first.height and x1 == 10.25
    for start, aim in (((9.775, 1.9, 0.8), 10.225), ((9.8, 1.9, 0.8), 10.2)):
        X, G = np.array([start]), np.array([[aim, 1.9, 0.0]])
        for c in cells:
            _, (ok,), _, _ = policies.step_on(X, G, np.array([c]), closest=True)
            assert not ok
            (u,), (ok,), (toe,), (apex,) = policies.step_on(X, G, np.array([c]), closest=True, run=True)
            assert ok and 0.0 < abs(toe - x1) < policies.families.margin / 2, toe
            r = step(Apex(*start), Control.from_array(u), Params(), "rough")
            assert r.apex is not None and abs(r.x_toe - toe) <= 1e-9
            assert np.allclose(r.apex.as_list(), apex, rtol=0, atol=1e-9)


def test_a_control_that_grazes_a_wall_in_flight_is_not_offered(policies):
    """``SlipPolicies.control`` keeps a control only where the flight clears the ground above
    the cell (the walls ahead) by half the families' clearance, on the map's path. Two policies
    before a rise, asked for goals beyond it (found by a search over every policy): some
    controls are refused for the wall, and every control kept, flown by the exact world over
    the actual ground (``SlipWorld.stride``, independent of the map's path), clears the walls
    by half the clearance, less a millimetre of map error. (The check is conservative: with the
    guard off, the controls it refused here still clear by the exact flight, so the refusals
    are what fire it.)"""
    pol, fam = policies, policies.families
    world, rng = SlipWorld("rough"), np.random.default_rng(5)
    ground = pol.terrain
    refused = kept = 0
    for p, q in ((66, 671), (196, 571)):
        cell = pol.cells[pol.cell_of[p]]
        band, level = fam.bands[pol.band[p]], fam.levels[pol.level[p]]
        X = state_of(FRAME.stack(zeta=cell.x0 + pol.offset[p] + rng.uniform(0, band.slice, 8),
                                 z=rng.uniform(*level.z, 8), vx=rng.uniform(*band.vx, 8)), cell.height, pol.params)
        lo, hi = pol.goal_boxes(q)
        for i in range(min(4, len(lo))):
            (G,) = goal_of(lo[i] + rng.uniform(size=3) * (hi[i] - lo[i]), pol.cells[pol.cell_of[q]].height, pol.params)
            c = pol.control(X, np.repeat(G[None], len(X), axis=0), np.full(len(X), p))
            for x, u, ok, x_td in zip(X, c.u, c.ok, c.x_td, strict=True):
                inside = cell.x0 + fam.margin / 2 <= x_td <= cell.x1 - fam.margin / 2
                if not (np.isfinite(u).all() and inside):
                    continue
                f = world.stride(x, u)
                path = f.path[f.path[:, 0] > f.x_lo] if len(f.path) else f.path  # the ascent
                top = np.array([ground.height_at(px) for px in path[:, 0]])
                wall = np.isfinite(top) & (top > cell.height + 1e-9)
                gap = np.min(path[wall, 1] - top[wall]) if wall.any() else np.inf
                if ok:
                    kept += 1
                    assert f.status == "ok" and gap >= fam.clearance / 2 - 1e-3, (p, x, G, gap)
                else:
                    refused += 1
    assert refused > 0 and kept > 0, (refused, kept)


@pytest.mark.parametrize("goal, words", [
    ("10.55,1.6,2.95", "no policy reaches the speed vx = 2.95"),
    ("10.55,4.5,1.0", "no policy reaches that height"),
    ("6.2,2.0,1.0", "over a hole"),
    ("11.5,1.6,1.0", "past the terrain's ends"),
])
def test_a_refused_goal_is_refused_without_a_build(goal, words, capfd, monkeypatch, tmp_path):
    from slipopt.planning.slip import policies as slip_policies

    def no_build(*a, **k):
        raise AssertionError("the policies were built for a goal the families refuse")

    monkeypatch.setattr(slip_policies.SlipPolicies, "__init__", no_build)
    code, out, err = run_cli(capfd, monkeypatch, ["plan", "--terrain", "rough", "--hopper", "slip", "--start",
                                                  "0.11,1.71,1.16", "--goal", goal, "--out", tmp_path / "o"], tmp_path)
    assert code == 2 and out == "" and words in err, err
    assert not (tmp_path / "o").exists()


def test_the_families_refuse_no_goal_a_goal_set_holds(policies, graph):
    # the check before the build is a necessary condition: every witness of the graph (a
    # point of some goal set) and the goal passes it
    from slipopt.planning.hoppers import hopper

    check = hopper("slip").check_goal
    rng = np.random.default_rng(3)
    for w in graph.witness[rng.choice(graph.size, 300, replace=False)]:
        check(policies.terrain, QUICK, policies.params, Apex(*w))
    check(policies.terrain, QUICK, policies.params, Apex(*GOAL))


def _stuck_then_recovered(order, policies, world, s):
    """The run from ``s``, a state in no domain, with recovery; without it the run is stuck
    there at once."""
    from slipopt.planning.core.executor import run_reactive

    assert policies.domain(s[None], depth=False).policy.size == 0
    bare = run_reactive(order, policies, world, s, hopper="slip", recover=False)
    assert (bare.status, bare.reason, bare.steps, bare.recoveries) == ("stuck", "out_of_every_domain", 0, ())
    return run_reactive(order, policies, world, s, hopper="slip")


def test_a_state_in_no_domain_recovers_into_one_and_the_run_records_it(policies, graph):
    # starts too slow for every band of the quick families (0.8-0.95 m/s, the slowest band
    # starting at 1.0) at a level's height over the first cells: in no domain, so the run
    # without recovery is stuck at once; with it, the first stride is a recovery into an
    # ordered domain, which the exact simulator over the actual ground confirms, and the
    # run goes on to the goal
    order = plan(graph, GOAL)
    world = SlipWorld("rough")

    rng = np.random.default_rng(5)
    recovered = 0
    for _ in range(4):
        s = np.array([rng.uniform(0.1, 0.6), rng.uniform(1.45, 1.75), rng.uniform(0.8, 0.95)])
        r = _stuck_then_recovered(order, policies, world, s)
        assert r.recoveries and r.recoveries[0].step == 0 and r.policies[0] == "recovery", (s, r.reason)
        assert r.recoveries[0].into != "goal"  # the goal is metres away
        into = policies.names.index(r.recoveries[0].into)
        # the apex after the recovery stride (the exact reference simulator on the actual
        # ground) lies in the domain of the ordered policy it aimed at, within the map's miss
        # of its target
        _, after, *_ = r.apexes
        assert into in policies.domain(after[None], depth=False).policy
        assert order.rank[into] < len(order)
        assert np.all(np.abs(after - r.targets[0]) <= np.asarray(policies.families.miss))
        assert r.to_json()["recoveries"] == [{"step": x.step, "into": x.into} for x in r.recoveries]
        recovered += r.status == "reached"
    assert recovered == 4
    # running off the end of the ground, nothing is ahead to recover into: no step, not an error
    assert policies.recover(np.array([10.9, 1.8, 1.9]), order.policy, order.global_goal) is None


def _no_rescue(self, X):
    """``Strides.controls_flown`` finding no control (the recovery without its rescue)."""
    return np.zeros((0, CONTROL.size)), np.zeros(0), np.zeros((0, APEX.size))


def test_a_state_whose_strides_to_targets_all_miss_is_rescued_by_a_flown_control(policies, graph, monkeypatch):
    # above the near edge of rough's hole [1.75, 2.25): every stride to a target (each stance
    # taken as nearly symmetric) misses its cell, and a rest or a lookahead finds nothing; a
    # control of the grid over U, flown as it is, lands its toe on a foothold and ends in an
    # ordered domain. The exact reference simulator over the actual ground is the judge.
    from slipopt.planning.core.executor import run_reactive

    order = plan(graph, GOAL)
    world = SlipWorld("rough")
    for start in ((1.522, 1.763, 0.802), (1.3, 2.052, 1.016)):
        s = np.array(start)
        assert policies.domain(s[None], depth=False).policy.size == 0
        with monkeypatch.context() as m:
            m.setattr(SlipPolicies, "controls_flown", _no_rescue)
            assert policies.recover(s, order.policy, order.global_goal) is None
        rec = policies.recover(s, order.policy, order.global_goal)
        assert rec is not None and order.rank[rec.policy] < len(order)
        f = world.stride(s, rec.u)
        assert f.status == "ok" and abs(f.x_td - rec.x_td) < 1e-9
        assert np.abs(f.apex - rec.target).max() < 1e-8  # the predicted apex is the exact one
        assert rec.policy in policies.domain(f.apex[None], depth=False).policy
        run = run_reactive(order, policies, world, s)
        assert run.status == "reached" and run.recoveries[0].step == 0 and run.policies[0] == "recovery"


def test_a_recovery_is_taken_only_when_its_exact_step_confirms_it(policies, graph, monkeypatch):
    # the exact step is the judge: a solved, valid recovery whose exact apex misses its target
    # (here moved by hand) is not offered, at the goal (by more than the families' miss) or
    # into a domain (out of the domain aimed into). The rescue, whose target is its exact apex
    # (no deadbeat, no target to miss), is left out: its test checks that apex on the reference
    # simulator
    order = plan(graph, GOAL)
    step_on = SlipPolicies.step_on
    monkeypatch.setattr(SlipPolicies, "controls_flown", _no_rescue)

    def moved(by):
        def wrapped(self, X, goal, cell, *rest, **kw):
            u, ok, x_td, apex = step_on(self, X, goal, cell, *rest, **kw)
            return u, ok, x_td, apex + by
        return wrapped

    near = np.array(GOAL) + [-1.0, -0.2, -0.1]  # a stride before the goal, in no domain
    assert policies.domain(near[None], depth=False).policy.size == 0
    s = np.array([0.5025, 1.6924, 0.8773])  # too slow for every band: recovers into a domain
    got = policies.recover(s, order.policy, order.global_goal)
    assert got is not None and got.policy >= 0
    monkeypatch.setattr(SlipPolicies, "step_on", moved(np.array([1.0, 0.0, 0.0])))
    assert policies.recover(s, order.policy, order.global_goal) is None
    # aimed at the goal: found as it is, refused when the exact apex is 2 cm off (miss 5 mm)
    monkeypatch.setattr(SlipPolicies, "step_on", step_on)
    goal_step = policies.recover(near, order.policy, order.global_goal)
    monkeypatch.setattr(SlipPolicies, "step_on", moved(np.array([0.02, 0.0, 0.0])))
    off = policies.recover(near, order.policy, order.global_goal)
    assert goal_step is not None and goal_step.policy == -1
    assert off is None or off.policy >= 0


def test_a_goal_regions_policies_reach_the_goal_from_their_domains(policies, graph):
    # with goal_region, a goal policy may aim at a point of its goal set within that fraction
    # of the tolerance of the goal: each such aim is in its own goal set and in the region,
    # and flown from random states of its domain by the exact simulator over the actual
    # ground, the stride ends within the run's tolerance of the goal (the run is reached)
    st = policies.settings
    assert st.goal_region == 0.5
    goal = np.array(GOAL)
    order = plan(graph, goal)
    region = order.policy[(order.successor < 0) & (order.priority > 0)]
    aims = order.goal[(order.successor < 0) & (order.priority > 0)]
    point = set(policies.goal_policies(goal).tolist())
    assert region.size >= 2 and not point & set(region.tolist())
    assert policies.in_goal(aims, region).all()
    assert np.all(np.abs(aims - goal) <= np.asarray(st.tolerance) * st.goal_region + 1e-12)
    world = SlipWorld("rough")
    rng = np.random.default_rng(11)
    fam = policies.families
    for p, aim in zip(region, aims, strict=True):
        cell = policies.cells[policies.cell_of[p]]
        band, level = fam.bands[policies.band[p]], fam.levels[policies.level[p]]
        lo = cell.x0 + policies.offset[p]
        f = np.vstack([rng.uniform(size=(6, 3)), np.zeros(3), np.ones(3)])  # random, and two corners
        X = state_of(FRAME.stack(zeta=lo + f[:, 0] * band.slice, z=level.z[0] + f[:, 1] * (level.z[1] - level.z[0]),
                                 vx=band.vx[0] + f[:, 2] * (band.vx[1] - band.vx[0])), cell.height, policies.params)
        for x in X:
            c = policies.control(x[None], aim[None], [p])
            (ok,), (u,) = c.ok, c.u
            assert ok, (policies.names[p], x)
            got = world.stride(x, u)
            assert got.status == "ok" and np.all(np.abs(got.apex - goal) <= np.asarray(st.tolerance)), x


def test_a_stop_goal_is_reached_and_held_on_the_exact_simulator(policies, graph):
    # a stop (vx = 0) is two strides: a goal policy's stride to a pre-stop apex of its own goal
    # set, then one stance to rest. From each pre-stop, that stance flown by the exact reference
    # simulator ends within the run's tolerance of the goal, at rest within it. Runs from the
    # middles of random ordered domains, in still air and in a 0.02 N wind, reach the goal and
    # hold it for 3 more strides in place: the last 4 apexes within the tolerance; the controls
    # of the still-air runs, replayed on the reference simulator, give the same apexes
    from slipopt.planning.core.executor import run_reactive

    goal = np.array(STOP)
    tol = np.asarray(policies.settings.tolerance)
    order = plan(graph, goal)
    last = order.successor < 0
    assert last.sum() >= 1 and policies.in_goal(order.goal[last], order.policy[last]).all()
    assert np.all(np.abs(order.goal[last][:, APEX.vx]) >= 0.1)  # a pre-stop moves
    for aim in order.goal[last]:
        rest = policies.finish(aim, goal)
        assert rest is not None
        r = step(Apex(*aim), Control.from_array(rest.u), Params(), "rough")
        assert r.apex is not None and np.all(np.abs(np.array(r.apex.as_list()) - goal) <= tol)
    # the exact step is the judge: a last stance whose exact apex is moved 12 cm off (by hand)
    # is not offered
    fly = SlipPolicies._fly
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(SlipPolicies, "_fly", lambda self, *a, **kw: (lambda r: (*r[:2], r[2] + [0.12, 0.0, 0.0]))(
            fly(self, *a, **kw)))
        assert all(policies.finish(aim, goal) is None for aim in order.goal[last])
    rng = np.random.default_rng(2)
    for wind in (0.0, 0.02):
        world = SlipWorld("rough", wind=wind)
        for p in rng.choice(order.policy, 2, replace=False):
            start = policies.middles[p]
            run = run_reactive(order, policies, world, start, hopper="slip", hold=3)
            assert (run.status, run.held, run.hold) == ("reached", 3, 3), (wind, start, run.reason)
            assert np.all(np.abs(run.apexes[-4:] - goal) <= tol)
            assert run.policies[-4:] == ["stop"] * 4
            assert (run.to_json()["hold"], run.to_json()["held"]) == (3, 3)
            if wind:
                continue
            apex = Apex(*start)
            for u, nxt in zip(run.controls, run.apexes[1:], strict=True):
                r = step(apex, Control.from_array(u), Params(), "rough")
                assert r.apex is not None
                assert np.allclose(r.apex.as_list(), nxt, rtol=0, atol=1e-9)
                apex = r.apex


def test_a_high_stop_is_held_in_the_wind_by_the_wind_the_strides_show(policies, graph, monkeypatch):
    # a hop in place 1.4 m above l0 flies a second a stride: in a 0.02 N wind its stance ends
    # several cm/s from rest unless it is solved under the wind the last stride showed. From
    # random ordered domains the runs reach the stop and hold it 3 strides, the last 4 apexes
    # within the tolerance; with the model's own (no) wind instead, none is held
    from slipopt.planning.core.executor import run_reactive
    from slipopt.planning.slip import strides

    goal = np.array([10.4, 2.4, 0.0])
    tol = np.asarray(policies.settings.tolerance)
    order = plan(graph, goal)
    world = SlipWorld("rough", wind=0.02)
    starts = policies.middles[np.random.default_rng(2).choice(order.policy, 3, replace=False)]
    for start in starts:
        run = run_reactive(order, policies, world, start, hopper="slip", hold=3)
        assert (run.status, run.held) == ("reached", 3), (start, run.reason)
        assert np.all(np.abs(run.apexes[-4:] - goal) <= tol)
    monkeypatch.setattr(strides, "wind_of", lambda start, u, end, terrain, params, scale: params)
    for start in starts:
        run = run_reactive(order, policies, world, start, hopper="slip", hold=3)
        assert run.status != "reached", start


def test_a_stops_last_stance_is_the_first_target_that_passes_and_the_hold_needs_no_tpsc(policies, graph, monkeypatch):
    # the finish takes the first (target, cell) pair, best first, whose stride passes, in
    # batches that grow from two: from states along runs to the stop (the last approach and the
    # hold, in still air and in a 0.02 N wind), the same control as one batch of every pair
    # gives, its exact apex within the tolerance of the goal. A second mode (TPSC) is the batch's
    # fallback: the hop in place from the goal at rest (LSC reaches it) asks nothing of it, where
    # TPSC's failure to reach the goal itself from an apex a millimetre off it costs 250 iterations
    from slipopt.planning.core.executor import run_reactive
    from slipopt.planning.slip import strides

    goal = np.array(STOP)
    tol = np.asarray(policies.settings.tolerance)
    order = plan(graph, goal)
    states = []
    for wind in (0.0, 0.02):
        start = policies.middles[order.policy[0]]
        run = run_reactive(order, policies, SlipWorld("rough", wind=wind), start, hopper="slip", hold=3)
        assert run.status == "reached", run.reason
        states += [(a, (b, u)) for a, b, u in zip(run.apexes[1:], run.apexes[:-1], run.controls, strict=False)]
    answers = [policies.finish(a, goal, before) for a, before in states]
    assert sum(r is not None for r in answers) >= 6
    monkeypatch.setattr(strides, "RECOVERY_FIRST", (strides.RECOVERY_TARGETS,))
    for (a, before), r in zip(states, answers, strict=True):
        one = policies.finish(a, goal, before)
        assert (one is None) == (r is None)
        if r is not None:
            assert np.array_equal(one.u, r.u) and np.array_equal(one.target, r.target)
            e = step(Apex(*a), Control.from_array(r.u), Params(), "rough")
            assert e.apex is not None
    # the quick families solve by LSC alone: a second mode (LSC again under another name,
    # recorded) stands for TPSC
    calls = []
    solve = strides.deadbeat_batch
    monkeypatch.setattr(policies, "modes", ("LSC", "second"))
    monkeypatch.setattr(strides, "deadbeat_batch", lambda mode, *a, **k: calls.append(mode) or solve("LSC", *a, **k))
    rest = goal.copy()
    rest[APEX.x] += 0.001
    got = policies.finish(rest, goal)
    assert got is not None and calls == ["LSC"], calls
    e = step(Apex(*rest), Control.from_array(got.u), Params(), "rough")
    assert e.apex is not None and np.all(np.abs(np.array(e.apex.as_list()) - goal) <= tol)


def test_starts_from_domains_too_thin_for_the_whole_box_are_drawn_from_the_ordered_policies_box(
        policies, graph, monkeypatch):
    # a goal half a metre from the ground's start, ordered by a few policies on its first
    # cells, their apexes before the first cell (x < 0), outside the cells' box: the bounds
    # of their domains (``state_box(order.policy)``) hold every state of those domains (of
    # 50,000 states drawn over three times their width in x, and every height and speed of the
    # box, each one an ordered domain holds lies inside them) and are a fifth of the box in x.
    # The whole box gives no start; the starts come from those bounds: as many as asked, each
    # in an ordered domain by the policies' own test and free over the ground
    from slipopt.planning.core import montecarlo
    from slipopt.planning.core.montecarlo import sample_starts

    order = plan(graph, np.array(THIN))
    box, tight = policies.state_box(), policies.state_box(order.policy)
    assert len(order) <= 10 and tight.x[0] < box.x[0] and tight.x[1] - tight.x[0] < (box.x[1] - box.x[0]) / 5
    rng = np.random.default_rng(5)
    n = 50_000
    y = montecarlo._y_range(policies)
    w = tight.x[1] - tight.x[0]
    X = APEX.stack(x=rng.uniform(tight.x[0] - w, tight.x[1] + w, n), y=rng.uniform(*y, n), vx=rng.uniform(*box.vx, n))
    m = policies.domain(X, depth=False)
    held = np.unique(m.point[np.isin(m.policy, order.policy)])
    assert held.size >= 20
    for ax, (lo, hi) in ((APEX.x, tight.x), (APEX.vx, tight.vx)):
        assert np.all((X[held, ax] >= lo) & (X[held, ax] <= hi)), ax
    world = SlipWorld("rough")
    monkeypatch.setattr(montecarlo, "_MAX_ROUNDS", 20)
    with pytest.raises(ValueError, match="too small a part"):
        montecarlo._draw(order, policies, 300, np.random.default_rng(1), (box.x, y, box.vx), world)
    S = sample_starts(order, policies, 300, 1, world)
    assert len(S) == 300
    m = policies.domain(S, depth=False)
    assert np.unique(m.point[np.isin(m.policy, order.policy)]).size == 300
    assert world.free(S).all()


def test_the_wind_a_stride_showed_is_the_wind_it_was_flown_in():
    # strides flown by the reference simulator over the rough ground in a known wind: the wind
    # fitted to the apexes before and after (one Gauss-Newton step on the batch simulator) is
    # that wind within 0.5 % (the fit's linearisation; 1e-3 N at 0.1 N); without wind it is
    # none; a miss no wind explains (the apex 5 cm higher, as a ground mapped wrong would
    # give), a push too strong to be a wind, or a stride into a hole leaves the model as it was
    from slipopt.planning.slip.wind import wind_of

    rough = Terrain.load("rough")
    u = Control(theta_td=0.12, r_td=1.0, r_lo=1.0, k_c=800.0, k_d=800.0)
    scale = (0.05, 0.05, 0.05)
    for a in (Apex(10.2, 2.4, 0.4), Apex(3.3, 2.2, 0.2)):
        for f in (0.0, 0.02, -0.05, 0.1):
            r = step(a, u, Params(f_wind=f), rough)
            assert r.apex is not None
            start, end = np.array(a.as_list()), np.array(r.apex.as_list())
            got = wind_of(start, np.array(u.as_list()), end, rough, Params(), scale)
            assert abs(got.f_wind - f) <= 0.005 * abs(f) + 1e-9, (a, f, got.f_wind)
            if f == 0.0:
                higher = end + APEX.pack(x=0.0, y=0.05, vx=0.0)
                assert wind_of(start, np.array(u.as_list()), higher, rough, Params(), scale) == Params()
    # a push beyond 0.05 m g (0.49 N) is not taken for a wind: 0.8 N, flown and fitted
    a = Apex(10.2, 2.4, 0.4)
    r = step(a, u, Params(f_wind=0.8), rough)
    assert r.apex is not None
    assert wind_of(np.array(a.as_list()), np.array(u.as_list()), np.array(r.apex.as_list()), rough, Params(),
                   scale) == Params()
    # a stride whose toe comes down in a hole (1.75-2.25 m) has no ground to fit over
    assert wind_of(np.array([2.0, 2.2, 0.0]), np.array(Control(0.0, 1.0, 1.0, 800.0, 800.0).as_list()),
                   np.array([2.0, 2.2, 0.0]), rough, Params(), scale) == Params()


@pytest.mark.parametrize("start", [(0.718, 2.041, -0.477), (1.018, 2.22, -0.68)])
def test_a_start_moving_away_from_the_goal_turns_and_reaches_it(policies, graph, start):
    # the order runs forward (the quick families have no backward band), so a start moving
    # backward is in no ordered domain: stuck without recovery. With it, the first stride is
    # one stance to rest, which the exact simulator confirms (the next apex at rest within the
    # families' miss), the second launches forward into an ordered domain, and the run reaches
    # the goal
    from slipopt.planning.core.executor import run_reactive

    order = plan(graph, GOAL)
    world = SlipWorld("rough")
    s = np.array(start)
    bare = run_reactive(order, policies, world, s, hopper="slip", recover=False)
    assert (bare.status, bare.reason, bare.steps) == ("stuck", "out_of_every_domain", 0)
    r = run_reactive(order, policies, world, s, hopper="slip")
    assert r.status == "reached", r.reason
    first, second, *_ = r.recoveries
    assert (first.step, first.into, second.step) == (0, "rest", 1)
    _, rest, after, *_ = r.apexes
    rest_x, _, rest_vx = rest
    assert abs(rest_vx) <= policies.families.miss[APEX.vx] and rest_x < s[APEX.x]
    into = policies.names.index(second.into)
    assert into in policies.domain(after[None], depth=False).policy and order.rank[into] < len(order)
    assert after[APEX.vx] >= 1.0  # the quick families' slowest band


def test_a_slow_start_is_covered_by_a_stance_to_rest_then_a_launch(policies, graph):
    # starts below every band (0-0.5 m/s forward; the quick families' slowest band starts at
    # 1.0) over the first 1.5 m of solid ground: in no domain, so stuck without recovery; with
    # it, each is reached, through one stance to rest (or a stride straight into a domain),
    # and every recovery's next apex is within the families' miss of its target on the exact
    # simulator over the actual ground (the executor flies the world's exact step)
    order = plan(graph, GOAL)
    world = SlipWorld("rough")
    miss = np.asarray(policies.families.miss)
    rng = np.random.default_rng(7)
    rests = 0
    for _ in range(5):
        s = np.array([rng.uniform(0.1, 1.5), rng.uniform(1.5, 2.1), rng.uniform(0.0, 0.5)])
        r = _stuck_then_recovered(order, policies, world, s)
        assert r.status == "reached", (s, r.reason)
        rests += r.recoveries[0].into == "rest"
        for k, name in enumerate(r.policies):
            if name == "recovery":
                assert np.all(np.abs(r.apexes[k + 1] - r.targets[k]) <= miss + 1e-9), (s, k)
    assert rests >= 3  # most slow starts go through rest (the launch is the way up to speed)


def test_a_leg_that_would_start_inside_the_ground_is_a_crash_not_an_error():
    # a control replayed blind (the open loop) from an apex it was not planned for: the leg,
    # placed 30 degrees forward at the apex, starts under the 1.1 m plateau at 5-5.5 m (its
    # toe at y = 1.9 - cos 30 deg = 1.03 m): the exact simulator refuses such a start, and the
    # run's world reads that as a crash with its own reason
    world = SlipWorld("rough")
    u = Control(theta_td=0.5236, r_td=1.0, r_lo=1.0, k_c=1000.0, k_d=1000.0)
    with pytest.raises(ValueError, match="below the touchdown height"):
        step(Apex(4.9, 1.9, 0.5), u, Params(), "rough")
    f = world.stride(np.array([4.9, 1.9, 0.5]), np.array(u.as_list()))
    assert (f.status, f.reason) == ("crashed", "toe_in_ground")


def test_the_lookahead_is_the_recoverys_last_resort_when_asked(policies, graph, monkeypatch):
    # with every recovery through the grid, the goal, rest and the rescue failing (here by
    # hand), a state too slow for every band is stuck unless the lookahead is asked
    # (lookahead_recovery): its first stride towards the goal is then offered, the exact stride over the actual ground
    # ends within the map's accuracy (1 cm) of its target, and a run from there takes it,
    # records it ("lookahead") and reaches the goal once a domain holds the state
    from slipopt.planning.core.executor import run_reactive
    from slipopt.planning.core.protocols import LOOKAHEAD
    from slipopt.planning.slip.strides import Strides

    order = plan(graph, GOAL)
    s = np.array([0.5025, 1.6924, 0.8773])
    monkeypatch.setattr(Strides, "_recover_to", lambda self, *a, **k: None)
    monkeypatch.setattr(Strides, "controls_flown", _no_rescue)
    assert policies.recover(s, order.policy, order.global_goal) is None
    monkeypatch.setattr(policies, "lookahead_recovery", True)
    got = policies.recover(s, order.policy, order.global_goal)
    assert got is not None and got.policy == LOOKAHEAD
    f = SlipWorld("rough").stride(s, got.u)
    assert f.status == "ok" and np.all(np.abs(f.apex - got.target) <= 0.01)
    run = run_reactive(order, policies, SlipWorld("rough"), s, hopper="slip")
    assert run.status == "reached", run.reason
    assert run.recoveries and run.recoveries[0].into == "lookahead" and run.policies[0] == "recovery"


def test_a_run_learns_the_ground_its_strides_show_and_records_it(policies, graph):
    # the quick families' run to GOAL on rough, in a world whose cell under its third toe is
    # 6 cm higher than the map: the run learns that cell's height from the stride onto it
    # (within 1 mm of the world's; planning/slip/ground.py), records it in the run and its
    # JSON, and still reaches the goal; without learning it records nothing; over the ground
    # as mapped nothing is learned
    from helpers import Knocked
    from slipopt.planning.core.executor import run_reactive
    from slipopt.terrain import Segment

    order = plan(graph, GOAL)
    rough = Terrain.load("rough")

    def raised(x, by):
        i = rough.segment_index(x)
        return Terrain([Segment(s.x0, s.x1, s.height + by, s.foothold) if j == i else s
                        for j, s in enumerate(rough.segments)])

    start = sample_box(order, policies, 1, seed=0, x=(0.0, 2.0), world=SlipWorld("rough")).starts[0]
    ref = run_reactive(order, policies, SlipWorld("rough"), start, hopper="slip")
    assert ref.status == "reached" and ref.grounds == () and ref.steps >= 6
    x_td = ref.footholds[2]
    world = SlipWorld(raised(x_td, 0.06))
    run = run_reactive(order, policies, world, start, hopper="slip")
    assert run.footholds[:2] == ref.footholds[:2]
    seen = [g for g in run.grounds if g.step == 2]
    assert len(seen) == 1
    (g,) = seen
    assert g.mapped == rough.height_at(x_td) and abs(g.height - (g.mapped + 0.06)) <= 1e-3
    assert run.to_json()["grounds"][run.grounds.index(g)] == {"step": 2, "x_td": g.x_td, "mapped": g.mapped,
                                                               "height": g.height}
    assert run.status == "reached"
    assert np.abs(run.prediction_errors[2]).max() > 0.01  # the stride onto it missed by centimetres
    bare = run_reactive(order, policies, world, start, hopper="slip", learn=False)
    assert bare.grounds == () and bare.footholds[:3] == run.footholds[:3]

    # the run goes on over the ground it learned: a world that puts the hopper back at the
    # start after its fifth stride; the same third stride, flown again onto that cell, now
    # ends within the families' miss of its target (the map's own error), where it missed
    again = run_reactive(order, policies, Knocked(world, 5, start), start, hopper="slip")
    assert again.footholds[5:7] == run.footholds[:2] and abs(again.footholds[7] - x_td) < 0.05
    miss = np.asarray(policies.families.miss)
    assert np.all(np.abs(again.prediction_errors[7]) <= miss), again.prediction_errors[7]
    forgot = run_reactive(order, policies, Knocked(world, 5, start), start, hopper="slip", learn=False)
    assert np.abs(forgot.prediction_errors[7]).max() > 0.01
