"""The robot's path in C (issue: warm starts, a faster cold solve, the exact controller in C).

Checked against independent facts: warm and cold solves of the generated program equal the
Python controller (to 1e-8, where the solution is unique); the exact-dynamics controller in C
reaches targets the exact simulator made from known controls (to 1e-9, flown again here by the
Python batch simulator) with the Python exact controller's status; malformed lines keep the
one-answer-per-line rule with ``--warm``; ``deadbeat_batch(start=)`` gives the cold answers;
the robot loop example reaches a scenario's targets on the exact simulator.
"""

import select
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import built_c

from helpers import make
from slipopt import Apex, Params
from slipopt.codegen import generate
from slipopt.control import Deadbeat, deadbeat_batch
from slipopt.exact.batch import step_batch
from slipopt.layouts import APEX, CONTROL

HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="gcc and make are needed to build generated C")
P = Params()
ROOT = Path(__file__).resolve().parents[1]


def _build(folder: Path, model: str, mode: str) -> Path:
    generate(model, mode, folder)
    make(folder, "deadbeat")
    return folder / "deadbeat"


def _run(program: Path, text: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(program), *args], input=text, capture_output=True, text=True, timeout=120)


def _rows(p: subprocess.CompletedProcess) -> list[list[str]]:
    return [line.split() for line in p.stdout.splitlines()]


def _exact_targets(mode: str, n: int, seed: int):
    """Targets the exact simulator reaches from known controls of ``mode`` inside U, from
    seeded apexes: ``(apexes, targets, controls)``."""
    rng = np.random.default_rng(seed)
    apexes, targets, controls = [], [], []
    for _ in range(50 * n):
        if len(targets) == n:
            break
        a = np.array([0.0, rng.uniform(1.15, 1.25), rng.uniform(2.8, 3.2)])
        th, k = rng.uniform(0.2, 0.3), rng.uniform(400, 700)
        # legs a centimetre short of l0 at least: LLC's exact problem within about 2 mm of
        # r_lo = l0 (the edge of its box in s) stalls short of the target in Python too
        leg = rng.uniform(0.95, 0.99)
        u = {"LSC": (th, 1.0, leg, k, k), "TPSC": (th, 1.0, 1.0, k, k * rng.uniform(0.95, 1.1)),
             "LLC": (th, leg, rng.uniform(0.95, 0.99), 500.0, 500.0),
             "free": (th, leg, rng.uniform(0.95, 0.99), k, k * rng.uniform(0.95, 1.1))}[mode]
        b = step_batch(a[None, :], np.array([u]), P)
        (nxt,) = b.apex
        if not b.ok[0] or not (1.05 < nxt[APEX.y] < 1.4 and 2.3 < nxt[APEX.vx] < 3.7):
            continue
        apexes.append(a)
        targets.append(nxt.copy())
        controls.append(u)
    assert len(targets) == n
    return np.array(apexes), np.array(targets), controls


def _lines(apex, target, k=None) -> str:
    return "".join(" ".join(f"{v:.17g}" for v in np.r_[a, t]) + (f" {k!r}" if k else "") + "\n"
                   for a, t in zip(apex, target, strict=True))


@pytest.fixture(scope="module")
def tpsc(tmp_path_factory):
    if not HAVE_CC:
        pytest.skip("gcc and make are needed to build generated C")
    return _build(tmp_path_factory.mktemp("tpsc"), "momentum_vs", "TPSC")


@needs_cc
@pytest.mark.parametrize("mode", ["LSC", "TPSC"])
def test_warm_and_cold_c_equal_python(mode, lsc, tpsc):
    """A run of steps (each apex the target before, as a robot's): the program cold and with
    --warm give the statuses of the Python controller, and its controls to 1e-8."""
    program = lsc / "deadbeat" if mode == "LSC" else tpsc
    rng = np.random.default_rng(4)
    n = 16
    apex = APEX.stack(x=np.cumsum(np.r_[0, rng.uniform(1.6, 1.8, n - 1)]), y=1.2 + 0.02 * rng.standard_normal(n),
                      vx=3.0 + 0.05 * rng.standard_normal(n))
    after = apex.take([n - 1], axis=0) + APEX.pack(x=1.7, y=0.0, vx=0.0)
    target = np.vstack([apex[1:], after])
    text = _lines(apex, target)
    cold, warm = _rows(_run(program, text)), _rows(_run(program, text, "--warm"))
    assert len(cold) == len(warm) == n
    ctrl = Deadbeat(mode, "momentum_vs", solver="gauss_newton")
    for a, t, c, w in zip(apex, target, cold, warm, strict=True):
        r = ctrl.make_step(Apex(*a), Apex(*t))
        assert c[-1] == w[-1] == r.status
        if r.control is not None:
            for row in (c, w):
                u = np.array([float(v) for v in row[:5]])
                assert np.max(np.abs(u - r.control.as_list()) / np.maximum(1, np.abs(u))) <= 1e-8
    assert sum(row[-1] == "ok" for row in cold) >= n - 2


@needs_cc
def test_warm_program_keeps_one_answer_per_line(lsc):
    text = ("0 1.2 3 1.7 1.3 2.5\n"
            "0 1.2 three 1.7 1.3 2.5\n"   # malformed: the start stays the line before's
            "0 1.2 3 40 1.3 2.5\n"        # out of reach: cold after the warm start fails
            "0 1.2 3 1.7 1.3\n"           # too few
            "0 1.2 3 1.7 1.3 2.5\n")
    p = _run(lsc / "deadbeat", text, "--warm")
    assert [r[-1] for r in _rows(p)] == ["ok", "error", "infeasible", "error", "ok"]
    assert p.returncode == 1 and [e.split(":")[0] for e in p.stderr.splitlines()] == ["line 2", "line 4"]
    assert _rows(p)[0] == _rows(p)[-1]  # the same line, warm from an infeasible answer: cold
    bad = _run(lsc / "deadbeat", "", "--hot")
    assert bad.returncode == 2 and "unknown argument" in bad.stderr and bad.stdout == ""


def test_batch_warm_start_gives_the_cold_answers():
    """deadbeat_batch(start=): each row from the previous row's control, then cold if not ok:
    the cold statuses, and the cold controls to 1e-8; a bad start is refused."""
    rng = np.random.default_rng(7)
    n = 60
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.15, 1.25, n), vx=rng.uniform(2.8, 3.2, n))
    target = APEX.stack(x=rng.uniform(1.6, 1.8, n), y=rng.uniform(1.15, 1.25, n), vx=rng.uniform(2.8, 3.2, n))
    for mode, k in (("LSC", None), ("LLC", 500.0)):
        cold = deadbeat_batch(mode, "momentum_vs", apex, target, k=k)
        prev = np.vstack([np.full((1, CONTROL.size), np.nan), cold.control[:-1]])
        warm = deadbeat_batch(mode, "momentum_vs", apex, target, k=k, start=prev)
        assert np.array_equal(warm.status, cold.status)
        ok = cold.ok
        assert ok.sum() >= n // 3
        d = np.abs(warm.control[ok] - cold.control[ok]) / np.maximum(1, np.abs(cold.control[ok]))
        assert d.max() <= 1e-8
        again = deadbeat_batch(mode, "momentum_vs", apex, target, k=k, start=cold)
        assert np.array_equal(again.status, cold.status)
    with pytest.raises(ValueError, match="start must be"):
        deadbeat_batch("LSC", "momentum_vs", apex, target, start=np.zeros((n, 4)))


@pytest.fixture(scope="module")
def exact_programs():
    """The exact controller's program of every mode, the four built at once at -O1 (the same
    IEEE arithmetic as -O2, in half the compile time of the 20,000-line problem), with every
    warning an error; kept between runs as the suite's other generated C (``built_c``)."""
    if not HAVE_CC:
        pytest.skip("gcc and make are needed to build generated C")
    modes = ("LLC", "LSC", "TPSC", "free")

    def build(out):
        folders = {m: out / m for m in modes}
        for m, f in folders.items():
            generate("exact", m, f)
        # warning-free as the maps' are (slipopt's own C held to -Werror, CasADi's by CASADI_CFLAGS)
        makes = [subprocess.Popen(["make", "-s", "-C", str(f), "deadbeat",
                                   "CFLAGS=-std=c99 -Wall -Wextra -pedantic -Werror -O1"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for f in folders.values()]
        assert all(p.wait(timeout=600) == 0 for p in makes)

    root = built_c("exact_programs", build)
    return {m: root / m / "deadbeat" for m in modes}


@needs_cc
@pytest.mark.parametrize("mode", ["LLC", "LSC", "TPSC", "free"])
def test_the_exact_controller_in_c_reaches_exact_targets(mode, exact_programs):
    """Targets the exact simulator made from known controls: the C controller's controls, cold
    and warm, flown again by the batch simulator, land on them to 1e-9, and its status is the
    Python exact controller's."""
    apex, target, _ = _exact_targets(mode, 6, seed={"LLC": 1, "LSC": 2, "TPSC": 3, "free": 4}[mode])
    k = 500.0 if mode == "LLC" else None
    text = _lines(apex, target, k)
    py = Deadbeat(mode, "exact")
    for args in ((), ("--warm",)):
        p = _run(exact_programs[mode], text, *args)
        assert p.returncode == 0, p.stderr
        rows = _rows(p)
        assert len(rows) == len(apex)
        u = np.array([[float(v) for v in row[:5]] for row in rows])
        assert [row[-1] for row in rows] == ["ok"] * len(apex)
        b = step_batch(apex, u, P)
        assert b.ok.all()
        assert np.max(np.abs(b.apex - target)) <= 1e-9
    for a, t in zip(apex, target, strict=True):
        assert py.make_step(Apex(*a), Apex(*t), k=k).status == "ok"


@needs_cc
def test_exact_program_answers_every_line(exact_programs):
    text = ("0 1.2 3 1.7 1.3 2.5\n"
            "0 1.2 3 nope 1.3 2.5\n"
            "0 1.2 3 40 1.3 2.5\n"     # out of reach
            "0 1.2 3 1.7 1.3 2.5\n")
    p = _run(exact_programs["LSC"], text, "--warm")
    status = [r[-1] for r in _rows(p)]
    assert status[0] == status[3] == "ok" and status[1] == "error" and status[2] in ("infeasible", "failed")
    assert p.returncode == 1 and len(p.stderr.splitlines()) == 1


@needs_cc
def test_the_robot_loop_example_tracks_a_scenario(tmp_path):
    """examples/robot_loop.py: the generated exact controller, warm-started, on the exact
    simulator compiled beside it, reaches every target of speed_up to 1e-9."""
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "robot_loop.py"), "--model", "exact",
                        "--mode", "LSC", "--scenario", "speed_up", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    steps = [line.split() for line in p.stdout.splitlines() if line[:1].isdigit()]
    assert len(steps) == 8 and all(s[1] == "ok" for s in steps)
    errors = np.array([[float(v) for v in s[4:7]] for s in steps])
    assert np.max(np.abs(errors)) <= 1e-9


@needs_cc
def test_the_program_answers_a_line_before_the_next_is_written(lsc, tmp_path):
    """The program writes its answers in bulk only while more input is waiting: a caller that
    writes one line and waits for its answer (a robot's controller process) gets it at once."""
    folder = tmp_path / "lsc"
    shutil.copytree(lsc, folder)
    subprocess.run(["make", "-s", "-C", str(folder), "deadbeat"], check=True, capture_output=True)
    p = subprocess.Popen([str(folder / "deadbeat"), "--warm"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True, bufsize=1)
    try:
        for line in ("0 1.2 3 1.7 1.3 2.5", "0 1.2 x 1.7 1.3 2.5", "1.7 1.3 2.5 3.4 1.3 2.5"):
            assert p.stdin is not None and p.stdout is not None
            p.stdin.write(line + "\n")
            p.stdin.flush()
            # the answer within 30 s, or the program is holding it back
            assert select.select([p.stdout], [], [], 30)[0], f"no answer to {line!r}"
            answer = p.stdout.readline().split()
            assert len(answer) == 9 and answer[-1] in ("ok", "error")
    finally:
        p.kill()
        p.wait()
