"""The exact batch simulator against a hand-written C loop, one core against two, small calls,
and the reference simulator, all on the same steps in one run.

* ``step_batch`` (compiled CasADi kernels driven row by row in C) on 1 and on 2 threads;
* ``rk8_loop.c``: the same step written by hand in C (same tableau, step size 0.1 / omega_ref,
  events and Henon event location), compiled with the same flags, one thread: the ceiling;
* ``step_batch`` and ``apex_map_batch`` with one point against one call of the compiled code
  beneath them (the step kernel through ctypes; the map through ``casadi.external``);
* ``slipopt.step`` (scipy DOP853, rtol = atol = 1e-12) in a loop, and the largest apex
  difference between it and the batch.

Random passive and two-phase steps from the Table 3.1/3.2 ranges; medians of repeated runs.

    python benchmarks/bench_exact.py [--n 20000] [--loop 300] [--repeats 5]
"""

import argparse
import ctypes
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from slipopt import Apex, Control, Params, jit, step, step_batch
from slipopt.dynamics.tableau import A as TA
from slipopt.dynamics.tableau import B as TB
from slipopt.exact import batch as B
from slipopt.layouts import APEX, CONTROL

HERE = Path(__file__).resolve().parent


def samples(n, seed=0):
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.1, 1.5, n), vx=rng.uniform(0, 5, n))
    k = rng.uniform(250, 1000, n)
    ctrl = CONTROL.stack(theta_td=rng.uniform(0.0, 0.45, n), r_td=np.ones(n), r_lo=np.ones(n),
                         k_c=k, k_d=k * rng.uniform(0.5, 2, n))
    return apex, ctrl


def median_time(fn, repeats):
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def stages_header() -> str:
    """The unrolled RK8 stages of rk8_loop.c from the tableau's nonzero coefficients."""
    lines = ["static void step(const double* z, double h, const par_t* P, const double* cev,",
             "                 double* out) {",
             "  double " + ", ".join(f"K{i}[5]" for i in range(len(TA))) + ", y[5];"]
    for i, row in enumerate(TA):
        terms = " + ".join(f"{a!r} * K{j}[j]" for j, a in enumerate(row) if a != 0.0)
        lines.append(f"  for (int j = 0; j < 5; ++j) y[j] = z[j]{' + h * (' + terms + ')' if terms else ''};")
        lines.append(f"  STAGE(K{i})")
    terms = " + ".join(f"{b!r} * K{i}[j]" for i, b in enumerate(TB) if b != 0.0)
    lines.append(f"  for (int j = 0; j < 5; ++j) out[j] = z[j] + h * ({terms});")
    lines.append("}")
    return "\n".join(lines) + "\n"


def c_loop(tmp: Path):
    """Compile rk8_loop.c with slipopt's own flags; returns the function."""
    (tmp / "rk8_stages.h").write_text(stages_header())
    lib = tmp / "rk8_loop.so"
    subprocess.run(["gcc", *jit.CFLAGS, f"-I{tmp}", str(HERE / "rk8_loop.c"), "-o", str(lib), "-lm"],
                   check=True)
    fn = ctypes.CDLL(str(lib)).rk8_steps
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                   ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_longlong]
    return fn


def per_call(fns, n=2000, repeats=7):
    """Median time of one call of each of ``fns``, measured in turn, and the median ratio of
    the first to the second, pair by pair."""
    for f in fns:
        f()
    ts = [[] for _ in fns]
    for _ in range(repeats):
        for t, f in zip(ts, fns, strict=True):
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            t.append((time.perf_counter() - t0) / n)
    return [statistics.median(t) for t in ts], statistics.median([a / b for a, b in zip(*ts, strict=True)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--loop", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    apex, ctrl = samples(args.n)
    p = Params()
    step_batch(apex[:10], ctrl[:10])  # compile / load the kernels outside the timing
    cores = jit.threads()

    with tempfile.TemporaryDirectory() as tmp:
        fn = c_loop(Path(tmp))
    out, status = np.full((args.n, 3), np.nan), np.zeros(args.n)
    a_c, u_c = np.ascontiguousarray(apex), np.ascontiguousarray(ctrl)

    def c_run():
        fn(a_c.ctypes.data, u_c.ctypes.data, p.m, p.l0, p.g, out.ctypes.data, status.ctypes.data,
           args.n)

    def batch_on(th):
        def run():
            jit.threads = lambda: th
            try:
                step_batch(apex, ctrl, clearance=0.0)
            finally:
                jit.threads = lambda: cores
        return run

    # the three side by side, in turn, so that a slow spell of the machine hits all of them;
    # ratios are taken pair by pair
    runs = {"one": batch_on(1), "all": batch_on(cores), "c": c_run}
    times = {k: [] for k in runs}
    for k in runs:
        runs[k]()
    for _ in range(args.repeats):
        for k, f in runs.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    rate = {k: args.n / statistics.median(v) for k, v in times.items()}
    vs_c = statistics.median([c / o for o, c in zip(times["one"], times["c"], strict=True)])
    speedup = statistics.median([o / a for o, a in zip(times["one"], times["all"], strict=True)])
    br = step_batch(apex, ctrl, clearance=0.0)
    same = (status == 0) & br.ok
    print(f"step_batch, 1 thread    : {rate['one']:>10,.0f} steps/s")
    print(f"step_batch, {cores} threads   : {rate['all']:>10,.0f} steps/s   ({speedup:.2f}x one thread, "
          f"pair by pair; goal >= 1.6)")
    print(f"hand-written C RK8 loop : {rate['c']:>10,.0f} steps/s   (1 thread)")
    print(f"ratio step_batch / C loop, 1 thread: {vs_c:.2f} (pair by pair; goal >= 0.70)")
    print(f"max |apex step_batch - apex C loop| over {int(same.sum())} steps: "
          f"{np.abs(out[same] - br.apex[same]).max():.1e}")
    rates = {1: rate["one"], cores: rate["all"]}

    # small calls: one point against the compiled code beneath it
    k = B._step_kernel()
    one_a, one_u, yg = apex[:1], ctrl[:1], np.zeros(1)
    (t_batch, t_kernel), ratio = per_call([lambda: step_batch(one_a, one_u),
                                           lambda: k(one_a, one_u, yg, p)])
    print(f"step_batch, 1 point: {t_batch * 1e6:.1f} us; the step kernel once: {t_kernel * 1e6:.1f} us; "
          f"ratio {ratio:.2f} (goal <= 3)")
    import casadi as ca

    from slipopt.maps import apex_map_batch, get_map
    from slipopt.maps.batch import _compiled_apex_map
    mk = _compiled_apex_map(get_map("gravity_vs"))
    ext = ca.external(mk.lib.meta["name"], str(mk.lib.path))
    a1, u1 = one_a.ravel(), one_u.ravel()
    (t_map, t_ext), ratio = per_call([lambda: apex_map_batch("gravity_vs", one_a, one_u),
                                      lambda: ext(a1, u1, 0.0, p.m, p.l0, p.g, p.f_wind)])
    print(f"apex_map_batch, 1 point: {t_map * 1e6:.1f} us; the compiled map once (casadi.external): "
          f"{t_ext * 1e6:.1f} us; ratio {ratio:.2f} (goal <= 3)")

    # the reference simulator
    loop_t, diffs = [], []
    for _ in range(max(1, args.repeats // 2)):
        t0 = time.perf_counter()
        refs = [step(Apex.from_array(a), Control.from_array(c), clearance=0.0)
                for a, c in zip(apex[:args.loop], ctrl[:args.loop], strict=True)]
        loop_t.append(time.perf_counter() - t0)
    for i, r in enumerate(refs):
        if r.apex is not None:
            diffs.append(np.abs(np.array(r.apex.as_list()) - br.apex[i]).max())
    loop_rate = args.loop / statistics.median(loop_t)
    print(f"reference step (solve_ivp): {loop_rate:,.0f} steps/s; step_batch is "
          f"{rates[cores] / loop_rate:,.0f}x faster")
    print(f"max |apex step_batch - apex reference| over {len(diffs)} steps: {max(diffs):.1e}")


if __name__ == "__main__":
    sys.exit(main())
