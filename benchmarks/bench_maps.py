"""Apex return map evaluations per second, every stance map beside the exact simulator.

All maps run through ``slipopt.maps.apex_map_batch`` (compiled C, vectorised over the points,
two threads); the exact rate is ``slipopt.step_batch`` on the same points. Points: random apex
states and controls from the Table 3.1 ranges. Prints medians of repeated runs and the ratio of
each map's rate to the exact simulator's.

    python benchmarks/bench_maps.py [--n 200000] [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

from slipopt import step_batch
from slipopt.layouts import APEX, CONTROL
from slipopt.maps import ITERATIVE, MAPS, apex_map_batch


def points(n, seed=0):
    rng = np.random.default_rng(seed)
    apex = APEX.stack(x=np.zeros(n), y=rng.uniform(1.1, 1.5, n), vx=rng.uniform(0, 8, n))
    k = rng.uniform(125, 1000, n)
    ctrl = CONTROL.stack(theta_td=rng.uniform(0.0, 0.4, n), r_td=np.ones(n), r_lo=np.ones(n), k_c=k,
                         k_d=k)
    return apex, ctrl


def median_rate(fn, n, repeats):
    fn()  # compile / warm up outside the timing
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    apex, ctrl = points(args.n)
    n_ex = min(args.n, 20000)
    exact = median_rate(lambda: step_batch(apex[:n_ex], ctrl[:n_ex], clearance=0.0), n_ex, args.repeats)
    print(f"{'exact (step_batch)':24s} {exact:>12,.0f} steps/s")
    for name in MAPS:
        opts = {"iterations": 10} if name in ITERATIVE else {}
        rate = median_rate(lambda name=name, opts=opts: apex_map_batch(name, apex, ctrl, **opts), args.n,
                           args.repeats)
        label = name + (" (n=10)" if opts else "")
        print(f"{label:24s} {rate:>12,.0f} evals/s   {rate / exact:8.0f}x exact")


if __name__ == "__main__":
    main()
