"""Accuracy of every stance map against the exact simulator on the full Table 3.1 and 3.2 grids.

Runs ``problems/studies/table3_1.toml`` and ``table3_2.toml`` in memory (the accuracy study's
grids, ``slipopt accuracy`` without the files) and prints, per method, the mean PE_ap and PE_lov
over the valid samples, over those with |relative angle| <= 0.2 rad (Table 3.1), and the ratio
of each thesis method's mean PE_ap to slipopt's map.

    python benchmarks/map_accuracy.py [--quick]
    python benchmarks/map_accuracy.py --box [--quick] [--figure docs/maps/error_over_box.png]

``--box`` takes the steps of the study ``table_u`` instead (``problems/studies/table_u.toml``:
the default control box ``U``, apex 0.9-2 m, speed 0.5-6 m/s, touchdown angle -0.1-0.6 rad,
``k_c`` log-uniform over [100, 3000] N/m, ``k_d / k_c`` within a factor e^0.4, both legs
0.8-1.0 m); steps whose exact next apex is below 1 m are dropped. Ground truth is the exact batch
simulator (``step_batch``); the near-exact map is also held against the reference simulator
(DOP853 at 1e-13) on a subsample, since there the batch simulator's own error shows. Prints per
map the mean and max PE_ap (the predicted apex position's error over the exact apex's
distance from the start, %), the 99th percentiles of the height and speed errors, the share of
steps the map calls valid, per band of stiffness and of compression, and each map's cost per
evaluation beside the others (medians of three runs, side by side). Then the error estimates
(``apex_map_batch(..., error=True)``): the share of steps each map trusts and the misses, steps
off by more than 1 % that it trusts. Then what the errors are made of: the momentum map cut
into ``n`` pieces (no extrapolation), and each map's error with only its compression or only
its decompression (the other subphase by ``near_exact``). ``--figure`` draws mean and max PE_ap
over ``k_c`` and over the compression.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from slipopt.accuracy.run import run_study
from slipopt.accuracy.study import load_study
from slipopt.layouts import APEX, CONTROL, EVENT
from slipopt.maps import MAPS, apex_map_batch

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

    study = load_study(path)
    A, U, runnable = study_inputs(study)
    A, U = A[runnable], U[runnable]
    ex = step_batch(A, U, study.params)
    ok = (ex.status == 0) & (ex.apex[:, APEX.y] >= study.min_apex_height)
    return study, A[ok], U[ok], ex, ok


def report_box(path):
    from slipopt.exact import reference
    from slipopt.quantities import Apex, Control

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
    # each map once, with its error estimate (the same kernel gives both)
    batches = {name: apex_map_batch(name, A, U, error=True, **opts.get(name, {}))
               for name, cls in MAPS.items() if cls.two_phase}  # the box has k_d != k_c
    for name, mb in batches.items():
        v = mb.valid
        pe = _pe(mb.apex, truth, dist)
        dy = np.abs(mb.apex - truth)[:, APEX.y]
        dv = np.abs(mb.apex - truth)[:, APEX.vx]
        per = " ".join(f"{np.nanmean(pe[v & m]):9.4f} / {np.nanmax(pe[v & m]):8.3f}"
                       if (v & m).any() else f"{'-':>20s}" for _, m in bands)
        print(f"{name:14s} {v.mean():7.1%} {np.nanmean(pe[v]):10.4f} {np.nanmax(pe[v]):8.3f} "
              f"{np.nanpercentile(dy[v], 99) * 100:7.3f}cm {np.nanpercentile(dv[v], 99) * 100:6.3f}cm/s {per}")
    print("\nerror estimates (1 % of the step): trusted share; misses = steps off by more than 1 % "
          "that are trusted")
    for name, mb in batches.items():
        pe = _pe(mb.apex, truth, dist)
        bad = mb.valid & (pe > 1)
        print(f"{name:14s} trusted {mb.trusted.mean():7.2%}  off by > 1 %: {int(bad.sum()):6d}  "
              f"missed: {int((bad & mb.trusted).sum())}  good steps refused: "
              f"{int((mb.valid & ~mb.trusted & (pe <= 1)).sum())}")
    decompose(A, U, truth, dist, bands)
    # the near-exact map against the reference simulator, where the batch one's error shows
    mb = batches["near_exact"]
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
    for name in ("split_vs", "momentum_vs", "gravity_vs", "simple_vs", "near_exact"):
        apex_map_batch(name, A, U)
        ts = []
        for _ in range(3):
            t0 = time.perf_counter()
            apex_map_batch(name, A, U)
            ts.append(time.perf_counter() - t0)
        reps[name] = float(np.median(ts)) / len(A)
    print("cost per evaluation (compiled, 2 threads, median of 3): " + ", ".join(
        f"{k} {v * 1e6:.2f} us" for k, v in reps.items())
        + f"; split_vs / momentum_vs {reps['split_vs'] / reps['momentum_vs']:.1f}x, near_exact / "
        f"split_vs {reps['near_exact'] / reps['split_vs']:.1f}x")
    return dict(A=A, U=U, truth=truth, dist=dist, comp=comp)


def _pe(apex, truth, dist):
    return 100 * np.linalg.norm((apex - truth)[:, [APEX.x, APEX.y]], axis=1) / dist


def _evaluate(method, A, U):
    """``method``'s apex map at every row, by CasADi's virtual machine (no compilation)."""
    from slipopt.maps.functions import functions_of
    from slipopt.symbolic import mapped

    out = mapped(functions_of(method).apex_map, len(A))(A.T, U.T, 0.0, 1.0, 1.0, 9.81, 0.0)
    return np.array(out[0]).T


def decompose(A, U, truth, dist, bands):
    """What the errors are made of: the order in the pieces, and the share of each subphase."""
    from slipopt.maps import get_map
    from slipopt.maps.base import StanceMap
    from slipopt.maps.momentum import MomentumVS

    print("\nthe momentum map with each subphase cut into n refitted arcs, no extrapolation: "
          "mean / max PE_ap %, with momentum_vs's torque nodes (3, 2 in the first pass) and with "
          "split_vs's one trapezoid interval")
    for nodes, first in ((3, 2), (1, 1)):
        prev = None
        for n in (1, 2, 3, 4):
            cls = type(f"Pieces{n}", (MomentumVS,), {
                "pieces": n, "nodes": nodes, "first_nodes": first,
                "key": lambda self, n=n, nodes=nodes: ("pieces", n, nodes)})
            pe = _pe(_evaluate(cls(), A, U), truth, dist)
            ratio = (f"  (1/n^2 predicts {(n / (n - 1)) ** 2:.2f}, measured {prev / pe.mean():.2f})"
                     if prev else "")
            print(f"  nodes {nodes}, n = {n}: {pe.mean():.4f} / {pe.max():.3f}{ratio}")
            prev = pe.mean()

    class Hybrid(StanceMap):
        """One map's compression, another's decompression."""

        two_phase = True

        def __init__(self, comp, decomp):
            self.comp, self.decomp = comp, decomp

        def key(self):
            return ("hybrid", self.comp.name, self.decomp.name)

        def td_to_bottom(self, guard, q_td, u, par):
            return self.comp.td_to_bottom(guard, q_td, u, par)

        def bottom_to_lo(self, guard, q_b, u, par, E=None):
            return self.decomp.bottom_to_lo(guard, q_b, u, par, E)

    exact = get_map("near_exact")
    print("\nthe error of each subphase alone (the other by near_exact): mean PE_ap %, "
          "whole step / compression only / decompression only")
    print(f"{'map':14s} " + " ".join(f"{b:>26s}" for b, _ in bands))
    for name in ("momentum_vs", "split_vs"):
        mp = get_map(name)
        whole = _pe(apex_map_batch(name, A, U).apex, truth, dist)
        c = _pe(_evaluate(Hybrid(mp, exact), A, U), truth, dist)
        d = _pe(_evaluate(Hybrid(exact, mp), A, U), truth, dist)
        print(f"{name:14s} " + " ".join(f"{whole[m].mean():8.4f} / {c[m].mean():7.4f} / {d[m].mean():7.4f}"
                                        for _, m in bands))


def figure(box, path):
    """Mean and max PE_ap over k_c and over the compression, per map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from slipopt.atomic_write import atomic_path

    A, U, truth, dist, comp = (box[k] for k in ("A", "U", "truth", "dist", "comp"))
    k = U[:, CONTROL.k_c]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    axes_of = ((axes[0], k, np.geomspace(100, 3000, 13), "k_c [N/m]", "log"),
               (axes[1], comp, np.linspace(0, comp.max(), 13), "compression 1 - r_b / l0", "linear"))
    colors = {"gravity_vs": "tab:orange", "momentum_vs": "tab:blue", "split_vs": "tab:red"}
    for name, color in colors.items():
        pe = _pe(apex_map_batch(name, A, U).apex, truth, dist)
        for ax, x, edges, label, scale in axes_of:
            idx = np.digitize(x, edges) - 1
            cells = [pe[idx == i] for i in range(len(edges) - 1)]
            mid = np.sqrt(edges[1:] * edges[:-1]) if scale == "log" else (edges[1:] + edges[:-1]) / 2
            has = [len(c) > 0 for c in cells]
            ax.plot(mid[has], [c.mean() for c in cells if len(c)], "-o", color=color, ms=3,
                    label=f"{name} mean")
            ax.plot(mid[has], [c.max() for c in cells if len(c)], "--", color=color, lw=1,
                    label=f"{name} max")
            ax.set_xscale(scale)
            ax.set_xlabel(label)
    for ax in axes:
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.axhline(0.05, color="k", lw=0.8, ls="-.")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("PE_ap [%] (step-length frame)")
    axes[0].legend(fontsize=7, ncol=3, loc="lower left")
    fig.suptitle(f"table_u: {len(A)} exact steps over the control box U (dotted: the 1 % max "
                 "goal; dash-dot: the 0.05 % mean goal)", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    print(path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--box", action="store_true", help="the steps of table_u, over the control box U")
    ap.add_argument("--figure", help="with --box: where to draw PE_ap over k_c and compression")
    args = ap.parse_args()
    sfx = "_quick" if args.quick else ""
    if args.box:
        box = report_box(ROOT / f"problems/studies/table_u{sfx}.toml")
        if args.figure:
            figure(box, args.figure)
        return
    report(ROOT / f"problems/studies/table3_1{sfx}.toml", "momentum")
    report(ROOT / f"problems/studies/table3_2{sfx}.toml", "momentum_vs")


if __name__ == "__main__":
    main()
