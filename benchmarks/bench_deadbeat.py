"""Deadbeat solve times: the single NLP per step (three solvers) beside the thesis's nested line
searches, on the same steps, in one run.

The steps are the consecutive targets of the shipped scenarios (``problems/deadbeat/``): each
solve goes from one target to the next, as in closed-loop tracking, and starts cold (the
controllers keep no history). Every solver is built once, before the timing. Solvers are interleaved step by
step, so that a slower spell of the machine hits them alike. Prints per solver the median and
90th percentile per solve [ms], the status counts, and the ratios of medians; then the
terrain-aware solve (stairs, up to 4 candidate segments), the exact-dynamics controller and
the free mode.

    python benchmarks/bench_deadbeat.py [--repeats 5] [--nested 8]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from slipopt.control import Deadbeat
from slipopt.studies.nested import nested_deadbeat
from slipopt.studies.tracking import Scenario

FLAT = ("symmetric", "speed_up", "slow_down", "height")


def problems(names):
    """``(apex, target, k, terrain)`` of consecutive targets of the scenarios ``names``."""
    out = []
    for name in names:
        sc = Scenario.load(name)
        prev = sc.start
        for t in sc.targets:
            out.append((prev, t, sc.k, sc.terrain))
            prev = t
    return out


def time_solves(ctrl: Deadbeat, probs, repeats: int):
    """Per-solve times [s] and statuses over ``repeats`` passes through ``probs``."""
    k_of = (lambda k: k) if ctrl.mode.takes_k else (lambda k: None)
    times, status = [], {}
    for _ in range(repeats):
        for apex, target, k, terrain in probs:
            t0 = time.perf_counter()
            res = ctrl.make_step(apex, target, k=k_of(k), terrain=terrain)
            times.append(time.perf_counter() - t0)
            status[res.status] = status.get(res.status, 0) + 1
    return times, status


def row(label, times, status, extra=""):
    ms = 1e3 * np.array(times)
    print(f"  {label:34s} median {np.median(ms):8.3f} ms   p90 {np.percentile(ms, 90):8.3f} ms   "
          f"{dict(sorted(status.items()))} {extra}", flush=True)
    return float(np.median(ms))


def compare(mode: str, model: str, probs, repeats: int, n_nested: int):
    print(f"\n{mode} on {model} ({len(probs)} steps x {repeats})")
    ctrls = {s: Deadbeat(mode, model, solver=s).prepare() for s in ("gauss_newton", "ipopt", "sqpmethod")}
    for c in ctrls.values():  # first solves (library loads, caches) outside the timing
        time_solves(c, probs[:2], 1)
    # interleave: one pass of each solver in turn, repeated
    times = {s: [] for s in ctrls}
    status = {s: {} for s in ctrls}
    for _ in range(repeats):
        for s, c in ctrls.items():
            t, st = time_solves(c, probs, 1)
            times[s] += t
            for k, v in st.items():
                status[s][k] = status[s].get(k, 0) + v
    med = {s: row(f"single NLP, {s}", times[s], status[s]) for s in ctrls}
    sub = probs[:: max(1, len(probs) // n_nested)][:n_nested]
    nt, ns, agree, resid, evals = [], {}, [], [], []
    gn = ctrls["gauss_newton"]
    for apex, target, k, _ in sub:
        kk = k if mode == "LLC" else None
        t0 = time.perf_counter()
        r = nested_deadbeat(mode, model, apex, target, k=kk)
        nt.append(time.perf_counter() - t0)
        ns[r.status] = ns.get(r.status, 0) + 1
        g = gn.make_step(apex, target, k=kk)
        agree.append(max(abs(a - b) / max(1.0, abs(b)) for a, b in
                         zip(r.control.as_list(), g.control.as_list(), strict=True)))
        resid.append((r.residual, g.residual))
        evals.append(r.iterations)
    rn, rg = (max(v) for v in zip(*resid, strict=True))
    med["nested"] = row("nested line searches", nt, ns,
                        f"\n{'':38s}{int(np.median(evals))} map evaluations per solve; largest control "
                        f"difference from the NLP {max(agree):.1e} (relative); largest residual: "
                        f"nested {rn:.1e}, NLP {rg:.1e}")
    base = med["gauss_newton"]
    print("  ratios of medians: " + ", ".join(f"{s} / gauss_newton = {m / base:.1f}x"
                                              for s, m in med.items() if s != "gauss_newton"))
    return med


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--nested", type=int, default=8, help="steps solved by the nested searches")
    args = ap.parse_args()
    flat, stairs = problems(FLAT), problems(["stairs"])
    summary = {}
    for model in ("momentum_vs", "gravity_vs"):
        for mode in ("LSC", "LLC", "TPSC"):
            summary[(mode, model)] = compare(mode, model, flat, args.repeats, args.nested)

    print(f"\nterrain-aware (stairs, {len(stairs)} steps x {args.repeats}, up to 4 candidates)")
    for mode in ("LSC", "LLC", "TPSC", "free"):
        for model in ("momentum_vs", "gravity_vs", "exact"):
            c = Deadbeat(mode, model).prepare()
            time_solves(c, stairs[:2], 1)
            row(f"{mode} on {model}", *time_solves(c, stairs, args.repeats))

    print(f"\nexact-dynamics controller and free mode (flat, {len(flat)} steps x {args.repeats})")
    for mode in ("LSC", "LLC", "TPSC", "free"):
        for model in (("exact",) if mode != "free" else ("momentum_vs", "gravity_vs", "exact")):
            c = Deadbeat(mode, model).prepare()
            time_solves(c, flat[:2], 1)
            row(f"{mode} on {model}", *time_solves(c, flat, args.repeats))

    print("\nnested / single NLP (gauss_newton), medians:")
    for (mode, model), med in summary.items():
        print(f"  {mode:5s} {model:12s} {med['nested'] / med['gauss_newton']:8.0f}x   "
              f"(ipopt {med['ipopt']:.2f} ms, sqpmethod {med['sqpmethod']:.2f} ms, "
              f"gauss_newton {med['gauss_newton']:.3f} ms)")


if __name__ == "__main__":
    main()
