"""Analytic stance maps against the exact simulator, finite differences and their own algebra."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import apex_energy, random_steps
from slipopt import Apex, Control, Params, neutral_angle, neutral_angle_batch, step, step_batch
from slipopt.accuracy.metrics import pe_ap, pe_lov
from slipopt.layouts import APEX, BODY, CONTROL, EVENT, VELOCITY
from slipopt.maps import MAPS, apex_map_batch, functions, map_step
from slipopt.maps.catalog import get_map
from slipopt.maps.common import Guard, _linearised
from slipopt.results import Status
from slipopt.symbolic import evaluate

ALL = [(n, {"iterations": 10} if n in ("schwind", "iterative_vs") else {}) for n in MAPS]
P = dict(m=1.0, l0=1.0, g=9.81)


@pytest.mark.parametrize("name,opts", ALL)
@pytest.mark.parametrize("y,vx,k", [(1.2, 3.0, 500.0), (1.4, 1.5, 900.0), (1.3, 4.5, 700.0)])
def test_symmetric_step_within_one_percent(name, opts, y, vx, k):
    a = Apex(0.0, y, vx)
    th = neutral_angle(a, k)
    ex = step(a, Control.passive(th, k), clearance=0.0)
    pr = map_step(name, a, Control.passive(th, k), clearance=0.0, **opts)
    assert pr.apex is not None, pr.message
    assert pe_ap(ex.apex.as_list(), pr.apex.as_list(), ex.x_toe)[0] <= 1.0
    assert abs(pr.apex.vx - ex.apex.vx) <= 0.01 * abs(ex.apex.vx)


@pytest.mark.parametrize("name,opts", ALL)
def test_derivatives_match_finite_differences(name, opts):
    F = functions(name, **opts).apex_map
    apex = np.array([0.0, 1.3, 2.5])
    u = CONTROL.pack(theta_td=0.25, r_td=0.97, r_lo=0.99, k_c=600.0,
                     k_d=750.0 if MAPS[name].two_phase else 600.0)
    args = dict(apex=apex, u=u, y_ground=0.05, f_wind=0.0, **P)
    J = F.factory("J", F.name_in(), ["jac:apex_next:u", "jac:apex_next:apex"])
    jac = J.call({k: ca.DM(v) for k, v in args.items()})
    free_u = ["theta_td", "k_c"] + (["k_d"] if MAPS[name].two_phase else [])
    for key, var, idx in (("jac_apex_next_u", "u", CONTROL.index(*free_u)),
                          ("jac_apex_next_apex", "apex", APEX.index("y", "vx"))):
        Jn = np.asarray(jac[key])
        for i in idx:
            h = 1e-6 * max(1.0, abs(args[var][i]))
            hi, lo = args[var].copy(), args[var].copy()
            hi[i] += h
            lo[i] -= h
            fd = (evaluate(F, **dict(args, **{var: hi}))["apex_next"]
                  - evaluate(F, **dict(args, **{var: lo}))["apex_next"]) / (2 * h)
            assert np.allclose(Jn[:, i], fd, rtol=1e-5, atol=1e-7 * max(1, np.abs(fd).max())), (var, i)


def test_simple_vs_with_equal_stiffness_is_geyer():
    rng = np.random.default_rng(0)
    n = 200
    k = rng.uniform(150, 1000, n)
    apex = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(1.1, 1.5, n), rng.uniform(0, 6, n)])
    ctrl = np.column_stack([rng.uniform(-0.1, 0.4, n), rng.uniform(0.95, 1, n), rng.uniform(0.95, 1, n), k, k])
    g, s = apex_map_batch("geyer", apex, ctrl), apex_map_batch("simple_vs", apex, ctrl)
    assert (g.valid == s.valid).all() and g.valid.sum() > 100
    assert np.allclose(g.apex[g.valid], s.apex[s.valid], rtol=1e-11, atol=1e-11)


def test_gravity_vs_is_gravity_per_subphase():
    # With k_c = k_d the two-phase form is gravity's td->bottom followed by gravity's
    # bottom->liftoff (two corrections), not gravity's single correction over the stance.
    q = [0.3, -2.2, 1.0, -3.0]
    u = [0.3, 1.0, 1.0, 500.0, 500.0]
    g, gv = functions("gravity"), functions("gravity_vs")
    b = evaluate(g.td_to_bottom, q_td=q, u=u, **P)
    assert np.allclose(evaluate(gv.td_to_bottom, q_td=q, u=u, **P)["q_b"], b["q_b"], atol=1e-14)
    lo = evaluate(g.bottom_to_lo, q_b=b["q_b"], u=u, **P)
    lo_vs = evaluate(gv.td_to_lo, q_td=q, u=u, **P)
    assert np.allclose(lo_vs["q_lo"], lo["q_lo"], atol=1e-12)
    single = evaluate(g.td_to_lo, q_td=q, u=u, **P)
    assert np.abs(single["q_lo"] - lo_vs["q_lo"]).max() > 1e-4  # they are different maps


def test_schwind_iterates_converge():
    q = [0.3, -2.2, 1.0, -3.0]
    u = [0.3, 1.0, 1.0, 500.0, 500.0]
    # the 2nd and 3rd iterates and the 11th and 12th (each n builds its map anew, at a cost
    # growing with n: the steps between are not needed for the claim)
    out = {n: evaluate(functions("schwind", iterations=n).td_to_lo, q_td=q, u=u, **P)["q_lo"]
           for n in (2, 3, 11, 12)}
    early, late = np.abs(out[3] - out[2]).max(), np.abs(out[12] - out[11]).max()
    assert late <= 1e-9 and late < early * 1e-4


@pytest.mark.parametrize("name,opts", ALL)
def test_validity_flag_on_no_liftoff(name, opts):
    # A leg latched at 0.6 l0 cannot re-extend to it from a shallow bottom, and a very soft leg
    # under a heavy fall gives way until it passes the horizontal: the exact simulator says so,
    # and every map must flag both steps invalid instead of predicting an apex.
    apex = np.array([[0.0, 1.2, 1.0], [0.0, 1.5, 0.5]])
    ctrl = np.array([[0.05, 1.0, 0.6, 1000.0, 1000.0], [0.01, 1.0, 1.0, 5.0, 5.0]])
    ex = step_batch(apex, ctrl)
    assert ex.statuses() == [Status.NO_LIFTOFF, Status.FALL]
    res = apex_map_batch(name, apex, ctrl, **opts)
    assert not res.valid.any()


@pytest.mark.parametrize("name,opts", ALL)
def test_compiled_equals_symbolic(name, opts):
    rng = np.random.default_rng(1)
    n = 50
    k = rng.uniform(200, 1000, n)
    kd = k * rng.uniform(0.6, 1.6, n) if MAPS[name].two_phase else k
    apex = np.column_stack([np.zeros(n), rng.uniform(1.1, 1.5, n), rng.uniform(0.5, 5, n)])
    ctrl = np.column_stack([rng.uniform(0.0, 0.4, n), np.ones(n), np.ones(n), k, kd])
    a = apex_map_batch(name, apex, ctrl, **opts)
    b = apex_map_batch(name, apex, ctrl, compile=False, **opts)
    assert (a.valid == b.valid).all()
    assert np.allclose(a.apex[a.valid], b.apex[b.valid], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["momentum", "momentum_vs", "iterative_vs"])
def test_energy_consistent_maps_obey_eq_5_3(name):
    # These maps take the liftoff speed from the true energy, so the predicted apex energy
    # changes by exactly the spring energies of a precompressed touchdown and a latched liftoff.
    a = Apex(0.0, 1.3, 2.5)
    u = Control(0.25, 0.93, 0.96, 700.0, 700.0)
    r = map_step(name, a, u, clearance=0.0)
    dE = apex_energy(r.apex, Params()) - apex_energy(a, Params())
    assert dE == pytest.approx(0.5 * 700 * ((1 - 0.93) ** 2 - (1 - 0.96) ** 2), abs=1e-9)


def test_momentum_meets_its_accuracy_goal_on_a_sample():
    # Table 3.1 ranges, valid samples (next apex >= l0, compression <= 25 %), |rel angle| <= 0.2.
    rng = np.random.default_rng(7)
    n = 600
    y, vx, k = rng.uniform(1.1, 1.5, n), rng.uniform(0, 8, n), rng.uniform(125, 1000, n)
    th = neutral_angle_batch(y, vx, k) + rng.uniform(-0.2, 0.2, n)
    apex = APEX.stack(x=np.zeros(n), y=y, vx=vx)
    ctrl = CONTROL.stack(theta_td=th, r_td=np.ones(n), r_lo=np.ones(n), k_c=k, k_d=k)
    ex = step_batch(apex, ctrl, clearance=0.0)
    ok = ex.ok & (ex.apex[:, APEX.y] >= 1.0) & (ex.bottom[:, EVENT.r] >= 0.75)
    assert ok.sum() > 150
    pe = {}
    for name in ("momentum", "gravity"):
        mb = apex_map_batch(name, apex, ctrl)
        pe[name] = pe_ap(ex.apex, mb.apex, ex.x_toe)[ok]
        lov = pe_lov(ex.liftoff[:, EVENT.offset(VELOCITY, "vx")], mb.liftoff[:, BODY.offset(VELOCITY, "vx")])
        if name == "momentum":
            assert np.mean(lov[ok]) <= 0.8
    assert np.mean(pe["momentum"]) <= 0.5
    assert np.mean(pe["gravity"]) >= 5 * np.mean(pe["momentum"])


@settings(max_examples=60, deadline=None)
@given(st.floats(1.0, 2.0), st.floats(-6, 6), st.floats(-0.6, 0.6), st.floats(0.8, 1.0),
       st.floats(0.8, 1.0), st.floats(50, 2000), st.floats(0.3, 3.0),
       st.sampled_from([n for n, _ in ALL]))
def test_outputs_are_finite_or_flagged(y, vx, th, r_td, r_lo, k, ratio, name):
    kd = k * ratio if MAPS[name].two_phase else k
    if y < r_td * math.cos(th):
        return
    opts = {"iterations": 4} if name in ("schwind", "iterative_vs") else {}
    res = apex_map_batch(name, [[0.0, y, vx]], [[th, r_td, r_lo, k, kd]], **opts)
    if res.valid[0]:
        assert np.isfinite(res.apex).all() and np.isfinite(res.liftoff).all()


def test_without_a_compiler_the_virtual_machine_gives_the_same_numbers(tmp_path):
    import json
    import os
    import subprocess
    import sys
    code = ("import json, numpy as np, warnings\n"
            "from slipopt.maps import apex_map_batch\n"
            "from slipopt import step_batch\n"
            "a = np.array([[0, 1.3, 2.5], [0, 1.2, 4.0]])\n"
            "u = np.array([[0.25, 1, 1, 600, 600], [0.3, 1, 1, 400, 400]])\n"
            "with warnings.catch_warnings(record=True) as w:\n"
            "    warnings.simplefilter('always')\n"
            "    r = apex_map_batch('momentum', a, u); e = step_batch(a, u)\n"
            "print(sum('compiling' in str(x.message) for x in w))\n"
            "print(json.dumps(r.apex.tolist())); print(json.dumps(e.apex.tolist()))\n")
    env = dict(os.environ, SLIPOPT_CACHE=str(tmp_path), CC=str(tmp_path / "no-such-cc"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    n_warn, vm_map, vm_exact = out.stdout.splitlines()
    assert int(n_warn) >= 2  # said so, for the map and for the integrator kernels
    a = np.array([[0, 1.3, 2.5], [0, 1.2, 4.0]])
    u = np.array([[0.25, 1, 1, 600, 600], [0.3, 1, 1, 400, 400]])
    assert np.allclose(json.loads(vm_map), apex_map_batch("momentum", a, u).apex, rtol=1e-12, atol=1e-12)
    assert np.allclose(json.loads(vm_exact), step_batch(a, u).apex, rtol=1e-12, atol=1e-12)


# --- the domain guard -------------------------------------------------------------------------

def test_the_guard_marks_a_negative_root_invalid():
    x = ca.SX.sym("x")
    g = Guard()
    root = g.sqrt(x)
    f = ca.Function("f", [x], [root, g.valid])
    assert [float(f(v)[1]) for v in (-0.5, -1e-12, 0.0, 0.5)] == [0.0, 0.0, 1.0, 1.0]
    assert float(f(-0.5)[0]) == 0.0  # clipped, finite: the flag says it is meaningless
    h = Guard()
    fa = ca.Function("fa", [x], [h.asin(x), h.valid])
    assert [float(fa(v)[1]) for v in (-1.0001, -1.0, 1.0, 1.0001)] == [0.0, 1.0, 1.0, 0.0]


# --- Geyer's linearisation (eq. 2.16) ---------------------------------------------------------

def test_geyer_linearisation_by_hand_and_as_the_limit_of_the_general_one():
    """Eq. 2.16: w_hat^2 = k/m + 3 omega^2 and a = (omega^2 - g/l0) / w_hat^2. By hand for
    k/m = 400, omega = 2, g = 9.81, l0 = 1: w_hat = sqrt(412), a = -5.81 / 412. And the
    linearisation about any leg length r_lin is Geyer's at r_lin = l0."""
    w, a = (float(v) for v in _linearised(2.0, 400.0, 1.0, 1.0, 9.81))
    assert w == pytest.approx(math.sqrt(412.0), rel=1e-15)
    assert a == pytest.approx(-5.81 / 412.0, rel=1e-14)
    for omega, k, m, l0 in ((2.0, 400.0, 1.0, 1.0), (0.7, 9000.0, 80.0, 1.1)):
        w0, a0 = (float(v) for v in _linearised(omega, k, m, l0, 9.81))
        w1, a1 = (float(v) for v in _linearised(omega, k, m, l0, 9.81, r_lin=l0))
        assert w0 == pytest.approx(w1, rel=1e-14) and a0 == pytest.approx(a1, rel=1e-12, abs=1e-15)


def test_schwind_iterates_ten_times_by_default_as_the_thesis():
    # section 3.2.1 compares with Schwind's 10th iterate: the default map is that iterate
    a, u = Apex(0.0, 1.3, 3.0), Control(0.35, 1.0, 1.0, 400.0, 400.0)
    want = map_step(get_map("schwind", iterations=10).name, a, u, iterations=10).apex
    assert map_step("schwind", a, u).apex == want
    assert map_step("schwind", a, u, iterations=9).apex != want


# --- accuracy claims, against the exact simulator ---------------------------------------------

def _mean_pe_ap(names, apex, ctrl):
    ex = step_batch(apex, ctrl)
    preds = {n: apex_map_batch(n, apex, ctrl) for n in names}
    ok = ex.ok & np.logical_and.reduce([p.valid.astype(bool) for p in preds.values()])
    assert ok.sum() >= 0.6 * len(apex)
    return {n: pe_ap(ex.apex[ok], p.apex[ok], ex.x_toe[ok], ex.y_ground[ok]) for n, p in preds.items()}, ok


def test_the_claims_on_the_maps_accuracy_hold_on_a_seeded_sample():
    """Over 300 seeded steps (rest-length legs, k_d = k_c, 1 to 5 m/s, the exact simulator as
    the truth): the thesis's claims (section 3.2.2, checked at full size in docs/accuracy.md)
    that the gravity correction beats Geyer's map on average and that both maps' errors fall
    with the stiffness (shorter stances leave gravity less time to act), and slipopt's that
    ``momentum`` is about 30 times more accurate than the gravity correction (29x on Table
    3.1's grid, 34x on Table 3.2's; 38x here, 28x with two quadrature nodes instead of three)."""
    apex, ctrl = random_steps(300, seed=5, k_ratio=(1.0, 1.0), speed=(1.0, 5.0))
    pe, ok = _mean_pe_ap(("geyer", "gravity", "momentum"), apex, ctrl)
    mean = {n: float(np.mean(e)) for n, e in pe.items()}
    assert mean["gravity"] < 0.5 * mean["geyer"]
    k = ctrl[ok, CONTROL.k_c]
    soft, stiff = k < 400, k > 700
    for n in ("geyer", "gravity"):
        assert np.mean(pe[n][stiff]) < np.mean(pe[n][soft])
    assert mean["momentum"] * 30 <= mean["gravity"]
