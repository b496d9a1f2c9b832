"""Shared builders for the tests: energies from the one definition, and random steps."""

import numpy as np

from slipopt.dynamics import flight
from slipopt.layouts import APEX, CONTROL
from slipopt.symbolic import evaluate


def apex_energy(apex, params):
    """Flight energy of an apex state, from the one definition in slipopt.dynamics.flight."""
    return evaluate(flight.energy(), y=apex.y, vx=apex.vx, vy=0.0, m=params.m, g=params.g)["E"]


def random_steps(n, seed, k_ratio=(0.5, 2.0), legs=False, k=(125.0, 1000.0), theta=(-0.1, 0.5),
                 speed=(0.0, 6.0), height=(1.1, 1.5)):
    """``n`` random apex rows and control rows over the Table 3.1/3.2 ranges (explicit seed):
    rest-length legs, or with ``legs`` precompressed (0.92-1) and latched (0.95-1) ones."""
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=rng.uniform(-1, 1, n), y=rng.uniform(*height, n), vx=rng.uniform(*speed, n))
    k_c = rng.uniform(*k, n)
    r_td = rng.uniform(0.92, 1.0, n) if legs else np.ones(n)
    r_lo = rng.uniform(0.95, 1.0, n) if legs else np.ones(n)
    theta_td = rng.uniform(*theta, n)
    ctrl = CONTROL.stack(theta_td=theta_td, r_td=r_td, r_lo=r_lo, k_c=k_c,
                         k_d=k_c * rng.uniform(*k_ratio, n))
    return apex, ctrl
