"""Generated code, side by side in one run: the apex map (symbolic, compiled from Python, the
standalone C loop); the deadbeat solve through the Python NLP (IPOPT), the Python controller, the
standalone C solver cold and warm, a line of the standalone program (its own parsing and
printing included, timed by its ``bench``), ``deadbeat_batch`` cold and warm; and the exact-dynamics controller in C
beside the Python one.

Problems (seeded): ``independent``, 200 flat-ground steps (apex 1.1-1.3 m high at 2.5-3.5 m/s,
target 1.4-2.0 m ahead at 1.1-1.3 m and 2.5-3.5 m/s); ``run``, 400 steps of one run, each apex
the target before, along slow profiles of speed, height and step length (a robot's sequence:
what a warm start is for), and ``walk``, the same with a random walk of 1 cm, 5 mm and 2 cm/s a
step. The cold C solve is timed on both, the warm one
on the run (each step from the cold answer of the step before). Each measurement is repeated
``--repeats`` times, the kinds interleaved so that a slow spell of the machine hits them alike;
prints medians and ratios. Needs gcc and make for the C numbers.

    python benchmarks/bench_codegen.py [--models geyer gravity_vs momentum_vs] [--modes LSC ...]
                                       [--exact-modes LLC LSC TPSC] [--repeats 3]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from slipopt import Apex, Params
from slipopt.codegen import compiled_function, generate
from slipopt.control import Deadbeat, deadbeat_batch
from slipopt.layouts import APEX, CONTROL
from slipopt.maps.functions import functions

K_LLC = 500.0


def problems(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.1, 1.3, n), vx=rng.uniform(2.5, 3.5, n))
    target = APEX.stack(x=rng.uniform(1.4, 2.0, n), y=rng.uniform(1.1, 1.3, n),
                        vx=rng.uniform(2.5, 3.5, n))
    return apex, target


def run(n: int, seed: int = 2, smooth: bool = True):
    """One run of ``n`` steps, each apex the target before (module doc): ``smooth``, along slow
    profiles (speed 2.6 to 3.4 m/s and back over the run, height 1.2 +- 0.05 m with a period of
    80 steps, step length 1.7 +- 0.1 m with a period of 60); else a random walk (1 cm, 5 mm,
    2 cm/s a step)."""
    if smooth:
        i = np.arange(n + 1)
        vx = 3.0 - 0.4 * np.cos(2 * np.pi * i / n)
        y = 1.2 + 0.05 * np.sin(2 * np.pi * i / 80)
        d = 1.7 + 0.1 * np.sin(2 * np.pi * i / 60)
        x = np.r_[0.0, np.cumsum(d[:-1])]
        a = APEX.stack(x=x, y=y, vx=vx)
        return a[:-1], a[1:]
    rng = np.random.default_rng(seed)
    rows, xx, yy, v, dd = [], 0.0, 1.2, 3.0, 1.7
    for _ in range(n):
        dd = float(np.clip(dd + rng.normal(0, 0.01), 1.5, 1.9))
        y2 = float(np.clip(yy + rng.normal(0, 0.005), 1.1, 1.3))
        v2 = float(np.clip(v + rng.normal(0, 0.02), 2.5, 3.5))
        rows.append((xx, yy, v, xx + dd, y2, v2))
        xx, yy, v = xx + dd, y2, v2
    r = np.array(rows)
    return r[:, :3], r[:, 3:]


def stiffness(model: str, apex, target) -> np.ndarray:
    """LLC's fixed stiffness per row: the one LSC's answer uses on ``model`` (an LSC control is
    an LLC control, so the target is within LLC's reach), ``K_LLC`` where LSC has none."""
    b = deadbeat_batch("LSC", "momentum_vs" if model == "exact" else model, apex, target)
    k = b.control[:, CONTROL.k_c].copy()
    k[~b.ok] = K_LLC
    return k


def lines(apex, target, k=None) -> str:
    ks = [None] * len(apex) if k is None else list(k)
    return "".join(" ".join(f"{v:.17g}" for v in np.r_[a, t]) + (f" {kk:.17g}" if kk is not None else "") + "\n"
                   for a, t, kk in zip(apex, target, ks, strict=True))


def per_call(f, args, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        f(*args)
    return (time.perf_counter() - t0) / n


def build(model: str, mode: str, folder: Path) -> Path:
    generate(model, mode, folder)
    subprocess.run(["make", "-s", "-j2", "-C", str(folder), "bench", "deadbeat"], check=True,
                   capture_output=True)
    return folder


def c_bench(folder: Path, text: str, repeat: int) -> dict:
    out = subprocess.run([str(folder / "bench"), str(repeat)], input=text, capture_output=True,
                         text=True, check=True).stdout
    return {k: float(v) for k, v in (line.split() for line in out.splitlines())}


def step_times(ctrls, apex, target, ks) -> list[float]:
    """The median time of ``make_step`` per controller over the problems (``ks``: LLC's
    stiffness per row, or None), the controllers interleaved problem by problem."""
    times: list[list[float]] = [[] for _ in ctrls]
    for i, (a, t) in enumerate(zip(apex, target, strict=True)):
        k = None if ks is None else float(ks[i])
        for ctrl, ts in zip(ctrls, times, strict=True):
            t0 = time.perf_counter()
            ctrl.make_step(Apex(*a), Apex(*t), k=k)
            ts.append(time.perf_counter() - t0)
    return [med(ts) for ts in times]


def med(v) -> float:
    return float(np.median(v)) if len(v) else float("nan")


def best(v) -> float:
    """The fastest of the repeats' medians: the machine at its quiet speed (a shared virtual
    machine here ran at half speed for seconds at a time)."""
    return float(np.min(v)) if len(v) else float("nan")


def bench_map(model: str, mode: str, tmp: Path, args, have_cc: bool) -> None:
    pr = Params()
    llc = mode == "LLC"
    apex, target = problems(200)
    r_apex, r_target = run(400)
    w_apex, w_target = run(400, smooth=False)
    big_apex, big_target = problems(args.batch, seed=1)
    b_apex, b_target = run(args.batch)
    # LLC's stiffness per row (LSC's answer's): None for the other modes
    ks = {name: stiffness(model, a, t) if llc else None for name, (a, t) in dict(
        ind=(apex, target), run=(r_apex, r_target), walk=(w_apex, w_target), big=(big_apex, big_target),
        b=(b_apex, b_target)).items()}
    print(f"\n{model}, {mode} (2-core machine; medians of {args.repeats} interleaved runs, and the "
          "best run's)", flush=True)
    F = functions(model).apex_map
    C = compiled_function(F)
    u = [0.28, 1.0, 0.96, 450.0, 450.0 * (1.0 if model in ("geyer", "gravity", "momentum") else 1.1)]
    margs = (next(iter(apex)), u, 0.0, pr.m, pr.l0, pr.g, pr.f_wind)
    n_map = 20000
    Fm, Cm = F.map(n_map), C.map(n_map)
    big_u = np.tile(np.array(u)[:, None], (1, n_map))
    bargs = tuple(ca.DM(v) for v in (big_apex.T, big_u, 0.0, pr.m, pr.l0, pr.g, pr.f_wind))
    nlp = Deadbeat(mode, model, solver="ipopt").prepare()
    gn = Deadbeat(mode, model, solver="gauss_newton")
    deadbeat_batch(mode, model, big_apex[:10], big_target[:10],
                   k=None if ks["big"] is None else ks["big"][:10])  # build outside the timing
    folder = build(model, mode, tmp / f"{model}_{mode}") if have_cc else None
    ind_text, run_text = lines(apex, target, ks["ind"]), lines(r_apex, r_target, ks["run"])
    walk_text = lines(w_apex, w_target, ks["walk"])
    rows: dict[str, list[float]] = {k: [] for k in (
        "map_sym", "map_ext", "map_sym_n", "map_ext_n", "map_c", "db_nlp", "db_py", "db_c",
        "db_c_run", "db_c_warm", "db_c_walk", "db_c_walk_warm", "line_cold", "line_warm", "batch",
        "batch_run", "batch_warm")}
    ok = {}
    for _ in range(args.repeats):
        rows["map_sym"].append(per_call(F, margs, 2000))
        rows["map_ext"].append(per_call(C, margs, 2000))
        rows["map_sym_n"].append(per_call(Fm, bargs, 3) / n_map)
        rows["map_ext_n"].append(per_call(Cm, bargs, 3) / n_map)
        t_nlp, t_py = step_times((nlp, gn), apex[:40], target[:40], ks["ind"])
        rows["db_nlp"].append(t_nlp)
        rows["db_py"].append(t_py)
        if folder is not None:
            s = c_bench(folder, ind_text, 50)
            rows["map_c"].append(s["apex_map_us"] * 1e-6)
            rows["db_c"].append(s["deadbeat_solve_us"] * 1e-6)
            s = c_bench(folder, run_text, 50)
            rows["db_c_run"].append(s["deadbeat_solve_us"] * 1e-6)
            rows["db_c_warm"].append(s["deadbeat_warm_us"] * 1e-6)
            ok = dict(s)
            s = c_bench(folder, walk_text, 50)
            rows["db_c_walk"].append(s["deadbeat_solve_us"] * 1e-6)
            rows["db_c_walk_warm"].append(s["deadbeat_warm_us"] * 1e-6)
            rows["line_cold"].append(ok["line_us"] * 1e-6)
            rows["line_warm"].append(ok["line_warm_us"] * 1e-6)
        t0 = time.perf_counter()
        b = deadbeat_batch(mode, model, big_apex, big_target, k=ks["big"])
        rows["batch"].append((time.perf_counter() - t0) / args.batch)
        t0 = time.perf_counter()
        cold = deadbeat_batch(mode, model, b_apex, b_target, k=ks["b"])
        rows["batch_run"].append((time.perf_counter() - t0) / args.batch)
        prev = np.vstack([np.full((1, 5), np.nan), cold.control[:-1]])
        t0 = time.perf_counter()
        warm = deadbeat_batch(mode, model, b_apex, b_target, k=ks["b"], start=prev)
        rows["batch_warm"].append((time.perf_counter() - t0) / args.batch)
    m = {k: med(v) for k, v in rows.items()}
    q = {k: best(v) for k, v in rows.items()}
    us = 1e6
    print(f"  apex map, symbolic Function, one call      {m['map_sym'] * us:9.3f} us")
    print(f"  apex map, compiled (casadi.external), one  {m['map_ext'] * us:9.3f} us"
          f"   ({m['map_sym'] / m['map_ext']:.1f}x; Python's call dominates)")
    print(f"  apex map, symbolic Function.map({n_map})   {m['map_sym_n'] * us:9.3f} us per point")
    print(f"  apex map, compiled .map({n_map})           {m['map_ext_n'] * us:9.3f} us per point"
          f"   ({m['map_sym_n'] / m['map_ext_n']:.1f}x)")
    print(f"  apex map, standalone C loop                {m['map_c'] * us:9.3f} us")
    print(f"  deadbeat, Python NLP (IPOPT)               {m['db_nlp'] * us:9.1f} us per solve")
    print(f"  deadbeat, Python controller (C driver)     {m['db_py'] * us:9.1f} us"
          f"   ({m['db_nlp'] / m['db_py']:.1f}x IPOPT)")
    print(f"  deadbeat, standalone C, cold, independent  {m['db_c'] * us:9.1f} us (best {q['db_c'] * us:.1f})"
          f"   ({m['db_py'] / m['db_c']:.0f}x the Python controller)")
    print(f"  deadbeat, standalone C, cold, run          {m['db_c_run'] * us:9.1f} us (best {q['db_c_run'] * us:.1f})")
    print(f"  deadbeat, standalone C, warm, run          {m['db_c_warm'] * us:9.1f} us (best {q['db_c_warm'] * us:.1f})"
          f"   ({m['db_c_run'] / m['db_c_warm']:.2f}x cold; ok {int(ok.get('ok_warm', 0))}, "
          f"agrees with cold on {int(ok.get('warm_agrees', 0))} of {int(ok.get('problems', 0))})")
    print(f"  deadbeat, standalone C, cold / warm, walk  {m['db_c_walk'] * us:5.1f} / {m['db_c_walk_warm'] * us:.1f} us"
          "   (the random walk)")
    print(f"  a line of ./deadbeat, run (parse, solve, print) {m['line_cold'] * us:5.1f} us"
          f" (best {q['line_cold'] * us:.1f})")
    print(f"  a line of ./deadbeat --warm, run                {m['line_warm'] * us:5.1f} us"
          f" (best {q['line_warm'] * us:.1f})")
    print(f"  deadbeat_batch, independent, 2 threads     {1 / m['batch']:9.0f} solves/s (best {1 / q['batch']:.0f})"
          f"   (ok {b.counts()['ok']} of {len(b)})")
    print(f"  deadbeat_batch, run, cold                  {1 / m['batch_run']:9.0f} solves/s"
          f" (best {1 / q['batch_run']:.0f})")
    print(f"  deadbeat_batch, run, warm (start=)         {1 / m['batch_warm']:9.0f} solves/s"
          f" (best {1 / q['batch_warm']:.0f})"
          f"   (same statuses: {bool(np.array_equal(warm.status, cold.status))})", flush=True)


def bench_exact(mode: str, tmp: Path, args, have_cc: bool) -> None:
    r_apex, r_target = run(400)
    r_apex, r_target = r_apex[:60], r_target[:60]  # the run's first 60 steps
    ks = stiffness("exact", r_apex, r_target) if mode == "LLC" else None
    print(f"\nexact, {mode} (medians of {args.repeats} interleaved runs)", flush=True)
    py = Deadbeat(mode, "exact").prepare()
    folder = build("exact", mode, tmp / f"exact_{mode}") if have_cc else None
    text = lines(r_apex, r_target, ks)
    rows: dict[str, list[float]] = {k: [] for k in ("py", "c", "c_warm", "line")}
    s: dict = {}
    for _ in range(args.repeats):
        rows["py"].append(step_times((py,), r_apex, r_target, ks)[0])
        if folder is not None:
            s = c_bench(folder, text, 5)
            rows["c"].append(s["deadbeat_solve_us"] * 1e-6)
            rows["c_warm"].append(s["deadbeat_warm_us"] * 1e-6)
            rows["line"].append(s["line_us"] * 1e-6)
    m = {k: med(v) for k, v in rows.items()}
    q = {k: best(v) for k, v in rows.items()}
    us = 1e6
    print(f"  exact controller, Python make_step         {m['py'] * us:9.1f} us per solve")
    print(f"  exact controller, standalone C, cold       {m['c'] * us:9.1f} us (best {q['c'] * us:.1f})"
          f"   ({m['py'] / m['c']:.1f}x Python; ok {int(s.get('ok', 0))} of {int(s.get('problems', 0))})")
    print(f"  exact controller, standalone C, warm       {m['c_warm'] * us:9.1f} us (best {q['c_warm'] * us:.1f})")
    print(f"  a line of ./deadbeat (parse, solve, print) {m['line'] * us:9.1f} us"
          f" (best {q['line'] * us:.1f})", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["geyer", "gravity_vs", "momentum_vs"])
    ap.add_argument("--modes", nargs="+", default=["LSC"], help="modes of every map")
    ap.add_argument("--momentum-modes", nargs="*", default=["LLC", "TPSC"],
                    help="further modes on momentum_vs")
    # LLC is left out by default: its problems here take LLC's stiffness from LSC's answers, whose
    # leg is at l0, the edge of LLC's box where its exact problem stalls (docs/codegen.md)
    ap.add_argument("--exact-modes", nargs="*", default=["LSC", "TPSC"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batch", type=int, default=20000, help="problems per batch call")
    args = ap.parse_args()
    have_cc = shutil.which("gcc") is not None and shutil.which("make") is not None
    tmp = Path(tempfile.mkdtemp(prefix="slipopt-bench-"))
    try:
        for model in args.models:
            for mode in args.modes:
                bench_map(model, mode, tmp, args, have_cc)
        if "momentum_vs" in args.models:
            for mode in args.momentum_modes:
                if mode not in args.modes:
                    bench_map("momentum_vs", mode, tmp, args, have_cc)
        for mode in args.exact_modes:
            bench_exact(mode, tmp, args, have_cc)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
