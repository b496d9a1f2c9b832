"""The ground a SLIP stride showed (planning/slip/ground.py, ``Strides.learned``) and the
reactive run that learns it: checked against the ground the reference simulator flew over."""

import numpy as np
import pytest

from slipopt import Apex, Control, Params
from slipopt.exact.reference import step
from slipopt.layouts import APEX
from slipopt.planning.slip.ground import LIMIT, ground_of, terrain_with
from slipopt.planning.slip.strides import Strides
from slipopt.planning.slip.world import SlipWorld
from slipopt.terrain import Segment, Terrain

SCALE = (0.05, 0.05, 0.05)


def _raised(terrain: Terrain, x: float, by: float) -> Terrain:
    """``terrain`` with the segment under ``x`` ``by`` [m] higher."""
    i = terrain.segment_index(x)
    return Terrain([Segment(s.x0, s.x1, s.height + by, s.foothold) if j == i else s
                    for j, s in enumerate(terrain.segments)])


def test_the_ground_a_stride_showed_is_the_ground_it_was_flown_over():
    # strides flown by the reference simulator over the rough ground with the cell under the
    # toe raised or lowered: the height fitted to the apexes before and after, from the map's,
    # is the true one within 1 mm (a few Gauss-Newton steps; the flights are exact); a stride
    # over the ground as mapped shows nothing, and neither does a miss no ground explains
    rough = Terrain.load("rough")
    u = Control(theta_td=0.12, r_td=1.0, r_lo=1.0, k_c=800.0, k_d=800.0)
    for a in (Apex(10.2, 2.4, 0.4), Apex(3.3, 2.2, 0.2)):
        ref = step(a, u, Params(), rough)
        assert ref.apex is not None and ref.x_toe is not None
        x_td = ref.x_toe
        mapped = rough.height_at(x_td)
        start = np.array(a.as_list())
        # a ground 2 mm off misses by about a millimetre, within the stance map's own error:
        # that shows nothing (FLOOR)
        r = step(a, u, Params(), _raised(rough, x_td, 0.002))
        assert ground_of(start, np.array(u.as_list()), np.array(r.apex.as_list()), mapped, Params(), SCALE) is None
        for by in (0.08, -0.08, 0.03, -0.1):
            r = step(a, u, Params(), _raised(rough, x_td, by))
            assert r.apex is not None
            got = ground_of(start, np.array(u.as_list()), np.array(r.apex.as_list()), mapped, Params(), SCALE)
            assert got is not None and abs(got - (mapped + by)) <= 1e-3, (a, by, got)
        end = np.array(ref.apex.as_list())
        assert ground_of(start, np.array(u.as_list()), end, mapped, Params(), SCALE) is None
        # the same stride in a wind: a ground 4 cm off would leave a tenth of its miss, which
        # is not taken for the ground (at a hop in place, such fits lost the hold)
        for f in (0.02, -0.02, 0.05):
            w = step(a, u, Params(f_wind=f), rough)
            assert ground_of(start, np.array(u.as_list()), np.array(w.apex.as_list()), mapped, Params(),
                             SCALE) is None, (a, f)
        # 5 cm/s faster at the apex and nothing else: no flat ground gives that
        faster = end + APEX.pack(x=0.0, y=0.0, vx=0.05)
        assert ground_of(start, np.array(u.as_list()), faster, mapped, Params(), SCALE) is None
    # a ground beyond LIMIT of the map is not learned: 0.3 m higher, flown and fitted
    a = Apex(10.2, 2.4, 0.4)
    x_td = step(a, u, Params(), rough).x_toe
    r = step(a, u, Params(), _raised(rough, x_td, LIMIT + 0.1))
    assert r.apex is not None
    assert ground_of(np.array(a.as_list()), np.array(u.as_list()), np.array(r.apex.as_list()),
                     rough.height_at(x_td), Params(), SCALE) is None


def test_a_toe_on_no_cell_of_the_map_teaches_nothing():
    # a stride onto [1.5, 1.75) of rough, the cell 5 cm higher than the map: learned from its
    # toe, and not from a toe said to be in the hole [1.75, 2.25) just past that cell (a
    # foothold the map has as a hole), which is on no cell of the map
    rough, strides = Terrain.load("rough"), Strides("rough")
    a, u = Apex(1.4, 2.3, 0.3), Control(theta_td=0.12, r_td=1.0, r_lo=1.0, k_c=800.0, k_d=800.0)
    x_td = step(a, u, Params(), rough).x_toe
    r = step(a, u, Params(), _raised(rough, x_td, 0.05))
    start, end, c = np.array(a.as_list()), np.array(r.apex.as_list()), np.array(u.as_list())
    assert 1.5 < x_td < 1.75 and strides.learned(start, c, end, x_td)[2] == pytest.approx(0.25, abs=1e-3)
    same, mapped, h = strides.learned(start, c, end, 2.0)
    assert same is strides and np.isnan(mapped) and h is None


def test_a_stride_onto_a_cell_mapped_wrong_is_solved_over_the_height_it_showed():
    # rough_sensed maps the cell [6.5, 6.75) 8 cm low. A stride to a backward goal standing on
    # it misses by centimetres in the true flight; the strides learned from that stride solve
    # the same stride over the height it showed, and the true flight then ends within the
    # families' miss of the goal. The map itself is left as it was.
    sensed, rough = Strides("rough_sensed"), SlipWorld("rough")
    x, target = np.array([7.256, 2.225, -1.35]), np.array([5.712, 2.475, -1.55])
    cell = sensed._cell_at(np.array([6.6]))
    (u,), (ok,), _, _ = sensed.step_on(x[None, :], target[None, :], cell)
    assert ok
    f = rough.stride(x, u)
    assert f.status == "ok" and np.abs(f.apex - target)[APEX.x] > 0.05  # out of the tolerance
    view, mapped, h = sensed.learned(x, u, f.apex, f.x_td)
    assert mapped == pytest.approx(0.32) and h == pytest.approx(0.4, abs=1e-3)
    (c,) = cell
    assert sensed.known[c] == pytest.approx(0.32) and view.known[c] == h
    assert view.terrain.height_at(6.6) == h and view.terrain.height_at(6.3) == sensed.terrain.height_at(6.3)
    (u2,), (ok2,), _, _ = view.step_on(x[None, :], target[None, :], cell)
    assert ok2
    g = rough.stride(x, u2)
    assert g.status == "ok" and np.all(np.abs(g.apex - target) <= np.asarray(sensed.families.miss))
    # the stride flown over the height it learned shows nothing more
    assert view.learned(x, u2, g.apex, g.x_td)[2] is None


def test_a_stride_a_ground_mapped_wrong_would_wreck_is_not_sure():
    # rough_sensed maps [7.5, 7.75) 7 cm high, before a wall up to 0.5 m at 7.75. A recovery's
    # stride from (7.154, 2.395, 1.05) valid on the map (its toe 1.1 cm before the wall) hits
    # the wall in the true flight; it is not sure (invalid with that cell 0.1 m lower or
    # higher), and a stride to the middle of a cell that ends ok in the true flight is
    sensed, rough = Strides("rough_sensed"), SlipWorld("rough")
    x = np.array([7.154, 2.395, 1.05])
    u = np.array(Control(theta_td=0.0826574, r_td=0.851660, r_lo=1.0, k_c=339.3825, k_d=339.3825).as_list())
    on_map = SlipWorld("rough_sensed").stride(x, u)
    cell = sensed._cell_at(np.array([on_map.x_td]))
    assert sensed.cells[cell[0]].x0 == 7.5 and 7.75 - on_map.x_td < 0.015
    assert sensed._fly(x[None, :], u[None, :], cell, sensed.params, True)[0][0]
    assert not sensed._sure(x, u[None, :], cell, sensed.params)[0]
    assert (rough.stride(x, u).status, rough.stride(x, u).reason) == ("crashed", "toe_wall")
    start, target = np.array([7.256, 2.225, -1.35]), np.array([5.712, 2.475, -1.55])
    mid = sensed._cell_at(np.array([6.6]))
    (v,), (ok,), (toe,), _ = sensed.step_on(start[None, :], target[None, :], mid)
    assert ok and abs(toe - 6.625) < 0.05
    assert sensed._sure(start, v[None, :], mid, sensed.params)[0] and rough.stride(start, v).status == "ok"
    # the recovery's search takes the first sure stride: the best target (that stride, 8.254 m)
    # is passed over for one whose toe lands 7 cm before the wall, which ends ok in the true flight
    targets = np.array([[8.254, 2.795, 0.85]] + [[a, b, c] for a in (8.1, 8.25, 8.4, 8.6) for b in (2.6, 2.8)
                                                 for c in (0.85, 1.05)])
    miss = np.asarray(sensed.families.miss)
    got = sensed._recover_to(x, targets, np.full(len(targets), -1),
                             lambda apex, _, t: np.all(np.abs(apex - t) <= miss, axis=1))
    assert got is not None and not np.array_equal(got.target, targets[0]) and got.x_td < 7.7
    assert rough.stride(x, got.u).status == "ok"
    # 0.95 m above [7.5, 7.75) with a 1 m leg: over that ground 0.1 m higher the toe would
    # start inside it, a crash there: not sure (and not an error)
    low, leg = np.array([7.6, 0.37 + 0.95, 0.5]), np.array(Control(0.0, 1.0, 1.0, 800.0, 800.0).as_list())
    assert not sensed._sure(low, leg[None, :], sensed._cell_at(np.array([7.6])), sensed.params)[0]


def test_terrain_with_the_heights_learned_keeps_the_holes_and_the_rest():
    s = Strides("rough")
    h = s.known.copy()
    h[3] += 0.05
    t = terrain_with(s.terrain, s.cells, h)
    xs = np.linspace(0.01, 10.99, 500)
    got, want = np.array([t.height_at(x) for x in xs]), np.array([s.terrain.height_at(x) for x in xs])
    c = s.cells[3]
    inside = (xs >= c.x0) & (xs < c.x1)
    assert np.allclose(got[inside], want[inside] + 0.05) and np.array_equal(got[~inside], want[~inside])
    def foothold(terrain, x):
        return terrain.segments[terrain.segment_index(x)].foothold

    assert [foothold(t, x) for x in xs] == [foothold(s.terrain, x) for x in xs]


def test_two_cells_learned_in_turn_are_both_kept():
    # two strides over rough, each onto a cell the world has 5 cm off the map: the second copy,
    # learned from the first, holds both heights (within 1 mm) and the map's elsewhere, and
    # its ground (the walls its paths are checked against) is the same terrain
    rough, u = Terrain.load("rough"), Control(theta_td=0.12, r_td=1.0, r_lo=1.0, k_c=800.0, k_d=800.0)
    strides, toes = Strides("rough"), []
    for a, by in ((Apex(10.2, 2.4, 0.4), 0.05), (Apex(3.3, 2.2, 0.2), -0.05)):
        x_td = step(a, u, Params(), rough).x_toe
        r = step(a, u, Params(), _raised(rough, x_td, by))
        strides, mapped, h = strides.learned(np.array(a.as_list()), np.array(u.as_list()),
                                             np.array(r.apex.as_list()), r.x_toe)
        assert h is not None and abs(h - (mapped + by)) <= 1e-3
        toes.append((x_td, mapped + by))
    xs = np.linspace(0.01, 10.99, 400)
    want = np.array([rough.height_at(x) for x in xs])
    for x_td, hh in toes:
        c = strides.cells[strides._cell_at(np.array([x_td]))[0]]
        want[(xs >= c.x0) & (xs < c.x1)] = hh
    got = np.array([strides.terrain.height_at(x) for x in xs])
    assert np.allclose(got, want, atol=1e-3)
    assert np.array_equal(strides.ground.height(xs), got)


def test_a_cell_learned_level_with_its_neighbours_joins_their_run():
    # the sensed stairs' failure: a map with the cell [3.733, 3.967) of the 0.2 m step 6.4 cm high.
    # A hop in place 5 mm past its old edge puts the toe within half the margin of it: not
    # valid over the map, nor over the cell learned level unless the run is learned with it.
    # Learned, the three cells are one run and the hop is valid, and the reference simulator
    # over the true stairs lands it on its target; a cell learned off a level run splits it
    stairs = Terrain.load("stairs")
    segs = [s for s in stairs.segments if s.x0 != 3.5]
    edge0, edge1 = 3.5 + 0.7 / 3, 3.5 + 1.4 / 3
    segs += [Segment(3.5, edge0, 0.2, True), Segment(edge0, edge1, 0.264, True), Segment(edge1, 4.9, 0.2, True)]
    mapped = Strides(Terrain(sorted(segs, key=lambda s: s.x0)))
    (c,) = mapped._cell_at(np.array([3.85]))
    assert (mapped._run_x0[c], mapped._run_x1[c]) == (edge0, edge1)
    learned = mapped._with_height(int(c), 0.2 + 1e-9)
    assert learned._run_x0[c - 1] == learned._run_x0[c] == learned._run_x0[c + 1] == 3.5
    assert learned._run_x1[c - 1] == learned._run_x1[c] == 4.9
    x = np.array([[edge0 + 0.005, 2.525, 0.0]])
    _, (before,), _, _ = mapped.step_on(x, x, c[None], run=True)
    assert not before  # over the map, the cell mapped high: the toe too near its edge
    (u,), (ok,), (toe,), (apex,) = learned.step_on(x, x, c[None] - 1, run=True)
    assert ok and edge0 - 0.01 < toe < edge0 + 0.01
    r = step(Apex(*x[0]), Control(*u), Params(), stairs)
    assert r.apex is not None and np.all(np.abs(np.array(r.apex.as_list()) - x[0]) <= 1e-6)
    # a level run's middle cell learned 5 cm high is a run of its own, its neighbours' runs end at it
    flat = Strides("stairs")
    (m,) = flat._cell_at(np.array([4.2]))
    split = flat._with_height(int(m), 0.25)
    assert split._run_x0[m] == flat._x0[m] and split._run_x1[m] == flat._x1[m]
    assert split._run_x1[m - 1] == flat._x0[m] and split._run_x0[m + 1] == flat._x1[m]
    assert flat._run_x0[m] == 3.5 and flat._run_x1[m] == 4.9
    # a cell mapped 3 mm low (a stride cannot show that) stays in its run; 6 mm low leaves it
    for by, joined in ((-0.003, True), (-0.006, False)):
        r = flat._with_height(int(m), 0.2 + by)
        assert (r._run_x0[m] == 3.5 and r._run_x1[m] == 4.9) == joined, by
