"""The planning core, hopper-agnostic: the protocols' shapes, a second and deliberately
different hopper through the same graph, order and executor, fallbacks on invalid controls,
cells from the ground's geometry, goals the hopper can hold, robustness wherever a run
starts, and no detours. Each test checks a number against an independent fact (the true
flight, the ball planner itself, a brute-force scan) and would fail without its fix."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from helpers import Knocked
from slipopt.dynamics import flight
from slipopt.layouts import APEX, Layout
from slipopt.planning.ball.policies import BallPolicies
from slipopt.planning.ball.world import BallWorld
from slipopt.planning.core.cells import cells_of
from slipopt.planning.core.executor import run_reactive
from slipopt.planning.core.geometry import Ground, raised
from slipopt.planning.core.graph import PreparesGraph, plan, shortest_strides
from slipopt.planning.core.montecarlo import detours, run_many, sample_box, sample_starts
from slipopt.planning.core.protocols import Candidates, Controls, Flight, Membership, StateBox
from slipopt.planning.planner import Planner
from slipopt.quantities import Apex
from slipopt.symbolic import evaluate_batch
from slipopt.terrain import QuadraticPath, Segment, Terrain

GOAL = (10.6, 1.7, 0.0)
START = (0.2, 2.2, 0.0)

TOY_CONTROL = Layout("TOY_CONTROL", ("dx", "theta", "k", "spare_a", "spare_b"))


class ToyWorld:
    """The ball's world driven by five controls; the two spare ones must be the toy's marks
    (a world that received a control of another width or layout would fail loudly)."""

    def __init__(self, inner: BallWorld):
        self.inner, self.terrain = inner, inner.terrain

    def stride(self, apex, u) -> Flight:
        u = np.asarray(u, dtype=float)
        assert u.shape == (TOY_CONTROL.size,)
        assert u[TOY_CONTROL.spare_a] == 7.0 and u[TOY_CONTROL.spare_b] == -7.0
        return self.inner.stride(apex, u[TOY_CONTROL.index("dx", "theta", "k")])

    def check_start(self, apex):
        return self.inner.check_start(apex)

    def free(self, X):
        return self.inner.free(X)


class ToyPolicies:
    """A policy set with five controls and an unequal number of policies per cell: every odd
    cell drops its turning kinds (fb, bf). Its policies are a subset of the ball's, renumbered
    (``keep[t]`` is the ball policy of toy policy ``t``). Controls of the policies in
    ``invalid`` come back not valid, with a control that would wreck the ball (``k < 0``)."""

    control_layout = TOY_CONTROL

    def __init__(self, ball: BallPolicies, invalid=()):
        self.ball = ball
        kinds = [ball.families.kinds[int(k)].name for k in ball.kind]
        keep = [p for p in range(ball.size)
                if not (ball.cell_of[p] % 2 and kinds[p] in ("fb", "bf"))]
        self.keep = np.array(keep)
        self.toy_of = np.full(ball.size, -1)
        self.toy_of[self.keep] = np.arange(self.keep.size)
        self.size = int(self.keep.size)
        self.names = [ball.names[p] for p in self.keep]
        self.cells, self.cell_of = ball.cells, ball.cell_of[self.keep]
        self.settings, self.terrain, self.params = ball.settings, ball.terrain, ball.params
        self.invalid = {i for i, n in enumerate(self.names) if n in set(invalid)}

    def policies_of(self, cell):
        return np.flatnonzero(self.cell_of == cell)

    def domain(self, X, depth=True):
        m = self.ball.domain(X, depth)
        t = self.toy_of[m.policy]
        k = t >= 0
        return Membership(m.point[k], t[k], m.depth[k])

    def in_goal(self, X, policy):
        return self.ball.in_goal(X, self.keep[np.asarray(policy)])

    def goal_policies(self, goal):
        return np.flatnonzero(self.in_goal(np.repeat(np.atleast_2d(goal), self.size, axis=0),
                                           np.arange(self.size)))

    def goal_candidates(self, cell):
        c = self.ball.goal_candidates(cell)
        cols = np.flatnonzero(self.toy_of[c.policies] >= 0)
        return Candidates(c.points, self.toy_of[c.policies[cols]], c.mask[:, cols],
                          c.depth[:, cols], c.cost[:, cols])

    def robustness(self, X, policy):
        return self.ball.robustness(X, self.keep[np.asarray(policy)])

    def control(self, X, goal, policy):
        policy = np.asarray(policy)
        c = self.ball.control(X, goal, self.keep[policy])
        n = len(c.u)
        bad = np.isin(policy, list(self.invalid))
        u = np.column_stack([c.u, np.full(n, 7.0), np.full(n, -7.0)])
        u[bad, TOY_CONTROL.k] = -3.0
        return Controls(u, c.ok & ~bad, c.x_td)

    def state_box(self, policies=None):
        return self.ball.state_box(policies)

    def model_world(self):
        return ToyWorld(self.ball.model_world())


@pytest.fixture(scope="module")
def toy(rough):
    pol = ToyPolicies(rough.policies)
    return pol, PreparesGraph.build(pol)


def _check_policy_set(pol, X):
    """The shapes and ranges every ``PolicySet`` promises (``protocols``)."""
    n = len(X)
    m = pol.domain(X)
    assert m.point.shape == m.policy.shape == m.depth.shape
    assert m.point.dtype.kind == m.policy.dtype.kind == "i"
    assert ((0 <= m.point) & (m.point < n)).all() and ((0 <= m.policy) & (m.policy < pol.size)).all()
    assert ((0 <= m.depth) & (m.depth <= 1)).all()
    assert len(pol.names) == pol.size == pol.cell_of.size
    owned = np.concatenate([pol.policies_of(c.index) for c in pol.cells])
    assert np.array_equal(np.sort(owned), np.arange(pol.size))
    for c in pol.cells[:6]:
        ps = pol.policies_of(c.index)
        assert (pol.cell_of[ps] == c.index).all() and (np.diff(ps) > 0).all()
        cand = pol.goal_candidates(c.index)
        k = cand.policies.size
        assert cand.points.shape[1] == APEX.size and np.array_equal(cand.policies, ps)
        assert cand.mask.shape == cand.depth.shape == cand.cost.shape == (len(cand.points), k)
        assert cand.mask.dtype == bool and (cand.cost >= 0).all()
        assert ((0 <= cand.depth) & (cand.depth <= 1)).all()
        # the mask is the goal-set test: the two agree point for point
        i, j = np.nonzero(cand.mask)
        assert pol.in_goal(cand.points[i], cand.policies[j]).all()
        r = pol.robustness(cand.points[i[:50]], cand.policies[j[:50]])
        assert r.shape == (min(50, i.size),) and ((0 <= r) & (r <= 1)).all()
    ctl = pol.control(X[m.point[:20]], X[m.point[:20]], m.policy[:20])
    assert ctl.u.shape == (min(20, m.point.size), pol.control_layout.size)
    assert ctl.ok.shape == ctl.x_td.shape == (ctl.u.shape[0],) and ctl.ok.dtype == bool
    box = pol.state_box()
    assert isinstance(box, StateBox) and all(lo < hi for lo, hi in box)


def test_policy_sets_keep_the_protocols_shapes(rough, toy):
    rng = np.random.default_rng(3)
    X = APEX.stack(x=rng.uniform(0, 11, 400), y=rng.uniform(1.3, 4.5, 400),
                   vx=rng.uniform(-2.5, 2.5, 400))
    _check_policy_set(rough.policies, X)
    pol, _ = toy
    _check_policy_set(pol, X)
    counts = {len(pol.policies_of(c.index)) for c in pol.cells}
    assert counts == {24, 16}  # unequal policies per cell: the toy drops 2 kinds x 4 levels


def test_a_toy_hopper_runs_through_the_same_graph_order_and_executor(rough, toy):
    pol, graph = toy
    ball = rough.policies
    # the toy's graph is the ball's restricted to the toy's policies: the same edges, costs
    # and witnesses, renumbered (the core treats both hoppers alike)
    kept = (pol.toy_of[rough.graph.source] >= 0) & (pol.toy_of[rough.graph.target] >= 0)
    ball_edges = {(int(pol.toy_of[s]), int(pol.toy_of[t])): c for s, t, c in
                  zip(rough.graph.source[kept], rough.graph.target[kept],
                      rough.graph.cost[kept], strict=True)}
    toy_edges = {(int(s), int(t)): c for s, t, c in
                 zip(graph.source, graph.target, graph.cost, strict=True)}
    assert toy_edges.keys() == ball_edges.keys()
    assert max(abs(toy_edges[e] - ball_edges[e]) for e in toy_edges) < 1e-12
    order = plan(graph, GOAL)
    assert len(order) > 0.7 * pol.size
    world = ToyWorld(BallWorld("rough", ball.params))
    run = run_reactive(order, pol, world, START)
    assert run.status == "reached"
    assert np.abs(np.array(run.end.as_list()) - np.array(GOAL)).max() < 1e-9
    assert run.controls.shape == (run.steps, 5) and run.control_fields == TOY_CONTROL.fields
    assert run.to_json()["controls"][0].keys() == set(TOY_CONTROL.fields)
    # the open loop plans in the toy's own model world and replays the same five controls
    from slipopt.planning.core.executor import run_open_loop

    o = run_open_loop(order, pol, world, START)
    assert o.status == "reached" and np.array_equal(o.controls, run.controls)
    # Monte-Carlo and figures speak only the protocols too
    starts = sample_starts(order, pol, 30, 4, world)
    t = run_many(order, pol, world, starts, graph=graph)
    assert t.rate == 1.0 and (t.shortest >= 1).all()


def test_an_invalid_control_falls_back_to_the_next_policy_of_the_order(rough, rough_order):
    ball = rough.policies
    first = run_reactive(rough_order, ball, rough.world(), START)
    # every policy the ideal run used returns a wrecking control flagged not valid
    pol = ToyPolicies(ball, invalid=first.policies)
    graph = PreparesGraph.build(pol)
    order = plan(graph, GOAL)
    world = ToyWorld(BallWorld("rough", ball.params))
    run = run_reactive(order, pol, world, START)
    assert run.status == "reached", (run.reason, run.policies)
    assert not set(run.policies) & set(first.policies)
    assert run.fallbacks and all(f.policy in first.policies and f.instead not in first.policies
                                 for f in run.fallbacks)
    assert (run.controls[:, TOY_CONTROL.k] > 0).all()  # no flagged control was applied
    assert run.to_json()["fallbacks"][0]["policy"] == run.fallbacks[0].policy
    # with every control flagged, the run stops at once, saying so
    none = ToyPolicies(ball, invalid=ball.names)
    run = run_reactive(order, none, world, START)
    assert (run.status, run.reason, run.steps) == ("stuck", "no_valid_control", 0)
    assert len(run.fallbacks) == 1 and run.fallbacks[0].instead == ""


# -- cells and paths from the ground's geometry --------------------------------------------

def _resegmented(terrain: Terrain, width: float) -> Terrain:
    """The same ground written as segments of ``width``."""
    out = []
    for s in terrain.segments:
        edges = np.linspace(s.x0, s.x1, int(round((s.x1 - s.x0) / width)) + 1)
        out += [Segment(float(a), float(b), s.height, s.foothold) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return Terrain(out)


def test_cells_and_domains_do_not_depend_on_how_the_file_is_segmented():
    for name in ("flat_run", "rough"):
        t = Terrain.load(name)
        fine = _resegmented(t, 0.05)
        assert len(fine.segments) == 5 * len(t.segments)
        a, b = cells_of(t, 0.25), cells_of(fine, 0.25)
        assert len(a) == len(b)
        assert np.allclose([(c.x0, c.x1, c.height) for c in a], [(c.x0, c.x1, c.height) for c in b],
                           rtol=0, atol=1e-12)
    assert len(cells_of(_resegmented(Terrain.load("flat_run"), 0.05), 0.25)) == 44
    coarse, fine = BallPolicies("flat_run"), BallPolicies(_resegmented(Terrain.load("flat_run"), 0.05))
    rng = np.random.default_rng(8)
    X = APEX.stack(x=rng.uniform(-0.5, 11.5, 3000), y=rng.uniform(1.1, 4.2, 3000),
                   vx=rng.uniform(-2.5, 2.5, 3000))
    ma, mb = coarse.domain(X), fine.domain(X)
    assert set(zip(ma.point, ma.policy, strict=True)) == set(zip(mb.point, mb.policy, strict=True))
    # the box reaches half a metre past the ends: 83 % of it is in some domain either way
    assert 0.75 < np.unique(mb.point).size / len(X) < 0.9


def test_long_paths_over_many_edges_are_checked_not_dropped():
    # 0.05 m segments of random heights: a 3 m flight crosses about 60 edges
    rng = np.random.default_rng(2)
    xs = np.arange(0.0, 11.0, 0.05)
    ground = Terrain([Segment(float(a), float(a + 0.05), float(h), True)
                      for a, h in zip(xs, rng.uniform(0.0, 0.3, xs.size), strict=True)])
    terr = raised(ground, 1.0)
    g = Ground(terr)
    n = 300
    x, y = rng.uniform(0.5, 4.0, n), rng.uniform(1.5, 2.2, n)
    vx, vy = rng.uniform(2.0, 5.0, n), rng.uniform(0.5, 3.0, n)
    pc = evaluate_batch(flight.path_coefficients(), n, x0=x, y0=y, vx0=vx, vy0=vy, m=1.0, g=9.81,
                        f_wind=0.0)
    cx, cy = pc["cx"].T, pc["cy"].T
    t_end = np.full(n, 0.9)
    m = g.edge_margin(cx, cy, t_end).height
    long, agree = 0, 0
    for i in range(n):
        if terr.is_solid(x[i], y[i]):
            continue
        swept = abs(cx[i, 1]) * 0.9
        long += swept > 16 * 0.05
        hit = terr.first_entry(QuadraticPath(tuple(cx[i]), tuple(cy[i])), 0.9)
        if hit is not None and hit.face == "top":
            continue  # the path lands first: the margin speaks of the edges only
        if abs(m[i]) < 1e-6:
            continue
        assert np.isfinite(m[i])  # no path is refused for its length
        assert (hit is not None) == (m[i] < 0), (i, m[i], hit)
        agree += 1
    assert long > 250 and agree > 100


# -- goals the hopper can hold -------------------------------------------------------------

@pytest.mark.parametrize("goal,where", [((2.0, 1.6, 0.0), "over the hole at 1.75-2.25 m"),
                                        ((6.1, 1.9, 0.0), "over the hole at 6-6.25 m"),
                                        ((11.1, 1.4, 0.0), "past the end"),
                                        ((-0.1, 1.4, 0.0), "before the start")])
def test_a_goal_the_hopper_cannot_stay_at_is_refused(rough, goal, where):
    ball = rough.policies
    g = np.array(goal)
    # an independent check: the true fall from the goal apex does not end on a foothold
    world = rough.world()
    down = world._path(g[0], g[1], g[2], 0.0)
    hit = world.virtual.first_entry(down, 5.0)
    assert hit is None or not world.virtual.segments[hit.segment].foothold, where
    with pytest.raises(ValueError, match="in no policy's domain"):
        plan(rough.graph, goal)
    assert ball.domain(g[None, :]).policy.size == 0


def test_the_plan_command_refuses_a_goal_over_a_hole(tmp_path):
    r = subprocess.run([sys.executable, "-m", "slipopt", "plan", "--terrain", "rough",
                        "--start", "0.2,2.2,0", "--goal", "2.0,1.6,0"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "cannot stay there" in r.stderr
    assert r.stderr.count("\n") == 1


def test_apexes_at_the_api_edges(rough):
    a = rough.order(Apex(*GOAL))
    b = rough.order(GOAL)
    assert np.array_equal(a.policy, b.policy) and a.goal_apex == Apex(*GOAL)
    run = rough.run(a, Apex(*START))
    assert isinstance(run.end, Apex) and run.start == Apex(*START)
    assert abs(run.end.x - GOAL[0]) < 1e-9
    with pytest.raises(ValueError, match="goal"):
        rough.order((1.0, 2.0))
    with pytest.raises(ValueError, match="start"):
        rough.run(a, (1.0, float("nan"), 0.0))


# -- robust wherever the run starts, and direct ----------------------------------------------

def test_sensed_ground_reactive_success_holds_in_every_metre_of_starts():
    # the planner is told rough_sensed (the first metre 0.1 m too high) and the ball runs on
    # rough; starts uniform over x in [0, 4] m. Before the fix: 89 % overall, 70 % in the
    # first metre (every forward lift-off from the cell before the unseen step was past it)
    planner = Planner("rough_sensed")
    order = planner.order(GOAL)
    world = planner.world("rough")
    box = sample_box(order, planner.policies, 400, 5, x=(0.0, 4.0), world=world)
    assert box.dropped > 0 and box.drawn == len(box.starts) + box.dropped
    assert (box.starts[:, APEX.x] >= 0).all() and (box.starts[:, APEX.x] < 4).all()
    t = run_many(order, planner.policies, world, box.starts)
    assert t.rate >= 0.95, t.outcomes
    xs = box.starts[:, APEX.x]
    for band in range(4):
        k, n = t.subset((xs >= band) & (xs < band + 1))
        assert n > 40 and k / n >= 0.90, (band, k, n)


def test_ideal_runs_reach_the_goal_without_detours(rough, rough_order):
    world = rough.world()
    starts = sample_starts(rough_order, rough.policies, 600, 1, world)
    t = run_many(rough_order, rough.policies, world, starts, graph=rough.graph)
    assert t.rate == 1.0 and t.detours == 0 and t.run_ups <= 3
    # the runs take about the prepares graph's shortest path from their starts' policies
    strides, shortest = t.mean_strides()
    assert shortest <= strides <= shortest + 0.5
    # the case that used to hop back first: from 0.6 m moving forward to the plateau top
    order = rough.order((5.4, 3.0, 0.0))
    run = rough.run(order, (0.6, 2.2, 0.5))
    # forward all the way, then the hold's hops in place at the goal
    to_goal = run.footholds[:run.steps - run.held]
    assert run.status == "reached" and np.all(np.diff(to_goal) > 0), run.footholds
    assert np.allclose(run.footholds[len(to_goal):], order.goal_apex.x, atol=1e-6)
    # a rest goal on the top step of the stairs: straight up the steps, two stopping hops at
    # the end (it took 7 strides, hopping down and back up, before the cost looked at it)
    stairs = Planner("stairs_run")
    order = stairs.order((5.4, 1.8, 0.0))
    run = stairs.run(order, (0.6, 2.2, 0.5))
    assert run.status == "reached" and run.held == 3 and run.steps - run.held <= 5, run.footholds
    assert not detours(run, order, stairs.policies, stairs.terrain).any
    assert np.all(np.diff(run.footholds) > -0.05), run.footholds


def test_detours_are_counted_from_the_footholds(rough, rough_order):
    class R:
        # apexes where no policy acts: no back hop can be called forced
        def __init__(self, feet, vx=1.0):
            self.footholds = feet
            self.apexes = np.array([[-5.0, 9.0, vx]] * (len(feet) + 1))

    pol, order = rough.policies, rough_order  # goal at 10.6 m; holes 1.75-2.25, 6-6.25, 8.25-8.5
    d = detours(R([1.0, 3.0, 1.3]), order, pol, rough.terrain)
    assert (d.back, d.forced, d.holes) == (1, 0, 1) and d.any
    assert not detours(R([1.0, 1.3, 3.0, 7.0]), order, pol, rough.terrain).any
    # inside one cell is not back over left ground; a start flying away may brake first
    assert not detours(R([0.45, 0.3, 3.0]), order, pol, rough.terrain).any
    assert not detours(R([1.6, 1.1, 3.0], vx=-1.5), order, pol, rough.terrain).any
    # a start at the lowest level running at the 0.6 m wall at 5 m: no forward policy of the
    # cell before it is in the order, so the run-up back is forced, not a detour
    run = rough.run(order, (4.56, 1.74, 1.88))
    d = detours(run, order, pol, rough.terrain)
    assert run.status == "reached" and (d.back, d.forced, d.holes) == (1, 1, 0) and not d.any


def test_shortest_strides_is_a_breadth_first_search(rough, rough_order):
    hops = shortest_strides(rough.graph, rough_order)
    g = rough.graph
    goal = rough_order.policy[rough_order.successor < 0]
    assert (hops[goal] == 1).all()
    reach = hops > 0
    # every edge shortens the path by at most one, and every policy off the goal has an edge
    # that does
    s, t = g.source, g.target
    both = reach[s] & reach[t]
    assert (hops[s][both] <= hops[t][both] + 1).all()
    best = np.full(hops.size, np.iinfo(int).max)
    np.minimum.at(best, s[both], hops[t][both])
    off = np.flatnonzero(reach & (hops > 1))
    assert (best[off] + 1 == hops[off]).all()


def test_an_order_asks_its_outer_tier_only_where_it_holds_nothing(rough):
    # the ball's edges out of the policies of the first 3 m, marked as turns: the first tier
    # is the order of the graph without them, the outer tier the order of the whole graph
    g = rough.graph
    cell_x0 = np.array([c.x0 for c in rough.policies.cells])[rough.policies.cell_of]
    turn = cell_x0[g.source] < 3.0
    marked = dataclasses.replace(g, turn=turn)
    kept = dataclasses.replace(g, source=g.source[~turn], target=g.target[~turn], witness=g.witness[~turn],
                               depth=g.depth[~turn], cost=g.cost[~turn], turn=np.zeros(int((~turn).sum()), bool))
    order, alone, whole = plan(marked, GOAL), plan(kept, GOAL), plan(g, GOAL)
    assert order.outer is not None and alone.outer is None and whole.outer is None
    for a, b in ((order, alone), (order.outer, whole)):
        assert np.array_equal(a.policy, b.policy) and np.allclose(a.priority, b.priority)
        assert np.array_equal(a.goal, b.goal)
    assert np.all(cell_x0[order.policy] >= 3.0)  # no policy of the first 3 m in the first tier
    # from a start only the outer tier holds, it decides until the order's domains hold the
    # state, and the run reaches the goal in the true flight; without it the run is stuck there
    run = run_reactive(order, rough.policies, rough.world(), START)
    assert run.status == "reached"
    k = len(run.outer)
    assert k >= 1 and run.outer == tuple(range(k)) and run.to_json()["outer"] == list(range(k))
    members = [rough.policies.domain(a[None, :], depth=False).policy for a in run.apexes[:-1]]
    assert [order.ranks(m).size == 0 for m in members] == [i < k for i in range(run.steps)]
    bare = run_reactive(dataclasses.replace(order, outer=None), rough.policies, rough.world(), START)
    assert (bare.status, bare.reason, bare.steps) == ("stuck", "out_of_every_domain", 0)

    # once the order has held the state, a state it loses is the recovery's; where none brings
    # it back (the ball has none) the outer tier leads again, the last resort: a world that
    # puts the hopper back at the start after its first stride in the order's domains
    class Asking:
        """The ball's policies with a recovery that is asked and finds nothing."""

        def __init__(self, inner):
            self.inner, self.asked = inner, []

        def __getattr__(self, name):
            return getattr(self.inner, name)

        def recover(self, X, ordered, goal):
            self.asked.append(np.array(X))

    asking = Asking(rough.policies)
    knocked = run_reactive(order, asking, Knocked(rough.world(), k + 1, START), START)
    assert (knocked.status, knocked.steps) == ("reached", k + 1 + run.steps)
    assert knocked.outer == run.outer + tuple(range(k + 1, 2 * k + 1))
    assert np.allclose(knocked.apexes[k + 1:], run.apexes, atol=1e-12)
    # the recovery was asked first, once, at the state knocked out (not at the start)
    assert len(asking.asked) == 1 and np.allclose(asking.asked[0], START)


def test_a_graph_made_without_turn_flags_has_no_turn_and_a_wrong_count_is_refused(rough):
    # the ball has no turn edges: a graph made from its arrays without ``turn`` flags each edge
    # as a step and plans the same order; flags that are not one per edge are an error
    g = rough.graph
    bare = PreparesGraph(g.policies, g.source, g.target, g.witness, g.depth, g.cost, 0.0)
    assert bare.turn.shape == g.source.shape and not bare.turn.any() and not g.turn.any()
    a, b = plan(bare, GOAL), plan(g, GOAL)
    assert a.outer is None and np.array_equal(a.policy, b.policy) and np.allclose(a.priority, b.priority)
    assert np.array_equal(shortest_strides(bare, a), shortest_strides(g, b))
    with pytest.raises(ValueError, match=r"one flag per edge \(\d+\); got shape \(3,\)"):
        dataclasses.replace(g, turn=np.zeros(3, dtype=bool))
