"""How Schwind's iterative map behaves with the number of iterations, per bottom-length choice,
and gravity_vs against gravity at k_c = k_d, on the full Table 3.1 grid's valid samples.

Prints, for n = 0..12 and bottom in {consistent, quartic (eq. 3.26), geyer (eq. 3.27)}: the
share of valid samples on which the map stays in its domain, and mean PE_ap / PE_lov there.

    python benchmarks/schwind_convergence.py [--quick]
"""

import argparse
from pathlib import Path

import numpy as np

from slipopt.accuracy.metrics import pe_ap, pe_lov
from slipopt.accuracy.run import run_study
from slipopt.accuracy.study import load_study
from slipopt.layouts import APEX, BODY, CONTROL, VELOCITY
from slipopt.maps import apex_map_batch

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    study = load_study(ROOT / f"problems/studies/table3_1{'_quick' if args.quick else ''}.toml")
    r = run_study(study, progress=False)
    v = r.valid
    n = int(v.sum())
    s = r.samples
    apex = APEX.stack(x=np.zeros(n), y=s["apex_height"][v], vx=s["speed"][v])
    ctrl = CONTROL.stack(theta_td=s["theta_td"][v], r_td=np.ones(n), r_lo=np.ones(n), k_c=s["k_c"][v],
                         k_d=s["k_c"][v])
    ex_apex, ex_v, x_toe = r.exact["apex"][v], r.exact["v_lo"][v], r.exact["x_toe"][v]

    def errors(name, **opts):
        mb = apex_map_batch(name, apex, ctrl, **opts)
        return mb.valid, pe_ap(ex_apex, mb.apex, x_toe), pe_lov(ex_v, mb.liftoff[:, BODY.offset(VELOCITY, "vx")])

    print(f"{n} valid samples of {study.name}")
    print(f"{'bottom':>11s} {'n':>3s} {'in domain':>10s} {'PE_ap':>8s} {'PE_lov':>8s}")
    for bottom in ("consistent", "quartic", "geyer"):
        for it in range(13):
            ok, a, lo = errors("schwind", iterations=it, bottom=bottom)
            pa = np.nanmean(a[ok]) if ok.any() else float("nan")
            pl = np.nanmean(lo[ok]) if ok.any() else float("nan")
            print(f"{bottom:>11s} {it:3d} {ok.mean():10.3f} {pa:8.3f} {pl:8.3f}")
    for name in ("gravity", "gravity_vs"):
        ok, a, lo = errors(name)
        print(f"{name:>11s}     {ok.mean():10.3f} {np.nanmean(a[ok]):8.3f} {np.nanmean(lo[ok]):8.3f}")


if __name__ == "__main__":
    main()
