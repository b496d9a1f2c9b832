"""End-to-end time of the full accuracy studies, from an empty cache: neutral angles, exact
ground truth, every map, summary.json, the per-sample table and all figures, exactly as
``slipopt accuracy table3_1`` and ``slipopt accuracy table3_2`` do them.

    python benchmarks/bench_accuracy.py [--workers 1] [--quick]
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    for name, limit in (("table3_1", 60), ("table3_2", 600)):
        with tempfile.TemporaryDirectory() as out:
            cmd = [sys.executable, "-m", "slipopt", "accuracy", name, "--out", out,
                   "--workers", str(args.workers)] + (["--quick"] if args.quick else [])
            t0 = time.perf_counter()
            p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            dt = time.perf_counter() - t0
            if p.returncode:
                sys.exit(p.stderr)
            print(p.stdout.splitlines()[0])
            print(f"  end to end: {dt:.1f} s (budget {limit} s, {dt / limit:.0%} of it)")


if __name__ == "__main__":
    main()
