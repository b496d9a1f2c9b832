"""Reliability of the interfaces: the JSON-lines contract under any input, strict types,
position-independent physics, file-system and scheduler errors, Ctrl-C, resources by name."""

import io
import json
import math
import random
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import run_cli
from slipopt import Apex, Control, Params, Terrain, step, step_batch
from slipopt.jsonl import MAX_DEPTH, MAX_LINE_BYTES, decode_line, run_lines
from slipopt.layouts import APEX, CONTROL, EVENT
from slipopt.maps import map_step

ROOT = Path(__file__).resolve().parents[1]
GOOD = {"apex": {"x": 0.0, "y": 1.2, "vx": 3.0}, "control": {"theta_td": 0.3, "k_c": 500}}


def _answers(lines):
    out = io.StringIO()
    run_lines(lines, out)
    return [json.loads(s) for s in out.getvalue().splitlines()]


def _cli(*args, input=None, cwd=ROOT, timeout=120):
    return subprocess.run([sys.executable, "-m", "slipopt", *args], input=input, cwd=cwd,
                          capture_output=True, timeout=timeout)


def _lines(p):
    return [json.loads(s) for s in p.stdout.decode().splitlines()]


# --- the contract, case by case -------------------------------------------------------------

@pytest.mark.parametrize("line,word", [
    ('{"apex": {"x": 0, "y": 1' + "0" * 400 + ', "vx": 3}, "control": {"theta_td": 0.3, "k_c": 500}}',
     "apex.y must be finite"),
    (json.dumps(dict(GOOD, model=["exact"])), "unknown model"),
    (json.dumps(dict(GOOD, terrain="problems")), "folder"),
    ("[" * 100_000 + "]" * 100_000, "deeper than"),
    (json.dumps(dict(GOOD, apex={"x": 0, "y": "1.2", "vx": 3})), "apex.y must be a number"),
    (json.dumps(dict(GOOD, control={"theta_td": 0.3, "k_c": "500"})), "k_c must be a number"),
    (json.dumps(dict(GOOD, apex={"x": 0, "y": True, "vx": 3})), "apex.y must be a number"),
    (json.dumps(dict(GOOD, terrain=[{"x0": -5, "x1": 5, "height": "0"}])), "height must be a number"),
    ('{"apex": {"x": 0, "y": 1.2, "y": 1.3, "vx": 3}, "control": {"theta_td": 0.3, "k_c": 500}}',
     "duplicate field 'y'"),
    ('{"apex": {"x": 0, "y": NaN, "vx": 3}, "control": {"theta_td": 0.3, "k_c": 500}}', "NaN"),
    (json.dumps(dict(GOOD, apex={"x": 1e12, "y": 1.2, "vx": 3})), "beyond the documented range"),
    (json.dumps(dict(GOOD, model="m" * 1_000_000)), "unknown model"),
    (json.dumps(dict(GOOD, terrain="nope")), "no terrain named 'nope'"),
    ("x" * (MAX_LINE_BYTES + 10), "longer than"),
    (json.dumps(dict(GOOD, control=None)), "control must be an object"),
    (json.dumps(dict(GOOD, control=[0.3, 1, 1, 500, 500])), "control must be an object"),
])
def test_bad_line_is_one_short_error_and_later_lines_are_answered(line, word):
    out = _answers([line, json.dumps(GOOD)])
    assert len(out) == 2 and out[0]["status"] == "error" and out[1]["status"] == "ok"
    assert word in out[0]["error"] and len(out[0]["error"]) <= 400
    assert "internal error" not in out[0]["error"]


def test_nesting_up_to_the_limit_is_parsed():
    ok = "[" * MAX_DEPTH + "]" * MAX_DEPTH
    assert "a request must be a JSON object" in _answers([ok])[0]["error"]


def test_blank_lines_get_no_answer():
    assert len(_answers([json.dumps(GOOD), "", "   ", json.dumps(GOOD) + "\n", "\n"])) == 2


def test_input_file_with_a_bad_byte_answers_every_line(tmp_path):
    f = tmp_path / "in.jsonl"
    f.write_bytes(json.dumps(GOOD).encode() + b"\n" + b'{"apex": "\xff"}\n' + json.dumps(GOOD).encode()
                  + b"\n\n")
    p = _cli("step", "--input", str(f))
    out = _lines(p)
    assert p.returncode == 0 and [o["status"] for o in out] == ["ok", "error", "ok"]
    assert "UTF-8" in out[1]["error"] and p.stderr == b""


def test_closed_output_pipe_ends_quietly(tmp_path):
    f = tmp_path / "in.jsonl"
    f.write_text((json.dumps(dict(GOOD, model="geyer")) + "\n") * 20000)
    p = subprocess.run(f"{sys.executable} -m slipopt step --input {f} | head -1", shell=True,
                       cwd=ROOT, capture_output=True, timeout=120)
    assert len(p.stdout.splitlines()) == 1 and p.stderr == b""


def test_strict_types_in_the_python_api_too():
    with pytest.raises(ValueError, match="apex.y must be a number"):
        Apex(0, "1.2", 3)
    with pytest.raises(ValueError, match="k_c must be a number"):
        Control(0.3, 1, 1, True, 500)
    with pytest.raises(ValueError, match="m must be a number"):
        Params(m="1")
    with pytest.raises(ValueError, match="finite"):
        Apex(0, 10**400, 3)


# --- position-independent physics -------------------------------------------------------

def _close(a, b, x_shift):
    """Two step answers agree to 1e-9 relative, the second being ``x_shift`` further on."""
    for key in ("touchdown", "bottom", "liftoff", "apex"):
        for f, v in a[key].items():
            w = b[key][f] - (x_shift if f == "x" else 0.0)
            assert abs(w - v) <= 1e-9 * max(1.0, abs(v)), (key, f, v, w)
    assert abs(b["x_toe"] - x_shift - a["x_toe"]) <= 1e-9 * max(1.0, abs(a["x_toe"]))


@pytest.mark.parametrize("model", ["exact", "gravity_vs"])
def test_the_same_step_far_along_x_is_the_same_step(model):
    u = Control(0.3, 0.95, 0.97, 600.0, 700.0)
    near = Terrain.from_toml(ROOT / "problems/terrains/steps.toml")
    far = near.shifted(-1e6)
    run = (lambda a, t: step(a, u, terrain=t)) if model == "exact" else (
        lambda a, t: map_step(model, a, u, terrain=t))
    a0, a1 = run(Apex(2.5, 1.3, 3.0), near), run(Apex(1e6 + 2.5, 1.3, 3.0), far)
    assert a0.ok and a1.ok
    _close(a0.as_dict(), a1.as_dict(), 1e6)


def test_the_batch_simulator_is_position_independent():
    apex = APEX.stack(x=[0.0, 1e6, -1e6 + 0.5], y=[1.3] * 3, vx=[3.0] * 3)
    ctrl = CONTROL.stack(theta_td=[0.3] * 3, r_td=[0.95] * 3, r_lo=[0.97] * 3, k_c=[600.0] * 3,
                         k_d=[700.0] * 3)
    br = step_batch(apex, ctrl)
    for i in (1, 2):
        for rows, j in ((br.liftoff, EVENT.x), (br.apex, APEX.x)):
            assert abs(rows[i, j] - apex[i, APEX.x] - rows[0, j]) <= 1e-9
        assert np.allclose(br.liftoff[i, EVENT.vx:], br.liftoff[0, EVENT.vx:], rtol=1e-9, atol=1e-12)


# --- throughput and latency -----------------------------------------------------------------

def test_batched_lines_equal_the_reference_line_by_line():
    rng = np.random.default_rng(11)
    lines = []
    for i in range(60):
        req = {"apex": {"x": float(rng.uniform(-5, 5)), "y": float(rng.uniform(1.1, 1.5)),
                        "vx": float(rng.uniform(0, 5))},
               "control": {"theta_td": float(rng.uniform(-0.1, 0.5)), "r_td": float(rng.uniform(0.92, 1)),
                           "k_c": float(rng.uniform(150, 900)), "k_d": float(rng.uniform(150, 900))}}
        if i % 3 == 0:
            req["terrain"] = [{"x0": -10, "x1": 10, "height": 0.2}]
            req["apex"]["y"] += 0.2
        if i % 7 == 0:
            req["clearance"] = 1.2
        lines.append(json.dumps(req))
    batched = _answers(lines)  # one group: exact steps on one segment go through step_batch
    one_by_one = [_answers([line])[0] for line in lines]
    assert sum(a["status"] == "ok" for a in batched) >= 30
    for a, b in zip(batched, one_by_one, strict=True):
        assert a["status"] == b["status"] and a.get("message") == b.get("message")
        if "apex" in a:
            _close(b, a, 0.0)


def test_a_line_arriving_alone_is_answered_before_the_input_ends():
    p = subprocess.Popen([sys.executable, "-m", "slipopt", "step"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    try:
        for _ in range(2):
            p.stdin.write((json.dumps(GOOD) + "\n").encode())
            p.stdin.flush()
            assert json.loads(p.stdout.readline())["status"] == "ok"  # stdin is still open
    finally:
        p.stdin.close()
        p.wait(timeout=30)
    assert p.returncode == 0


# --- Ctrl-C -------------------------------------------------------------------------------

def test_ctrl_c_stops_step_with_one_line():
    p = subprocess.Popen([sys.executable, "-m", "slipopt", "step"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    p.stdin.write((json.dumps(GOOD) + "\n").encode())
    p.stdin.flush()
    assert json.loads(p.stdout.readline())["status"] == "ok"
    p.send_signal(signal.SIGINT)
    p.wait(timeout=10)
    err = p.stderr.read().decode()
    assert p.returncode == 130 and err == "slipopt step: interrupted\n"


def test_a_ctrl_c_while_the_parser_is_built_says_the_commands_own_words():
    # the signal before the arguments are parsed (sent by the parser's builder itself, as a
    # loaded machine's 0.5 s may fall there): exit 130 with the command's own line, as later
    code = ("import os, signal, sys; from slipopt import cli; build = cli._parser\n"
            "def parser():\n    os.kill(os.getpid(), signal.SIGINT)\n    return build()\n"
            "cli._parser = parser; sys.exit(cli.main(['accuracy', 'table3_2', '--quick']))")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, timeout=60)
    assert p.returncode == 130
    assert p.stderr.decode() == "slipopt accuracy: interrupted; run again to resume from the cached chunks\n"


def test_ctrl_c_at_any_time_leaves_a_study_that_resumes_to_the_same_summary(tmp_path, capfd, monkeypatch):
    ref = tmp_path / "ref"
    assert run_cli(capfd, monkeypatch, ["accuracy", "table3_2", "--quick", "--out", ref], tmp_path)[0] == 0
    out = tmp_path / "run"
    stopped = 0
    # the signal at times spread over a run (start-up, the chunks, the summary and figures), once
    # with worker processes; each stopped run leaves its chunks for the next
    for k, after in enumerate((0.5, 1.0, 1.6, 2.4, 3.2)):
        args = ["accuracy", "table3_2", "--quick", "--out", str(out)] + (["--workers", "2"] if k == 2 else [])
        p = subprocess.Popen([sys.executable, "-m", "slipopt", *args], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(after)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
        if p.returncode == 130:
            stopped += 1
            assert err.decode() == ("slipopt accuracy: interrupted; run again to resume from the "
                                    "cached chunks\n")
        else:
            assert p.returncode == 0, err
    assert stopped >= 3
    p = _cli("accuracy", "table3_2", "--quick", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert (out / "summary.json").read_text() == (ref / "summary.json").read_text()
    assert not list(out.rglob(".slipopt-*"))


# --- file-system, scheduler and figure errors -------------------------------------------------

def _one_error_line(p, *words):
    err = p.stderr.decode()
    assert p.returncode == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


def test_accuracy_output_that_cannot_be_written(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    _one_error_line(_cli("accuracy", "table3_1", "--quick", "--out", str(f)), str(f), "a file")
    _one_error_line(_cli("accuracy", "table3_1", "--quick", "--out", "/proc/slipopt/out"), "/proc")


def test_demo_errors(tmp_path):
    _one_error_line(_cli("demo", "--out", "/nonexistent/d.png"), "/nonexistent")
    _one_error_line(_cli("demo", "--out", str(tmp_path / "d.xyz")), "xyz")
    _one_error_line(_cli("demo", "--out", str(tmp_path / "d.png"), "--terrain", "README.md"),
                    "README.md", "TOML")
    _one_error_line(_cli("demo", "--out", str(tmp_path / "d.png"), "--terrain", "nope.toml"),
                    "nope.toml", "does not exist")


def test_step_input_that_cannot_be_read(tmp_path):
    _one_error_line(_cli("step", "--input", str(tmp_path / "missing.jsonl")), "missing.jsonl")
    _one_error_line(_cli("step", "--input", str(tmp_path)), "folder")


# --- limits and names -----------------------------------------------------------------------

def test_huge_studies_are_refused_unless_forced(tmp_path):
    f = tmp_path / "huge.toml"
    f.write_text('name = "huge"\n[grid]\napex_height = {start = 1.1, stop = 1.5, count = 2000}\n'
                 'speed = {start = 0, stop = 5, count = 2000}\nk_c = {start = 300, stop = 900, count = 2000}\n'
                 'rel_angle = {values = [0.0]}\n')
    p = _cli("accuracy", str(f), "--out", str(tmp_path / "o"), timeout=60)
    _one_error_line(p, "8,000,000,000 samples", "--force")


@pytest.mark.parametrize("workers", ["0", "-2"])
def test_workers_must_be_at_least_one(workers, tmp_path):
    p = _cli("accuracy", "table3_1", "--quick", "--out", str(tmp_path), "--workers", workers)
    assert p.returncode == 2 and b"a whole number from 1 to 64" in p.stderr


def test_study_names_are_names_not_paths(tmp_path):
    _one_error_line(_cli("accuracy", "../../evil", "--out", str(tmp_path)), "evil")


def test_names_resolve_from_any_folder(tmp_path):
    line = json.dumps(dict(GOOD, terrain="steps")) + "\n"
    here = _lines(_cli("step", input=line.encode(), cwd=tmp_path))
    at_root = _lines(_cli("step", input=line.replace('"steps"', '"problems/terrains/steps.toml"').encode()))
    assert here == at_root and here[0]["status"] == "ok"


def test_installed_package_works_from_an_empty_folder(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    # the dependencies come from this interpreter's own site-packages, a venv's too (a venv's
    # "system" packages are its base interpreter's, which need not have casadi)
    child = subprocess.run([str(venv / "bin" / "python"), "-c",
                            "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                           capture_output=True, text=True, check=True).stdout.strip()
    ours = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    (Path(child) / "_slipopt_test_parent.pth").write_text("\n".join(sorted(ours)) + "\n")
    pip = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "--no-deps", str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr
    exe, empty = str(venv / "bin" / "slipopt"), tmp_path / "empty"
    empty.mkdir()
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import slipopt; print(slipopt.__file__)"],
                           capture_output=True, text=True, cwd=empty)
    assert str(venv) in where.stdout  # the installed copy, not the checkout
    demo = subprocess.run([exe, "demo", "--out", "d.png"], cwd=empty, capture_output=True, text=True)
    assert demo.returncode == 0 and (empty / "d.png").stat().st_size > 10000, demo.stderr
    line = json.dumps(dict(GOOD, terrain="steps")) + "\n"
    st_ = subprocess.run([exe, "step"], input=line, cwd=empty, capture_output=True, text=True)
    assert json.loads(st_.stdout)["status"] == "ok", st_.stderr
    acc = subprocess.run([exe, "accuracy", "table3_1", "--quick"], cwd=empty, capture_output=True, text=True)
    assert acc.returncode == 0 and (empty / "out/accuracy/table3_1_quick/summary.json").exists(), acc.stderr


# --- the contract under any input (hypothesis) ----------------------------------------------

_json = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False)
                     | st.text(max_size=20),
                     lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
                     max_leaves=12)
_requestish = st.fixed_dictionaries({}, optional={
    "model": st.sampled_from(["exact", "geyer", "momentum_vs", "nope"]) | _json,
    "apex": st.fixed_dictionaries({"x": st.floats(-3, 3), "y": st.floats(0.5, 2.5),
                                   "vx": st.floats(-5, 5)}) | _json,
    "control": st.fixed_dictionaries({"theta_td": st.floats(-1, 1), "k_c": st.floats(50, 3000)},
                                     optional={"r_td": st.floats(0.5, 1.1),
                                               "k_d": st.floats(50, 3000) | _json}) | _json,
    "terrain": st.sampled_from(["steps", "flat", "nope"]) | _json, "params": _json, "clearance": _json})


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.binary(max_size=60) | _json.map(json.dumps) | _requestish.map(json.dumps), max_size=8))
def test_one_answer_per_non_blank_line_whatever_the_lines_hold(lines):
    raw = [x.encode() if isinstance(x, str) else x.replace(b"\n", b" ") for x in lines]
    expected = sum(1 for x in raw if x.strip())
    out = _answers(raw)
    assert len(out) == expected
    for o in out:
        assert isinstance(o, dict) and o["status"] in (
            "ok", "error", "hole", "toe_wall", "body_collision", "no_liftoff", "fall", "low_apex", "invalid")
        if o["status"] == "error":
            assert "internal error" not in o["error"] and len(o["error"]) <= 400
        else:
            assert all(math.isfinite(v) for ev in ("touchdown", "liftoff") if ev in o for v in o[ev].values())


def test_arbitrary_bytes_through_the_command(tmp_path):
    rng = random.Random(2)
    lines = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80))).replace(b"\n", b"") for _ in range(40)]
    lines += [json.dumps(GOOD).encode()] * 3
    rng.shuffle(lines)
    f = tmp_path / "noise.bin"
    f.write_bytes(b"\n".join(lines) + b"\n")
    p = _cli("step", "--input", str(f))
    assert p.returncode == 0 and p.stderr == b""
    out = _lines(p)
    assert len(out) == sum(1 for x in lines if x.strip()) and sum(o["status"] == "ok" for o in out) == 3


# --- slipopt deadbeat inherits the contract -------------------------------------------------

DB_GOOD = {"mode": "LSC", "apex": {"x": 0.0, "y": 1.2, "vx": 3.0}, "target": {"x": 1.7, "y": 1.3, "vx": 2.5}}


def test_deadbeat_command_answers_every_non_blank_line_in_order(tmp_path):
    rng = random.Random(3)
    noise = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 60))).replace(b"\n", b"")
             for _ in range(12)]
    good = [json.dumps(dict(DB_GOOD, target={"x": 1.6 + 0.02 * i, "y": 1.3, "vx": 2.5})).encode()
            for i in range(4)]
    lines = noise + good + [b"", b"  ", b'{"mode": "LSC", "apex": "\xff"}']
    rng.shuffle(lines)
    f = tmp_path / "in.bin"
    f.write_bytes(b"\n".join(lines) + b"\n")
    p = _cli("deadbeat", "--input", str(f))
    out = _lines(p)
    assert p.returncode == 0 and p.stderr == b""
    assert len(out) == sum(1 for x in lines if x.strip())
    answered = [o for o in out if o["status"] != "error"]
    # the good lines, in their order: each reaches its own target
    order = [json.loads(x)["target"]["x"] for x in lines if x in good]
    assert [o["status"] for o in answered] == ["ok"] * 4
    assert [round(o["predicted"]["x"], 9) for o in answered] == [round(x, 9) for x in order]
    assert all("internal error" not in o["error"] for o in out if o["status"] == "error")


def test_ctrl_c_stops_deadbeat_with_one_line():
    p = subprocess.Popen([sys.executable, "-m", "slipopt", "deadbeat"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    p.stdin.write((json.dumps(DB_GOOD) + "\n").encode())
    p.stdin.flush()
    assert json.loads(p.stdout.readline())["status"] == "ok"  # answered while stdin is open
    p.send_signal(signal.SIGINT)
    p.wait(timeout=10)
    assert p.returncode == 130 and p.stderr.read().decode() == "slipopt deadbeat: interrupted\n"


def test_deadbeat_closed_output_pipe_ends_quietly(tmp_path):
    f = tmp_path / "in.jsonl"
    f.write_text((json.dumps(DB_GOOD) + "\n") * 3000)
    p = subprocess.run(f"{sys.executable} -m slipopt deadbeat --input {f} | head -1", shell=True,
                       cwd=ROOT, capture_output=True, timeout=120)
    assert len(p.stdout.splitlines()) == 1 and p.stderr == b""


# --- defaults and limits of the JSON lines -----------------------------------------------------

def test_control_defaults_are_the_rest_length_and_one_stiffness():
    u = Control.from_dict({"theta_td": 0.3, "k_c": 700.0, "r_td": 0.95})
    assert (u.r_td, u.r_lo, u.k_c, u.k_d) == (0.95, 1.0, 700.0, 700.0)
    assert Control.from_dict({"theta_td": 0.3, "k_c": 700.0, "r_td": 1.1}, l0=1.2).r_lo == 1.2


def test_a_json_step_without_r_lo_lifts_off_at_rest_length():
    line = json.dumps({"model": "exact", "apex": {"x": 0, "y": 1.2, "vx": 3},
                       "control": {"theta_td": 0.3, "k_c": 500, "r_td": 0.95}})
    out = io.StringIO()
    run_lines([line], out)
    ans = json.loads(out.getvalue())
    assert ans["status"] == "ok"
    assert ans["liftoff"]["r"] == pytest.approx(1.0, abs=1e-9)  # the liftoff event r = r_lo = l0
    assert ans["touchdown"]["r"] == pytest.approx(0.95, abs=1e-12)


def test_json_depth_limit_is_exactly_32_levels():
    nested = []
    for _ in range(31):
        nested = [nested]
    assert decode_line("[" * 32 + "]" * 32) == nested
    with pytest.raises(ValueError, match="deeper than 32 levels"):
        decode_line("[" * 33 + "]" * 33)
    # brackets inside strings do not count
    assert decode_line(json.dumps({"a": "[" * 40})) == {"a": "[" * 40}


@pytest.mark.parametrize("kind", [bytes, str])
def test_json_line_limit_is_exactly_one_mebibyte(kind):
    body = '{"a": "' + "x" * ((1 << 20) - 9) + '"}'
    assert len(body) == 1 << 20
    assert decode_line(kind(body, "ascii") if kind is bytes else body) == {"a": "x" * ((1 << 20) - 9)}
    longer = body[:-2] + 'x"}'
    with pytest.raises(ValueError, match="longer than 1048576 bytes"):
        decode_line(kind(longer, "ascii") if kind is bytes else longer)
