"""Generated C (issue: code generation): the standalone programs built with gcc must give the
Python map's numbers to 1e-12 and the Python controller's controls to 1e-8, report unreachable
targets as infeasible or failed and survive malformed lines; the batch solver must equal the
single solve; compiled Functions must equal symbolic ones, derivatives included."""

import shutil
import subprocess
import sys
import warnings

import casadi as ca
import numpy as np
import pytest

from helpers import make, random_steps
from slipopt import Apex, Params
from slipopt.codegen import compiled_function, generate
from slipopt.codegen.standalone import _jacobian, map_entries
from slipopt.control import Deadbeat, deadbeat_batch
from slipopt.control.candidates import Candidate
from slipopt.control.problem import effort
from slipopt.control.solvers import Task
from slipopt.layouts import APEX, CONTROL
from slipopt.maps.functions import functions

HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="gcc and make are needed to build generated C")
P = Params()
A = Apex(0.0, 1.2, 3.0)


def _targets(model: str, mode: str, n: int, seed: int):
    """Targets the map itself predicts from known controls of ``mode`` (so each is reachable),
    with their starting apexes."""
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.1, 1.3, n), vx=rng.uniform(2.5, 3.5, n))
    th, k = rng.uniform(0.2, 0.35, n), rng.uniform(350, 700, n)
    legs = {"LSC": (np.ones(n), rng.uniform(0.94, 1.0, n)), "TPSC": (np.ones(n), np.ones(n)),
            "LLC": (rng.uniform(0.93, 0.98, n), rng.uniform(0.93, 0.98, n))}[mode]
    k_d = k * rng.uniform(0.9, 1.2, n) if mode == "TPSC" else k
    u = CONTROL.stack(theta_td=th, r_td=legs[0], r_lo=legs[1], k_c=k, k_d=k_d)
    F = functions(model).apex_map.map(n)
    nxt = np.asarray(F(apex.T, u.T, 0.0, P.m, P.l0, P.g, P.f_wind)[0]).T
    return apex, nxt, k


def _python(mode, model, apex, target, k=None):
    """The Python controller's answer from its grid (a fresh controller: no warm start), with
    Gauss-Newton alone as the C code has."""
    r = Deadbeat(mode, model, solver="gauss_newton").make_step(Apex(*apex), Apex(*target), k=k)
    return r


def _run(program, text):
    return subprocess.run([str(program)], input=text, capture_output=True, text=True, timeout=60)


@needs_cc
def test_standalone_map_equals_python(lsc):
    apex, ctrl = random_steps(40, seed=11, legs=True, k_ratio=(0.7, 1.4))
    lines = "\n".join(" ".join(f"{v:.17g}" for v in np.r_[a, u]) for a, u in zip(apex, ctrl, strict=True))
    p = _run(lsc / "apex_map", lines + "\n")
    assert p.returncode == 0, p.stderr
    got = np.array([[float(v) for v in line.split()] for line in p.stdout.splitlines()])
    F = functions("momentum_vs").apex_map.map(len(apex))
    res = F(apex.T, ctrl.T, 0.0, P.m, P.l0, P.g, P.f_wind)
    want, valid = np.asarray(res[0]).T, np.asarray(res[-1]).ravel()
    assert np.array_equal(got[:, 3], valid > 0.5)
    ok = valid > 0.5
    assert ok.sum() >= 30
    # the same C from the same SX: equal up to the compiler's rounding
    assert np.max(np.abs(got[ok, :3] - want[ok]) / np.abs(want[ok]).clip(1e-3)) <= 1e-12


@needs_cc
def test_standalone_deadbeat_equals_python(lsc):
    apex, target, _ = _targets("momentum_vs", "LSC", 12, seed=3)
    lines = "".join(" ".join(f"{v:.17g}" for v in np.r_[a, t]) + "\n" for a, t in zip(apex, target, strict=True))
    p = _run(lsc / "deadbeat", lines)
    assert p.returncode == 0 and p.stderr == ""
    rows = [line.split() for line in p.stdout.splitlines()]
    assert len(rows) == len(apex)
    for a, t, row in zip(apex, target, rows, strict=True):
        r = _python("LSC", "momentum_vs", a, t)
        assert row[-1] == r.status == "ok"
        u = np.array([float(v) for v in row[:5]])
        assert np.max(np.abs(u - r.control.as_list()) / np.maximum(1, np.abs(u))) <= 1e-8
        # its own prediction reaches the target: the map's, to the solver's tolerance
        assert np.max(np.abs(np.array([float(v) for v in row[5:8]]) - t)) <= 1e-8


@needs_cc
def test_standalone_unreachable_and_malformed_lines(lsc):
    text = ("0 1.2 3 1.7 1.3 2.5\n"        # reachable
            "0 1.2 3 40 1.3 2.5\n"         # 40 m in one hop: out of reach
            "0 1.2 3 1.7 1.3 -2.5\n"       # the mirror: backwards at the next apex
            "0 1.2 three 1.7 1.3 2.5\n"    # malformed: not a number
            "\n"                           # blank: skipped
            "0 1.2 3 1.7 1.3\n"            # too few
            "0 1.2 3 1.7 1.3 2.5 9\n"      # too many
            "0 1.2 3 1.7 -1 2.5\n"         # below the ground
            "0 1.2 3 1.7 1.3 nan\n"        # not finite
            "0 1.2 3 1.7 1.3 2.5\n")       # and it went on
    p = _run(lsc / "deadbeat", text)
    out = [line.split() for line in p.stdout.splitlines()]
    assert [r[-1] for r in out] == ["ok", "infeasible", "infeasible", "error", "error", "error",
                                    "error", "error", "ok"]
    assert p.returncode == 1
    errs = p.stderr.splitlines()
    assert [e.split(":")[0] for e in errs] == ["line 4", "line 6", "line 7", "line 8", "line 9"]
    assert all("error" in e for e in errs)
    # an infeasible answer is an allowed control
    b = Deadbeat("LSC", "momentum_vs").bounds
    u = np.array([float(v) for v in out[1][:5]])
    assert np.all(u >= b.lo - 1e-12) and np.all(u <= b.hi + 1e-12)


@needs_cc
def test_standalone_llc_reads_the_stiffness(tmp_path):
    generate("momentum_vs", "LLC", tmp_path)
    make(tmp_path, "deadbeat")
    apex, target, k = _targets("momentum_vs", "LLC", 6, seed=5)
    lines = "".join(" ".join(f"{v:.17g}" for v in np.r_[a, t, kk]) + "\n"
                    for a, t, kk in zip(apex, target, k, strict=True))
    p = _run(tmp_path / "deadbeat", lines + "0 1.2 3 1.7 1.3 2.5\n0 1.2 3 1.7 1.3 2.5 -5\n")
    rows = [line.split() for line in p.stdout.splitlines()]
    assert [r[-1] for r in rows[-2:]] == ["error", "error"]
    assert "positive" in p.stderr.splitlines()[-1]
    for a, t, kk, row in zip(apex, target, k, rows[:-2], strict=True):
        r = _python("LLC", "momentum_vs", a, t, k=float(kk))
        assert row[-1] == r.status
        if r.status == "ok":
            u = np.array([float(v) for v in row[:5]])
            assert np.max(np.abs(u - r.control.as_list()) / np.maximum(1, np.abs(u))) <= 1e-8
            assert float(row[3]) == kk  # LLC keeps the given stiffness
    assert sum(r[-1] == "ok" for r in rows) >= 4


@pytest.mark.parametrize("mode,model", [("LSC", "momentum_vs"), ("LSC", "gravity_vs"),
                                        ("TPSC", "momentum_vs"), ("LLC", "momentum_vs")])
def test_batch_equals_single_solves(mode, model):
    apex, target, k = _targets(model, mode, 10, seed=7)
    kk = k if mode == "LLC" else None
    b = deadbeat_batch(mode, model, apex, target, k=kk)
    # gravity_vs does not keep LSC's energy balance: its answers are least-squares minima
    assert b.counts()["closest" if model == "gravity_vs" else "ok"] >= 7
    for i in range(len(apex)):
        r = _python(mode, model, apex[i], target[i], None if kk is None else float(kk[i]))
        assert b.status[i] == r.status
        if r.status in ("ok", "closest"):
            assert np.max(np.abs(b.control[i] - r.control.as_list())
                          / np.maximum(1, np.abs(b.control[i]))) <= 1e-8
            assert abs(b.residual[i] - r.residual) <= 1e-9


def test_batch_statuses_and_allowed_controls():
    b = deadbeat_batch("LSC", "momentum_vs", A.as_list(), [[1.7, 1.3, 2.5], [40.0, 1.3, 2.5],
                                                           [1.7, 1.3, -2.5]])
    assert list(b.status) == ["ok", "infeasible", "infeasible"]
    lo, hi = Deadbeat("LSC", "momentum_vs").bounds.lo, Deadbeat("LSC", "momentum_vs").bounds.hi
    assert np.all(b.control >= lo - 1e-12) and np.all(b.control <= hi + 1e-12)
    assert b.residual[0] <= 1e-9 < b.residual[1]


@pytest.mark.parametrize("kwargs,why", [
    (dict(mode="LSC", model="exact"), "exact"),
    (dict(mode="free", model="momentum_vs"), "free"),
    (dict(mode="LSC", model="momentum_vs", apex=[[0, 1.2]]), "(n, 3)"),
    (dict(mode="LSC", model="momentum_vs", target=[[1, np.nan, 2]]), "not finite"),
    (dict(mode="LSC", model="momentum_vs", target=[[1, -0.5, 2]]), "above the ground"),
    (dict(mode="LSC", model="momentum_vs", k=500.0), "LLC's fixed stiffness"),
    (dict(mode="LLC", model="momentum_vs"), "needs the leg stiffness"),
    (dict(mode="LLC", model="momentum_vs", k=-1.0), "k"),
    (dict(mode="LSC", model="nope"), "nope"),
    (dict(mode="LSC", model="momentum_vs", apex=np.zeros((2, 3)) + [0, 1.2, 3],
          target=np.zeros((3, 3)) + [1.7, 1.3, 2.5]), "rows"),
])
def test_batch_bad_input(kwargs, why):
    args = {"apex": A.as_list(), "target": [1.7, 1.3, 2.5], **kwargs}
    with pytest.raises(ValueError, match=None) as e:
        deadbeat_batch(args.pop("mode"), args.pop("model"), **args)
    assert why in str(e.value)


def test_generated_jacobians_match_finite_differences():
    F = functions("momentum_vs").apex_map
    J = _jacobian(F)
    x0 = [np.array([0.0, 1.2, 3.0]), np.array([0.28, 0.97, 0.96, 450.0, 520.0]), 0.0, P.m, P.l0,
          P.g, P.f_wind]
    jac = np.asarray(J(*x0))
    flat = np.concatenate([np.ravel(v) for v in x0])
    sizes = [np.size(v) for v in x0]

    def outputs(v):
        parts, i = [], 0
        for s in sizes:
            parts.append(v[i:i + s])
            i += s
        res = F(*parts)
        return np.concatenate([np.ravel(np.asarray(r)) for r, n in zip(res, F.name_out(), strict=True) if n != "valid"])

    assert jac.shape == (outputs(flat).size, flat.size)
    for j in range(flat.size):
        h = 1e-6 * max(1.0, abs(flat[j]))
        e = np.zeros_like(flat)
        e[j] = h
        fd = (outputs(flat + e) - outputs(flat - e)) / (2 * h)
        # central differences: error ~ h^2 f''' plus rounding eps |f| / h
        assert np.allclose(jac[:, j], fd, rtol=1e-5, atol=1e-6), F.name_in()


def test_map_entries_cover_every_part_with_its_jacobian():
    names = [f.name() for f in map_entries("gravity_vs")]
    parts = ["apex_map", "td_to_bottom", "bottom_to_lo", "td_to_lo", "apex_to_touchdown",
             "liftoff_to_apex"]
    assert names == [n for p in parts for n in (f"gravity_vs_{p}", f"gravity_vs_{p}_jac")]


@needs_cc
def test_compiled_function_equals_symbolic_and_differentiates():
    F = functions("gravity_vs").apex_map
    C = compiled_function(F)
    apex, ctrl = random_steps(20, seed=2, legs=True)
    a, b = F.map(20), C.map(20)
    args = (apex.T, ctrl.T, 0.0, P.m, P.l0, P.g, P.f_wind)
    assert np.max(np.abs(np.asarray(a(*args)[0]) - np.asarray(b(*args)[0]))) <= 1e-13
    s = ca.MX.sym("u", 5)
    a0, u0 = next(zip(apex, ctrl, strict=True))  # the first step
    jf = ca.Function("j", [s], [ca.jacobian(F(a0, s, 0, 1, 1, P.g, 0)[0], s)])
    jc = ca.Function("j", [s], [ca.jacobian(C(a0, s, 0, 1, 1, P.g, 0)[0], s)])
    assert np.max(np.abs(np.asarray(jf(u0)) - np.asarray(jc(u0)))) <= 1e-10


def test_compiled_function_falls_back_without_a_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("SLIPOPT_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    import slipopt.jit as jit

    monkeypatch.setattr(jit, "_LOADED", {})
    x = ca.SX.sym("x")
    f = ca.Function("fallback_probe", [x], [ca.sin(x) * x])
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        g = compiled_function(f)
    assert g is f
    assert any("symbolic" in str(m.message) for m in w)


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "slipopt", *args], capture_output=True, text=True,
                          timeout=300, **kw)


@pytest.mark.parametrize("args,why", [
    (["--model", "momentum_vs", "--mode", "FREE"], "unknown mode"),
    (["--model", "nope"], "nope"),
    (["--model", "geyer", "--mode", "TPSC"], "two-phase"),
    (["--model", "geyer", "--params", "[1]"], "JSON object"),
    (["--model", "geyer", "--bounds", '{"k": [1]}'], "bounds.k"),
])
def test_cli_codegen_refuses_bad_input(tmp_path, args, why):
    p = _cli("codegen", *args, "--out", str(tmp_path / "g"))
    assert p.returncode == 2 and p.stdout == ""
    assert why in p.stderr and len(p.stderr.splitlines()) == 1
    assert not (tmp_path / "g").exists()


def test_cli_codegen_unwritable_out(tmp_path):
    (tmp_path / "file").write_text("x")
    p = _cli("codegen", "--model", "geyer", "--out", str(tmp_path / "file" / "g"))
    assert p.returncode == 2 and "cannot write" in p.stderr and len(p.stderr.splitlines()) == 1


@pytest.mark.parametrize("mode,model", [("LSC", "exact"), ("TPSC", "gravity_vs")])
def test_c_gauss_newton_equals_the_virtual_machine_iteration(mode, model):
    """The C loop (fused line search, the no-decrease stop) and the SX/MX iteration the virtual
    machine runs are one algorithm: the same iterates. The exact problem's Jacobian has a
    structural zero, which once shifted the C driver's entries."""
    ctrl = Deadbeat(mode, model, solver="gauss_newton")
    gn = ctrl.gauss_newton
    if not gn.compiled:
        pytest.skip("no compiled library: the virtual machine is all there is")
    target = Apex(1.7, 1.3, 2.5)
    p = ctrl._p(A, target, 0.0, 0.0)
    lo, hi = ctrl.bounds.lo, ctrl.bounds.hi
    z0 = np.r_[0.3, 600.0, 0.08, 0.06] if model == "exact" else np.r_[0.3, 600.0]
    iterate, z = gn.functions[0], z0.copy()
    for k in (1, 2, 3, 6):
        zc, _, _ = gn.solve(z0, p, lo, hi, max_iter=k)
        while k > 0:
            z = np.asarray(iterate(z, p, lo, hi)[0]).ravel()
            k -= 1
        z0, z = zc[0], z  # continue both from where they are
        assert np.max(np.abs(zc[0] - z) / np.maximum(1, np.abs(z))) <= 1e-13


def test_cli_codegen_writes_the_folder(tmp_path):
    out = tmp_path / "g"
    p = _cli("codegen", "--model", "geyer", "--out", str(out), "--params", '{"m": 2.0}')
    assert p.returncode == 0, p.stderr
    assert "make -C" in p.stdout
    names = {f.name for f in out.iterdir()}
    assert {"slipopt_map.c", "slipopt_db.c", "slipopt_db_config.h", "slipopt_deadbeat.c",
            "slipopt_deadbeat.h", "main.c", "Makefile", "README.md", "bench.c"} <= names
    # the parameters given are the ones compiled in, and the stiffness bounds scale with m
    cfg = (out / "slipopt_db_config.h").read_text()
    assert "#define DB_DEFAULT_M 2.0" in cfg
    assert "#define DB_DEFAULT_ULO {-1.0, 0.8, 0.8, 200.0, 200.0}" in cfg
    assert "m = 2.0 kg" in (out / "README.md").read_text()


def _effort(u):
    """The free mode's cost of a control, by its one definition (slipopt.control.problem)."""
    p = Deadbeat("free", "momentum_vs")._p(A, A, 0.0, 0.0)  # l0 and k_nom are what it reads
    return float(effort(CONTROL.unpack(np.asarray(u, dtype=float)), p))


@needs_cc
def test_standalone_free_mode_is_the_least_effort(tmp_path):
    """The free mode in C is generated sqpmethod started from Gauss-Newton's answer, judged by
    slipopt (Gauss-Newton's answer stays when sqpmethod's is not ok): it must equal the Python
    controller's sqpmethod path, reach the target, and cost no more effort than the first
    control Gauss-Newton finds."""
    generate("momentum_vs", "free", tmp_path)
    make(tmp_path, "deadbeat")
    apex, target, _ = _targets("momentum_vs", "TPSC", 5, seed=9)
    lines = "".join(" ".join(f"{v:.17g}" for v in np.r_[a, t]) + "\n" for a, t in zip(apex, target, strict=True))
    p = _run(tmp_path / "deadbeat", lines)
    rows = [line.split() for line in p.stdout.splitlines()]
    assert [r[-1] for r in rows] == ["ok"] * len(apex), p.stderr
    by = []
    sqp, ctrl = Deadbeat("free", "momentum_vs", solver="sqpmethod"), Deadbeat("free", "momentum_vs")
    for a, t, row in zip(apex, target, rows, strict=True):
        u = np.array([float(v) for v in row[:5]])
        r = sqp.make_step(Apex(*a), Apex(*t))
        assert r.status == "ok"
        by.append(r.solver)
        assert np.max(np.abs(u - r.control.as_list()) / np.maximum(1, np.abs(u))) <= 1e-8
        assert np.max(np.abs(np.array([float(v) for v in row[5:8]]) - t)) <= 1e-8
        gn = ctrl.solvers["gauss_newton"].solve(Task(ctrl._p(Apex(*a), Apex(*t), 0.0, 0.0), Candidate(0, 0.0)), [])
        assert gn.status == "ok"
        assert _effort(u) <= _effort(gn.ev["u"][0]) + 1e-12
    assert by.count("sqpmethod") >= 2  # the least effort, not only a control that reaches


@pytest.mark.parametrize("model", ["momentum_vs", "gravity_vs"])
def test_the_mirror_root_is_never_ok(model):
    """A target at 2.5 m/s backwards cannot end this forward hop: Python and C both refuse it,
    far from it: on momentum_vs as infeasible (the stiffness held on its bound, the prediction
    slowly backwards), on gravity_vs as failed (its best is a mirror root, a prediction moving
    forwards: a root of the model, not a certificate that no other root exists). (A slow
    backward drift is reachable and stays ok; the guard only refuses a prediction of the other
    sign.)"""
    mirror = Apex(1.7, 1.3, -2.5)
    r = Deadbeat("LSC", model, solver="gauss_newton").make_step(A, mirror)
    b = deadbeat_batch("LSC", model, A.as_list(), mirror.as_list())
    assert r.status == b.status[0] == {"momentum_vs": "infeasible", "gravity_vs": "failed"}[model]
    assert r.residual > 0.1 and b.residual[0] > 0.1  # far from it, as it must be
