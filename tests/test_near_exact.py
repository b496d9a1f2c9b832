"""The near-exact map: the stance ODE integrated in SX with Newton-located events, against the
reference simulator (scipy's DOP853 at 1e-13) over the whole control box, where the closed
forms are weakest; energy conservation; and a deadbeat solve on it reaching an exact target."""

from pathlib import Path

import numpy as np
import pytest

from helpers import apex_energy
from slipopt.accuracy.run import study_inputs
from slipopt.accuracy.study import load_study
from slipopt.exact import reference
from slipopt.layouts import CONTROL
from slipopt.maps import apex_map_batch, map_step
from slipopt.quantities import Apex, Control, Params

ROOT = Path(__file__).resolve().parents[1]


def _box(n):
    """The first ``n`` steps of ``table_u_quick``, drawn over the default box U (apex 0.9-2 m,
    speed 0.5-6 m/s, touchdown angle -0.1-0.6 rad, k_c log-uniform over [100, 3000] N/m,
    k_d / k_c within e^0.4, legs 0.8-1.0 m) with the touchdown above the ground."""
    A, U, runnable = study_inputs(load_study(ROOT / "problems/studies/table_u_quick.toml"))
    return A[runnable][:n], U[runnable][:n]


def test_near_exact_matches_the_reference_over_the_control_box():
    A, U = _box(400)
    ne = apex_map_batch("near_exact", A, U)
    mv = apex_map_batch("momentum_vs", A, U)
    rng = np.random.default_rng(1)
    errs, closed, soft = [], [], 0
    for i in rng.choice(len(A), 60, replace=False):
        r = reference.step(Apex.from_array(A[i]), Control.from_array(U[i]), rtol=1e-13, atol=1e-13)
        if r.apex is None or r.apex.y < 1.0:
            continue
        ref = np.array(r.apex.as_list())
        assert ne.valid[i], (A[i], U[i])  # every step the reference completes is valid
        errs.append(np.abs(ne.apex[i] - ref).max())
        closed.append(np.abs(mv.apex[i] - ref).max())
        soft += U[i, CONTROL.k_c] < 300
    assert len(errs) > 25 and soft > 3
    # measured 3e-11; the goal is 1e-6 of the exact simulator
    assert max(errs) < 1e-9
    # where the closed form is off by centimetres, the near-exact map is not
    assert max(closed) > 1e-3


@pytest.mark.parametrize("k", [100.0, 800.0, 3000.0])
def test_near_exact_conserves_energy_with_one_stiffness(k):
    # r_td = r_lo = l0 and k_d = k_c: the stance is conservative, the next apex has the energy
    # of the last to the integration's error
    a = Apex(0.0, 1.4, 3.0)
    r = map_step("near_exact", a, Control(0.3, 1.0, 1.0, k, k), clearance=0.0)
    assert r.status == "ok"
    assert apex_energy(r.apex, Params()) == pytest.approx(apex_energy(a, Params()), abs=1e-9)


def test_a_deadbeat_solve_on_the_near_exact_map_reaches_an_exact_target():
    from slipopt import Deadbeat

    start = Apex(0.0, 1.2, 3.0)
    target = reference.step(start, Control(0.25, 0.95, 1.0, 300.0, 300.0)).apex
    r = Deadbeat("LSC", "near_exact").make_step(start, target)
    assert r.status == "ok"
    got = reference.step(start, r.control).apex
    assert abs(got.y - target.y) < 1e-9 and abs(got.vx - target.vx) < 1e-9


def test_a_stance_whose_events_are_not_met_is_not_valid():
    """``valid`` holds where both events (the bottom's ``r_dot = 0``, lift-off's ``r = r_lo``) are
    met to ``EVENT_TOL`` after the Newton corrections: with one correction instead of the
    default's, the same touchdowns leave events missed and are not valid."""
    from slipopt.maps.functions import functions_of
    from slipopt.maps.near_exact import NEWTON, NearExact

    states = ([0.3, -3.0, 1.0, -1.5], [0.4, -4.0, 1.0, -2.5])  # polar touchdown states
    u = [0.3, 1.0, 1.0, 500.0, 500.0]
    for newton, valid in ((NEWTON, 1.0), (1, 0.0)):
        f = functions_of(NearExact(newton=newton)).td_to_lo
        for q in states:
            assert float(f(q_td=q, u=u, m=1.0, l0=1.0, g=9.81)["valid"]) == valid, (newton, q)
