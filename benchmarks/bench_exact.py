"""Exact steps per second: the batch simulator beside a solve_ivp loop, on the same steps.

The loop is ``slipopt.step``: ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12,
terminal events) on the CasADi stance dynamics, one step at a time. The batch form is
``slipopt.step_batch`` (compiled fixed-step RK8 with exact event location). Both run the same
random passive and two-phase steps from the Table 3.1/3.2 ranges; the script prints medians of
repeated runs, the ratio, and the largest apex difference between the two.

    python benchmarks/bench_exact.py [--n 20000] [--loop 300] [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

from slipopt import Apex, Control, step, step_batch
from slipopt.layouts import APEX, CONTROL


def samples(n, seed=0):
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.1, 1.5, n), vx=rng.uniform(0, 5, n))
    k = rng.uniform(250, 1000, n)
    ctrl = CONTROL.stack(theta_td=rng.uniform(0.0, 0.45, n), r_td=np.ones(n), r_lo=np.ones(n),
                         k_c=k, k_d=k * rng.uniform(0.5, 2, n))
    return apex, ctrl


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--loop", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    apex, ctrl = samples(args.n)
    step_batch(apex[:10], ctrl[:10])  # compile / load the kernels outside the timing

    batch_times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        br = step_batch(apex, ctrl, clearance=0.0)
        batch_times.append(time.perf_counter() - t0)
    batch_rate = args.n / statistics.median(batch_times)

    loop_times, diffs = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        refs = [step(Apex.from_array(a), Control.from_array(c), clearance=0.0) for a, c in zip(apex[:args.loop], ctrl[:args.loop])]
        loop_times.append(time.perf_counter() - t0)
    for i, r in enumerate(refs):
        if r.apex is not None:
            diffs.append(np.abs(np.array(r.apex.as_list()) - br.apex[i]).max())
    loop_rate = args.loop / statistics.median(loop_times)
    print(f"batch  step_batch : {args.n} steps, median {statistics.median(batch_times):.3f} s "
          f"-> {batch_rate:,.0f} steps/s ({int(br.ok.sum())} ok)")
    print(f"loop   solve_ivp  : {args.loop} steps, median {statistics.median(loop_times):.3f} s "
          f"-> {loop_rate:,.0f} steps/s")
    print(f"ratio  batch/loop : {batch_rate / loop_rate:,.0f}x")
    print(f"max |apex batch - apex loop| over {len(diffs)} steps: {max(diffs):.2e}")


if __name__ == "__main__":
    main()
