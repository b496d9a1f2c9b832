"""Chapter 6, the reactive footstep planner of the ball hopper: each test checks a number
against an independent fact (the forward map, a brute-force scan, the true flight over the
ground) with a tolerance that rounding alone can explain."""

import json
import subprocess
import sys
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from slipopt.cli import parse_state
from slipopt.layouts import APEX, BALL_CONTROL
from slipopt.planning.ball import formulas as ball
from slipopt.planning.ball.policies import BallFamilies, BallPolicies
from slipopt.planning.ball.world import BallWorld
from slipopt.planning.core.cells import cells_of
from slipopt.planning.core.executor import run_reactive
from slipopt.planning.core.geometry import Ground, raised
from slipopt.planning.core.montecarlo import sample_starts, wilson
from slipopt.planning.planner import Planner
from slipopt.quantities import Params
from slipopt.symbolic import evaluate, evaluate_batch
from slipopt.terrain import QuadraticPath, Terrain

GOAL = (10.6, 1.7, 0.0)
START = (0.2, 2.2, 0.0)
PR = dict(m=1.0, g=9.81, f_wind=0.0)


@pytest.fixture(scope="module")
def sensed():
    return Planner("rough_sensed")


# -- the ball hopper (eq. 6.3) and its deadbeat inverse ------------------------------------

def test_symmetric_bounce_reflects_the_vertical_velocity():
    # theta = 0, k = 1 is the symmetric step of section 6.2.1: vy reversed, vx kept
    out = evaluate(ball.stance(), x_td=0.3, y_td=1.0, vx_td=1.7, vy_td=-4.2, dx=0.2, theta=0.0,
                   k=1.0)
    assert out["vx_lo"] == pytest.approx(1.7, abs=1e-15)
    assert out["vy_lo"] == pytest.approx(4.2, abs=1e-15)
    assert out["x_lo"] == pytest.approx(0.5, abs=1e-15) and out["y_lo"] == 1.0


@settings(max_examples=60, deadline=None)
@given(st.floats(-2.5, 2.5), st.floats(-8, -0.5), st.floats(-1.4, 1.4), st.floats(0.3, 3))
def test_bounce_keeps_the_tangential_and_scales_the_normal_velocity(vx, vy, th, k):
    out = evaluate(ball.stance(), x_td=0, y_td=0, vx_td=vx, vy_td=vy, dx=0, theta=th, k=k)
    n = np.array([-np.sin(th), np.cos(th)])
    t = np.array([np.cos(th), np.sin(th)])
    a, b = np.array([vx, vy]), np.array([out["vx_lo"], out["vy_lo"]])
    assert b @ t == pytest.approx(a @ t, abs=1e-12)
    assert b @ n == pytest.approx(-k * (a @ n), abs=1e-12)


def test_the_inverse_reaches_its_goal_exactly():
    rng = np.random.default_rng(3)
    n = 400
    X = APEX.stack(x=rng.uniform(-1, 1, n), y=rng.uniform(1.3, 4, n), vx=rng.uniform(-2.5, 2.5, n))
    G = APEX.stack(x=rng.uniform(-2, 2, n), y=rng.uniform(1.3, 4, n), vx=rng.uniform(-2.5, 2.5, n))
    c, g = APEX.columns(X), APEX.columns(G)
    u = evaluate_batch(ball.inverse(), n, x=c["x"], y=c["y"], vx=c["vx"], x_g=g["x"], y_g=g["y"],
                       vx_g=g["vx"], y_ground=0.1, l0=1.0, **PR)
    ok = (u["valid"] > 0) & (u["D"] > 0)
    assert ok.mean() > 0.8
    f = evaluate_batch(ball.apex_map(), n, x=c["x"], y=c["y"], vx=c["vx"], dx=u["dx"],
                       theta=u["theta"], k=u["k"], y_ground=0.1, l0=1.0, **PR)
    for field, key in (("x", "x_apex"), ("y", "y_apex"), ("vx", "vx_apex")):
        assert np.abs(f[key][ok] - g[field][ok]).max() < 1e-12
    assert (np.abs(u["theta"][ok]) < np.pi / 2).all()


@settings(max_examples=40, deadline=None)
@given(st.floats(-2.5, 2.5), st.floats(0.5, 7.5), st.floats(0, 2.5), st.floats(0.1, 2.0),
       st.floats(2.0, 6.0), st.floats(0.5, 3.0))
# each corner of the box the least once (found by a seeded scan): a fast lift-off over a slow
# box puts it at (vx_max, vy_max), which random boxes seldom do
@example(-0.48, 1.89, 0.23, 1.2, 3.19, 2.18)
@example(-1.17, 7.09, 0.28, 1.56, 2.08, 1.09)
@example(0.53, 5.61, 1.36, 1.88, 5.26, 0.51)
@example(2.0, 7.5, 2.5, 0.5, 2.0, 0.5)
def test_goal_gain_agrees_with_a_scan_of_the_box(bx, by, x0, wx, w0, ww):
    """``goal_gain``'s corner-and-clamp minima against the gain on a fine grid of the box."""
    k_min, k_max = 0.5, 2.0
    box = dict(vx_min=x0 - wx, vx_max=x0, vy_min=-(w0 + ww), vy_max=-w0)
    gg = evaluate(ball.goal_gain(), vx_lo=bx, vy_lo=by, k_min=k_min, k_max=k_max, **box)
    ax, ay = np.meshgrid(np.linspace(box["vx_min"], box["vx_max"], 41),
                         np.linspace(box["vy_min"], box["vy_max"], 41))
    t = evaluate_batch(ball.gain_terms(), ax.size, vx_td=ax.ravel(), vy_td=ay.ravel(), vx_lo=bx,
                       vy_lo=by)
    low = (t["N"] - k_min * t["D"]).min()
    high = (k_max * t["D"] - t["N"]).min()
    # the grid holds the box's corners: its minimum is never below the exact one
    assert gg["low"] == pytest.approx(low, abs=1e-9)
    assert gg["high"] <= high + 1e-9
    assert gg["approach"] <= t["D"].min() + 1e-9
    # and the exact minimum of a convex quadratic is within the grid's resolution
    assert high - gg["high"] <= 0.05 * (1 + abs(high))


# -- the ground, cells and domains ---------------------------------------------------------

@pytest.mark.parametrize("wind", [0.0, 3.0])  # 3 N: x quadratic in t, some paths turn back
def test_edge_margin_agrees_with_the_first_entry_into_the_ground(wind):
    terr = raised(Terrain.load("rough"), 1.0)
    g = Ground(terr)
    rng = np.random.default_rng(5)
    n = 300
    x, y = rng.uniform(0.2, 10.8, n), rng.uniform(2.3, 5, n)
    vx, vy = rng.uniform(-2.5, 2.5, n), rng.uniform(-1, 5, n)
    from slipopt.dynamics import flight

    pc = evaluate_batch(flight.path_coefficients(), n, x0=x, y0=y, vx0=vx, vy0=vy,
                        **dict(PR, f_wind=wind))
    cx, cy = pc["cx"].T, pc["cy"].T
    t_end = np.full(n, 0.6)
    m = g.edge_margin(cx, cy, t_end).height
    agree = 0
    for i in range(n):
        if terr.is_solid(x[i], y[i]):
            continue
        hit = terr.first_entry(QuadraticPath(tuple(cx[i]), tuple(cy[i])), 0.6)
        if hit is not None and hit.face == "top":
            continue  # the path lands first: the margin speaks of the edges only
        if abs(m[i]) < 1e-6:
            continue  # grazing a corner: either answer is rounding
        assert (hit is not None) == (m[i] < 0), (i, m[i], hit)
        agree += 1
    assert agree > 150


def test_cells_cut_the_footholds_into_quarter_metres():
    cells = cells_of(Terrain.load("flat_run"), 0.25)
    assert len(cells) == 44
    assert cells[-1].x1 == pytest.approx(11.0) and cells[0].x0 == 0.0
    assert len(cells_of(Terrain.load("rough"), 0.25)) == 40
    with pytest.raises(ValueError, match="endless"):
        cells_of(Terrain.flat(), 0.25)


def test_rough_ground_has_what_the_thesis_names():
    t = Terrain.load("rough")
    s = Terrain.load("rough_sensed")
    assert sum(seg.foothold for seg in t.segments) == 40
    assert sum(not seg.foothold for seg in t.segments) == 4
    walls = [b.height - a.height for a, b in pairwise(t.segments)]
    assert max(walls) >= 0.6
    diff = [abs(a.height - b.height) for a, b in zip(t.segments, s.segments, strict=True) if a.foothold]
    assert max(diff) == pytest.approx(0.1) and max(diff) <= 0.1 + 1e-12
    assert [a.foothold for a in t.segments] == [b.foothold for b in s.segments]


def test_domains_hold_exactly_the_states_that_land_on_their_cell(rough):
    """Eq. 6.1 against the true flight: a state claimed in a policy's domain falls onto the
    policy's cell without meeting a wall, with the policy's speed and height; a state that
    does so (away from every bound) is claimed."""
    pol = rough.policies
    world = rough.world()
    rng = np.random.default_rng(11)
    n = 600
    X = APEX.stack(x=rng.uniform(0, 11, n), y=rng.uniform(1.3, 5, n), vx=rng.uniform(-2.5, 2.5, n))
    m = pol.domain(X)
    claimed = {}
    for i, p in zip(m.point, m.policy, strict=True):
        claimed.setdefault(int(i), set()).add(int(p))
    checked = 0
    for i in range(n):
        a = APEX.unpack(X[i])
        if world.virtual.is_solid(a["x"], a["y"]):
            assert i not in claimed
            continue
        hit = world.virtual.first_entry(world._path(a["x"], a["y"], a["vx"], 0.0), 5.0)
        landed = hit is not None and hit.face == "top" and hit.segment is not None and \
            world.virtual.segments[hit.segment].foothold
        for p in claimed.get(i, ()):
            cell = pol.cells[int(pol.cell_of[p])]
            assert landed, (X[i], pol.names[p])
            assert cell.x0 - 1e-9 <= hit.x <= cell.x1 + 1e-9
            assert world.virtual.segments[hit.segment].height == cell.height + 1.0
            z = a["y"] - cell.height - 1.0
            assert pol.z_lo[p % pol.per_cell] - 1e-9 <= z <= pol.z_hi[p % pol.per_cell] + 1e-9
        if landed:
            seg = world.virtual.segments[hit.segment]
            cell = [c for c in pol.cells if c.height + 1.0 == seg.height and
                    c.x0 + 1e-3 < hit.x < c.x1 - 1e-3]
            z = a["y"] - seg.height
            if cell and 0.21 < z < 2.99 and abs(a["vx"]) > 1e-3:
                assert i in claimed and any(int(pol.cell_of[p]) == cell[0].index
                                            for p in claimed[i]), X[i]
                checked += 1
    assert checked > 100


def test_goal_sets_are_inner_approximations(rough):
    """Eq. 6.2 on samples: from random domain states, the deadbeat control to a random goal
    point of the same policy lies in U, and the true flight reaches the goal point."""
    pol = rough.policies
    world = rough.world()
    rng = np.random.default_rng(2)
    tested = 0
    for cell in rng.choice(len(pol.cells), 12, replace=False):
        cand = pol.goal_candidates(int(cell))
        G, mask = cand.points, cand.mask
        cl = pol.cells[int(cell)]
        box = APEX.stack(x=rng.uniform(cl.x0 - 2.5, cl.x1 + 2.5, 4000),
                         y=rng.uniform(1.3, 5.0, 4000), vx=rng.uniform(-2.5, 2.5, 4000))
        m = pol.domain(box)
        for q in rng.choice(pol.per_cell, 6, replace=False):
            p = int(cell) * pol.per_cell + int(q)
            starts = box[m.point[m.policy == p]]
            goals = G[mask[:, q]]
            if len(starts) == 0 or len(goals) == 0:
                continue
            k = min(len(starts), 8)
            X0 = starts[rng.choice(len(starts), k, replace=False)]
            X1 = goals[rng.choice(len(goals), k)]
            ctl = pol.control(X0, X1, np.full(k, p))
            assert ctl.ok.all(), pol.names[p]
            for x0, x1, u in zip(X0, X1, ctl.u, strict=True):
                f = world.stride(x0, u)
                assert f.status == "ok", (pol.names[p], x0, x1, f.reason)
                assert np.abs(f.apex - x1).max() < 1e-9
                tested += 1
    assert tested > 100


def test_bad_families_are_refused():
    d = {"cell_length": 0.25, "height_range": [0.2, 3], "h_min": 0.2, "k": [0, 2],
         "theta": [-1.5, 1.5], "level": [{"name": "a", "z": [0.2, 1]}],
         "kind": [{"name": "ff", "v_in": [0, 1], "v_out": [0, 1], "dx": [0, 0.5]}]}
    with pytest.raises(ValueError, match="k must be positive"):
        BallFamilies.from_dict(d)
    with pytest.raises(ValueError, match="unknown field"):
        BallFamilies.from_dict(dict(d, k=[0.5, 2], colour=1))
    with pytest.raises(ValueError, match="low <= high"):
        BallFamilies.from_dict(dict(d, k=[2, 0.5]))
    with pytest.raises(ValueError, match="planning"):
        BallFamilies.load("no_such_families")


# -- the prepares graph and the planner ----------------------------------------------------

def test_every_edge_has_a_witness(rough):
    g = rough.graph
    pol = rough.policies
    assert g.size > 1000
    assert pol.in_goal(g.witness, g.source).all()
    m = pol.domain(g.witness)
    hits = set(zip(m.point.tolist(), m.policy.tolist(), strict=True))
    assert all((e, int(t)) in hits for e, t in enumerate(g.target))
    st = pol.settings
    assert (g.depth >= st.min_depth - 1e-12).all()
    assert (g.cost >= st.cost_step).all()


def test_the_order_is_a_valid_backchain(rough, rough_order):
    o = rough_order
    pol = rough.policies
    assert len(o) > 0.7 * pol.size
    assert np.all(np.diff(o.priority) >= 0)
    top = o.successor < 0
    assert (o.priority[top] == 0).all()
    assert np.abs(o.goal[top] - np.array(GOAL)).max() == 0
    assert pol.in_goal(o.goal, o.policy).all()
    succ = o.successor[~top]
    m = pol.domain(o.goal[~top])
    hits = set(zip(m.point.tolist(), m.policy.tolist(), strict=True))
    assert all((i, int(s)) in hits for i, s in enumerate(succ))
    # each instance prepares one strictly earlier in the order, down to a goal policy
    assert (o.rank[succ] < o.rank[o.policy[~top]]).all()


def test_a_goal_nothing_can_stop_at_is_an_error(rough):
    with pytest.raises(ValueError, match="no policy's feasible goal set"):
        rough.order((10.6, 5.5, 0.0))  # 4.5 m above the virtual ground: beyond every level
    with pytest.raises(ValueError, match="no policy's feasible goal set"):
        rough.order((5.2, 1.9, 0.0))  # inside the wall's virtual ground
    with pytest.raises(ValueError, match="finite"):
        rough.order((np.nan, 1.7, 0.0))


# -- the executors -------------------------------------------------------------------------

def _on_footholds(run, terrain):
    return all(terrain.segments[terrain.segment_index(x)].foothold for x in run.footholds)


def test_reactive_run_reaches_the_goal_on_rough_ground(rough, rough_order):
    run = rough.run(rough_order, START, "rough")
    assert (run.status, run.reason) == ("reached", "goal")
    *_, last = run.apexes
    assert np.abs(last - np.array(GOAL)).max() < 1e-9
    assert _on_footholds(run, Terrain.load("rough"))
    # the ideal model replays exactly: the open loop reaches it as well
    again = rough.run(rough_order, START, "rough", open_loop=True)
    assert again.status == "reached" and np.allclose(again.apexes, run.apexes, atol=1e-9)


def test_wind_defeats_the_open_loop_not_the_reactive_controller(rough, rough_order):
    reactive = rough.run(rough_order, START, "rough", wind=0.02)
    blind = rough.run(rough_order, START, "rough", wind=0.02, open_loop=True)
    assert reactive.status == "reached"
    *_, last = reactive.apexes
    assert np.abs(last - np.array(GOAL)).max() <= 0.05
    assert blind.status != "reached"
    assert _on_footholds(reactive, Terrain.load("rough"))


def test_sensed_ground_defeats_the_open_loop_not_the_reactive_controller(sensed):
    order = sensed.order(GOAL)
    reactive = sensed.run(order, START, "rough")
    blind = sensed.run(order, START, "rough", open_loop=True)
    assert reactive.status == "reached"
    assert blind.status == "crashed"
    assert _on_footholds(reactive, Terrain.load("rough"))


def test_disturbed_runs_are_reproducible_from_their_seeds(rough, rough_order):
    a = rough.run(rough_order, START, "rough", wind=0.02, noise=0.01, seed=7)
    b = rough.run(rough_order, START, "rough", wind=0.02, noise=0.01, seed=7)
    c = rough.run(rough_order, START, "rough", wind=0.02, noise=0.01, seed=8)
    assert np.array_equal(a.apexes, b.apexes) and a.policies == b.policies
    assert a.apexes.shape != c.apexes.shape or not np.array_equal(a.apexes, c.apexes)


def test_a_start_outside_every_domain_is_stuck_at_once(rough, rough_order):
    run = rough.run(rough_order, (2.0, 2.5, 0.0), "rough")  # over the hole, no forward speed
    assert (run.status, run.reason, run.steps) == ("stuck", "out_of_every_domain", 0)
    blind = rough.run(rough_order, (2.0, 2.5, 0.0), "rough", open_loop=True)
    assert (blind.status, blind.reason, blind.steps) == ("stuck", "plan_out_of_every_domain", 0)
    with pytest.raises(ValueError, match="three finite"):
        rough.run(rough_order, (1.0, np.inf, 0.0), "rough")
    with pytest.raises(ValueError, match="l0 above"):
        rough.run(rough_order, (5.2, 1.5, 0.0), "rough")  # inside the wall's virtual ground


def test_failures_are_classified():
    world = BallWorld("rough")
    # straight down into the hole at 1.75..2.25, into the wall at x = 5, past the end
    assert world.stride((2.0, 3.0, 0.0), BALL_CONTROL.pack(dx=0, theta=0, k=1)).reason == "hole"
    assert world.stride((4.6, 1.9, 1.0), BALL_CONTROL.pack(dx=0, theta=0, k=1)).reason == "wall"
    assert world.stride((10.9, 2.0, 2.0), BALL_CONTROL.pack(dx=0, theta=0, k=1)).reason == "hole"
    # a bounce that stops the ball dead, or sends it into the ground
    for k in (0.0, -0.1, -0.5):
        f = world.stride((0.5, 2.0, 0.0), BALL_CONTROL.pack(dx=0, theta=0, k=k))
        assert (f.status, f.reason) == ("crashed", "no_liftoff"), k


def test_the_step_limit_stops_a_run(rough, rough_order):
    run = run_reactive(rough_order, rough.policies, rough.world("rough"), START, max_steps=2)
    assert (run.status, run.reason, run.steps) == ("stuck", "step_limit", 2)


def test_monte_carlo_starts_come_from_the_global_domain(rough, rough_order):
    a = sample_starts(rough_order, rough.policies, 50, seed=4)
    b = sample_starts(rough_order, rough.policies, 50, seed=4)
    assert np.array_equal(a, b)
    m = rough.policies.domain(a)
    ordered = set(rough_order.policy.tolist())
    assert {int(i) for i, p in zip(m.point, m.policy, strict=True) if int(p) in ordered} == set(range(50))
    # a few runs from them, reactive, in the ideal model: all reach the goal
    for s in a[:10]:
        assert run_reactive(rough_order, rough.policies, rough.world(), s).status == "reached"


def test_wilson_interval():
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson(95, 100)
    assert (lo, hi) == pytest.approx((0.8882, 0.9785), abs=1e-4)


def test_parse_state():
    assert parse_state("start", " 1, 2.5,-3") == (1.0, 2.5, -3.0)
    for bad in ("1,2", "1,2,x", "1,2,nan", "1,2,3,4", ""):
        with pytest.raises(ValueError, match="start"):
            parse_state("start", bad)


# -- the command -------------------------------------------------------------------------

def _plan(*args, cwd):
    return subprocess.run([sys.executable, "-m", "slipopt", "plan", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_plan_command_json_and_figure(tmp_path):
    r = _plan("--terrain", "rough", "--start", "0.2,2.2,0", "--goal", "10.6,1.7,0", "--wind",
              "0.02", "--out", str(tmp_path / "o"), "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert set(obj) == {"status", "reason", "hopper", "apexes", "footholds", "policies",
                        "controls", "fallbacks", "recoveries", "outer", "grounds", "hold", "held", "targets", "steps",
                        "plan_time_s", "mean_decision_time_s"}
    assert obj["hopper"] == "ball" and len(obj["controls"]) == obj["steps"] == len(obj["targets"])
    assert set(obj["controls"][0]) == {"dx", "theta", "k"}
    assert obj["status"] == "reached" and obj["steps"] == len(obj["footholds"])
    assert len(obj["apexes"]) == obj["steps"] + 1 and set(obj["apexes"][0]) == {"x", "y", "vx"}
    assert abs(obj["apexes"][-1]["x"] - 10.6) <= 0.05
    assert (tmp_path / "o" / "plan.png").read_bytes()[:4] == b"\x89PNG"


def test_plan_command_stuck_start_and_animation(tmp_path):
    gif = tmp_path / "run.gif"
    r = _plan("--terrain", "rough", "--start", "2.0,2.5,0", "--goal", "10.6,1.7,0", "--json",
              "--out", str(tmp_path), "--animate", str(gif), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert (obj["status"], obj["reason"], obj["steps"]) == ("stuck", "out_of_every_domain", 0)
    assert gif.read_bytes()[:6] == b"GIF89a"


@pytest.mark.parametrize("args,msg", [
    (("--terrain", "nope", "--start", "0.2,2.2,0", "--goal", "10.6,1.7,0"), "terrain"),
    (("--terrain", "rough", "--start", "0.2,2.2", "--goal", "10.6,1.7,0"), "--start"),
    (("--terrain", "rough", "--start", "0.2,2.2,0", "--goal", "a,b,c"), "--goal"),
    (("--terrain", "rough", "--start", "0.2,2.2,0", "--goal", "10.6,1.7,0", "--animate",
      "x.mp4"), "gif"),
    (("--terrain", "rough", "--start", "0.2,2.2,0", "--goal", "10.6,5.5,0"), "no policy"),
    (("--terrain", "flat", "--start", "0.2,2.2,0", "--goal", "10.6,1.7,0"), "endless"),
])
def test_plan_command_refuses_bad_input(tmp_path, args, msg):
    r = _plan(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert msg in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_malformed_terrain_file_is_an_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[[segment]]\nx0 = 0\nx1 = -1\nheight = 0\n")
    r = _plan("--terrain", str(bad), "--start", "0.2,2.2,0", "--goal", "1,1.7,0", cwd=tmp_path)
    assert r.returncode == 2 and "x0 < x1" in r.stderr


def test_ball_policies_on_other_grounds():
    # flat and stairs plan too: the goal is reached from the far end
    for name, goal in (("flat_run", (10.6, 1.7, 0.0)), ("stairs_run", (10.6, 1.7, 0.0))):
        p = Planner(name)
        o = p.order(goal)
        r = p.run(o, (0.3, 2.0, 0.0))
        assert r.status == "reached", (name, r.reason)
        assert _on_footholds(r, Terrain.load(name))


def test_the_virtual_ground_is_l0_above_the_cell():
    # an apex 1.25 m above flat ground is 0.45 m above the virtual ground of a 0.8 m leg (very
    # low and low levels, [0.2, 0.5] and [0.4, 1.0]) but 0.25 m above that of a 1 m leg
    X = APEX.stack(x=[1.0], y=[1.25], vx=[0.0])
    for l0, levels in ((0.8, {"very_low", "low"}), (1.0, {"very_low"})):
        pol = BallPolicies("flat_run", params=Params(l0=l0))
        m = pol.domain(X)
        got = {pol.families.levels[int(pol.level[p])].name for p in m.policy}
        assert got == levels, l0


def test_every_planner_figure_has_a_legend_for_its_patches(rough, rough_order, monkeypatch, tmp_path):
    # the filled areas (domain and goal slices, the ground's footholds and holes) are named in
    # the legend beside the lines and markers, on the run figure and on the global domain's
    from slipopt.planning.core import figures

    seen = []
    monkeypatch.setattr(figures, "_save", lambda fig, path, plt: seen.append(fig) or path)
    run = rough.run(rough_order, (0.2, 2.2, 0.0))
    figures.run_figure(tmp_path / "a.png", rough.policies, rough_order, run, rough.terrain)
    figures.coverage_figure(tmp_path / "b.png", rough.policies, rough_order, speeds=(1.0,), n=20)
    (run_fig, cov_fig) = seen
    labels = [t.get_text() for t in run_fig.axes[0].get_legend().get_texts()]
    for want in ("body", "goal", "active policy's domain (slice at the apex's speed)",
                 "previous policy's goal set", "ground: foothold", "ground: hole"):
        assert want in labels, labels
    labels = [t.get_text() for t in cov_fig.axes[0].get_legend().get_texts()]
    assert {"global domain D_g", "goal coverage G_g", "ground: foothold", "ground: hole"} <= set(labels)
