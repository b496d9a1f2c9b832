"""What the optimisation level of the runtime libraries costs and buys: each deadbeat library
compiled at -O1 and at -O3 from empty caches (the compile's wall time), then the same steps
solved by both controllers in turn (medians per step, and their ratio). ``jit.LARGE_SOURCE``
picks -O1 for the long generated sources on this evidence.

    python benchmarks/bench_compile.py [--steps 40] [--rounds 5] [--levels O1 O3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

from slipopt import Apex, Control, Deadbeat, jit, step

CASES = [("LSC", "momentum_vs"), ("LSC", "split_vs"), ("LSC", "exact"), ("free", "exact"), ("LSC", "near_exact")]


def _controller(mode: str, model: str, level: str) -> tuple[Deadbeat, float, int]:
    """A controller whose libraries are all compiled at ``level``, into a cache of its own:
    ``(controller, compile and load seconds, bytes of C of its own library)``."""
    os.environ["SLIPOPT_CACHE"] = tempfile.mkdtemp(prefix=f"slipopt-bench-{level}-")
    sizes: list[int] = []
    real = jit.cflags

    def forced(n: int) -> tuple[str, ...]:
        sizes.append(n)
        return tuple(level if f.startswith("-O") else f for f in real(n))

    jit.cflags = forced
    try:
        t0 = time.perf_counter()
        ctrl = Deadbeat(mode, model)
        return ctrl, time.perf_counter() - t0, max(sizes, default=0)
    finally:
        jit.cflags = real


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--levels", nargs=2, default=["O1", "O3"], help="the two levels compared (O1 O3)")
    args = ap.parse_args()
    lo, hi = (f"-{v.lstrip('-')}" for v in args.levels)
    print(f"| problem | C [kB] | compile {lo} / {hi} [s] | solve {lo} / {hi} [ms] | {lo} / {hi} time |")
    print("|---|---|---|---|---|")
    for mode, model in CASES:
        c1, b1, size = _controller(mode, model, lo)
        c3, b3, _ = _controller(mode, model, hi)
        rng = np.random.default_rng(1)
        start = Apex(0.0, 1.2, 3.0)
        targets = [step(start, Control(rng.uniform(0.2, 0.3), 1.0, rng.uniform(0.95, 1.0), k, k)).apex
                   for k in rng.uniform(400, 600, args.steps)]
        times: dict[str, list[float]] = {lo: [], hi: []}
        for _ in range(args.rounds):
            for level, ctrl in ((lo, c1), (hi, c3)):
                for t in targets:
                    t0 = time.perf_counter()
                    ctrl.make_step(start, t)
                    times[level].append(time.perf_counter() - t0)
        m1, m3 = (statistics.median(times[k]) * 1e3 for k in (lo, hi))
        print(f"| {mode} on {model} | {size / 1024:.0f} | {b1:.1f} / {b3:.1f} | {m1:.3f} / {m3:.3f} | "
              f"{m1 / m3:.2f} |", flush=True)


if __name__ == "__main__":
    main()
