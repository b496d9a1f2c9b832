"""``split_vs``, the closed-form map over the whole control box, and the maps' error estimates,
against the exact simulator on the steps of ``table_u_quick`` (apex 0.9-2 m, speed 0.5-6 m/s,
touchdown angle -0.1-0.6 rad, ``k_c`` log-uniform over [100, 3000] N/m, ``k_d / k_c`` within
e^0.4, legs 0.8-1.0 m; steps whose exact next apex is below 1 m dropped)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from helpers import controller
from slipopt import Apex, step, step_batch
from slipopt.accuracy.run import study_inputs
from slipopt.accuracy.study import load_study
from slipopt.layouts import APEX, CONTROL, EVENT
from slipopt.maps import MAPS, apex_map_batch, map_step
from slipopt.maps.functions import functions_of
from slipopt.maps.momentum import MomentumVS
from slipopt.maps.split import SplitVS
from slipopt.quantities import Control, Params
from slipopt.studies.tracking import Scenario, track
from slipopt.symbolic import mapped

ROOT = Path(__file__).resolve().parents[1]
XY = [APEX.x, APEX.y]


def _box(single: bool):
    study = load_study(ROOT / "problems/studies/table_u_quick.toml")
    A, U, runnable = study_inputs(study)
    A, U = A[runnable], U[runnable]
    if single:  # one stiffness, for the single-stiffness maps
        U[:, CONTROL.k_d] = U[:, CONTROL.k_c]
    ex = step_batch(A, U, study.params)
    ok = (ex.status == 0) & (ex.apex[:, APEX.y] >= study.min_apex_height)
    A, U, truth = A[ok], U[ok], ex.apex[ok]
    return dict(A=A, U=U, truth=truth, comp=1 - ex.bottom[ok][:, EVENT.r],
                dist=np.linalg.norm((truth - A)[:, XY], axis=1))


@pytest.fixture(scope="module")
def box():
    """The exact steps of ``table_u_quick``: apexes, controls, exact next apexes, compression,
    and each step's length (PE_ap's denominator)."""
    return _box(False)


@pytest.fixture(scope="module")
def box_single():
    """The same draws with ``k_d = k_c``."""
    return _box(True)


def _pe(apex, box):
    """PE_ap of predicted apexes [%]: position error over the exact step's length."""
    return 100 * np.linalg.norm((apex - box["truth"])[:, XY], axis=1) / box["dist"]


def test_split_vs_meets_the_control_box_goals_against_the_exact_simulator(box):
    mb = apex_map_batch("split_vs", box["A"], box["U"])
    assert len(box["A"]) > 2000
    assert mb.valid.all()  # every step the exact simulator completes
    pe = _pe(mb.apex, box)
    err = np.abs(mb.apex - box["truth"])
    # the goals: mean PE_ap <= 0.05 %, max <= 1 %, p99 height <= 1 cm and speed <=
    # 2 cm/s. Measured here: 0.0017 %, 0.26 %, 0.34 mm, 0.88 mm/s. The max is held to the
    # goal itself (one draw's worst step); the others to a tenth of theirs, which momentum_vs
    # fails by far (0.27 %, 67 %, 6.6 cm, 12 cm/s)
    assert pe.mean() < 0.005
    assert pe.max() < 1.0
    assert np.percentile(err[:, APEX.y], 99) < 1e-3
    assert np.percentile(err[:, APEX.vx], 99) < 2e-3
    mv = _pe(apex_map_batch("momentum_vs", box["A"], box["U"]).apex, box)
    assert mv.mean() > 20 * pe.mean() and mv.max() > 5


@pytest.mark.parametrize("band", ["soft", "stiff", "deep", "two_phase", "unequal_legs"])
def test_split_vs_holds_in_every_corner_of_the_box(box, band):
    U, k = box["U"], box["U"][:, CONTROL.k_c]
    mask = {"soft": k < 250, "stiff": k > 1500, "deep": box["comp"] > 0.4,
            "two_phase": np.abs(np.log(U[:, CONTROL.k_d] / k)) > 0.3,
            "unequal_legs": np.abs(U[:, CONTROL.r_td] - U[:, CONTROL.r_lo]) > 0.12}[band]
    assert mask.sum() > 50
    pe = _pe(apex_map_batch("split_vs", box["A"][mask], U[mask]).apex, {
        key: v[mask] for key, v in box.items()})
    # the goal's 1 % max in each band (measured: at most 0.26 %, soft and unequal legs; mean at
    # most 0.012 %, deep compressions)
    assert pe.max() < 1.0
    assert pe.mean() < 0.03


def test_the_single_arc_error_is_second_order_in_the_subphase(box):
    # the claim behind split_vs: cutting each subphase into n refitted arcs divides the error
    # by n^2 (measured over table_u: ratios 3.98 and 2.20 for n = 1 -> 2 -> 3, against 4 and
    # 2.25); Richardson's weights rest on it
    f = {}
    for n in (1, 2, 3):
        cls = type(f"MomentumVS{n}", (MomentumVS,), {"pieces": n, "nodes": 1, "first_nodes": 1,
                                                     "key": lambda self, n=n: ("momentum_vs_pieces", n)})
        F = functions_of(cls()).apex_map
        A, U = box["A"], box["U"]
        out = mapped(F, len(A))(A.T, U.T, 0.0, 1.0, 1.0, 9.81, 0.0)
        f[n] = _pe(np.array(out[0]).T, box).mean()
    assert 3.2 < f[1] / f[2] < 4.8
    assert 1.8 < f[2] / f[3] < 2.7


def test_split_with_one_piece_is_the_momentum_map(box):
    # the pieces are momentum_vs's own two-pass arcs: one piece each is momentum_vs, exactly
    cls = type("MomentumVS1", (MomentumVS,), {"pieces": 1, "key": lambda self: ("mvs_one",)})
    A, U = box["A"][:200], box["U"][:200]
    out = mapped(functions_of(cls()).apex_map, len(A))(A.T, U.T, 0.0, 1.0, 1.0, 9.81, 0.0)
    ref = apex_map_batch("momentum_vs", A, U, compile=False).apex
    assert np.abs(np.array(out[0]).T - ref).max() < 1e-12


def test_split_vs_levels_are_checked():
    with pytest.raises(ValueError, match="levels"):
        SplitVS((3, 2))
    assert SplitVS().error_chain()[0].levels == (1, 2)
    assert SplitVS((1, 2)).error_chain() == []


@pytest.mark.parametrize("name", list(MAPS))
def test_no_step_off_by_more_than_1_percent_is_trusted(box, box_single, name):
    # the validity flag's misses, counted: a step whose PE_ap exceeds 1 % must not be trusted.
    # Measured on table_u (61,720 steps): no misses for any map; trusted: split_vs 99.96 %,
    # momentum_vs 93.4 %, gravity_vs 23.6 %. Single-stiffness maps on the same draws with
    # k_d = k_c (no misses either; split trusted on 99.9 %, momentum 93 %)
    if not MAPS[name].two_phase:
        box = box_single
    opts = {"iterations": 10} if name in ("iterative_vs", "schwind") else {}
    mb = apex_map_batch(name, box["A"], box["U"], error=True, **opts)
    pe = _pe(mb.apex, box)
    assert mb.trusted is not None
    bad = mb.valid & (pe > 1)
    assert int((bad & mb.trusted).sum()) == 0
    # and it is no blanket refusal: most good steps are trusted by the good maps
    good = mb.valid & (pe < 0.5)
    if name in ("split", "split_vs", "momentum", "momentum_vs", "near_exact"):
        assert mb.trusted[good].mean() > 0.95
    # the estimate is an upper bound in the median (not merely a flag)
    err = np.linalg.norm((mb.apex - box["truth"])[:, XY], axis=1)
    if name != "near_exact":  # its errors are the ground truth's own
        assert np.nanmedian(mb.error_position[mb.valid] / err[mb.valid]) > 0.9


def test_the_error_estimate_matches_finite_evaluations():
    # the estimate is the disagreement along the chain: momentum_vs's is |M - S23| + |S23 - S12|
    a, u = Apex(0.0, 1.3, 3.0), Control(0.35, 0.9, 0.85, 180.0, 220.0)
    mb = apex_map_batch("momentum_vs", [a.as_list()], [u.as_list()], error=True)
    m = np.array(map_step("momentum_vs", a, u, clearance=0.0).apex.as_list())
    s23 = np.array(map_step("split_vs", a, u, clearance=0.0).apex.as_list())
    chain = SplitVS().error_chain()[0]
    F = functions_of(chain).apex_map
    s12 = np.array(F(a.as_list(), u.as_list(), 0.0, 1.0, 1.0, 9.81, 0.0)[0]).ravel()
    want = np.linalg.norm((m - s23)[XY]) + np.linalg.norm((s23 - s12)[XY])
    assert mb.error_position[0] == pytest.approx(want, rel=1e-9)
    exact = np.array(step(a, u).apex.as_list())
    assert mb.error_position[0] >= np.linalg.norm((m - exact)[XY])


def test_a_bad_tolerance_is_refused():
    with pytest.raises(ValueError, match="tolerance"):
        apex_map_batch("split_vs", [[0, 1.2, 2.0]], [[0.2, 1, 1, 500, 500]], error=True, tolerance=2)


def test_soft_leg_tracking_on_split_vs_is_a_hundred_times_closer():
    # the soft scenario's first four targets (k = 150 N/m, compressions 31-33 %), each step
    # flown by the reference simulator: LSC on momentum_vs misses them by up to 3.1 mm and
    # 11 mm/s, on split_vs by 16 um and 50 um/s (measured; docs/deadbeat.md has all eight)
    sc = Scenario.load("soft")
    sc = replace(sc, targets=sc.targets[:4], controls=sc.controls[:4])
    worst = {}
    for model in ("momentum_vs", "split_vs"):
        run = track(sc, "LSC", model)
        assert all(s.result.status == "ok" and s.achieved is not None for s in run.steps)
        worst[model] = max(abs(s.achieved.vx - s.target.vx) + abs(s.achieved.x - s.target.x)
                           for s in run.steps)
    assert worst["split_vs"] < 3e-4
    assert worst["momentum_vs"] > 30 * worst["split_vs"]


def test_split_vs_is_energy_consistent_with_unequal_legs():
    # k_d != k_c and r_td != r_lo: the next apex energy is the last one's plus the spring
    # energies of eqs. 5.3 and 3.14, exactly for an energy-consistent map
    p = Params()
    a, u = Apex(0.0, 1.5, 2.0), Control(0.2, 0.85, 0.95, 200.0, 260.0)
    r = map_step("split_vs", a, u, clearance=0.0)
    r_b = r.bottom.r
    e0 = p.m * a.vx**2 / 2 + p.m * p.g * a.y
    e1 = p.m * r.apex.vx**2 / 2 + p.m * p.g * r.apex.y
    gain = (u.k_c * (p.l0 - u.r_td) ** 2 - u.k_d * (p.l0 - u.r_lo) ** 2) / 2 \
        + (u.k_d - u.k_c) * (p.l0 - r_b) ** 2 / 2
    assert e1 == pytest.approx(e0 + gain, abs=1e-9)


def test_a_controller_can_refuse_a_step_its_map_cannot_predict():
    # the estimate of a solved step bounds the distance between the map's predicted apex and
    # the exact simulator's under the same control (soft leg: momentum_vs is off by millimetres)

    sc = Scenario.load("soft")
    for model in ("momentum_vs", "split_vs"):
        ctrl = controller("LSC", model)
        res = ctrl.make_step(sc.start, sc.targets[0])
        assert res.status == "ok"
        est = ctrl.map_error(sc.start, res)
        exact = np.array(step(sc.start, res.control).apex.as_list())
        miss = np.linalg.norm((np.array(res.predicted.as_list()) - exact)[XY])
        assert est.error_position[0] >= miss
        assert est.error_position[0] < 20 * miss  # and not vacuous: measured 1.0-8x
        assert bool(est.trusted[0])
    from slipopt.control.deadbeat import DeadbeatResult

    with pytest.raises(ValueError, match="without a control"):
        ctrl.map_error(sc.start, DeadbeatResult("failed", None, None, float("inf")))


def test_a_json_step_on_a_map_reports_its_error_estimate():
    from slipopt.jsonl.step_service import handle

    req = {"model": "momentum_vs", "apex": {"x": 0, "y": 1.3, "vx": 1.5}, "error": True,
           "control": {"theta_td": 0.19, "r_td": 0.9, "r_lo": 1.0, "k_c": 150, "k_d": 150}}
    out = handle(req)
    a = out["apex"]
    exact = step(Apex(0.0, 1.3, 1.5), Control(0.19, 0.9, 1.0, 150.0, 150.0)).apex
    miss = np.hypot(a["x"] - exact.x, a["y"] - exact.y)
    # measured: estimate 5.9e-4 m against a true error of 3.4e-4 m
    assert miss <= out["error"]["position"] < 10 * miss
    assert out["error"]["trusted"] is True
    assert "error" not in handle({k: v for k, v in req.items() if k != "error"})
    with pytest.raises(ValueError, match="true or false"):
        handle(dict(req, error=1))
    with pytest.raises(ValueError, match="unknown field"):
        handle(dict(req, model="exact"))
