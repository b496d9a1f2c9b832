"""The SLIP planner on goals drawn at random among those it accepts (the issue "the SLIP planner
as a tool"): for each goal, three conditions (ideal; a 0.02 N wind; the planner told a map
off by up to 0.1 m), starts drawn from the planner's own ordered domains (the global
sampler), each run reactive (with the recovery step), reactive without it (the ablation) and
open loop; Wilson intervals, failures by cause, recovery steps; the worst goal first. Also
per goal the coverage of random starts a user might try (``x`` in [0, 4] m, 1.2-2.5 m above
the ground under it, ``vx`` in [-0.5, 2] m/s): in an ordered domain (and in one of the order's
outer tier through the turns, ``Order.outer``; ``--no-turns``: none, the ablation), and reached
by the reactive run in the ideal world (its recoveries and turns included); and the reactive
decision times (median, 99th percentile, largest; over every decision and over those of the
runs without recovery).

``--terrain`` is the actual ground. The sensed map is ``rough_sensed`` for ``rough``, and for
another ground a copy with about a third of its cells off by up to ``--sensed-error`` (seeded).
Goals are the prepares graph's witnesses (points of some goal set and deep in some domain)
drawn at random (seeded), kept where both planners accept them; ``--backward`` of them run
towards -x and ``--stops`` are stops (a witness's place and height at ``vx = 0``, held for the
default 3 strides).

Baselines, on the first ``K`` starts of each goal and condition and of the user's starts (no
domains of their own to sample: their coverage is the runs they reach):
- ``--receding K``: the receding-horizon baseline (``baselines.receding``: a two-step lookahead
  with the deadbeat, no precomputed policies), reactive;
- ``--ball K``: the 2012 baseline (``baselines.ball_on_slip``: the ball's plan on the same map,
  flown by the SLIP's deadbeat), reactive; a goal the ball's families refuse is said so.
``--baselines-only`` runs them alone (the SLIP's rows of the same seed are those of a run
without them: the same goals and starts); ``--merge`` puts the two runs' rows together.

    python benchmarks/slip_goals.py [--terrain rough] [--goals 10] [--backward 3] [--stops 3] [--n 200]
        [--receding K] [--ball K] [--baselines-only] [--no-turns] [--coverage-only]
        [--figure FILE.png] [--seed 1] [--out FILE.md]
"""

import argparse
import json
import time

import numpy as np

from slipopt.layouts import APEX
from slipopt.planning.baselines.receding import RecedingHorizon
from slipopt.planning.core.executor import Disturbance
from slipopt.planning.core.montecarlo import run_many, sample_starts, wilson
from slipopt.planning.planner import Planner
from slipopt.terrain import Segment, Terrain

CONDITIONS = ("ideal", "wind", "sensed")
#: the baselines (their rows' key, their columns' name)
BASELINES = {"receding": "receding horizon", "ball": "2012 baseline (ball's plan)"}
#: witnesses tried per direction before the draw settles for fewer goals
MAX_TRIES = 60
WIND = 0.02
#: the random starts of a user (the issue's box)
USER_X, USER_ABOVE, USER_VX = (0.0, 4.0), (1.2, 2.5), (-0.5, 2.0)


def sensed_of(terrain: Terrain, error: float, seed: int, cell: float = 0.25) -> Terrain:
    """``terrain`` with about a third of its foothold cells off by up to ``error`` [m]."""
    rng = np.random.default_rng(seed)
    segs = []
    for s in terrain.merged().segments:
        n = max(1, round((s.x1 - s.x0) / cell)) if np.isfinite(s.x1 - s.x0) else 1
        edges = np.linspace(s.x0, s.x1, n + 1) if n > 1 else [s.x0, s.x1]
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            off = rng.uniform(-error, error) if s.foothold and rng.uniform() < 1 / 3 else 0.0
            segs.append(Segment(float(a), float(b), s.height + off, s.foothold))
    return Terrain(segs)


def user_starts(terrain: Terrain, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        x = rng.uniform(*USER_X)
        i = terrain.segment_index(x)
        if i is None or not terrain.segments[i].foothold:
            continue
        out.append((x, terrain.segments[i].height + rng.uniform(*USER_ABOVE), rng.uniform(*USER_VX)))
    return np.array(out)


def draw_goals(ideal: Planner, sensed: Planner, k: int, backward: int, stops: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    w = ideal.graph.witness[~ideal.graph.turn]  # the steps' witnesses: the draw with or without turns
    goals = []
    for want, count in ((1, k - backward - stops), (-1, backward), (0, stops)):
        # a stop: a witness's place and height, at rest
        pool = np.flatnonzero(np.sign(w[:, APEX.vx]) == want) if want else np.arange(len(w))
        rng.shuffle(pool)
        got = 0
        # a bound: each try is an ordering (its goal policies' point test), and a ground may
        # accept few goals of a direction
        for i in pool[:MAX_TRIES]:
            if got == count:
                break
            g = tuple(float(v) for v in np.round(w[i], 3))
            if not want:
                g = (g[APEX.x], g[APEX.y], 0.0)
            try:
                ideal.order(g)
                sensed.order(g)
            except ValueError:
                continue
            goals.append(g)
            got += 1
    return goals


def _kept(old: dict, new: dict) -> dict:
    """What a condition's earlier row keeps under a later one (``--merge``): all of it under a
    baseline's row; under a row of the SLIP's (its rates, or its error), the baselines' numbers."""
    if "n" not in new and "error" not in new:
        return old
    return {k: v for k, v in old.items() if k.split("_")[0] in BASELINES}


def _share(row: dict, k: str, n: str) -> float:
    return row.get(k, 0) / row[n] if row.get(n) else 0.0


def _worst(per: list, cov: dict, baseline: str | None = None) -> float:
    """A goal's figure: its worst row from the domains (a ``baseline``'s rows when it is named),
    or its coverage when it has none."""
    k, n = (baseline, f"{baseline}_n") if baseline else ("reached", "n")
    return min((_share(p, k, n) for p in per), default=_share(cov, "reached", "n"))


def run_baseline(key: str, b, goal: tuple, world, starts: np.ndarray, dist=None) -> dict:
    """The baseline ``b`` (a ``RecedingHorizon``, or a ``Planner`` of the 2012 baseline)
    reactive from ``starts`` to ``goal``: its row's numbers under ``key``, or the reason it
    refused the goal."""
    try:
        order = b.order(goal)
    except ValueError as e:
        return {f"{key}_n": 0, f"{key}_error": str(e)}
    r = run_many(order, b.policies if isinstance(b, Planner) else b, world, starts,
                 disturbance=dist or Disturbance())
    return {f"{key}_n": r.n, key: r.reached, f"{key}_fails": fails(r), f"{key}_ms": _ms(r.decision_times)}


def _ms(times: list) -> list:
    """The median and 99th percentile of decision ``times`` [s], in ms."""
    t = 1e3 * np.asarray(times)
    return [float(np.median(t)), float(np.percentile(t, 99))] if t.size else []


def rate(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k / n:.1%} ({lo:.1%}-{hi:.1%})" if n else "-"


def fails(t) -> str:
    return ", ".join(f"{k.split('/')[1]} {v}" for k, v in sorted(t.outcomes.items())
                     if not k.startswith("reached")) or "none"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--terrain", default="rough")
    ap.add_argument("--goals", type=int, default=10)
    ap.add_argument("--backward", type=int, default=3)
    ap.add_argument("--stops", type=int, default=3, help="goals at rest (held --hold strides) among --goals")
    ap.add_argument("--n", type=int, default=200, help="starts per goal and condition")
    ap.add_argument("--users", type=int, default=300, help="random user starts per goal (coverage)")
    ap.add_argument("--sensed-error", type=float, default=0.1)
    ap.add_argument("--no-turns", action="store_true", help="no outer tier through the turns (the ablation)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="also write the tables as Markdown here (and the numbers as FILE.json)")
    ap.add_argument("--stops-only", action="store_true", help="draw as usual, run the stop goals alone")
    ap.add_argument("--skip", type=int, default=0, help="draw as usual, run all but the first SKIP goals drawn")
    ap.add_argument("--count", type=int, help="and of those the first COUNT")
    ap.add_argument("--coverage-only", action="store_true", help="the user starts alone (no rows from the domains)")
    ap.add_argument("--figure", help="also draw each goal's user starts, reached or not, by start (x, vx) here")
    ap.add_argument("--receding", type=int, default=0, help="starts per row for the receding-horizon baseline")
    ap.add_argument("--ball", type=int, default=0, help="starts per row for the 2012 baseline (the ball's plan)")
    ap.add_argument("--baselines-only", "--receding-only", dest="baselines_only", action="store_true",
                    help="the baselines alone (no SLIP runs)")
    ap.add_argument("--conditions", nargs="+", choices=CONDITIONS, default=list(CONDITIONS),
                    help="the conditions run from the domains (the others may come from --merge)")
    ap.add_argument("--merge", nargs="+", help="no runs: the tables of these runs' printed goal lines or "
                    "--out JSON files (a goal's later line replaces the numbers it made: of the conditions "
                    "it ran and of its coverage)")
    args = ap.parse_args()
    if args.merge:
        byg = {}
        for f in args.merge:
            rows = json.load(open(f)) if f.endswith(".json") else [json.loads(line) for line in open(f)
                                                                    if line.startswith("{")]
            for d in rows:
                g = tuple(d["goal"])
                # a later line keeps the goal's rows of the conditions it did not run
                # (a baseline's numbers and the SLIP's may come from different runs)
                conds = {c["cond"]: c for c in byg.get(g, {}).get("conditions", [])}
                conds.update({c["cond"]: {**_kept(conds.get(c["cond"], {}), c), **c} for c in d["conditions"]})
                # and its coverage when it ran no user starts (--users 0); a coverage run keeps
                # the numbers it did not make (a baseline's beside the SLIP's)
                old = byg.get(g, {}).get("coverage", {})
                cov = {**old, **d["coverage"]} if d["coverage"].get("n") or not old else old
                byg[g] = {**byg.get(g, {}), **d, "coverage": cov,
                          "conditions": [conds[c] for c in CONDITIONS if c in conds]}
                byg[g]["worst"] = _worst(byg[g]["conditions"], byg[g]["coverage"])
        write(sorted(byg.values(), key=lambda d: d["worst"]), args, "merged runs", None, None)
        return
    actual = Terrain.load(args.terrain)
    t0 = time.perf_counter()
    ideal = Planner(actual, hopper="slip", turns=not args.no_turns)
    t_ideal = time.perf_counter() - t0
    sensed_map = "rough_sensed" if args.terrain == "rough" else sensed_of(actual, args.sensed_error, args.seed)
    sensed = Planner(sensed_map, hopper="slip", turns=not args.no_turns)
    goals = draw_goals(ideal, sensed, args.goals, args.backward, args.stops, args.seed)
    # each baseline's starts per row, and its planner on the map and on the sensed map
    baselines = {k: (n, {"ideal": make(actual), "sensed": make(sensed_map)}) for k, n, make in (
        ("receding", args.receding, RecedingHorizon), ("ball", args.ball, lambda t: Planner(t, hopper="ball-on-slip")))
        if n}
    if len(goals) < args.goals:
        print(f"drew {len(goals)} of {args.goals} goals in {MAX_TRIES} tries per direction", flush=True)
    numbers = []
    times, plain = [], []
    users = []  # per goal: the user starts and which were reached (--figure)
    for g in goals[args.skip:None if args.count is None else args.skip + args.count]:
        if args.stops_only and g[APEX.vx] != 0:
            continue
        per = []
        t_goal, p_goal = len(times), len(plain)
        for cond in () if args.coverage_only else args.conditions:
            planner = sensed if cond == "sensed" else ideal
            wind = WIND if cond == "wind" else 0.0
            order = planner.order(g)
            world = planner.world(actual, wind)
            try:
                S = sample_starts(order, planner.policies, args.n, args.seed, world)
            except ValueError as e:  # a domain too thin to draw from
                per.append(dict(cond=cond, error=str(e), ordered=len(order)))
                continue
            dist = Disturbance(wind=wind)
            row = dict(cond=cond, ordered=len(order))
            for key, (k, b) in baselines.items():
                row.update(run_baseline(key, b["sensed" if cond == "sensed" else "ideal"], g, world, S[:k], dist))
            if not args.baselines_only:
                rec = run_many(order, planner.policies, world, S, disturbance=dist)
                bare = run_many(order, planner.policies, world, S, disturbance=dist, recover=False)
                ol = run_many(order, planner.policies, world, S, mode="open_loop")
                times += rec.decision_times
                plain += bare.decision_times
                row.update(n=rec.n, reached=rec.reached, bare=bare.reached, open=ol.reached,
                           fails=fails(rec), bare_fails=fails(bare), recoveries=rec.recoveries,
                           recovered=rec.recovered, strides=float(rec.strides[rec.reached_mask].mean())
                           if rec.reached else float("nan"))
            per.append(row)
        # coverage of a user's random starts, for the ideal planner's order: in an ordered domain,
        # and reached by the reactive run (with its recoveries and turns) in the ideal world
        order = ideal.order(g)
        if not args.users:  # the rows alone (--merge keeps an earlier coverage)
            cov: dict = dict(n=0)
        else:
            U = user_starts(actual, args.users, args.seed)
            free = ideal.world(actual).free(U)
            m = ideal.policies.domain(U[free], depth=False)
            inside = np.zeros(int(free.sum()), bool)
            inside[m.point[order.rank[m.policy] < len(order)]] = True
            cov = dict(n=int(free.sum()), domain=int(inside.sum()))
            if order.outer is not None:
                inside[m.point[order.outer.rank[m.policy] < len(order.outer)]] = True
                cov.update(outer_domain=int(inside.sum()))
            if not args.baselines_only:
                runs = run_many(order, ideal.policies, ideal.world(actual), U[free])
                cov.update(reached=int(runs.reached), fails=fails(runs), ms=_ms(runs.decision_times),
                           outer=runs.outer)
                users.append((g, U[free], runs.reached_mask))
            for key, (k, b) in baselines.items():
                cov.update(run_baseline(key, b["ideal"], g, ideal.world(actual), U[free][:k]))
        worst = _worst(per, cov, next(iter(baselines)) if args.baselines_only and baselines else None)
        dt, dp = np.array(times[t_goal:]) * 1e3, np.array(plain[p_goal:]) * 1e3
        decide = (dict(median=float(np.median(dt)), p99=float(np.percentile(dt, 99)), max=float(dt.max()),
                       bare_median=float(np.median(dp)), bare_p99=float(np.percentile(dp, 99)),
                       bare_max=float(dp.max())) if dt.size and dp.size else {})
        numbers.append(dict(goal=g, conditions=per, coverage=cov, worst=worst, decide_ms=decide))
        print(json.dumps(numbers[-1]), flush=True)
    numbers.sort(key=lambda d: d["worst"])
    write(numbers, args, f"policies built or read in {t_ideal:.1f} s", np.array(times) * 1e3,
          np.array(plain) * 1e3)
    if args.figure and users:
        draw_users(users, args.terrain, args.figure)


def draw_users(users: list, terrain: str, path: str) -> None:
    """One panel per goal: the user starts by start position and speed, reached (green) or not
    (red), the goal's place and the ground's holes marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    holes = [seg for seg in Terrain.load(terrain).merged().segments if not seg.foothold]
    cols = min(5, len(users))
    rows = -(-len(users) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.8 * rows), sharex=True, sharey=True, squeeze=False)
    for ax, (g, U, ok) in zip(axes.ravel(), users, strict=False):
        ax.scatter(U[ok, APEX.x], U[ok, APEX.vx], s=6, c="tab:green", label="reached")
        ax.scatter(U[~ok, APEX.x], U[~ok, APEX.vx], s=9, c="tab:red", marker="x", label="not reached")
        ax.axvline(g[APEX.x], color="k", lw=0.8, ls="--", label="goal x")
        for k, seg in enumerate(h for h in holes if h.x0 < max(4.0, g[APEX.x])):
            ax.axvspan(seg.x0, seg.x1, color="0.6", alpha=0.3, lw=0, label="hole" if k == 0 else None)
        ax.set_title(f"goal ({g[0]:g}, {g[1]:g}, {g[2]:g}): {ok.mean():.0%}", fontsize=8)
    for ax in axes.ravel()[len(users):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("start x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("start vx [m/s]")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(f"{terrain}: a user's random starts (x in [0, 4] m, 1.2-2.5 m above the ground), "
                 f"reactive, ideal world", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _baseline_cells(p: dict, k: str, timed: bool = False) -> str:
    """A row's cells of the baseline ``k``: its rate and failures (and decision times), the
    reason it refused the goal, or dashes where it did not run."""
    if p.get(f"{k}_error"):
        return f" refused: {p[f'{k}_error']} | - |" + (" - |" if timed else "")
    if not p.get(f"{k}_n"):
        return " - | - |" + (" - |" if timed else "")
    ms = p.get(f"{k}_ms") or [float("nan")] * 2
    return f" {rate(p[k], p[f'{k}_n'])} | {p[f'{k}_fails']} |" + (f" {ms[0]:.0f} / {ms[1]:.0f} |" if timed else "")


def write(numbers: list, args, built: str, dt, dp) -> None:
    """The Markdown tables of ``numbers`` (worst goal first), printed and, with ``--out``,
    written with the numbers beside them; ``dt``, ``dp`` every decision time [ms] (with and
    without recovery), or None to give each goal's (``--merge``)."""
    what = "rough_sensed" if args.terrain == "rough" else f"a sensed copy off by up to {args.sensed_error:g} m"
    shown = [k for k in BASELINES if any(f"{k}_n" in c for d in numbers for c in [*d["conditions"], d["coverage"]])]
    lines = [f"`{args.terrain}` ({what}), {len(numbers)} goals drawn among accepted ones (seed {args.seed}), "
             f"{args.n} starts per goal and condition from the ordered domains; {built}", "",
             "| goal (x, y, vx) | condition | reactive (95 % interval) | without recovery | open loop | "
             "reactive failures | recoveries (runs saved) | strides | ordered |"
             + "".join(f" {BASELINES[k]}, first starts (95 % interval) | its failures | "
                       "its decision median / p99 [ms] |" for k in shown),
             "|---|---|---|---|---|---|---|---|---|" + "---|---|---|" * len(shown)]
    for d in numbers:
        for p in d["conditions"]:
            if "error" in p:
                lines.append(f"| {d['goal']} | {p['cond']} | no starts: {p['error']} | | | | | | {p['ordered']} |"
                             + " | | |" * len(shown))
                continue
            if "n" in p:
                lines.append(f"| {d['goal']} | {p['cond']} | {rate(p['reached'], p['n'])} | "
                             f"{p['bare'] / p['n']:.1%} | {p['open'] / p['n']:.1%} | {p['fails']} | "
                             f"{p['recoveries']} ({p['recovered']}) | {p['strides']:.1f} | {p['ordered']} |")
            else:
                lines.append(f"| {d['goal']} | {p['cond']} | - | - | - | - | - | - | {p['ordered']} |")
            for k in shown:
                lines[-1] += _baseline_cells(p, k, timed=True)
    lines += ["", "coverage of random user starts (x in [0, 4] m, 1.2-2.5 m above the ground, vx in "
              "[-0.5, 2] m/s), ideal planner:", "", "| goal | starts | in an ordered domain (or the outer tier's) "
              "| reached (reactive, ideal) | failures | runs begun in the outer tier | decision median / p99 [ms] |"
              + "".join(f" {BASELINES[k]} reached, first starts | its failures |" for k in shown),
              "|---|---|---|---|---|---|---|" + "---|---|" * len(shown)]
    for d in numbers:
        c = d["coverage"]
        if not c.get("n"):  # no user starts run (--users 0)
            continue
        ms = c.get("ms") or [float("nan")] * 2
        lines.append(f"| {d['goal']} | {c['n']} | {rate(c['domain'], c['n'])}"
                     + (f" ({c['outer_domain'] / c['n']:.1%})" if "outer_domain" in c else "") + " | "
                     + (f"{rate(c['reached'], c['n'])} | {c['fails']} | {c.get('outer', '-')} | "
                        f"{ms[0]:.1f} / {ms[1]:.0f} |" if "reached" in c else "- | - | - | - |")
                     + "".join(_baseline_cells(c, k) for k in shown))
    if dt is not None and dt.size and dp.size:
        lines += ["", f"reactive decision times: every decision (with recoveries) median {np.median(dt):.2f} ms, "
                  f"p99 {np.percentile(dt, 99):.2f} ms, max {dt.max():.1f} ms over {dt.size}; without recovery "
                  f"median {np.median(dp):.2f} ms, p99 {np.percentile(dp, 99):.2f} ms, max {dp.max():.1f} ms "
                  f"over {dp.size}"]
    else:
        lines += ["", "reactive decision times per goal [ms] (median / p99 / largest; with recoveries, then the "
                  "runs without):", ""]
        lines += [f"- {d['goal']}: {t['median']:.2f} / {t['p99']:.2f} / {t['max']:.1f}; {t['bare_median']:.2f} / "
                  f"{t['bare_p99']:.2f} / {t['bare_max']:.1f}" for d in numbers if (t := d.get("decide_ms"))]
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
        with open(args.out.rsplit(".", 1)[0] + ".json", "w") as f:
            json.dump(numbers, f, indent=1)


if __name__ == "__main__":
    main()
