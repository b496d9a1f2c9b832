"""Deadbeat control (chapter 5): targets made by the simulators from known controls must be
reached, unreachable ones reported with an allowed control, the thesis's nested searches and the
single NLP must agree, terrain footholds must be footholds, and bad input must be refused."""

import io
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import controller
from slipopt import Apex, Control, Params, Terrain, step
from slipopt.control import Deadbeat
from slipopt.control.bounds import Bounds
from slipopt.control.judge import TOL
from slipopt.dynamics import flight
from slipopt.jsonl import DEADBEAT, run_lines
from slipopt.layouts import CONTROL
from slipopt.maps import apex_map_batch, map_step
from slipopt.studies.nested import _relations, nested_deadbeat
from slipopt.symbolic import evaluate

A = Apex(0.0, 1.2, 3.0)
# a known control per mode, inside the default bounds, and LLC's stiffness
TRUE = {"LLC": Control(0.28, 0.95, 0.97, 500.0, 500.0), "LSC": Control(0.28, 1.0, 0.96, 450.0, 450.0),
        "TPSC": Control(0.28, 1.0, 1.0, 450.0, 520.0), "free": Control(0.27, 0.95, 0.97, 450.0, 520.0)}
K = {"LLC": 500.0}


def _gap(a: Apex, b: Apex) -> float:
    return max(abs(x - y) for x, y in zip(a.as_list(), b.as_list(), strict=True))


def _within(u: Control, b: Bounds) -> bool:
    v = np.array(u.as_list())
    return bool(np.all(v >= b.lo - 1e-12) and np.all(v <= b.hi + 1e-12))


@pytest.mark.parametrize("mode", list(TRUE))
def test_exact_controller_reaches_exact_targets(mode):
    ctrl = controller(mode, "exact")
    for apex, scale in ((A, 1.0), (Apex(0.5, 1.35, 2.0), 0.9)):
        u = TRUE[mode]
        u = Control(u.theta_td * scale, u.r_td, u.r_lo, u.k_c, u.k_d)
        target = step(apex, u).apex
        res = ctrl.make_step(apex, target, k=K.get(mode))
        assert res.status == "ok", res.message
        reached = step(apex, res.control).apex
        assert _gap(reached, target) <= 1e-7  # on the exact simulator itself
        assert _within(res.control, ctrl.bounds)


# every mode on slipopt's map; the iterative map (its compiled solver takes half a minute to
# build) with one mode, for "any consistent map plugs in"
@pytest.mark.parametrize("mode,model", [(m, "momentum_vs") for m in TRUE] + [("LSC", "iterative_vs")])
def test_map_controllers_reach_their_own_predictions(mode, model):
    # energy-consistent maps: the mode's relation holds on their predictions, so a target they
    # predicted for a control of the mode is reachable
    # three iterations keep iterative_vs energy-consistent and its compiled solver small
    opts = {"iterations": 3} if model == "iterative_vs" else {}
    ctrl = controller(mode, model, **opts)
    target = map_step(model, A, TRUE[mode], **opts).apex
    res = ctrl.make_step(A, target, k=K.get(mode))
    assert res.status == "ok", res.message
    assert res.residual <= 1e-8
    again = map_step(model, A, res.control, **opts).apex  # the map's own prediction, not the solver's
    assert _gap(again, target) <= 1e-8


@pytest.mark.parametrize("mode", ["LSC", "TPSC"])
def test_a_map_that_breaks_the_energy_balance_gets_its_least_squares_minimum(mode):
    # gravity_vs does not keep eq. 5.3: the three target conditions overdetermine the two
    # unknowns, and the answer must be a minimum of the weighted residual: no nearby control
    # of the mode (finite steps along each free control) does better; its status says so
    # (closest, not ok: the map's own prediction misses the target by the residual)
    ctrl = controller(mode, "gravity_vs")
    target = map_step("gravity_vs", A, TRUE[mode]).apex
    res = ctrl.make_step(A, target)
    assert res.status == "closest" and res.residual > 1e-6 and not res.ok
    rel, _ = _relations(mode)
    p = ctrl._p(A, target, 0.0, 0.0)
    z = np.array([res.control.theta_td, res.control.k_c])
    w = np.array([1.0, 1.0, 1 / math.sqrt(9.81)])
    for dz in ([1e-4, 0], [-1e-4, 0], [0, 0.05], [0, -0.05]):
        zz = z + dz
        r_b = map_step("gravity_vs", A, Control(zz[0], 1, 1, zz[1], zz[1])).bottom.r
        u = Control.from_array(np.asarray(rel(zz, p, r_b)).ravel())
        near = map_step("gravity_vs", A, u).apex
        assert np.linalg.norm((np.array(near.as_list()) - target.as_list()) * w) >= res.residual - 1e-12


def test_energy_of_the_modes_relations():
    # LLC and LSC put exactly dE = E(target) - E(apex) into the springs (eq. 5.3, Table 5.1)
    target = Apex(1.7, 1.33, 2.6)
    E = lambda a: evaluate(flight.energy(), y=a.y, vx=a.vx, vy=0, m=1.0, g=9.81)["E"]  # noqa: E731 - a one-line local formula, named for its use
    dE = E(target) - E(A)
    for mode in ("LLC", "LSC"):
        u = controller(mode, "momentum_vs").make_step(A, target, k=K.get(mode)).control
        spring = 0.5 * u.k_c * ((1 - u.r_td) ** 2 - (1 - u.r_lo) ** 2)
        assert spring == pytest.approx(dE, abs=1e-12)
    u = controller("TPSC", "momentum_vs").make_step(A, target).control
    r_b = map_step("momentum_vs", A, u).bottom.r
    assert 0.5 * (u.k_d - u.k_c) * (1 - r_b) ** 2 == pytest.approx(dE, abs=1e-12)  # eq. 3.14


@pytest.mark.parametrize("mode", ["LLC", "LSC", "TPSC"])
def test_unreachable_target_is_infeasible_with_an_allowed_control(mode):
    ctrl = controller(mode, "momentum_vs")
    far = Apex(9.0, 1.3, 2.5)  # 9 m in one hop from 3 m/s
    res = ctrl.make_step(A, far, k=K.get(mode))
    assert res.status == "infeasible" and res.control is not None
    assert _within(res.control, ctrl.bounds) and res.residual > 1.0
    if mode == "TPSC":
        return
    # the closest allowed control: no control of the mode on a fine grid of its box comes closer
    rel, box = _relations(mode)
    p = ctrl._p(A, far, K.get(mode, 0.0), 0.0)
    lb, ub = (np.asarray(v).ravel() for v in box(p, ctrl.bounds.lo, ctrl.bounds.hi))
    grid = [(a, b) for a in np.linspace(lb[0], ub[0], 41) for b in np.linspace(lb[1], ub[1], 21)]
    u = np.array([np.asarray(rel(z, p, 1.0)).ravel() for z in grid])
    pred = apex_map_batch("momentum_vs", np.tile(A.as_list(), (len(u), 1)), u).apex
    w = np.array([1.0, 1.0, 1 / math.sqrt(9.81)])
    best = np.nanmin(np.linalg.norm((pred - far.as_list()) * w, axis=1))
    assert res.residual <= best + 1e-9


@pytest.mark.parametrize("mode", ["LLC", "LSC", "TPSC"])
def test_nested_line_searches_agree_with_the_nlp(mode):
    target = map_step("momentum_vs", A, TRUE[mode]).apex
    nested = nested_deadbeat(mode, "momentum_vs", A, target, k=K.get(mode))
    nlp = controller(mode, "momentum_vs").make_step(A, target, k=K.get(mode))
    assert nested.status == nlp.status == "ok"
    a, b = np.array(nested.control.as_list()), np.array(nlp.control.as_list())
    assert np.allclose(a, b, rtol=1e-5, atol=1e-6)
    assert nested.iterations > 100 * 1  # the nested searches evaluate the map hundreds of times


@pytest.mark.parametrize("solver", ["ipopt", "sqpmethod"])
def test_nlpsol_back_ends_give_the_same_control(solver):
    target = map_step("momentum_vs", A, TRUE["LSC"]).apex
    gn = controller("LSC", "momentum_vs").make_step(A, target)
    other = controller("LSC", "momentum_vs", solver=solver).make_step(A, target)
    assert other.status == "ok" and other.solver == solver
    assert np.allclose(gn.control.as_list(), other.control.as_list(), rtol=1e-7)


def test_stairs_foothold_is_a_foothold_and_the_flight_clears_the_walls():
    terr = Terrain.load("stairs")
    ctrl = controller("LSC", "momentum_vs")
    apex = Apex(1.6, 1.4, 2.5)
    for u in (Control(0.22, 1.0, 0.97, 600, 600), Control(0.15, 1, 1, 700, 700)):
        target = map_step("momentum_vs", apex, u, terrain=terr).apex
        res = ctrl.make_step(apex, target, terrain=terr)
        assert res.status == "ok", res.message
        seg = terr.segments[res.segment]
        ex = step(apex, res.control, terrain=terr)  # the exact step on the stairs
        assert ex.status.value in ("ok", "low_apex"), ex.message
        assert seg.foothold and seg.x0 + ctrl.margin - 1e-9 <= ex.x_toe <= seg.x1 - ctrl.margin + 1e-9
        assert ex.y_ground == seg.height


def test_a_foothold_too_close_to_an_edge_is_refused():
    terr = Terrain.load("stairs")
    apex = Apex(1.1, 1.3, 2.5)
    u = Control(0.3, 0.95, 1.0, 500, 500)  # lands 1.2 cm before the first stair
    m = map_step("momentum_vs", apex, u, terrain=terr)
    edge = terr.segments[1].x0
    assert edge - 0.02 < m.x_toe < edge
    res = controller("LSC", "momentum_vs").make_step(apex, m.apex, terrain=terr)
    assert res.status == "infeasible" and "segment" in res.message


def _db(lines):
    out = io.StringIO()
    run_lines(lines, out, DEADBEAT)
    return [json.loads(s) for s in out.getvalue().splitlines()]


GOOD = {"mode": "LSC", "apex": {"x": 0, "y": 1.2, "vx": 3.0}, "target": {"x": 1.7, "y": 1.3, "vx": 2.5}}


@pytest.mark.parametrize("change,word", [
    ({"apex": {"x": 0, "y": float("nan"), "vx": 3}}, "NaN"),
    ({"target": {"x": 1.7, "y": -0.5, "vx": 2.5}}, "below the ground"),
    ({"bounds": {"k": [900, 200]}}, "lower bound"),
    ({"mode": "LXC"}, "unknown mode"),
    ({"model": "nope"}, "unknown model"),
    ({"mode": "TPSC", "model": "geyer"}, "two-phase"),
    ({"mode": "LLC"}, "needs the leg stiffness"),
    ({"k": 500}, "LLC's fixed stiffness"),
    ({"solver": "newton"}, "unknown solver"),
    ({"bounds": {"r_td": [0.8, 0.95]}}, "keeps r_td at l0"),
    ({"target": {"x": 1.7, "y": "1.3", "vx": 2.5}}, "target.y must be a number"),
])
def test_every_bad_input_class_is_an_error_line(change, word):
    line = json.dumps(dict(GOOD, **change)).replace("NaN", "NaN")
    out = _db([line, json.dumps(GOOD)])
    assert out[0]["status"] == "error" and word in out[0]["error"], out[0]
    assert out[1]["status"] == "ok"


def test_deadbeat_lines_answer_in_order_with_the_documented_fields():
    lines = [json.dumps(GOOD), json.dumps(dict(GOOD, mode="LLC", k=500, model="gravity_vs")),
             json.dumps(dict(GOOD, target={"x": 9.0, "y": 1.3, "vx": 2.5})),
             json.dumps(dict(GOOD, model="exact")), "", "not json"]
    out = _db(lines)
    assert [o["status"] for o in out] == ["ok", "closest", "infeasible", "ok", "error"]
    for o in out[:4]:
        assert set(o) >= {"status", "control", "predicted", "residual", "segment", "iterations",
                          "solve_time_s"}
        assert set(o["control"]) == set(CONTROL.fields)
    assert abs(out[0]["predicted"]["x"] - 1.7) <= 1e-9


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["LSC", "LLC", "TPSC", "free", 3]), st.floats(1.0, 1.6), st.floats(0.0, 5.0),
       st.floats(-1.0, 4.0), st.floats(0.9, 1.8), st.floats(-1.0, 5.0),
       st.sampled_from([None, 500.0, "x", -2.0]))
def test_deadbeat_lines_keep_the_contract(mode, y, vx, xt, yt, vxt, k):
    req = {"mode": mode, "apex": {"x": 0.0, "y": y, "vx": vx}, "target": {"x": xt, "y": yt, "vx": vxt}}
    if k is not None:
        req["k"] = k
    out = _db([json.dumps(req)])
    assert len(out) == 1 and out[0]["status"] in ("ok", "infeasible", "failed", "error")
    if out[0]["status"] != "error":
        u = out[0]["control"]
        if u is None:  # no allowed control found, or none keeps the mode's energy relation
            assert out[0]["status"] in ("infeasible", "failed")
            assert ("outside the bounds" in out[0]["message"]
                    or out[0]["message"].startswith("no allowed control found"))
            return
        b = Bounds.default()
        assert all(b.lo[i] - 1e-9 <= u[f] <= b.hi[i] + 1e-9 for i, f in enumerate(CONTROL.fields))
    else:
        assert "internal error" not in out[0]["error"]


@pytest.mark.parametrize("mode,k,vx", [("LLC", 500.0, 5.0), ("LSC", None, 12.0)])
def test_an_energy_change_the_bounds_cannot_store_is_infeasible_without_a_control(mode, k, vx):
    # dE = m vx^2 / 2 more in one step; the spring stores at most k (l0 - r_min)^2 / 2 with the
    # shortest leg allowed, at LLC's k or LSC's stiffest k
    db = controller(mode, "momentum_vs")
    res = db.make_step(Apex(0.0, 1.0, 0.0), Apex(0.0, 1.0, vx), k=k)
    b = Bounds.default()
    stiff = b.hi[CONTROL.k_c] if k is None else k
    assert vx**2 / 2 > stiff * (1 - b.lo[CONTROL.r_td]) ** 2 / 2  # the reason, independently
    assert res.status == "infeasible" and res.control is None
    assert f"energy change dE = {vx**2 / 2:g} J" in res.message
    # the C driver says the same, with no control
    from slipopt.control.batch import deadbeat_batch

    out = deadbeat_batch(mode, "momentum_vs", [0.0, 1.0, 0.0], [[0.0, 1.0, vx], [0.0, 1.3, 2.0]], k=k)
    row, other = out.control
    assert out.status[0] == "infeasible" and np.isnan(row).all()
    assert np.isfinite(other).all()  # the row beside it is solved as ever


@pytest.mark.parametrize("vx", [1.0, 2.5])
def test_a_failed_solve_offers_only_an_allowed_control(vx):
    # TPSC stopping dead within a metre: the map leaves its domain; at 2.5 m/s the three best
    # starts' solutions broke k_d's bounds (a constraint, not a box), and none was offered, in
    # Python and in C alike (found by the contract property test); since a failed start goes on
    # through the rest of the grid, an allowed control is found there too. Whatever the
    # branch, Python and C agree and a control offered is within U (no control: NaN in C)
    from slipopt.control.batch import deadbeat_batch

    b = Bounds.default()
    res = controller("TPSC", "momentum_vs", solver="gauss_newton").make_step(
        Apex(0.0, 1.0, vx), Apex(1.0, 1.0, 0.0))
    out = deadbeat_batch("TPSC", "momentum_vs", [0.0, 1.0, vx], [1.0, 1.0, 0.0])
    assert res.status == out.status[0] == "failed"
    (row,) = out.control
    if res.control is None:
        assert res.message.startswith("no allowed control found") and np.isnan(row).all()
    else:
        u = CONTROL.pack(res.control.as_dict())
        assert all(b.lo[i] - 1e-9 <= u[i] <= b.hi[i] + 1e-9 for i in range(CONTROL.size))
        assert np.allclose(row, u, rtol=1e-9)


def test_params_scale_the_default_bounds():
    b = Bounds.default(Params(m=2.0, l0=1.5))
    assert b.lo[CONTROL.k_c] == 200.0 and b.hi[CONTROL.k_d] == 6000.0
    assert b.lo[CONTROL.r_td] == pytest.approx(1.2) and b.hi[CONTROL.r_lo] == 1.5
    assert tuple(b.lo[[CONTROL.theta_td]]) == (-1.0,)


@pytest.mark.parametrize("solver", ["ipopt", "sqpmethod"])
def test_solvers_are_silent_unless_asked(solver, capfd):
    target = Apex(1.7, 1.3, 2.5)
    controller("TPSC", "momentum_vs", solver=solver).make_step(A, target)
    controller("free", "momentum_vs").make_step(A, target)  # sqpmethod, then IPOPT if needed
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    Deadbeat("LSC", "momentum_vs", solver=solver, verbose=True).make_step(A, target)
    out, _ = capfd.readouterr()
    assert ("Ipopt" if solver == "ipopt" else "iter") in out


@pytest.mark.parametrize("mode", ["LLC", "LSC", "TPSC"])
def test_nested_and_nlp_pose_the_same_problem_for_a_heavier_body(mode):
    """At m = 2 kg every stiffness scales with the mass (the bounds, LLC's k, the nominal
    stiffness): the nested baseline and the NLP reach the same control to 1e-6 relative."""
    params = Params(m=2.0)
    k = 2 * K["LLC"] if mode == "LLC" else None
    nested = nested_deadbeat(mode, "momentum_vs", A, Apex(1.7, 1.3, 2.5), k=k, params=params)
    nlp = controller(mode, "momentum_vs", params=params).make_step(A, Apex(1.7, 1.3, 2.5), k=k)
    assert nested.status == nlp.status == "ok"
    np.testing.assert_allclose(nested.control.as_list(), nlp.control.as_list(), rtol=1e-6)
    assert controller(mode, "momentum_vs", params=params).k_nom == 2 * controller(mode, "momentum_vs").k_nom


def test_the_exact_controller_s_ok_is_confirmed_by_the_exact_simulator(monkeypatch):
    """An ok of the exact-dynamics controller holds on the exact simulator (here to 1e-9, on
    flat ground and on the stairs); and a control the simulator does not confirm is retried cold
    and then reported failed, never ok (the verification is made to refuse it here)."""
    ctrl = controller("LSC", "exact")
    for terrain in (None, "stairs"):
        res = ctrl.make_step(A, Apex(1.7, 1.3, 2.5), terrain=terrain)
        assert res.status == "ok"
        flown = step(A, res.control, Params(), Terrain.load(terrain))
        assert np.max(np.abs(np.array(flown.apex.as_list()) - [1.7, 1.3, 2.5])) <= 1e-9
    calls = []

    def refuse(self, apex, control, terrain, segment, target):
        calls.append(control)
        return 0.2

    monkeypatch.setattr(Deadbeat, "_exact_miss", refuse)
    res = ctrl.make_step(A, Apex(1.7, 1.3, 2.5))
    assert res.status == "failed" and "misses the target" in res.message
    assert len(calls) == 2  # the warm answer, then the cold one


def test_the_same_requests_get_the_same_answers_in_any_order():
    """Warm starts are a speed-up only: a file of deadbeat requests (reachable targets made by
    the map from known controls, unreachable ones, targets on the stairs) answered in order and
    shuffled gives the same status for every request, and the same control to 1e-8 relative where
    the solution is unique (all but an ok of the free mode's least effort)."""
    rng = np.random.default_rng(11)
    lines = []
    for i in range(48):
        mode = ("LLC", "LSC", "TPSC", "free")[i % 4]
        a = Apex(0.0, float(rng.uniform(1.1, 1.4)), float(rng.uniform(1.5, 4.0)))
        k = float(rng.uniform(300, 1500))
        # LLC with both legs at l0 has a curve of solutions (no energy to change: any equal
        # shortening of both legs keeps it); an energy change makes its solution unique
        legs = (float(rng.uniform(0.9, 0.97)), float(rng.uniform(0.9, 0.97))) if mode == "LLC" else (1.0, 1.0)
        u = Control(float(rng.uniform(0.1, 0.4)), *legs, k, k * float(rng.uniform(0.8, 1.25))
                    if mode in ("TPSC", "free") else k)
        t = map_step("momentum_vs", a, u, clearance=0.0).apex
        if i % 5 == 3:
            t = Apex(t.x + 3.0, t.y, t.vx)  # out of reach
        line = {"mode": mode, "apex": a.as_dict(), "target": t.as_dict()}
        if mode == "LLC":
            line["k"] = k
        if i % 6 == 5:
            line["terrain"] = "stairs"
        lines.append(json.dumps(line))

    def answers(order):
        out = io.StringIO()
        run_lines([lines[i] for i in order], out, DEADBEAT)
        got = [json.loads(s) for s in out.getvalue().splitlines()]
        return {i: g for i, g in zip(order, got, strict=True)}

    lines_mode = [json.loads(x)["mode"] for x in lines]
    first = answers(list(range(len(lines))))
    shuffled = answers(list(rng.permutation(len(lines))))
    differ = []
    for i in range(len(lines)):
        a, b = first[i], shuffled[i]
        if a["status"] != b["status"]:
            differ.append((i, a["status"], b["status"]))
        elif (a["control"] is not None and (lines_mode[i] != "free" or a["status"] != "ok")
              and not np.allclose(list(b["control"].values()), list(a["control"].values()),
                                  rtol=1e-8, atol=1e-10)):
            # (the free mode's least effort can have several local minima, so an ok control
            # need not be unique; an answer that is not ok is the cold one, the same always)
            differ.append((i, a["control"], b["control"]))
    assert not differ, differ
    assert {a["status"] for a in first.values()} >= {"ok", "infeasible"}


def test_llc_says_infeasible_only_after_a_second_solver():
    """Targets the momentum_vs map makes from known LLC controls inside U (legs 0.82 to 0.99
    l0): projected Gauss-Newton stopped with a leg on a bound on 2 of these 53 and answered
    infeasible; the default now hands such an answer to IPOPT, which reaches every one."""
    rng = np.random.default_rng(5)
    ctrl = controller("LLC", "momentum_vs")
    n = 0
    for _ in range(75):
        a = Apex(0.0, float(rng.uniform(1.1, 1.4)), float(rng.uniform(1.5, 4.5)))
        k = float(rng.uniform(300, 2500))
        u = Control(float(rng.uniform(0.05, 0.45)), float(rng.uniform(0.82, 0.99)),
                    float(rng.uniform(0.82, 0.99)), k, k)
        r = map_step("momentum_vs", a, u, clearance=0.0)
        if not r.ok:
            continue
        n += 1
        res = ctrl.make_step(a, r.apex, k=k)
        assert res.status == "ok" and res.residual <= 1e-9, (a, u, res)
    assert n == 53


def test_targets_of_height_and_speed_leave_x_free():
    """``free_x``: the target's x is not read (two targets that differ only in x get the same
    control, bit for bit), the map's own step of the answer lands on the height and the speed
    (to TOL), and the free mode's answer is the least effort over x: no fixed-x target near
    the x it chose costs less (and at that x the fixed-x free mode finds the same effort)."""
    import casadi as ca

    from slipopt.control.modes import DB_PARAM
    from slipopt.control.problem import effort
    from slipopt.layouts import CONTROL
    from slipopt.maps.map_step import map_step

    a = Apex(0.0, 1.2, 3.0)
    lsc = Deadbeat("LSC", "momentum_vs", free_x=True)
    r1, r2 = lsc.make_step(a, Apex(5.0, 1.3, 2.8)), lsc.make_step(a, Apex(-40.0, 1.3, 2.8))
    assert r1.status == r2.status == "ok" and r1.control == r2.control
    m = map_step("momentum_vs", a, r1.control)
    assert abs(m.apex.y - 1.3) <= TOL and abs(m.apex.vx - 2.8) <= TOL and m.apex.x == pytest.approx(r1.predicted.x)
    u, p = CONTROL.sym("u"), DB_PARAM.sym("p")
    cost = ca.Function("effort", [u, p], [effort(CONTROL.unpack(u), p)])
    free, fixed = Deadbeat("free", "momentum_vs", free_x=True), Deadbeat("free", "momentum_vs")
    target = Apex(0.0, 1.3, 2.8)
    best = free.make_step(a, target)
    assert best.status == "ok"
    pp = free._p(a, target, 0.0)
    e_best = float(cost(best.control.as_list(), pp))
    x = best.predicted.x
    for dx in (-0.1, -0.03, 0.0, 0.03, 0.1):
        r = fixed.make_step(a, Apex(x + dx, target.y, target.vx))
        assert r.status == "ok"
        e = float(cost(r.control.as_list(), pp))
        assert e >= e_best - 1e-9 * max(1.0, e_best), (dx, e, e_best)
        if dx == 0.0:
            assert e == pytest.approx(e_best, rel=1e-6, abs=1e-12)
    with pytest.raises(ValueError, match="free_x"):
        Deadbeat("LSC", "exact", free_x=True)
    with pytest.raises(ValueError, match="free_x must be"):
        Deadbeat("LSC", "momentum_vs", free_x="yes")
