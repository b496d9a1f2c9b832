"""Start-up costs, each in fresh processes: ``import slipopt``, ``slipopt --help``, and the first
use of every stance map (one ``apex_map_batch`` call) with a warm kernel cache.

    python benchmarks/bench_startup.py [--repeats 5]
"""

import argparse
import statistics
import subprocess
import sys
import time

from slipopt.maps import ITERATIVE, MAPS

FIRST_USE = """
import time
import numpy as np
from slipopt.maps import apex_map_batch
t0 = time.perf_counter()
apex_map_batch({name!r}, np.array([[0.0, 1.2, 3.0]]), np.array([[0.3, 1, 1, 500, 500]]), **{opts!r})
print(time.perf_counter() - t0)
"""


def wall(cmd, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    bare = wall([sys.executable, "-c", "pass"], args.repeats)
    imp = wall([sys.executable, "-c", "import slipopt"], args.repeats)
    hlp = wall([sys.executable, "-m", "slipopt", "--help"], args.repeats)
    print(f"python -c pass            : {bare * 1e3:6.0f} ms")
    print(f"import slipopt            : {imp * 1e3:6.0f} ms  ({(imp - bare) * 1e3:.0f} ms over a bare "
          f"interpreter; goal <= 200 ms)")
    print(f"slipopt --help            : {hlp * 1e3:6.0f} ms")
    for name in MAPS:
        opts = {"iterations": 10} if name in ITERATIVE else {}
        code = FIRST_USE.format(name=name, opts=opts)
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # warm the cache
        firsts = [float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                                       text=True).stdout) for _ in range(args.repeats)]
        print(f"first use of {name:<13}: {statistics.median(firsts) * 1e3:6.1f} ms  (warm cache; goal <= 50 ms)")


if __name__ == "__main__":
    main()
