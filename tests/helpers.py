"""Shared builders for the tests."""

from slipopt import flight
from slipopt.symbolic import evaluate


def apex_energy(apex, params):
    """Flight energy of an apex state, from the one definition in slipopt.flight."""
    return evaluate(flight.energy(), y=apex.y, vx=apex.vx, vy=0.0, m=params.m, g=params.g)["E"]
