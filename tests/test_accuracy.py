"""Accuracy studies: grids, validity against the reference simulator, caching and resumption,
local processes and Dask, summaries, figures and the study-file checks."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slipopt import Apex, Control, neutral_angle, step
from slipopt.accuracy.metrics import pe_ap, pe_lov
from slipopt.accuracy.run import check_size, run_study
from slipopt.accuracy.study import load_study
from slipopt.accuracy.summary import summarize

ROOT = Path(__file__).resolve().parents[1]
Q1 = ROOT / "problems/studies/table3_1_quick.toml"
Q2 = ROOT / "problems/studies/table3_2_quick.toml"


@pytest.fixture(scope="module")
def quick1():
    return run_study(load_study(Q1), progress=False)


def test_full_grids_have_the_thesis_sample_counts():
    assert load_study(ROOT / "problems/studies/table3_1.toml").size == 25500
    assert load_study(ROOT / "problems/studies/table3_2.toml").size == 258570


def test_random_study_draws_the_printed_box_reproducibly():
    st = load_study(ROOT / "problems/studies/table3_2_random.toml")
    assert st.random and st.size == 258570
    s = st.samples()
    printed = {"apex_height": (1.1, 1.5), "speed": (0.0, 5.0), "k_c": (250.0, 1000.0),
               "k_ratio": (0.5, 2.0), "rel_angle": (-0.25, 0.25)}
    for a, (lo, hi) in printed.items():
        assert lo <= s[a].min() < lo + 0.001 * (hi - lo) and hi - 0.001 * (hi - lo) < s[a].max() <= hi
    # the slow end that the grid's speed axis (from 0.5 m/s) leaves out is sampled
    assert (s["speed"] < 0.5).mean() == pytest.approx(0.1, abs=0.005)
    assert all(np.array_equal(s[a], v) for a, v in st.samples().items())


def test_random_study_gives_every_sample_its_own_neutral_angle():
    st = load_study(ROOT / "problems/studies/table3_2_random_quick.toml")
    r = run_study(st, progress=False)
    s = r.samples
    assert st.size == 300 and 0.5 < r.valid.mean() < 1
    for i in (0, 17, 211):
        th = neutral_angle(Apex(0, s["apex_height"][i], s["speed"][i]), s["k_c"][i],
                           s["k_c"][i] * s["k_ratio"][i], definition="vertical_bottom")
        assert s["theta_td"][i] - s["rel_angle"][i] == pytest.approx(th, abs=1e-10)
    summ = summarize(r)
    assert summ["sampling"] == {"kind": "random", "count": 300, "seed": 2009} and "grid" not in summ
    e = summ["methods"]["momentum_vs"]
    assert sum(b["pe_ap"]["count"] for b in e["by_rel_angle"]) == e["pe_ap"]["count"]


def test_quick_counts_and_validity_match_the_reference_simulator(quick1):
    st = quick1.study
    assert st.size == 2 * 5 * 4 * 8 == len(quick1.valid)
    s = quick1.samples
    rng = np.random.default_rng(0)
    for i in rng.choice(st.size, 30, replace=False):
        a = Apex(0.0, s["apex_height"][i], s["speed"][i])
        u = Control.passive(s["theta_td"][i], s["k_c"][i])
        r = step(a, u, clearance=st.min_apex_height)
        valid = r.ok and (1.0 - r.bottom.r) <= st.max_compression
        assert valid == quick1.valid[i], i
        if valid:
            assert np.allclose(quick1.exact["apex"][i], r.apex.as_list(), atol=1e-8)


def test_neutral_angles_are_the_scalar_ones(quick1):
    # every sample's touchdown angle is the scalar search's neutral angle plus its relative angle
    s = quick1.samples
    for i in (0, 8 * 7, 8 * 13 + 3):
        th = neutral_angle(Apex(0, s["apex_height"][i], s["speed"][i]), s["k_c"][i])
        assert s["theta_td"][i] - s["rel_angle"][i] == pytest.approx(th, abs=1e-10)


def test_errors_are_finite_on_valid_samples_and_summary_has_its_fields(quick1):
    v = quick1.valid
    assert 0 < v.sum() < v.size
    summ = summarize(quick1)
    assert summ["samples"] == 320 and summ["valid"] == int(v.sum())
    for m in quick1.study.methods:
        ok = v & quick1.predictions[m]["valid"]
        assert np.isfinite(quick1.pe_ap[m][ok]).all() and np.isfinite(quick1.pe_lov[m][ok]).all()
        e = summ["methods"][m]
        for key in ("pe_ap", "pe_lov"):
            assert set(e[key]) == {"count", "mean", "std", "max"}
            assert e[key]["mean"] == pytest.approx(np.nanmean(getattr(quick1, key)[m][v]))
        assert sum(b["pe_ap"]["count"] for b in e["by_rel_angle"]) == e["pe_ap"]["count"]
        assert len(e["by_k_ratio"]) == 1


def test_resumed_run_equals_uninterrupted(tmp_path):
    st = load_study(Q2)
    full = run_study(st, progress=False)
    with pytest.raises(KeyboardInterrupt):
        run_study(st, tmp_path, progress=False, stop_after=1)
    assert len(list((tmp_path / "truth").glob("*.npz"))) == 1
    resumed = run_study(st, tmp_path, progress=False)
    assert len(list((tmp_path / "truth").glob("*.npz"))) == -(-st.size // st.chunk)
    _assert_same(full, resumed)
    again = run_study(st, tmp_path, progress=False)  # all from cache
    _assert_same(full, again)


def test_cache_of_another_grid_is_refused(tmp_path):
    run_study(load_study(Q2), tmp_path, progress=False)
    with pytest.raises(ValueError, match="different study"):
        run_study(load_study(Q1), tmp_path, progress=False)


def test_local_processes_and_dask_equal_the_serial_run(tmp_path):
    pytest.importorskip("distributed")
    from dask.distributed import LocalCluster

    st = load_study(Q2)
    serial = run_study(st, progress=False)
    _assert_same(serial, run_study(st, tmp_path / "w", workers=2, progress=False))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        _assert_same(serial, run_study(st, tmp_path / "d", scheduler=c.scheduler_address, progress=False))


RUNNER_SCRIPT = """
from slipopt.runner import Runner

def main():
    got = {}
    Runner(2, None).run(pow, [(k, (2, k)) for k in range(4)], got.__setitem__, lambda _: None)
    print(sorted(got.items()))

GUARD
"""


@pytest.mark.parametrize("guard, works", [("if __name__ == '__main__':\n    main()", True), ("main()", False)])
def test_worker_processes_from_a_script_need_its_main_guard(tmp_path, guard, works):
    # each worker is spawned (a fork copies the locks other threads hold) and imports the main
    # script again: a script without the guard starts workers from each worker, and is told why
    script = tmp_path / "build.py"
    script.write_text(RUNNER_SCRIPT.replace("GUARD", guard))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    if works:
        assert out.returncode == 0 and out.stdout.strip() == "[(0, 1), (1, 2), (2, 4), (3, 8)]", out.stderr
    else:
        assert out.returncode != 0 and 'if __name__ == "__main__":' in out.stderr.splitlines()[-1], out.stderr


def _assert_same(a, b):
    assert (a.valid == b.valid).all()
    assert np.array_equal(a.exact["apex"], b.exact["apex"], equal_nan=True)
    for m in a.study.methods:
        assert np.array_equal(a.pe_ap[m], b.pe_ap[m], equal_nan=True)
        assert np.array_equal(a.pe_lov[m], b.pe_lov[m], equal_nan=True)


def test_cli_writes_summary_table_and_figures(tmp_path):
    p = subprocess.run([sys.executable, "-m", "slipopt", "accuracy", "table3_2", "--quick", "--out",
                        str(tmp_path)], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    summ = json.loads((tmp_path / "summary.json").read_text())
    ref = summarize(run_study(load_study(Q2), progress=False))
    assert summ["valid"] == ref["valid"]
    for m, e in ref["methods"].items():
        assert summ["methods"][m]["pe_ap"]["mean"] == pytest.approx(e["pe_ap"]["mean"], rel=1e-12)
    for f in ("errors_bar", "error_vs_rel_angle", "best_method", "error_vs_k_ratio",
              "map2d_k_ratio_rel_angle", "map2d_k_ratio_k_c"):
        assert (tmp_path / f"{f}.png").stat().st_size > 10000
    import gzip
    with gzip.open(tmp_path / "samples.csv.gz", "rt") as fh:
        header = fh.readline().strip().split(",")
        rows = fh.read().strip().splitlines()
    assert len(rows) == 270 and "momentum_vs_pe_ap" in header


BASE = """name = "t"
[grid]
apex_height = {start = 1.1, stop = 1.5, count = 2}
speed = {start = 0.0, stop = 4.0, count = 2}
k_c = {values = [500.0]}
rel_angle = {values = [0.0]}
"""


@pytest.mark.parametrize("extra,word", [
    ("colour = 1\n", "top level"),
    ("[methods]\nnames = ['nope']\n", "methods.names"),
    ("[methods]\nnames = ['gravity_vs']\n[methods.options.gravity_vs]\niterations = 3\n",
     "methods.options.gravity_vs"),
    ("[methods]\nnames = ['schwind']\n[methods.options.schwind]\niterations = -2\n",
     "methods.options.schwind"),
    ("[validity]\nmax_compression = 'a'\n", "validity.max_compression"),
    ("[bins]\nrel_angle = [0.2, 0.1]\n", "bins.rel_angle"),
    ("neutral = 'level'\n", "neutral"),
    ("chunk = 0\n", "chunk"),
    ("[params]\nm = -1\n", "params"),
])
def test_bad_study_files_name_the_field(tmp_path, extra, word):
    f = tmp_path / "s.toml"
    top, rest = (extra, "") if not extra.startswith("[") else ("", extra)
    f.write_text(top + BASE + rest)
    with pytest.raises(ValueError, match=word.replace(".", r"\.")):
        load_study(f)


@pytest.mark.parametrize("grid,word", [
    ("apex_height = {start = 1.1, stop = 1.5}\n", "grid.apex_height"),
    ("apex_height = {start = 1.1, stop = 1.5, count = 1.5}\n", "grid.apex_height.count"),
    ("apex_height = {values = []}\n", "grid.apex_height.values"),
    ("apex_height = {values = [-1.0]}\n", "grid.apex_height"),
    ("height = {values = [1.2]}\n", "grid"),
])
def test_bad_grid_axes(tmp_path, grid, word):
    lines = [ln for ln in BASE.splitlines() if not ln.startswith("apex_height")]
    f = tmp_path / "s.toml"
    f.write_text("\n".join(lines) + "\n" + grid)
    with pytest.raises(ValueError, match=word.replace(".", r"\.")):
        load_study(f)


def test_single_stiffness_method_on_a_two_phase_grid(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(BASE + "k_ratio = {values = [0.5, 1.0]}\n[methods]\nnames = ['geyer']\n")
    with pytest.raises(ValueError, match="single-stiffness"):
        load_study(f)


RANDOM = """name = "r"
[sampling]
kind = "random"
count = 10
seed = 1
[box]
apex_height = [1.1, 1.5]
speed = [0.0, 4.0]
k_c = [500.0]
rel_angle = [-0.1, 0.1]
"""


@pytest.mark.parametrize("old,new,word", [
    ("count = 10", "count = 0", "sampling.count"),
    ("seed = 1", "seed = -1", "sampling.seed"),
    ("speed = [0.0, 4.0]", "speed = [4.0, 0.0]", "box.speed"),
    ("speed = [0.0, 4.0]", "speed = [-1.0, 4.0]", "box.speed"),
    ("[box]", "[grid]", "sampling"),
    ('kind = "random"', 'kind = "sobol"', "sampling"),
    ("rel_angle = [-0.1, 0.1]\n", "", "box"),
])
def test_bad_random_study_files_name_the_field(tmp_path, old, new, word):
    f = tmp_path / "r.toml"
    f.write_text(RANDOM.replace(old, new))
    with pytest.raises(ValueError, match=word.replace(".", r"\.")):
        load_study(f)


def test_models_table_and_its_older_name_are_the_same(tmp_path):
    new = BASE + "[models]\nnames = ['schwind', 'sq']\n[models.options.sq]\nmodel = 'schwind'\nbottom = 'quartic'\n"
    old = BASE + "[methods]\nnames = ['schwind', 'sq']\n[methods.options.sq]\nmethod = 'schwind'\nbottom = 'quartic'\n"
    (tmp_path / "a.toml").write_text(new)
    (tmp_path / "b.toml").write_text(old)
    a, b = load_study(tmp_path / "a.toml"), load_study(tmp_path / "b.toml")
    assert a.methods == b.methods == ("schwind", "sq") and a.options == b.options
    assert a.method_of("sq") == "schwind" and a.method_options("sq") == {"bottom": "quartic"}


# --- the error measures on worked examples -----------------------------------------------------

def test_pe_ap_on_a_worked_example():
    # toe at x = 1: exact apex (2, 1) is (1, 1) in the toe's frame, |.| = sqrt(2); the prediction
    # misses by 0.1 in height: 100 * 0.1 / sqrt(2) = 7.0711 % (about the origin it would be 4.47 %)
    assert pe_ap([[2.0, 1.0, 3.0]], [[2.0, 1.1, 3.0]], x_toe=1.0)[0] == pytest.approx(
        100 * 0.1 / np.sqrt(2), rel=1e-12)
    # the ground's height is the frame's origin too
    assert pe_ap([[2.0, 1.5, 3.0]], [[2.0, 1.6, 3.0]], x_toe=1.0, y_ground=0.5)[0] == pytest.approx(
        100 * 0.1 / np.sqrt(2), rel=1e-12)


def test_pe_lov_on_a_worked_example():
    # exact (3, 4), |.| = 5; predicted (3, 5): 100 * 1 / 5 = 20 % (by the prediction's norm: 17.1 %)
    assert pe_lov([[3.0, 4.0]], [[3.0, 5.0]])[0] == pytest.approx(20.0, rel=1e-12)


# --- the study loader at its boundaries --------------------------------------------------------

def _study(tmp_path, grid, extra=""):
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\n[grid]\n' + grid + extra)
    return f


GRID = ('apex_height = {start = 1.1, stop = 1.5, count = 2}\nspeed = {start = 1, stop = 5, count = 2}\n'
        'k_c = {start = 300, stop = 900, count = 2}\nrel_angle = {values = [0.0]}\n')


def test_a_study_without_validity_takes_table_3_1s_limits(tmp_path):
    s = load_study(_study(tmp_path, GRID))
    assert (s.min_apex_height, s.max_compression) == (1.0, 0.25)


def test_a_grid_axis_needs_at_least_one_point(tmp_path):
    with pytest.raises(ValueError, match="positive integer"):
        load_study(_study(tmp_path, GRID.replace("count = 2}\nk_c", "count = 0}\nk_c")))


def test_the_size_limit_is_five_million_samples(tmp_path):
    def grid(speeds, ks):
        return GRID.replace("speed = {start = 1, stop = 5, count = 2}",
                            f"speed = {{start = 1, stop = 5, count = {speeds}}}").replace(
            "k_c = {start = 300, stop = 900, count = 2}", f"k_c = {{start = 300, stop = 900, count = {ks}}}")
    at = load_study(_study(tmp_path, grid(1000, 2500)))
    assert at.size == 2 * 1000 * 2500 == 5_000_000
    check_size(at)  # at the limit: accepted
    over = load_study(_study(tmp_path, grid(1001, 2500)))
    assert over.size == 5_005_000
    with pytest.raises(ValueError, match="more than the limit of 5,000,000"):
        check_size(over)


# -- table_u: the whole control box -----------------------------------------------------------

def test_table_u_draws_the_control_box_and_the_older_draws_stay():
    st = load_study(ROOT / "problems/studies/table_u_quick.toml")
    s = st.samples()
    k = s["k_c"]
    assert 100 <= k.min() and k.max() <= 3000
    # log-uniform: the median is the geometric mean of the bounds, sqrt(100 * 3000) = 548
    assert abs(np.median(k) / np.sqrt(100 * 3000) - 1) < 0.1
    assert abs(np.median(np.log(s["k_ratio"]))) < 0.05
    for a, (lo, hi) in (("r_td", (0.8, 1.0)), ("r_lo", (0.8, 1.0)), ("rel_angle", (-0.1, 0.6))):
        assert lo <= s[a].min() and s[a].max() <= hi and np.ptp(s[a]) > 0.9 * (hi - lo)
    # the older random studies draw what they drew before the leg axes: five uniform calls
    old = load_study(ROOT / "problems/studies/table3_2_random_quick.toml")
    rng = np.random.default_rng(old.seed)
    got = old.samples()
    for a in ("apex_height", "speed", "k_c", "k_ratio", "rel_angle"):
        assert np.array_equal(got[a], rng.uniform(*old.box(a), old.count)), a
    assert (got["r_td"] == 1.0).all() and (got["r_lo"] == 1.0).all()


def test_table_u_runs_on_the_exact_inputs_it_draws():
    st = load_study(ROOT / "problems/studies/table_u_quick.toml")
    r = run_study(st, progress=False)
    s, v = r.samples, r.valid
    assert np.array_equal(s["theta_td"], s["rel_angle"])  # no neutral angle: the angle itself
    assert 0.4 * st.size < v.sum() < 0.8 * st.size
    # the ground truth is the exact simulator on the drawn controls, legs included
    i = int(np.flatnonzero(v)[7])
    ex = step(Apex(0.0, s["apex_height"][i], s["speed"][i]),
              Control(s["theta_td"][i], s["r_td"][i], s["r_lo"][i], s["k_c"][i],
                      s["k_c"][i] * s["k_ratio"][i]))
    assert np.allclose(ex.apex.as_list(), r.exact["apex"][i], atol=1e-6)
    # the near-exact map is the truth's twin; the closed form fails on the soft springs
    assert np.nanmax(r.pe_ap["near_exact"][v]) < 1e-3
    soft = v & (s["k_c"] < 500)
    mv = r.pe_ap["momentum_vs"]
    assert np.nanmean(mv[soft]) > 5 * np.nanmean(mv[v & ~soft])


def test_legs_other_than_l0_need_the_touchdown_angle_itself(tmp_path):
    text = (ROOT / "problems/studies/table_u_quick.toml").read_text()
    f = tmp_path / "u.toml"
    f.write_text(text.replace('neutral = "none"', 'neutral = "vertical_bottom"'))
    with pytest.raises(ValueError, match='neutral = "none"'):
        load_study(f)
    f.write_text(text.replace("k_c = [100.0, 3000.0]", "k_c = [0.0, 3000.0]"))
    with pytest.raises(ValueError, match="k_c"):
        load_study(f)
    f.write_text(text.replace('log = ["k_c", "k_ratio"]', 'log = ["stiffness"]'))
    with pytest.raises(ValueError, match="sampling.log"):
        load_study(f)


def test_a_study_with_legs_at_l0_keeps_its_cache_fingerprint():
    # the fingerprint of the studies written before the leg axes, by its old formula: their
    # cached ground truth stays good
    import hashlib

    from slipopt.accuracy.run import _fingerprint

    st = load_study(ROOT / "problems/studies/table3_2_random_quick.toml")
    old = {"axes": {k: v.tolist() for k, v in st.axes.items() if k not in ("r_td", "r_lo")},
           "neutral": st.neutral, "params": st.params.as_dict(), "chunk": st.chunk,
           "sampling": st.sampling, "count": st.count, "seed": st.seed}
    assert _fingerprint(st) == hashlib.sha256(json.dumps(old, sort_keys=True).encode()).hexdigest()[:16]
    u = load_study(ROOT / "problems/studies/table_u_quick.toml")
    assert _fingerprint(u) != _fingerprint(st)
