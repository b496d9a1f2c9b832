"""The batch simulator against the reference simulator, and its event location."""

import numpy as np
import pytest

from slipopt import Apex, Control, Params, Status, step, step_batch
from slipopt.exact.batch import EVENT_FIELDS, STATUSES
from slipopt.exact.kernels import Event
from helpers import apex_energy


def _samples(n, seed, k_ratio=(0.5, 2.0), legs=False):
    rng = np.random.default_rng(seed)
    apex = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(1.1, 1.5, n), rng.uniform(0, 6, n)])
    k = rng.uniform(125, 1000, n)
    r_td = rng.uniform(0.92, 1.0, n) if legs else np.ones(n)
    r_lo = rng.uniform(0.95, 1.0, n) if legs else np.ones(n)
    ctrl = np.column_stack([rng.uniform(-0.1, 0.5, n), r_td, r_lo, k, k * rng.uniform(*k_ratio, n)])
    return apex, ctrl


@pytest.mark.parametrize("seed,legs,wind", [(0, False, 0.0), (1, True, 0.0), (2, True, 0.5)])
def test_batch_matches_reference(seed, legs, wind):
    params = Params(f_wind=wind)
    apex, ctrl = _samples(60, seed, legs=legs)
    br = step_batch(apex, ctrl, params)
    n_ok = 0
    for i in range(len(apex)):
        ref = step(Apex(*apex[i]), Control(*ctrl[i]), params)
        assert STATUSES[br.status[i]] is ref.status, (i, ref.message)
        if ref.apex is not None:
            n_ok += ref.ok
            assert np.abs(br.apex[i] - ref.apex.as_list()).max() <= 1e-8
            for name in ("touchdown", "bottom", "liftoff"):
                ev = getattr(ref, name)
                row = getattr(br, name)[i]
                assert np.abs(row - [getattr(ev, f) for f in EVENT_FIELDS]).max() <= 1e-9, name
        else:
            assert np.isnan(br.apex[i]).all()
    assert n_ok >= 20  # the comparison is not vacuous


def test_batch_conserves_energy_on_passive_steps():
    apex, ctrl = _samples(400, 3, k_ratio=(1.0, 1.0))
    br = step_batch(apex, ctrl, clearance=0.0)
    ok = br.ok
    assert ok.sum() > 200
    p = Params()
    E0 = np.array([apex_energy(Apex(*a), p) for a in apex[ok]])
    E1 = np.array([apex_energy(Apex(*a), p) for a in br.apex[ok]])
    assert np.abs(E1 / E0 - 1).max() <= 1e-9


def test_event_kernel_lands_on_the_event_surface():
    # The Henon step integrates *in* the event function, so r_dot at the bottom and r at
    # liftoff come out of the integration: their residuals measure the location error.
    from slipopt.exact.batch import _stance
    apex, ctrl = _samples(200, 4)
    br = step_batch(apex, ctrl, clearance=0.0)
    run = br.ok
    q_td = br.touchdown[:, 5:].T.copy()
    code, t, q = _stance(q_td, br.touchdown[:, 0], ctrl[:, 3], ctrl[:, 2], 0, Params(), run)
    assert (code[run] == Event.BOTTOM).all()
    assert np.abs(q[3, run]).max() <= 1e-9
    q_b = q.copy()
    q_b[3] = 0.0
    code, t, q = _stance(q_b, t, ctrl[:, 4], ctrl[:, 2], 1, Params(), run)
    assert (code[run] == Event.LIFTOFF).all()
    assert np.abs(q[2, run] - ctrl[run, 2]).max() <= 1e-9


def test_batch_failure_classes():
    apex = np.array([[0, 1.2, 1.0], [0, 1.2, 0.5], [0, 1.05, 0.3], [0, 1.2, 3.0]])
    ctrl = np.array([[0.05, 1, 0.8, 1000, 1000],     # latch below the bottom
                     [0.02, 1, 1, 1000, 15],         # decompression too weak
                     [1.2, 1, 1, 60, 60],            # falls past pi/2
                     [0.3, 1, 0.9, 500, 500]])       # apex below clearance 1.2
    br = step_batch(apex, ctrl, clearance=1.2)
    assert br.statuses() == [Status.NO_LIFTOFF, Status.NO_LIFTOFF, Status.FALL, Status.LOW_APEX]
    for i, row in enumerate(apex):
        ref = step(Apex(*row), Control(*ctrl[i]), clearance=1.2)
        assert ref.status is br.statuses()[i]


@pytest.mark.parametrize("col,value,word", [(0, 1.7, "theta_td"), (1, 1.2, "r_td"),
                                            (3, -1.0, "k_c"), (4, np.nan, "k_d")])
def test_batch_bad_control(col, value, word):
    apex, ctrl = _samples(5, 5)
    ctrl[2, col] = value
    with pytest.raises(ValueError, match=rf"{word}\[2\]"):
        step_batch(apex, ctrl)


def test_batch_apex_below_touchdown_height():
    apex, ctrl = _samples(3, 6)
    apex[1, 1] = 0.5
    with pytest.raises(ValueError, match=r"apex.y\[1\]"):
        step_batch(apex, ctrl)


def test_batch_shapes_are_checked():
    with pytest.raises(ValueError, match="shape"):
        step_batch(np.zeros((3, 2)), np.zeros((3, 5)))
    with pytest.raises(ValueError, match="shape"):
        step_batch(np.zeros((3, 3)), np.zeros((2, 5)))
