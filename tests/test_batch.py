"""The batch simulator against the reference simulator, and its event location."""

import numpy as np
import pytest

from helpers import apex_energy, random_steps
from slipopt import Apex, Control, Params, Status, step, step_batch
from slipopt.dynamics.events import Event
from slipopt.layouts import APEX, CONTROL, EVENT, POLAR
from slipopt.results import STATUSES


def _samples(n, seed, k_ratio=(0.5, 2.0), legs=False):
    return random_steps(n, seed, k_ratio=k_ratio, legs=legs)


@pytest.mark.parametrize("seed,legs,wind", [(0, False, 0.0), (1, True, 0.0), (2, True, 0.5)])
def test_batch_matches_reference(seed, legs, wind):
    params = Params(f_wind=wind)
    apex, ctrl = _samples(60, seed, legs=legs)
    br = step_batch(apex, ctrl, params)
    n_ok = 0
    for i in range(len(apex)):
        ref = step(Apex.from_array(apex[i]), Control.from_array(ctrl[i]), params)
        assert STATUSES[br.status[i]] is ref.status, (i, ref.message)
        if ref.apex is not None:
            n_ok += ref.ok
            assert np.abs(br.apex[i] - ref.apex.as_list()).max() <= 1e-8
            for name in ("touchdown", "bottom", "liftoff"):
                ev = getattr(ref, name)
                row = getattr(br, name)[i]
                assert np.abs(row - ev.as_list()).max() <= 1e-9, name
        else:
            assert np.isnan(br.apex[i]).all()
    assert n_ok >= 20  # the comparison is not vacuous


def test_batch_conserves_energy_on_passive_steps():
    apex, ctrl = _samples(400, 3, k_ratio=(1.0, 1.0))
    br = step_batch(apex, ctrl, clearance=0.0)
    ok = br.ok
    assert ok.sum() > 200
    p = Params()
    E0 = np.array([apex_energy(Apex.from_array(a), p) for a in apex[ok]])
    E1 = np.array([apex_energy(Apex.from_array(a), p) for a in br.apex[ok]])
    assert np.abs(E1 / E0 - 1).max() <= 1e-9


def test_event_kernel_lands_on_the_event_surface():
    # The Henon step integrates *in* the event function, so r_dot at the bottom and r at
    # liftoff come out of the integration: their residuals measure the location error.
    from slipopt.exact.batch import _stance
    apex, ctrl = _samples(200, 4)
    br = step_batch(apex, ctrl, clearance=0.0)
    run = br.ok
    u = CONTROL.columns(ctrl)
    q_td = br.touchdown[:, EVENT.offset(POLAR, "theta")].T.copy()
    code, t, q = _stance(q_td, br.touchdown[:, EVENT.t], u["k_c"], u["r_lo"], 0, Params(), run)
    assert (code[run] == Event.BOTTOM).all()
    assert np.abs(q[POLAR.r_dot, run]).max() <= 1e-9
    q_b = q.copy()
    q_b[POLAR.r_dot] = 0.0
    code, t, q = _stance(q_b, t, u["k_d"], u["r_lo"], 1, Params(), run)
    assert (code[run] == Event.LIFTOFF).all()
    assert np.abs(q[POLAR.r, run] - u["r_lo"][run]).max() <= 1e-9


def test_batch_failure_classes():
    apex = np.array([[0, 1.2, 1.0], [0, 1.2, 0.5], [0, 1.05, 0.3], [0, 1.2, 3.0]])
    ctrl = np.array([[0.05, 1, 0.8, 1000, 1000],     # latch below the bottom
                     [0.02, 1, 1, 1000, 15],         # decompression too weak
                     [1.2, 1, 1, 60, 60],            # falls past pi/2
                     [0.3, 1, 0.9, 500, 500]])       # apex below clearance 1.2
    br = step_batch(apex, ctrl, clearance=1.2)
    assert br.statuses() == [Status.NO_LIFTOFF, Status.NO_LIFTOFF, Status.FALL, Status.LOW_APEX]
    for i, row in enumerate(apex):
        ref = step(Apex.from_array(row), Control.from_array(ctrl[i]), clearance=1.2)
        assert ref.status is br.statuses()[i]


@pytest.mark.parametrize("field,value", [("theta_td", 1.7), ("r_td", 1.2), ("k_c", -1.0),
                                         ("k_d", np.nan)])
def test_batch_bad_control(field, value):
    apex, ctrl = _samples(5, 5)
    ctrl[2, getattr(CONTROL, field)] = value
    word = field
    with pytest.raises(ValueError, match=rf"{word}\[2\]"):
        step_batch(apex, ctrl)


def test_batch_apex_below_touchdown_height():
    apex, ctrl = _samples(3, 6)
    apex[1, APEX.y] = 0.5
    with pytest.raises(ValueError, match=r"apex.y\[1\]"):
        step_batch(apex, ctrl)


def test_batch_shapes_are_checked():
    with pytest.raises(ValueError, match="shape"):
        step_batch(np.zeros((3, 2)), np.zeros((3, 5)))
    with pytest.raises(ValueError, match="shape"):
        step_batch(np.zeros((3, 3)), np.zeros((2, 5)))


def test_batch_matches_reference_with_stiff_two_phase_short_legs():
    """k from 125 to 3000 N/m, k_d / k_c from 0.5 to 2, precompressed legs: where a step size
    error shows first. Measured 1.6e-11 on these 34 steps; with the RK8 step doubled, 1.7e-7."""
    apex, ctrl = random_steps(40, seed=21, legs=True, k=(125.0, 3000.0), k_ratio=(0.5, 2.0))
    br = step_batch(apex, ctrl)
    worst, n = 0.0, 0
    for i in range(len(apex)):
        ref = step(Apex.from_array(apex[i]), Control.from_array(ctrl[i]))
        if ref.ok:
            n += 1
            worst = max(worst, float(np.abs(br.apex[i] - ref.apex.as_list()).max()))
    assert n >= 30
    assert worst <= 1e-9
