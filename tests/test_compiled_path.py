"""The compiled fast path of a deadbeat step changes no answer: a map's step starts with the C
driver's whole cold solve (``GaussNewtonSolver.cold``), the candidates are ranked in C
(``slipopt_db_rank``), and small CasADi evaluations go through the buffer interface
(``symbolic.evaluate``). Each is checked against the path it replaces, run on the same
requests: the Python grid and starts, ``Starts.rank``'s Python rule, a CasADi call by name; the
exact free mode's least effort runs CasADi's sqpmethod as generated C (``ProblemSpec.
least_effort``), checked against the same sqpmethod in CasADi's virtual machine."""

import casadi as ca
import numpy as np
import pytest

from slipopt import Apex, Control, Params, Terrain, step
from slipopt.control import Deadbeat
from slipopt.control.solvers import GaussNewtonSolver, NlpSolver
from slipopt.dynamics import flight
from slipopt.maps import map_step
from slipopt.symbolic import evaluate, evaluate_batch

P = Params()


def _requests(mode: str, n: int, seed: int):
    """Targets made by the map's own step from known controls inside U (as the campaign), a
    third each on flat ground, ``stairs`` and ``steps``."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        terrain = (None, "stairs", "steps")[len(out) % 3]
        x0 = 0.0 if terrain is None else float(rng.uniform(-1.0, 7.0))
        ground = Terrain.load(terrain).height_at(x0)
        if not np.isfinite(ground):
            continue
        apex = Apex(x0, ground + float(rng.uniform(1.05, 1.5)), float(rng.uniform(1.0, 4.5)))
        k = float(rng.uniform(300, 2500))
        leg = float(rng.uniform(0.85, 0.99))
        th = float(rng.uniform(0.05, 0.45))
        u = {"LSC": Control(th, leg, 1.0, k, k), "TPSC": Control(th, 1.0, 1.0, k, k * rng.uniform(0.8, 1.2)),
             "free": Control(th, leg, float(rng.uniform(0.85, 1.0)), k, k * rng.uniform(0.8, 1.2))}[mode]
        try:
            r = map_step("momentum_vs", apex, u, P, terrain)
        except ValueError:
            continue
        if r.ok and r.apex.vx > 0.2:
            out.append((apex, r.apex, terrain))
    return out


@pytest.mark.parametrize("mode", ["LSC", "TPSC", "free"])
def test_the_c_drivers_cold_solve_gives_the_python_paths_answers(mode, monkeypatch):
    """With and without the C driver's cold solve first, every request gets the same status,
    segment and control: to 1e-9 relative for Gauss-Newton (the C path starts from the guide
    map's point, the Python path from the grid: the same root, each stopped within a residual of
    1e-12), to 1e-8 for the free mode's least effort (the generated sqpmethod against CasADi's
    nlpsol running the same algorithm, from the same grid)."""
    reqs = _requests(mode, 12, 3)
    fast = Deadbeat(mode, "momentum_vs")
    answers = [fast.make_step(a, t, terrain=terr) for a, t, terr in reqs]
    monkeypatch.setattr(GaussNewtonSolver, "cold", lambda self, task: None)
    slow = Deadbeat(mode, "momentum_vs")
    tol = 1e-8 if mode == "free" else 1e-9
    for (a, t, terr), got in zip(reqs, answers, strict=True):
        ref = slow.make_step(a, t, terrain=terr)
        assert (got.status, got.segment) == (ref.status, ref.segment), (a, t, terr)
        assert (got.control is None) == (ref.control is None)
        if got.control is not None:
            u, v = np.array(got.control.as_list()), np.array(ref.control.as_list())
            assert np.all(np.abs(u - v) <= tol * np.maximum(1.0, np.abs(v))), (u, v)
    # most requests are reached (the others: a toe near a segment's edge, kept out by the
    # margin), so the fast path is what was compared
    assert sum(r.status == "ok" for r in answers) >= 9


def test_the_candidates_ranked_in_c_follow_the_python_rule(monkeypatch):
    """``slipopt_db_rank`` orders the foothold candidates as ``Starts.rank`` does in Python
    (the best grid point with the toe inside each segment, its residual)."""
    ctrl = Deadbeat("LSC", "momentum_vs")
    terrain = Terrain.load("stairs")
    orders = []
    for a, t, _ in _requests("LSC", 12, 5)[1::3]:  # the stairs requests
        cands = ctrl._candidates(a, terrain)
        if len(cands) < 2:
            continue
        P = ctrl._on(ctrl._p(a, t, 0.0), *(c.height for c in cands))
        c_order = [c.segment for c in ctrl.starts.rank(P, cands)]
        with monkeypatch.context() as m:
            m.setattr(type(ctrl.gauss_newton), "compiled", property(lambda self: False))
            py_order = [c.segment for c in ctrl.starts.rank(P, cands)]
        orders.append(c_order)
        assert c_order == py_order
    assert orders  # some requests had a choice to make


def test_a_buffer_evaluation_equals_a_call_by_name():
    """``evaluate`` (CasADi's buffer interface) and ``evaluate_batch`` (a small map as one SX
    graph) give the numbers of a call by name, bit for bit, for an SX Function and for an MX
    composition; an input not given is 0, as in a call by name."""
    args = dict(x=0.3, y=1.25, vx=2.2, theta_td=0.21, r_td=0.97, y_ground=0.1, m=80.0, g=9.81, f_wind=3.0)
    for f in (flight.apex_to_touchdown(), flight.touchdown_polar()):
        fast = evaluate(f, **args)
        ref = f.call({k: ca.DM(v) for k, v in args.items()})
        for k, v in ref.items():
            assert np.array_equal(np.atleast_1d(fast[k]), np.asarray(v.full()).ravel()), k
    part = {k: v for k, v in args.items() if k != "f_wind"}
    assert evaluate(flight.apex_to_touchdown(), **part) == evaluate(flight.apex_to_touchdown(), **part, f_wind=0.0)
    th = np.linspace(-0.4, 0.4, 7)
    batch = evaluate_batch(flight.apex_to_touchdown(), th.size, **dict(args, theta_td=th))
    for i, a in enumerate(th):
        one = evaluate(flight.apex_to_touchdown(), **dict(args, theta_td=a))
        assert all(batch[k][i] == one[k] for k in one)


def test_the_exact_free_modes_compiled_least_effort_is_casadis(monkeypatch):
    """The exact free mode with its least effort compiled and with CasADi's own sqpmethod (the
    same algorithm from the same start: the guide map's answer): the same status and control,
    to 1e-8 relative (both converge to 1e-12 in the constraints; the graphs differ in
    evaluation order only), on targets the exact simulator reached from known controls, flat
    and on ``stairs``, and on a target 5 m further (where the sqpmethod fails and IPOPT follows)."""
    rng = np.random.default_rng(11)
    reqs = []
    while len(reqs) < 4:
        terrain = (None, "stairs")[len(reqs) % 2]
        x0 = 0.0 if terrain is None else float(rng.uniform(0.0, 6.0))
        ground = Terrain.load(terrain).height_at(x0)
        k = float(rng.uniform(400, 700))
        u = Control(float(rng.uniform(0.2, 0.3)), float(rng.uniform(0.95, 0.99)),
                    float(rng.uniform(0.95, 0.99)), k, k * float(rng.uniform(0.95, 1.1)))
        a = Apex(x0, ground + float(rng.uniform(1.15, 1.25)), float(rng.uniform(2.8, 3.2)))
        r = step(a, u, terrain=terrain)
        if r.ok:
            reqs.append((a, r.apex, terrain))
    reqs.append((reqs[0][0], Apex(reqs[0][1].x + 5.0, reqs[0][1].y, reqs[0][1].vx), None))
    fast = Deadbeat("free", "exact")
    assert fast.solvers["sqpmethod"].kernel is not None  # the compiled call is what is compared
    answers = [fast.make_step(a, t, terrain=terr) for a, t, terr in reqs]
    monkeypatch.setattr(NlpSolver, "kernel", property(lambda self: None))
    slow = Deadbeat("free", "exact")
    for (a, t, terr), got in zip(reqs, answers, strict=True):
        ref = slow.make_step(a, t, terrain=terr)
        assert (got.status, got.solver, got.segment) == (ref.status, ref.solver, ref.segment), (a, t, terr)
        assert (got.control is None) == (ref.control is None)
        if got.control is not None:
            u, v = np.array(got.control.as_list()), np.array(ref.control.as_list())
            assert np.all(np.abs(u - v) <= 1e-8 * np.maximum(1.0, np.abs(v))), (u, v)
    # the far target: no least effort reaches it, and the free mode certifies no closest
    # control (its objective is the effort), so it is failed, as before the compiled call
    assert [r.status for r in answers] == ["ok"] * 4 + ["failed"]
    assert sum(r.solver == "sqpmethod" for r in answers) >= 3  # reached by the compiled call itself
