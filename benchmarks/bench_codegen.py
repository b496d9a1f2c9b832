"""Generated code, side by side in one run: the apex map through the symbolic Function, through
the compiled library from Python (``casadi.external``) and in the standalone C program's loop;
the LSC deadbeat solve through the Python NLP (IPOPT), the Python controller (compiled
Gauss-Newton driven from Python), the standalone C solver, and ``deadbeat_batch``.

Problems: seeded random flat-ground steps (apex height 1.1-1.3 m, speed 2.5-3.5 m/s, target
1.4-2.0 m ahead at height 1.1-1.3 m and speed 2.5-3.5 m/s). Each measurement is repeated
``--repeats`` times, the kinds interleaved so that a slow spell of the machine hits them alike;
prints medians and ratios. Needs gcc and make for the standalone numbers.

    python benchmarks/bench_codegen.py [--models geyer gravity_vs momentum_vs] [--repeats 3]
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
from slipopt.layouts import APEX
from slipopt.maps.functions import functions


def problems(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.1, 1.3, n), vx=rng.uniform(2.5, 3.5, n))
    target = APEX.stack(x=rng.uniform(1.4, 2.0, n), y=rng.uniform(1.1, 1.3, n),
                        vx=rng.uniform(2.5, 3.5, n))
    return apex, target


def per_call(f, args, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        f(*args)
    return (time.perf_counter() - t0) / n


def standalone(model: str, folder: Path, apex, target, repeat: int) -> dict:
    generate(model, "LSC", folder)
    subprocess.run(["make", "-s", "-j2", "-C", str(folder), "bench"], check=True, capture_output=True)
    text = "".join(" ".join(f"{v:.17g}" for v in np.r_[a, t]) + "\n" for a, t in zip(apex, target, strict=True))
    out = subprocess.run([str(folder / "bench"), str(repeat)], input=text, capture_output=True,
                         text=True, check=True).stdout
    return {k: float(v) for k, v in (line.split() for line in out.splitlines())}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["geyer", "gravity_vs", "momentum_vs"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batch", type=int, default=20000, help="problems per batch call")
    args = ap.parse_args()
    pr = Params()
    have_cc = shutil.which("gcc") is not None and shutil.which("make") is not None
    apex, target = problems(200)
    big_apex, big_target = problems(args.batch, seed=1)
    tmp = Path(tempfile.mkdtemp(prefix="slipopt-bench-"))
    for model in args.models:
        print(f"\n{model}, LSC (2-core machine; medians of {args.repeats} runs)", flush=True)
        F = functions(model).apex_map
        C = compiled_function(F)
        u = [0.28, 1.0, 0.96, 450.0, 450.0 * (1.0 if model in ("geyer", "gravity", "momentum") else 1.1)]
        margs = (next(iter(apex)), u, 0.0, pr.m, pr.l0, pr.g, pr.f_wind)
        n_map = 20000
        Fm, Cm = F.map(n_map), C.map(n_map)
        big_u = np.tile(np.array(u)[:, None], (1, n_map))
        # converted once: the timing is the evaluation, not numpy's conversion
        bargs = tuple(ca.DM(v) for v in (big_apex.T, big_u, 0.0, pr.m, pr.l0, pr.g, pr.f_wind))
        nlp = Deadbeat("LSC", model, solver="ipopt").prepare()
        gn = Deadbeat("LSC", model, solver="gauss_newton")
        deadbeat_batch("LSC", model, big_apex[:10], big_target[:10])  # build outside the timing
        rows = {k: [] for k in ("map_sym", "map_ext", "map_sym_n", "map_ext_n", "map_c", "db_nlp",
                                "db_py", "db_c", "batch")}
        for _ in range(args.repeats):
            rows["map_sym"].append(per_call(F, margs, 2000))
            rows["map_ext"].append(per_call(C, margs, 2000))
            rows["map_sym_n"].append(per_call(Fm, bargs, 3) / n_map)
            rows["map_ext_n"].append(per_call(Cm, bargs, 3) / n_map)
            t_nlp, t_py = [], []
            for a, t in zip(apex[:40], target[:40], strict=True):
                for ctrl, times in ((nlp, t_nlp), (gn, t_py)):
                    t0 = time.perf_counter()
                    ctrl.make_step(Apex(*a), Apex(*t))
                    times.append(time.perf_counter() - t0)
            rows["db_nlp"].append(float(np.median(t_nlp)))
            rows["db_py"].append(float(np.median(t_py)))
            if have_cc:
                s = standalone(model, tmp / model, apex, target, 100)
                rows["map_c"].append(s["apex_map_us"] * 1e-6)
                rows["db_c"].append(s["deadbeat_solve_us"] * 1e-6)
            t0 = time.perf_counter()
            b = deadbeat_batch("LSC", model, big_apex, big_target)
            rows["batch"].append((time.perf_counter() - t0) / args.batch)
        med = {k: float(np.median(v)) if v else float("nan") for k, v in rows.items()}
        print(f"  apex map, symbolic Function, one call     {med['map_sym'] * 1e6:9.3f} us per call")
        print(f"  apex map, compiled (casadi.external), one {med['map_ext'] * 1e6:9.3f} us per call"
              f"   ({med['map_sym'] / med['map_ext']:.1f}x; Python's call dominates)")
        print(f"  apex map, symbolic Function.map({n_map})  {med['map_sym_n'] * 1e6:9.3f} us per point")
        print(f"  apex map, compiled .map({n_map})          {med['map_ext_n'] * 1e6:9.3f} us per point"
              f"   ({med['map_sym_n'] / med['map_ext_n']:.1f}x)")
        print(f"  apex map, standalone C loop               {med['map_c'] * 1e6:9.3f} us per call"
              f"   ({med['map_sym_n'] / med['map_c']:.1f}x the symbolic map)")
        print(f"  deadbeat, Python NLP (IPOPT)              {med['db_nlp'] * 1e6:9.1f} us per solve")
        print(f"  deadbeat, Python controller (C G-N)       {med['db_py'] * 1e6:9.1f} us per solve"
              f"   ({med['db_nlp'] / med['db_py']:.1f}x)")
        print(f"  deadbeat, standalone C                    {med['db_c'] * 1e6:9.1f} us per solve"
              f"   ({med['db_nlp'] / med['db_c']:.0f}x)")
        print(f"  deadbeat_batch ({args.batch} problems, 2 threads) {1 / med['batch']:9.0f} solves/s"
              f"   ({med['batch'] * 1e6:.1f} us each; ok {b.counts()['ok']} of {len(b)})", flush=True)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
