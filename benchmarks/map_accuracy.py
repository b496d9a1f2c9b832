"""Accuracy of every stance map against the exact simulator on the full Table 3.1 and 3.2 grids.

Runs ``problems/studies/table3_1.toml`` and ``table3_2.toml`` in memory (the accuracy study's
grids, ``slipopt accuracy`` without the files) and prints, per method, the mean PE_ap and PE_lov
over the valid samples, over those with |relative angle| <= 0.2 rad (Table 3.1), and the ratio
of each thesis method's mean PE_ap to slipopt's map.

    python benchmarks/map_accuracy.py [--quick]
    python benchmarks/map_accuracy.py --box [--quick]

``--box`` takes the steps of the study ``table_u`` instead (``problems/studies/table_u.toml``:
the default control box ``U``, apex 0.9-2 m, speed 0.5-6 m/s, touchdown angle -0.1-0.6 rad,
``k_c`` log-uniform over [100, 3000] N/m, ``k_d / k_c`` within a factor e^0.4, both legs
0.8-1.0 m); steps whose exact next apex is below 1 m are dropped. Ground truth is the exact batch
simulator (``step_batch``); the near-exact map is also held against the reference simulator
(DOP853 at 1e-13) on a subsample, since there the batch simulator's own error shows. Prints per
map the mean and max PE_ap (the predicted apex position's error over the exact apex's
distance from the start, %), the 99th percentiles of the height and speed errors, the share of
steps the map calls valid, per band of stiffness and of compression, and each map's cost per
evaluation beside the others (medians of three runs, side by side).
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


def box_steps(path):
    """The steps of the control-box study at ``path`` whose exact step completes above 1 m."""
    from slipopt import step_batch
    from slipopt.accuracy.run import study_inputs
    from slipopt.layouts import APEX

    study = load_study(path)
    A, U, runnable = study_inputs(study)
    A, U = A[runnable], U[runnable]
    ex = step_batch(A, U, study.params)
    ok = (ex.status == 0) & (ex.apex[:, APEX.y] >= study.min_apex_height)
    return study, A[ok], U[ok], ex, ok


def report_box(path):
    from slipopt.exact import reference
    from slipopt.layouts import APEX, CONTROL, EVENT
    from slipopt.maps import MAPS, apex_map_batch
    from slipopt.model import Apex, Control

    study, A, U, ex, ok = box_steps(path)
    truth = ex.apex[ok]
    comp = 1 - ex.bottom[ok][:, EVENT.r] / 1.0
    k = U[:, CONTROL.k_c]
    dist = np.linalg.norm((truth - A)[:, [APEX.x, APEX.y]], axis=1)
    bands = [("k < 500", k < 500), ("k >= 500", k >= 500), ("compression <= 25 %", comp <= 0.25),
             ("25-40 %", (comp > 0.25) & (comp <= 0.4)), ("> 40 %", comp > 0.4)]
    print(f"\n{study.name}: {len(A)} steps of {study.size} drawn (seed {study.seed}) complete "
          "above 1 m; "
          + ", ".join(f"{b} {int(m.sum())}" for b, m in bands))
    head = (f"{'map':14s} {'valid':>7s} {'mean PE_ap':>10s} {'max':>8s} {'p99 |dy|':>9s} "
            f"{'p99 |dvx|':>9s} " + " ".join(f"{b:>20s}" for b, _ in bands))
    print(head)
    opts = {"schwind": {"iterations": 10}, "iterative_vs": {"iterations": 10}}
    for name, cls in MAPS.items():
        if not cls.two_phase:
            continue  # the box has k_d != k_c
        mb = apex_map_batch(name, A, U, **opts.get(name, {}))
        v = mb.valid
        pe = 100 * np.linalg.norm((mb.apex - truth)[:, [APEX.x, APEX.y]], axis=1) / dist
        dy = np.abs(mb.apex - truth)[:, APEX.y]
        dv = np.abs(mb.apex - truth)[:, APEX.vx]
        per = " ".join(f"{np.nanmean(pe[v & m]):9.4f} / {np.nanmax(pe[v & m]):8.3f}"
                       if (v & m).any() else f"{'-':>20s}" for _, m in bands)
        print(f"{name:14s} {v.mean():7.1%} {np.nanmean(pe[v]):10.4f} {np.nanmax(pe[v]):8.3f} "
              f"{np.nanpercentile(dy[v], 99) * 100:7.3f}cm {np.nanpercentile(dv[v], 99) * 100:6.3f}cm/s {per}")
    # the near-exact map against the reference simulator, where the batch one's error shows
    mb = apex_map_batch("near_exact", A, U)
    rng = np.random.default_rng(study.seed)
    worst = worst_batch = 0.0
    pick = rng.choice(len(A), min(300, len(A)), replace=False)
    for i in pick:
        r = reference.step(Apex.from_array(A[i]), Control.from_array(U[i]), rtol=1e-13, atol=1e-13)
        ref = np.array(r.apex.as_list())
        worst = max(worst, float(np.abs(mb.apex[i] - ref).max()))
        worst_batch = max(worst_batch, float(np.abs(truth[i] - ref).max()))
    print(f"near_exact against the reference simulator on {len(pick)} of them: max apex error "
          f"{worst:.1e} (the batch simulator's own: {worst_batch:.1e})")
    # cost per evaluation, side by side
    reps = {}
    for name in ("momentum_vs", "gravity_vs", "simple_vs", "near_exact"):
        apex_map_batch(name, A, U)
        ts = []
        for _ in range(3):
            t0 = time.perf_counter()
            apex_map_batch(name, A, U)
            ts.append(time.perf_counter() - t0)
        reps[name] = float(np.median(ts)) / len(A)
    print("cost per evaluation (compiled, 2 threads, median of 3): " + ", ".join(
        f"{k} {v * 1e6:.2f} us" for k, v in reps.items())
        + f"; near_exact / momentum_vs {reps['near_exact'] / reps['momentum_vs']:.1f}x")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--box", action="store_true", help="the steps of table_u, over the control box U")
    args = ap.parse_args()
    sfx = "_quick" if args.quick else ""
    if args.box:
        report_box(ROOT / f"problems/studies/table_u{sfx}.toml")
        return
    report(ROOT / f"problems/studies/table3_1{sfx}.toml", "momentum")
    report(ROOT / f"problems/studies/table3_2{sfx}.toml", "momentum_vs")


if __name__ == "__main__":
    main()
