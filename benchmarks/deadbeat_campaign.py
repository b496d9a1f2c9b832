"""How honest are the deadbeat statuses? Targets made by the exact simulator from known controls
inside U, answered in shuffled order by one controller per mode and model, and judged
independently (the honest-status issue's campaign).

    python benchmarks/deadbeat_campaign.py [--per-mode 1000] [--unreachable 200] [--seed 1]

For each mode (LLC, LSC, TPSC, free) and model (exact, momentum_vs, gravity_vs): ``--per-mode``
targets, a third each on flat ground, on ``stairs`` and on ``steps`` (a hole and a wall), each
the next apex of a known control drawn inside ``U`` with a 2 % margin from every bound (the
mode's own relation: LSC one leg at l0 and k_c = k_d, TPSC both legs at l0, LLC and free any
legs), flown by the reference simulator, with the toe twice the controller's margin inside its
segment; plus ``--unreachable`` targets 5 m further than a reachable one; and for
``momentum_vs`` a second set made by its own forward map (which it must reach). It prints per
mode and model: the statuses; false ``ok`` (for ``exact``: the control misses the target on the
exact simulator by more than 1e-7; for a map: the map's own step of the control, evaluated
apart by ``map_step``, misses by more than ``TOL`` in the weighted residual); false
``infeasible`` (for ``exact`` every one, as the known control reaches the target; for a map,
a fresh controller started from the known control reaches it); the achieved miss on the exact
simulator (median, max); median solve times over all targets, on flat ground and on the
terrains, and the p90, each solve timed after the exact simulator's check of the one before
(cold caches, as in a loop that does other work between steps); the same medians for the same
solves run again back to back (warm: the controller's own cost); and for the unreachable
targets, how many were not ``infeasible`` or ``failed``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from slipopt import Apex, Control, Deadbeat, Params, Terrain, step
from slipopt.control.judge import TOL
from slipopt.control.modes import MODES
from slipopt.maps.map_step import map_step

TERRAINS = (None, "stairs", "steps")
MODELS = ("exact", "momentum_vs", "gravity_vs")
MARGIN = 0.02
#: the controller's default margin of the toe inside its segment [m] (``Deadbeat(margin=...)``)
TOE_MARGIN = 0.02


def _inside(rng, lo, hi):
    span = hi - lo
    return float(rng.uniform(lo + MARGIN * span, hi - MARGIN * span))


def _known(rng, mode: str, bounds) -> Control:
    """A control of ``mode``'s form inside ``bounds`` with the margin (angles near the neutral
    range of a forward hop, where steps complete)."""
    lo, hi = bounds.lo, bounds.hi
    th = float(rng.uniform(0.05, 0.45))
    k_c = float(np.exp(rng.uniform(np.log(lo[3] * 1.02), np.log(hi[3] * 0.98))))
    if mode == "TPSC":
        return Control(th, 1.0, 1.0, k_c, float(np.clip(k_c * rng.uniform(0.7, 1.4), lo[4] * 1.02, hi[4] * 0.98)))
    if mode == "LSC":
        leg = _inside(rng, lo[1], 1.0)
        return Control(th, leg, 1.0, k_c, k_c) if rng.random() < 0.5 else Control(th, 1.0, leg, k_c, k_c)
    r_td, r_lo = _inside(rng, lo[1], hi[1]), _inside(rng, lo[2], hi[2])
    if mode == "LLC":
        return Control(th, r_td, r_lo, k_c, k_c)
    return Control(th, r_td, r_lo, k_c, float(np.clip(k_c * rng.uniform(0.7, 1.4), lo[4] * 1.02, hi[4] * 0.98)))


def _guess(mode: str, u: Control, l0: float = 1.0) -> np.ndarray:
    """The known control as the mode's free controls (``Mode.layout``)."""
    if mode == "LLC":
        return np.array([u.theta_td, (l0 - u.r_td) + (l0 - u.r_lo)])
    if mode == "LSC":
        return np.array([u.theta_td, u.k_c])
    if mode == "TPSC":
        return np.array([u.theta_td, u.k_c])
    return np.array(u.as_list())


def _toe_clear(terrain: Terrain, x_toe: float) -> bool:
    """Whether the toe lands twice the controller's margin inside its segment (the controller
    keeps it ``margin`` inside: a known control closer to an edge is not one it may use)."""
    i = terrain.segment_index(x_toe)
    if i is None:
        return False
    seg = terrain.segments[i]
    return seg.x0 + 2 * TOE_MARGIN <= x_toe <= seg.x1 - 2 * TOE_MARGIN


def _map_miss(model: str, apex: Apex, u: Control, params: Params, terrain, target: Apex) -> float:
    """The weighted distance (``TOL``'s units: positions in l0, speed in sqrt(g l0)) of the map's
    own step of ``u`` (``slipopt.maps.map_step.map_step``, an independent evaluation) from ``target``."""
    r = map_step(model, apex, u, params, terrain)
    if r.apex is None:
        return np.inf
    w = np.array([1 / params.l0, 1 / params.l0, 1 / np.sqrt(params.g * params.l0)])
    return float(np.linalg.norm((np.array(r.apex.as_list()) - target.as_list()) * w))


def make_targets(mode: str, n: int, rng, params: Params, maker: str = "exact"):
    """``n`` targets of ``mode``: each the next apex of a known control from a random apex, by
    the reference simulator (``maker`` ``"exact"``) or by the stance map ``maker``."""
    bounds = Deadbeat(mode, "momentum_vs", params).bounds
    out = []
    tries = 0
    while len(out) < n and tries < 50 * n:
        tries += 1
        terrain = TERRAINS[len(out) % len(TERRAINS)]
        x0 = 0.0 if terrain is None else float(rng.uniform(-1.0, 7.0))
        ground = 0.0 if terrain is None else Terrain.load(terrain).height_at(x0)
        if not np.isfinite(ground):
            continue
        apex = Apex(x0, ground + float(rng.uniform(1.05, 1.5)), float(rng.uniform(1.0, 4.5)))
        u = _known(rng, mode, bounds)
        try:
            r = (step(apex, u, params, terrain) if maker == "exact"
                 else map_step(maker, apex, u, params, terrain))
        except ValueError:  # the leg would start under the ground ahead: not a start
            continue
        if not r.ok or r.apex.vx <= 0.2:
            continue
        if terrain is not None and not _toe_clear(Terrain.load(terrain), r.x_toe):
            continue
        out.append((apex, r.apex, u, terrain))
    return out


def run(mode: str, model: str, targets, unreachable, rng, params: Params, show: bool = False) -> dict:
    ctrl = Deadbeat(mode, model, params)
    order = rng.permutation(len(targets))
    st: dict[str, int] = {}
    times, misses = [], []
    by_ground: dict[bool, list[float]] = {True: [], False: []}
    false_ok = false_inf = 0
    for i in order:
        apex, target, u, terrain = targets[i]
        k = u.k_c if mode == "LLC" else None
        t0 = time.perf_counter()
        res = ctrl.make_step(apex, target, k=k, terrain=terrain)
        times.append(time.perf_counter() - t0)
        by_ground[terrain is None].append(times[-1])
        st[res.status] = st.get(res.status, 0) + 1
        if res.control is not None:
            flown = step(apex, res.control, params, terrain)
            miss = (float(np.max(np.abs(np.array(flown.apex.as_list()) - target.as_list())))
                    if flown.apex is not None else np.inf)
            misses.append(miss)
            if res.status == "ok" and (miss > 1e-7 if model == "exact" else _map_miss(
                    model, apex, res.control, params, terrain, target) > TOL):
                false_ok += 1
        if res.status == "infeasible":
            if model == "exact":  # the known control is in U and reaches the target exactly
                false_inf += 1
                wrong = True
            else:
                fresh = Deadbeat(mode, model, params).make_step(apex, target, k=k, terrain=terrain,
                                                                guess=_guess(mode, u))
                wrong = fresh.status == "ok"
                false_inf += wrong
            if wrong and show:
                print(f"  false infeasible: {mode} {model} {apex} -> {target} k={k} terrain={terrain} "
                      f"known {u}: {res.message} (residual {res.residual:.3g})", flush=True)
        elif show and res.status != "ok" and model == "exact":
            print(f"  {res.status}: {mode} {model} {apex} -> {target} k={k} terrain={terrain} "
                  f"known {u}: {res.message}", flush=True)
    # the same solves again back to back, in the same order: the times above each follow the
    # exact simulator's check of the previous answer, which evicts the caches (a robot's loop
    # does other work between steps too); these are the controller's own, warm
    warm: dict[bool, list[float]] = {True: [], False: []}
    for i in order:
        apex, target, u, terrain = targets[i]
        t0 = time.perf_counter()
        ctrl.make_step(apex, target, k=u.k_c if mode == "LLC" else None, terrain=terrain)
        warm[terrain is None].append(time.perf_counter() - t0)
    not_refused = 0
    for apex, target, u, terrain in unreachable:
        k = u.k_c if mode == "LLC" else None
        res = ctrl.make_step(apex, target, k=k, terrain=terrain)
        not_refused += res.status not in ("infeasible", "failed")
    ms = sorted(times)
    finite = [m for m in misses if np.isfinite(m)]
    return dict(n=len(targets), statuses=st, false_ok=false_ok, false_infeasible=false_inf,
                miss_median=statistics.median(finite) if finite else np.nan,
                miss_max=max(finite) if finite else np.nan,
                median_ms=1e3 * statistics.median(ms), p90_ms=1e3 * ms[int(0.9 * (len(ms) - 1))],
                flat_ms=1e3 * statistics.median(by_ground[True]) if by_ground[True] else np.nan,
                terrain_ms=1e3 * statistics.median(by_ground[False]) if by_ground[False] else np.nan,
                warm_ms=1e3 * statistics.median(warm[True] + warm[False]),
                warm_flat_ms=1e3 * statistics.median(warm[True]) if warm[True] else np.nan,
                warm_terrain_ms=1e3 * statistics.median(warm[False]) if warm[False] else np.nan,
                unreachable=len(unreachable), unreachable_not_refused=not_refused)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-mode", type=int, default=1000)
    ap.add_argument("--unreachable", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--show", action="store_true", help="print every false status and exact non-ok")
    args = ap.parse_args()
    params = Params()
    rng = np.random.default_rng(args.seed)
    print("| mode | model (targets by) | targets | statuses | false ok | false infeasible | miss on the exact "
          "SLIP, median / max | median: all / flat / terrain, p90 [ms] | back to back: all / flat / terrain [ms] "
          "| unreachable not refused |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for mode in args.modes.split(","):
        targets = make_targets(mode, args.per_mode, rng, params)
        unreachable = [(a, Apex(t.x + 5.0, t.y, t.vx), u, terr)
                       for a, t, u, terr in targets[: args.unreachable]]
        rows = [(model, "exact", targets, unreachable) for model in args.models.split(",")]
        if "momentum_vs" in args.models.split(","):
            # the map's own targets: its forward map from known controls, which it must reach
            own = make_targets(mode, args.per_mode, rng, params, maker="momentum_vs")
            rows.append(("momentum_vs", "momentum_vs", own, []))
        for model, maker, tg, unr in rows:
            r = run(mode, model, tg, unr, rng, params, args.show)
            sts = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
            print(f"| {mode} | {model} ({maker}) | {r['n']} | {sts} | {r['false_ok']} | {r['false_infeasible']} | "
                  f"{r['miss_median']:.1e} / {r['miss_max']:.1e} | {r['median_ms']:.2f} / {r['flat_ms']:.2f} / "
                  f"{r['terrain_ms']:.2f}, {r['p90_ms']:.2f} | {r['warm_ms']:.2f} / {r['warm_flat_ms']:.2f} / "
                  f"{r['warm_terrain_ms']:.2f} | "
                  f"{r['unreachable_not_refused']} of {r['unreachable']} |", flush=True)


if __name__ == "__main__":
    main()
