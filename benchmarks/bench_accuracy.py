"""End-to-end time of the full accuracy studies, from an empty result cache: neutral angles,
exact ground truth, every map, summary.json, the per-sample table and all figures, exactly as
``slipopt accuracy table3_1`` and ``slipopt accuracy table3_2`` do them, beside the same runs of
an earlier revision checked out in a temporary git worktree (default 5f4e12b, the last revision
before the performance work), alternately in one run. Compiled kernels are warmed up first on
both sides (each side keeps its own kernel cache), so the times are the studies' own.

    python benchmarks/bench_accuracy.py [--baseline REV] [--repeats 1] [--workers 1] [--quick]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(src: Path, cache: Path, name: str, quick: bool, workers: int) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "slipopt", "accuracy", name, "--out", out,
               "--workers", str(workers)] + (["--quick"] if quick else [])
        env = dict(os.environ, PYTHONPATH=str(src), SLIPOPT_CACHE=str(cache))
        t0 = time.perf_counter()
        p = subprocess.run(cmd, cwd=src, capture_output=True, text=True, env=env)
        dt = time.perf_counter() - t0
        if p.returncode:
            sys.exit(p.stderr)
        return dt, json.loads((Path(out) / "summary.json").read_text())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", default="5f4e12b")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(old), args.baseline], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            sides = {"now": (ROOT, Path(tmp) / "cache_now"), args.baseline: (old, Path(tmp) / "cache_old")}
            for src, cache in sides.values():  # compile every kernel outside the timing
                for name in ("table3_1", "table3_2"):
                    run(src, cache, name, True, 1)
            for name, limit in (("table3_1", 60), ("table3_2", 600)):
                times = {k: [] for k in sides}
                summaries = {}
                for _ in range(args.repeats):
                    for k, (src, cache) in sides.items():
                        dt, summaries[k] = run(src, cache, name, args.quick, args.workers)
                        times[k].append(dt)
                now, base = statistics.median(times["now"]), statistics.median(times[args.baseline])
                s = summaries["now"]
                print(f"{s['study']}: {s['samples']} samples, {s['valid']} valid")
                print(f"  now {now:.1f} s, {args.baseline} {base:.1f} s: {base / now:.2f}x faster "
                      f"(budget {limit} s)")
                worst = max(abs(s["methods"][m][e]["mean"] - summaries[args.baseline]["methods"][m][e]["mean"])
                            for m in s["methods"] for e in ("pe_ap", "pe_lov"))
                print(f"  largest change of a mean error against {args.baseline}: {worst:.1e} %")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT,
                           capture_output=True)


if __name__ == "__main__":
    main()
