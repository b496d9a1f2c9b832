"""Accuracy of every stance map against the exact simulator on the full Table 3.1 and 3.2 grids.

Runs ``problems/studies/table3_1.toml`` and ``table3_2.toml`` in memory (the accuracy study's
grids, ``slipopt accuracy`` without the files) and prints, per method, the mean PE_ap and PE_lov
over the valid samples, over those with |relative angle| <= 0.2 rad (Table 3.1), and the ratio
of each thesis method's mean PE_ap to slipopt's map.

    python benchmarks/map_accuracy.py [--quick]
"""

import argparse
import time
from pathlib import Path

import numpy as np

from slipopt.accuracy.run import run_study
from slipopt.accuracy.study import load_study

ROOT = Path(__file__).resolve().parents[1]


def report(path, ours):
    study = load_study(path)
    t0 = time.perf_counter()
    r = run_study(study, progress=False)
    dt = time.perf_counter() - t0
    v = r.valid
    near = v & (np.abs(r.samples["rel_angle"]) <= 0.2 + 1e-12)
    print(f"\n{study.name}: {study.size} samples, {int(v.sum())} valid, {dt:.1f} s")
    print(f"{'method':14s} {'PE_ap':>8s} {'PE_lov':>8s} {'|rel|<=0.2: PE_ap':>18s} {'PE_lov':>8s} "
          f"{'PE_ap / ' + ours:>16s}")
    ref = np.nanmean(r.pe_ap[ours][v])
    for m in study.methods:
        a, lo = r.pe_ap[m], r.pe_lov[m]
        print(f"{m:14s} {np.nanmean(a[v]):8.3f} {np.nanmean(lo[v]):8.3f} {np.nanmean(a[near]):18.3f} "
              f"{np.nanmean(lo[near]):8.3f} {np.nanmean(a[v]) / ref:16.1f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    sfx = "_quick" if args.quick else ""
    report(ROOT / f"problems/studies/table3_1{sfx}.toml", "momentum")
    report(ROOT / f"problems/studies/table3_2{sfx}.toml", "momentum_vs")


if __name__ == "__main__":
    main()
