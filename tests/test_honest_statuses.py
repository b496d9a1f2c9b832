"""Deadbeat statuses are promises (the honest-status issue's four findings): no ``ok`` the model's
own step does not confirm, no ``infeasible`` without a certificate, no answer that depends on
what was solved before, and ``closest`` (not ``ok``) for a map's least-squares minimum. Each
target is made as the campaign makes them: the next apex of a known control inside ``U``."""

import io
import json

import numpy as np
import pytest

from helpers import controller
from slipopt import Apex, Control, Params, Terrain, step
from slipopt.control import Deadbeat
from slipopt.control.candidates import Candidate
from slipopt.control.judge import RANK, STATUSES
from slipopt.control.problem import SUBPHASE_LIMIT
from slipopt.control.solvers import Task
from slipopt.jsonl import DEADBEAT, run_lines
from slipopt.maps import map_step

A = Apex(0.0, 1.2, 3.0)
T = Apex(1.7, 1.3, 2.5)
FLAT = Candidate(0, 0.0)


def _miss(apex: Apex, u: Control, target: Apex, terrain=None) -> float:
    flown = step(apex, u, Params(), terrain)
    return max(abs(a - b) for a, b in zip(flown.apex.as_list(), target.as_list(), strict=True))


# --- 1. a false ok: a stance the SLIP does not take ------------------------------------------


@pytest.fixture(scope="module")
def lsc_exact():
    return controller("LSC", "exact")


def _late_crossing(ctrl):
    """A zero of the old exact problem's residual: the stiff spring (k = 2600 N/m) meets its
    bottom and liftoff conditions on a later crossing, 1.5 oscillations into the stance
    (the true first bottom of that spring comes at about 0.03 s)."""
    p = ctrl._p(A, T, 0.0, 0.0)
    z, _, _ = ctrl.gauss_newton.solve(np.array([0.28132, 2600.287, 0.0927, 0.0868]), p,
                                      ctrl.bounds.lo, ctrl.bounds.hi)
    return z[0], p


def test_a_later_spring_crossing_meets_the_old_residual_but_not_the_physical_stance(lsc_exact):
    z, p = _late_crossing(lsc_exact)
    ev = lsc_exact.gauss_newton.evaluate(z, p, lsc_exact.bounds.lo, lsc_exact.bounds.hi)
    # the target, bottom and liftoff rows all vanish: the old problem called this ok
    assert ev["rnorm"][0, 0] < 1e-9 and z[2] > 0.08
    # the exact simulator flies the control elsewhere (the spring pulls on the ground)
    u = Control.from_array(ev["u"][0])
    assert _miss(A, u, T) > 0.05
    # the physical-stance rows say why: the compression outlasts half an oscillation and the
    # radial speed changes sign in it
    assert z[2] * np.sqrt(z[1] / Params().m) > SUBPHASE_LIMIT
    sol = lsc_exact.judge.judge_at(z, p, FLAT, 0, "gauss_newton")
    assert sol.status == "failed" and sol.violates and "radial speed" in sol.message


def test_the_exact_controller_started_on_a_later_crossing_finds_the_first(lsc_exact, monkeypatch):
    """Started on the late crossing (as a warm start from another target could), the answer
    is the SLIP's own stance: confirmed by the exact simulator to 1e-9 even with the
    controller's own verification switched off (the problem's constraints alone decide)."""
    z, _ = _late_crossing(lsc_exact)
    monkeypatch.setattr(Deadbeat, "_exact_miss", lambda *a: 0.0)
    res = lsc_exact.make_step(A, T, guess=z)
    assert res.status == "ok"
    assert _miss(A, res.control, T) <= 1e-9
    assert res.control.k_c < 1000  # the first crossing's spring, not the stiff one


def test_an_ok_the_map_does_not_confirm_is_not_ok(monkeypatch):
    """A map controller's ok passes the map's own forward step of the full control; one that
    fails it is solved cold and then reported failed."""
    ctrl = controller("LSC", "momentum_vs")
    assert ctrl.make_step(A, T).status == "ok"
    calls = []
    monkeypatch.setattr(Deadbeat, "_miss", lambda self, *a: calls.append(a) or 1e-3)
    res = ctrl.make_step(A, T)
    assert res.status == "failed" and "forward step" in res.message and len(calls) == 2


# --- 2. false infeasible -----------------------------------------------------------------------

# exact-made LLC targets with soft springs that the exact controller called infeasible
# ("the mode cannot reach the target", residual 2e-9: an absolute gradient test passed at a
# point that was not a minimum); the known controls reach them
SOFT = [(Apex(0.0, 1.278211998388075, 2.6459767935421548), None,
         Control(0.4160342922070202, 0.9941826302454984, 0.894407941422489, 104.68235247715207,
                 104.68235247715207)),
        (Apex(0.2247444449898106, 1.4622655787384304, 2.2906519009772968), "steps",
         Control(0.27678381873410485, 0.9761685713478059, 0.9944644050148095, 167.1899786967017,
                 167.1899786967017))]


@pytest.mark.parametrize("apex,terrain,u", SOFT)
def test_soft_spring_targets_are_reached_not_infeasible(apex, terrain, u):
    target = step(apex, u, Params(), terrain).apex
    res = controller("LLC", "exact").make_step(apex, target, k=u.k_c, terrain=terrain)
    assert res.status == "ok", res.message
    assert _miss(apex, res.control, target, terrain) <= 1e-7


def test_infeasible_needs_a_certificate():
    """A far target (9 m in one hop): Gauss-Newton stopped after 2 iterations is short of the
    least-squares minimum and is failed, not infeasible (a held bound alone is no reason); the
    default answer is infeasible with a certificate that holds: IPOPT's KKT conditions with
    the bound's multiplier of the outward sign, and no allowed control on a fine grid of the
    box comes closer (tests/test_deadbeat.py)."""
    ctrl = controller("LSC", "momentum_vs")
    far = Apex(9.0, 1.3, 2.5)
    p = ctrl._p(A, far, 0.0, 0.0)
    z0 = ctrl.starts.best(p, [], 1, FLAT)[0]
    z, _, _ = ctrl.gauss_newton.solve(z0, p, ctrl.bounds.lo, ctrl.bounds.hi, max_iter=2)
    short = ctrl.judge.judge_at(z[0], p, FLAT, 2, "gauss_newton")
    assert short.status == "failed" and "stopped short" in short.message
    res = ctrl.make_step(A, far)
    assert res.status == "infeasible" and "bounds" in res.message
    sol = ctrl.solvers["ipopt"].polish(Task(p, FLAT), z[0])
    z_i, _, _, lam = ctrl.nlp.solve("ipopt", z[0], p, ctrl.bounds.lo, ctrl.bounds.hi)
    assert ctrl.nlp.certify(z_i, p, ctrl.bounds.lo, ctrl.bounds.hi, lam) == (True, True)
    # the wrong sign on the held bound's multiplier breaks the certificate
    bad = dict(lam, lam_x=-lam["lam_x"])
    assert ctrl.nlp.certify(z_i, p, ctrl.bounds.lo, ctrl.bounds.hi, bad)[0] is False
    assert sol.status == "infeasible" and abs(sol.residual - res.residual) <= 1e-9 * res.residual


# --- 3. history-free answers -----------------------------------------------------------------


def test_error_lines_and_order_change_no_answer():
    """The same requests with error lines between them, and shuffled, give the same statuses
    and the same controls to 1e-8 relative (the free mode, whose least effort can have several
    minima, excepted): the controllers keep no state but warm starts, which are a speed-up
    only."""
    rng = np.random.default_rng(4)
    lines: list[str] = []
    while len(lines) < 24:
        i = len(lines)
        mode = ("LLC", "LSC", "TPSC")[i % 3]
        a = Apex(0.0, float(rng.uniform(1.1, 1.4)), float(rng.uniform(1.5, 4.0)))
        k = float(rng.uniform(300, 1500))
        legs = (float(rng.uniform(0.88, 0.97)), float(rng.uniform(0.88, 0.97))) if mode == "LLC" else (
            (1.0, float(rng.uniform(0.88, 0.99))) if mode == "LSC" else (1.0, 1.0))
        u = Control(float(rng.uniform(0.1, 0.4)), *legs, k, k * float(rng.uniform(0.8, 1.25))
                    if mode == "TPSC" else k)
        t = map_step("momentum_vs", a, u, clearance=0.0).apex
        if t is None:  # the map leaves its domain: not a target
            continue
        if i % 7 == 3:
            t = Apex(t.x + 3.0, t.y, t.vx)
        line = {"mode": mode, "apex": a.as_dict(), "target": t.as_dict()}
        if mode == "LLC":
            line["k"] = k
        lines.append(json.dumps(line))

    def answers(texts):
        out = io.StringIO()
        run_lines(texts, out, DEADBEAT)
        return [json.loads(s) for s in out.getvalue().splitlines()]

    plain = answers(lines)
    noisy_in = []
    for i, line in enumerate(lines):
        noisy_in += [line] + (['{"mode": "LSC"}', "not json"] if i % 4 == 1 else [])
    noisy = [o for o in answers(noisy_in) if o["status"] != "error"]
    order = rng.permutation(len(lines))
    shuffled = dict(zip(order, answers([lines[i] for i in order]), strict=True))
    for i, a in enumerate(plain):
        for b in (noisy[i], shuffled[i]):
            assert a["status"] == b["status"], (i, a, b)
            if a["control"] is not None:
                np.testing.assert_allclose(list(b["control"].values()), list(a["control"].values()),
                                           rtol=1e-8, atol=1e-10)
    assert {a["status"] for a in plain} >= {"ok", "infeasible"}


# --- 4. closest, not ok --------------------------------------------------------------------------


def test_a_least_squares_minimum_is_closest_and_its_prediction_misses():
    """gravity_vs does not keep LSC's energy balance: its best control is a least-squares
    minimum, reported closest with a residual the map's own step confirms (not ok, which
    promises the target is reached in the model)."""
    u = Control(0.28, 1.0, 0.96, 450.0, 450.0)
    target = step(A, u).apex  # the exact SLIP's apex: the map cannot reach it exactly
    res = controller("LSC", "gravity_vs").make_step(A, target)
    assert res.status == "closest" and not res.ok and "least-squares" in res.message
    pred = map_step("gravity_vs", A, res.control).apex
    w = np.array([1.0, 1.0, 1 / np.sqrt(9.81)])
    miss = float(np.linalg.norm((np.array(pred.as_list()) - target.as_list()) * w))
    assert miss == pytest.approx(res.residual, rel=1e-9) and miss > 1e-4
    # the statuses are ordered as the C driver's codes
    assert STATUSES == ("ok", "closest", "infeasible", "failed")
    assert [RANK[s] for s in STATUSES] == [0, 1, 2, 3]


# --- the settings: one frozen value per controller ----------------------------------------------


def test_equal_settings_are_one_controller():
    """Settings written differently but equal (bounds as a dictionary or as Bounds, "k" for
    both stiffnesses) compare and hash alike, so the JSON-lines service builds one controller
    for them (the one cache, `control.controllers`); a different margin is another controller; bad
    settings are refused by name."""
    from dataclasses import replace

    from slipopt.control.bounds import Bounds
    from slipopt.control.controllers import _BUILT
    from slipopt.control.settings import Settings

    a = Settings("LSC", "momentum_vs", Params(), {"k": [200, 2000]})
    b = Settings("LSC", "momentum_vs", Params(), Bounds.from_dict({"k_c": [200.0, 2000.0],
                                                                   "k_d": [200.0, 2000.0]}))
    assert a == b and hash(a) == hash(b) and a != replace(a, margin=0.03)
    ctrl = Deadbeat.from_settings(a)
    assert ctrl.settings == a and ctrl.bounds == b.bounds
    with pytest.raises(ValueError, match="solver"):
        Settings(solver="newton")
    with pytest.raises(ValueError, match="max_candidates"):
        Settings(max_candidates=0)
    before = len(_BUILT)
    lines = [json.dumps({"mode": "LSC", "apex": A.as_dict(), "target": T.as_dict(), "bounds": bd})
             for bd in ({"k": [200, 2000]}, {"k_c": [200, 2000], "k_d": [200.0, 2000.0]})]
    out = io.StringIO()
    run_lines(lines, out, DEADBEAT)
    assert [json.loads(s)["status"] for s in out.getvalue().splitlines()] == ["ok", "ok"]
    assert len(_BUILT) == before + 1


@pytest.mark.parametrize("apex,far", [
    (Apex(0.0, 1.156434670672875, 2.689114324435825), Apex(6.566297654380595, 1.1481173364268764, 2.214022907555371)),
    (Apex(0.0, 1.257935448671095, 2.231764612086007), Apex(5.7883678085335655, 1.3423135149855556, 0.3829705131824488)),
])
def test_an_unreachable_exact_target_offers_no_control_outside_u(apex, far):
    """Unreachable TPSC targets (5 m further than reachable ones, from the campaign): the best
    the exact controller finds leaves the model's domain with k_d far outside its bounds (once
    -1.9e5 N/m, and the step raised instead of answering); the answer refuses it: not ok, and
    no control, or one within U."""
    ctrl = controller("TPSC", "exact")
    res = ctrl.make_step(apex, far)
    assert res.status in ("infeasible", "failed")
    if res.control is None:
        assert res.message.startswith("no allowed control found")
    else:
        u = np.array(res.control.as_list())
        assert np.all(u >= ctrl.bounds.lo - 1e-9) and np.all(u <= ctrl.bounds.hi + 1e-9)


def test_a_foothold_whose_best_starts_fail_is_searched_further():
    """A TPSC target momentum_vs makes on the stairs from a known control (the toe on
    segment 2): the three best starts of that segment all left the map's domain, and the
    answer was infeasible, certified on the wrong segment (1). Now the rest of the grid is
    tried when the best starts fail, and an infeasible answer needs every foothold certified."""
    a = Apex(3.270149243316202, 1.1511210526909221, 2.7480804515425596)
    u = Control(0.3256259666554001, 1.0, 1.0, 1298.884279628499, 1775.6196848234727)
    r = map_step("momentum_vs", a, u, Params(), "stairs")
    res = controller("TPSC", "momentum_vs").make_step(a, r.apex, terrain="stairs")
    assert res.status == "ok" and res.segment == 2 and res.residual <= 1e-9


# --- 5. guards fired: each test builds the case its guard exists for ----------------------------

_TOE_ANYWHERE = np.array([-1e9, 1e9])


def _cold_in_c(ctrl: Deadbeat, apex: Apex, target: Apex):
    """The compiled driver's own cold solve and status (``slipopt_db_solve``: what the generated
    exact controller answers), with the exact simulator's miss of its control [m, m/s]."""
    from slipopt.exact.batch import step_batch

    p = ctrl._p(apex, target, 0.0, 0.0)
    z, info, ev = ctrl.gauss_newton.solve_cold(p, _TOE_ANYWHERE, ctrl.bounds.lo, ctrl.bounds.hi, ctrl.consistent)
    flown = step_batch(np.array([apex.as_list()]), ev["u"], ctrl.params)
    miss = float(np.max(np.abs(flown.apex.ravel() - np.array(target.as_list()))))  # the one row
    return STATUSES[info["status"]], ev, miss


def test_the_c_driver_flies_an_exact_ok_and_refuses_one_its_discretisation_gets_wrong():
    """Three RK8 steps a subphase for a 0.49 s stance of a 60 N/m spring: the driver solves its
    discretised problem to its tolerance, and the control it found lands 0.7 um off the target
    on the exact simulator, beyond EXACT_VERIFY: not an ok, in C (``db_verified``) and in the
    Python controller."""
    from slipopt.control.judge import TOL
    from slipopt.control.settings import EXACT_VERIFY

    soft = {"k_c": [20.0, 3000.0], "k_d": [20.0, 3000.0]}
    ctrl = Deadbeat("LSC", "exact", exact_steps=3, bounds=soft)
    apex = Apex(0.0, 1.6, 0.5)
    target = step(apex, Control(0.1, 1.0, 0.97, 60.0, 60.0)).apex
    status, ev, miss = _cold_in_c(ctrl, apex, target)
    # its own problem is solved: the residual (target, bottom and lift-off rows) within TOL
    assert float(ev["rnorm"][0, 0]) <= TOL
    # and the exact step of its control misses: the discretisation, not the solve
    assert miss > 3 * EXACT_VERIFY
    assert status != "ok"
    assert ctrl.make_step(apex, target).status != "ok"
    # with the default 16 steps the same target is an ok that the simulator confirms
    fine = Deadbeat("LSC", "exact", bounds=soft)
    status, _, miss = _cold_in_c(fine, apex, target)
    assert status == "ok" and miss <= EXACT_VERIFY


def test_a_least_squares_point_that_misses_the_stance_events_is_not_infeasible():
    """Two RK8 steps a subphase do not keep the stance's energy, so the energy-keeping LSC
    turns into least squares on the exact problem: Gauss-Newton stops at a stationary point
    whose bottom and lift-off rows are off by 3e-9 (no stance of the SLIP) short of a target
    that a known control inside U reaches. Judged as a least-squares minimum it would be an
    infeasible claim, and false: failed, in C and in Python."""
    from slipopt.control.judge import STATIONARY, TOL

    ctrl = Deadbeat("LSC", "exact", exact_steps=2, solver="gauss_newton")
    apex = Apex(0.0, 1.2, 2.0)
    target = step(apex, Control(0.2, 1.0, 0.97, 150.0, 150.0)).apex
    status, ev, _ = _cold_in_c(ctrl, apex, target)
    p = ctrl._p(apex, target, 0.0, 0.0)
    full = ctrl.gauss_newton.evaluate(ctrl.gn_solver.cold(Task(p, FLAT)).z, p, ctrl.bounds.lo, ctrl.bounds.hi)
    rnorm, target_rnorm = float(full["rnorm"][0, 0]), float(full["target_rnorm"][0, 0])
    # the case: a stationary point, no bound held, the events missed by more than TOL
    assert float(full["stationarity"][0, 0]) <= STATIONARY and float(full["n_held"][0, 0]) == 0
    assert np.sqrt(rnorm**2 - target_rnorm**2) > TOL
    assert status == "failed"
    res = ctrl.make_step(apex, target)
    assert res.status == "failed" and "bottom and liftoff" in res.message


def _hole_under(x: float) -> list[dict]:
    """Flat ground with a 0.2 m hole centred at ``x``: footholds at one height on either side."""
    return [{"x0": -2.0, "x1": x - 0.1, "height": 0.0},
            {"x0": x - 0.1, "x1": x + 0.1, "height": 0.0, "foothold": False},
            {"x0": x + 0.1, "x1": 6.0, "height": 0.0}]


def test_a_warm_start_carried_onto_another_foothold_gives_the_cold_answer():
    """The flat-ground answer's controls, carried as the guess onto ground with a hole where
    that answer's toe lands: polished on either foothold's problem the guess flows back to its
    own root, a toe in the hole, which reaches the target. Every answer is checked against its
    foothold's segment (``judge``, and ``db_decide`` in C), so the guess changes nothing: the
    warm answer is the cold one, its toe on the segment it names, and the compiled driver
    offers no ok with the toe off its candidate."""
    from slipopt.control.modes import get_mode

    ctrl = controller("LSC", "momentum_vs")
    flat = ctrl.make_step(A, T)
    assert flat.status == "ok"
    hole_at = step(A, flat.control).x_toe
    ground = _hole_under(hole_at)
    p = ctrl._p(A, T, 0.0, 0.0)
    guess = np.asarray(get_mode("LSC").free_of(flat.control.as_dict(), p)).ravel()
    cold = ctrl.make_step(A, T, terrain=ground)
    warm = ctrl.make_step(A, T, terrain=ground, guess=guess)
    assert (warm.status, warm.segment) == (cold.status, cold.segment)
    assert warm.segment != 1 and warm.control is not None and cold.control is not None
    assert np.allclose(warm.control.as_list(), cold.control.as_list(), rtol=1e-8, atol=1e-10)
    seg = Terrain.load(ground).segments[warm.segment]
    assert seg.x0 <= step(A, warm.control, Params(), ground).x_toe < seg.x1
    # the C driver on the near foothold's problem (the toe short of the hole, with the margin)
    left = (-2.0 + ctrl.margin, hole_at - 0.1 - ctrl.margin)
    z, info, ev = ctrl.gauss_newton.solve_cold(p, np.array(left), ctrl.bounds.lo, ctrl.bounds.hi, ctrl.consistent)
    x_toe = float(ev["x_toe"][0, 0])
    assert STATUSES[info["status"]] != "ok" or left[0] <= x_toe <= left[1]


def _far_minimum():
    """The certified least-squares minimum of a far LSC target on momentum_vs (4 m in one hop:
    infeasible, a bound held) by Gauss-Newton alone, with its parameters and evaluation."""
    ctrl = controller("LSC", "momentum_vs")
    p = ctrl._p(A, Apex(4.0, 1.3, 2.5), 0.0, 0.0)
    sol = ctrl.solvers["gauss_newton"].solve(Task(p, FLAT), [])
    assert sol.status == "infeasible"  # certified by Gauss-Newton's stationarity
    return ctrl, p, sol


def test_a_point_short_of_stationary_is_not_a_certified_minimum():
    """STATIONARY (1e-6, the largest cosine between the residual and a free control's column of
    the Jacobian) is the certificate of a least-squares minimum: a point moved off the far
    target's minimum along the free angle until its stationarity is 1e-4 (100 times the limit,
    still a residual within 1e-6 of the minimum's) is failed, not infeasible."""
    from slipopt.control.judge import STATIONARY

    ctrl, p, sol = _far_minimum()
    gn, lo, hi = ctrl.gauss_newton, ctrl.bounds.lo, ctrl.bounds.hi
    held = np.isclose(sol.z, ctrl.starts.box(p)[0]) | np.isclose(sol.z, ctrl.starts.box(p)[1])
    free = int(np.flatnonzero(~held)[0])

    def stationarity(d):
        z = sol.z.copy()
        z[free] += d
        return float(gn.evaluate(z, p, lo, hi)["stationarity"][0, 0]), z

    lo_d, hi_d = 0.0, 1e-2  # bisect on the step for a stationarity of 1e-4
    assert stationarity(hi_d)[0] > 1e-4
    for _ in range(60):
        mid = (lo_d + hi_d) / 2
        lo_d, hi_d = (mid, hi_d) if stationarity(mid)[0] < 1e-4 else (lo_d, mid)
    s, z = stationarity(hi_d)
    assert 50 * STATIONARY < s < 200 * STATIONARY
    short = ctrl.judge.judge_at(z, p, FLAT, 0, "gauss_newton")
    assert short.status == "failed" and "stopped short" in short.message
    assert abs(short.residual - sol.residual) <= 1e-6 * sol.residual


def test_a_minimum_with_the_toe_on_its_segment_edge_needs_multipliers():
    """The far target's certified minimum, judged for a foothold whose toe interval ends exactly
    where its toe lands: the toe's constraint is active, and Gauss-Newton's stationarity (which
    knows only the box) certifies nothing about it: failed until the NLP's multipliers say
    whether the edge holds the solution."""
    ctrl, p, sol = _far_minimum()
    x_toe = float(sol.ev["x_toe"][0, 0])
    edge = Candidate(0, 0.0, (x_toe - 1.0, x_toe))
    judged = ctrl.judge.judge_at(sol.z, p, edge, 0, "gauss_newton")
    assert judged.status == "failed" and "no multipliers certify" in judged.message
    # the same point with the edge a millimetre further is the box's certified minimum again
    assert ctrl.judge.judge_at(sol.z, p, Candidate(0, 0.0, (x_toe - 1.0, x_toe + 1e-3)), 0,
                               "gauss_newton").status == "infeasible"


def test_every_candidate_keeps_the_margin_from_both_ends_of_its_segment():
    """A foothold candidate's toe interval is its segment less the margin at both ends
    (``Deadbeat(margin=...)``), wherever the step starts."""
    from slipopt.control.bounds import Bounds
    from slipopt.control.candidates import foothold_candidates

    terrain, seen = Terrain.load("stairs"), 0
    for x in (0.3, 1.8, 3.2, 4.6, 6.0):
        apex = Apex(x, terrain.height_at(x) + 1.2, 3.0)
        for c in foothold_candidates(apex, terrain, Bounds.default(Params()), Params(), 0.05, 4):
            s = terrain.segments[c.segment]
            assert c.toe == pytest.approx((s.x0 + 0.05, s.x1 - 0.05), abs=1e-12)
            seen += 1
    assert seen >= 8  # several footholds from every start


def test_a_toe_that_lands_past_its_candidate_is_a_blocked_flight():
    """``flight_blocked``: the exact descent (``find_foothold``, independent of the solve) must
    land the toe on the candidate's own segment, whether the toe lands beyond it or short."""
    from slipopt.control.candidates import flight_blocked
    from slipopt.dynamics.footholds import find_foothold
    from slipopt.layouts import BODY
    from slipopt.results import Status

    terrain, u = Terrain.load("stairs"), Control(0.3, 1.0, 1.0, 500.0, 500.0)
    apex = next(a for x in np.linspace(1.0, 3.0, 41)
                if (fh := find_foothold(a := Apex(float(x), 1.3, 3.0), u, Params(), terrain)).status is Status.OK
                and fh.segment == 1)
    no_ascent = np.full(BODY.size, np.nan)  # only the descent is asked about
    row = np.array(u.as_list())
    assert flight_blocked(apex, row, no_ascent, terrain, Candidate(1, 0.1), Params()) == ""
    for other in (0, 2):
        why = flight_blocked(apex, row, no_ascent, terrain, Candidate(other, terrain.segments[other].height), Params())
        assert why == f"the toe lands on segment 1, not {other}"


def test_a_returned_control_is_inside_u_whatever_the_solver_left(monkeypatch):
    """The guard after the solve: an answer whose control lies outside ``U`` (here the solver's
    ok answer moved 0.5 % past the touchdown angle's bound) offers no control."""
    from slipopt.layouts import CONTROL

    ctrl = Deadbeat("LSC", "momentum_vs")
    real = ctrl.strategy.solve_at

    def outside(p, c, guess, fallback=True):
        sol = real(p, c, guess, fallback)
        u = sol.ev["u"].copy()
        u[0, CONTROL.theta_td] = ctrl.bounds.hi[CONTROL.theta_td] * 1.005
        sol.ev = dict(sol.ev, u=u)
        return sol

    assert ctrl.make_step(A, T).status == "ok"
    monkeypatch.setattr(ctrl.strategy, "solve_at", outside)
    res = ctrl.make_step(A, T)
    assert res.status == "failed" and res.control is None and "no allowed control" in res.message


def test_infeasible_is_a_claim_about_every_foothold(monkeypatch):
    """A far target from between two footholds: both solves are infeasible. When one foothold's
    solve fails instead, nothing is certified about that foothold, so the answer is failed and
    names it (not the other foothold's infeasible)."""
    from slipopt.control.judge import Solution

    terrain, apex, far = Terrain.load("stairs"), Apex(1.0, 1.3, 3.0), Apex(12.0, 1.6, 2.5)
    ctrl = Deadbeat("LSC", "momentum_vs")
    segments = {c.segment for c in ctrl._candidates(apex, terrain)}
    assert {0, 1} <= segments
    assert ctrl.make_step(apex, far, terrain=terrain).status == "infeasible"
    real = ctrl.strategy.solve_at

    def fails_on_1(p, c, guess, fallback=True):
        sol = real(p, c, guess, fallback)
        if c.segment != 1:
            return sol
        return Solution("failed", sol.z, sol.ev, sol.iterations, sol.solver, "a solve that failed")

    monkeypatch.setattr(ctrl.strategy, "solve_at", fails_on_1)
    res = ctrl.make_step(apex, far, terrain=terrain)
    assert res.status == "failed" and "segment 1 failed (a solve that failed)" in res.message
