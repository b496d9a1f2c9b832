"""Shared builders for the tests: energies from the one definition, random steps, and a world
that knocks the hopper back."""

import dataclasses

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


def make(folder, *targets):
    """Build generated C in ``folder`` (``slipopt codegen``'s Makefile) at -O0: the same IEEE
    arithmetic as its default -O2 (no fast-math), in a fifth of the compile time of the long
    generated functions. The ``lsc`` fixture builds with the Makefile's own flags, as a user
    does, and the strict builds (-Werror) at -O1, whose analyses find more."""
    import subprocess

    subprocess.run(["make", "-s", "-j2", "-C", str(folder), *targets, "CFLAGS=-O0"], check=True,
                   capture_output=True, timeout=600)


def run_cli(capfd, monkeypatch, args, cwd, stdin=b""):
    """``slipopt ARGS`` run in this process (``slipopt.cli.main``) from the folder ``cwd`` with
    ``stdin`` as its input: ``(exit status, standard output, standard error)``. A traceback
    is an exception here, which fails the caller. ``quiet_exit`` (``os._exit`` after a stream
    error) raises instead, and the SIGINT handler the command installs is put back."""
    import io
    import signal
    import sys

    from slipopt import cli
    from slipopt.jsonl import transport

    def quiet_exit(code):
        raise SystemExit(code)

    monkeypatch.setattr(transport, "quiet_exit", quiet_exit)
    monkeypatch.chdir(cwd)
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin)))
    capfd.readouterr()
    handler = signal.getsignal(signal.SIGINT)
    try:
        code = cli.main([str(a) for a in args])
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    finally:
        signal.signal(signal.SIGINT, handler)
    sys.stdout.flush()
    out, err = capfd.readouterr()
    return code, out, err


_CONTROLLERS: dict = {}


def controller(mode, model, **settings):
    """The deadbeat controller of ``mode`` on ``model`` (``Deadbeat``), built once per test
    process and shared by the test files: a controller's answers do not depend on what it
    solved before (tests/test_honest_statuses.py), so sharing it changes no result. Settings
    must be hashable (a ``Params``, a solver's name; not a dictionary of bounds)."""
    from slipopt.control import Deadbeat

    key = (mode, model, tuple(sorted(settings.items())))
    if key not in _CONTROLLERS:
        _CONTROLLERS[key] = Deadbeat(mode, model, **settings)
    return _CONTROLLERS[key]


class Knocked:
    """A planner's world that flies ``inner``'s strides but puts the hopper at the apex ``to``
    after its ``after``-th stride (a push the planner did not see)."""

    def __init__(self, inner, after, to):
        self.inner, self.terrain, self.after, self.to, self.strides = inner, inner.terrain, after, to, 0

    def stride(self, apex, u):
        f = self.inner.stride(apex, u)
        self.strides += 1
        return dataclasses.replace(f, apex=np.array(self.to)) if self.strides == self.after else f

    def check_start(self, apex):
        return self.inner.check_start(apex)
