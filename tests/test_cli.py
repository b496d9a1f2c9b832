"""The JSON-lines interface and the command line."""

import io
import json
import subprocess
import sys
from pathlib import Path

from slipopt import Apex, Control, step
from slipopt.jsonl import run_lines

ROOT = Path(__file__).resolve().parents[1]
REQ = {"model": "exact", "params": {"m": 1, "l0": 1, "g": 9.81},
       "apex": {"x": 0.0, "y": 1.2, "vx": 3.0},
       "control": {"theta_td": 0.3, "r_td": 1.0, "r_lo": 1.0, "k_c": 500, "k_d": 500},
       "terrain": str(ROOT / "problems/terrains/flat.toml")}


def _run(lines):
    out = io.StringIO()
    run_lines(lines, out)
    return [json.loads(s) for s in out.getvalue().splitlines()]


def test_step_line_matches_library():
    (res,) = _run([json.dumps(REQ)])
    ref = step(Apex(0, 1.2, 3.0), Control(0.3, 1, 1, 500, 500))
    assert res["status"] == "ok"
    assert res["apex"] == ref.apex.as_dict()
    assert set(res) >= {"touchdown", "bottom", "liftoff", "stance_time"}
    assert res["liftoff"]["vy"] == ref.liftoff.vy


def test_errors_and_failures_do_not_stop_other_lines():
    hole = dict(REQ, terrain=[{"x0": -5, "x1": 0.5, "height": 0}, {"x0": 0.5, "x1": 2, "height": -1,
                                                                   "foothold": False}])
    lines = ["not json", json.dumps(dict(REQ, control={"theta_td": 2.0, "k_c": 500})), "",
             json.dumps(hole), json.dumps(dict(REQ, model="nope")), json.dumps(REQ),
             json.dumps(dict(REQ, params={"m": -1})), json.dumps({"apex": REQ["apex"]})]
    out = _run(lines)
    assert len(out) == len(lines) - 1  # one answer per non-blank line
    assert [o["status"] for o in out] == ["error", "error", "hole", "error", "ok", "error", "error"]
    assert "theta_td" in out[1]["error"] and "nope" in out[3]["error"] and "m must be" in out[5]["error"]
    assert "control" in out[6]["error"]


def test_defaults_for_optional_fields():
    (res,) = _run([json.dumps({"apex": REQ["apex"], "control": {"theta_td": 0.3, "k_c": 500}})])
    assert res["status"] == "ok" and res["apex"] == _run([json.dumps(REQ)])[0]["apex"]


def test_cli_reads_file_and_exits_zero_with_failures(tmp_path):
    f = tmp_path / "in.jsonl"
    f.write_text(json.dumps(REQ) + "\n" + "{bad\n")
    p = subprocess.run([sys.executable, "-m", "slipopt", "step", "--input", str(f)],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0
    out = [json.loads(s) for s in p.stdout.splitlines()]
    assert [o["status"] for o in out] == ["ok", "error"]


def test_models_lists_exact():
    p = subprocess.run([sys.executable, "-m", "slipopt", "models"], capture_output=True, text=True)
    assert p.returncode == 0
    names = [line.split()[0] for line in p.stdout.splitlines()]
    assert "exact" in names


def test_every_map_is_reachable_by_name_with_the_exact_fields():
    from slipopt.maps import MAPS
    exact = _run([json.dumps(REQ)])[0]
    for name in MAPS:
        req = dict(REQ, model=name)
        if name in ("schwind", "iterative_vs"):
            req["iterations"] = 4
        (res,) = _run([json.dumps(req)])
        assert res["status"] == "ok", (name, res)
        assert set(res) == set(exact), name
        for k, v in exact["touchdown"].items():  # the descent is exact in every model
            assert abs(res["touchdown"][k] - v) <= 1e-12, (name, k)
        assert abs(res["apex"]["y"] - exact["apex"]["y"]) < 0.1


def test_map_options_and_single_stiffness_errors():
    two = dict(REQ, model="geyer", control=dict(REQ["control"], k_d=800))
    bad_it = dict(REQ, model="schwind", iterations=-1)
    wrong = dict(REQ, model="gravity", iterations=3)
    out = _run([json.dumps(two), json.dumps(bad_it), json.dumps(wrong)])
    assert [o["status"] for o in out] == ["error"] * 3
    assert "single-stiffness" in out[0]["error"] and "iterations" in out[1]["error"]
    assert "iterations" in out[2]["error"]


def test_models_lists_every_map():
    from slipopt.maps import MAPS
    p = subprocess.run([sys.executable, "-m", "slipopt", "models"], capture_output=True, text=True)
    lines = p.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == ["exact", *MAPS]
    assert all(len(ln.split(maxsplit=1)) == 2 for ln in lines)


def test_bad_option_types_are_error_lines():
    lines = [json.dumps(dict(REQ, clearance=[1])), json.dumps(dict(REQ, clearance="low")),
             json.dumps(dict(REQ, model="momentum", clearance=None)), json.dumps(dict(REQ, terrain={"a": 1})),
             json.dumps(dict(REQ, apex={"x": 0, "y": "high", "vx": 1}))]
    out = _run(lines)
    assert [o["status"] for o in out] == ["error", "error", "ok", "error", "error"]
    assert "clearance" in out[0]["error"] and "apex.y" in out[4]["error"]
