"""How far the MuJoCo hopper is from the SLIP the controllers plan with, and what a correction
buys back (the plants issue's measurement).

    python benchmarks/plant_mismatch.py [--out docs/plants] [--steps 40] [--planner 0]

1. One stride from (0, 1.2, 3.0) with theta_td = 0.3, k = 500 (legs at l0): MuJoCo minus
   ``slipopt.step`` in x, y [mm] and vx [mm/s], over the leg's mass (0.01 % to 10 % of the body's)
   and three contact settings (the stiff default, a 2 ms time constant, MuJoCo's own defaults);
   then 18 random controls at 0.01 % for three timesteps (the convergence of the model itself).
2. Closed loop: LSC on ``split_vs`` tracking a 40-step speed profile at 1.2 m (2.5 to 3.5 to
   1.5 m/s; each target a stride of 0.6 s of its speed ahead) on the hopper at 1, 5 and 10 %,
   with no correction, the bias and the ratio estimators, the leg-mass model
   (``plants.LegMassAware``: the latch at liftoff; with ``swing``, the leg's swing in flight too)
   alone and with the ratio estimator: the first stride's miss, the median and largest per-step
   miss from the fourth step on, falls, and the wall time per MuJoCo stride.
3. With ``--planner N``: the reactive SLIP planner (``Planner("rough", hopper="slip")``, goals
   (10.55, 1.6, 1.0) and (10.0, 1.6, 0.5)) from N starts drawn from its global domain, its
   strides flown by the MuJoCo hopper at 1, 5 and 10 % as it is and through
   ``plants.Compensated`` (the free mode on the exact model with the leg-mass model, latch and
   swing, and the ratio estimator); about 4 s a compensated run.
Writes ``mismatch.md`` and ``tracking.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from slipopt import Apex, Control, Deadbeat, step
from slipopt.layouts import APEX
from slipopt.plants import LegMassAware, MujocoHopper, track

A, U = Apex(0.0, 1.2, 3.0), Control(0.3, 1.0, 1.0, 500.0, 500.0)
CONTACTS = {"stiff (default)": {}, "2 ms time constant": dict(solref=(0.002, 1.0)),
            "MuJoCo's defaults": dict(solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001, 0.5, 2.0))}
LEG_MASSES = (1e-4, 1e-3, 0.01, 0.05, 0.1)
#: the rows of the closed-loop table: the controller and the correction
WHO = {"model": "leg-mass model (latch), none", "model+ratio": "leg-mass model (latch), ratio",
       "swing": "leg-mass model (latch, swing), none", "swing+ratio": "leg-mass model (latch, swing), ratio"}
#: the planner's goals: the SLIP Monte Carlo's (docs/planning.md) and the SLIP-planner issue's "B"
PLANNER_GOALS = ((10.55, 1.6, 1.0), (10.0, 1.6, 0.5))


def one_stride(leg_mass: float, **settings) -> np.ndarray | str:
    plant = MujocoHopper(leg_mass=leg_mass, **settings)
    plant.reset(A)
    s = plant.stride(U)
    if not s.ok:
        return s.status
    return 1e3 * (np.array(s.apex.as_list()) - np.array(step(A, U).apex.as_list()))


def random_misses(timestep: float, n: int = 18) -> np.ndarray:
    rng = np.random.default_rng(0)
    out = []
    plant = MujocoHopper(leg_mass=1e-4, timestep=timestep, solref=(4 * timestep, 1.0))
    while len(out) < n:
        a = Apex(0.0, float(rng.uniform(1.1, 1.4)), float(rng.uniform(1.0, 4.0)))
        k = float(rng.uniform(300, 2000))
        u = Control(float(rng.uniform(0.1, 0.4)), float(rng.uniform(0.9, 1.0)), float(rng.uniform(0.9, 1.0)),
                    k, k * float(rng.uniform(0.8, 1.2)))
        ref = step(a, u)
        if not ref.ok:
            continue
        plant.reset(a)
        s = plant.stride(u)
        out.append(np.abs(1e3 * (np.array(s.apex.as_list()) - np.array(ref.apex.as_list()))) if s.ok
                   else np.full(3, np.inf))
    return np.array(out)


def profile(n: int) -> tuple[Apex, list[Apex]]:
    """The speed profile's start and targets: up from 2.5 to 3.5 m/s, then down to 1.5."""
    up = max(2, n // 3)
    speeds = np.r_[np.linspace(2.5, 3.5, up + 1)[1:], np.linspace(3.5, 1.5, n - up + 1)[1:]]
    x, targets = 0.0, []
    for v in speeds:
        x += 0.6 * v
        targets.append(Apex(x, 1.2, float(v)))
    return Apex(0.0, 1.2, 2.5), targets


def fmt(v, sign: bool = True) -> str:
    return v if isinstance(v, str) else " / ".join(f"{x:+.1f}" if sign else f"{x:.1f}" for x in v)


class Timed:
    """A plant whose strides are timed (the wall time MuJoCo and its event layer take)."""

    def __init__(self, plant) -> None:
        self.plant, self.seconds, self.strides = plant, 0.0, 0
        self.terrain = plant.terrain

    def reset(self, apex) -> None:
        self.plant.reset(apex)

    def stride(self, control):
        t0 = time.perf_counter()
        s = self.plant.stride(control)
        self.seconds += time.perf_counter() - t0
        self.strides += 1
        return s


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/plants")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--planner", type=int, default=0, help="starts of the planner section (0: skip it)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# The MuJoCo hopper against the SLIP", "",
             "Written by `benchmarks/plant_mismatch.py`.", "",
             "## One stride: MuJoCo minus `slipopt.step`, x / y [mm] and vx [mm/s]", "",
             "from (0, 1.2, 3.0), theta_td = 0.3, k = 500 N/m, legs at l0", "",
             "| leg mass | " + " | ".join(CONTACTS) + " |", "|---|" + "---|" * len(CONTACTS)]
    for lm in LEG_MASSES:
        lines.append(f"| {100 * lm:g} % | " + " | ".join(fmt(one_stride(lm, **c)) for c in CONTACTS.values()) + " |")
    lines += ["", "18 random controls (theta_td 0.1-0.4, legs 0.9-1, k 300-2000 N/m) at 0.01 %: "
              "median and largest |miss|, x / y [mm] / vx [mm/s]", "",
              "| MuJoCo timestep | median | largest |", "|---|---|---|"]
    for dt in (1e-4, 5e-5, 2.5e-5):
        m = random_misses(dt)
        lines.append(f"| {1e3 * dt:g} ms | {fmt(np.median(m, axis=0), False)} | {fmt(m.max(axis=0), False)} |")
    start, targets = profile(args.steps)
    ctrl = Deadbeat("LSC", "split_vs").prepare()
    lines += ["", f"## Closed loop: LSC on `split_vs`, {len(targets)} targets (2.5 to 3.5 to 1.5 m/s at 1.2 m)", "",
              "per-step miss from the fourth step on, x / y [mm] / vx [mm/s]; MuJoCo time per stride", "",
              "| leg mass | controller, correction | completed | first stride | median | largest | ms per stride |",
              "|---|---|---|---|---|---|---|"]
    runs = {}
    for lm in (0.01, 0.05, 0.1):
        for corr in ("none", "bias", "ratio", "model", "model+ratio", "swing", "swing+ratio"):
            plant = Timed(MujocoHopper(leg_mass=lm, record=True))
            c = (LegMassAware(ctrl, lm, swing=corr.startswith("swing"))
                 if corr.startswith(("model", "swing")) else ctrl)
            run = track(plant, c, start, targets, correct="ratio" if corr.endswith("ratio") else
                        "bias" if corr == "bias" else "none")
            e = 1e3 * np.abs(run.errors[3:])
            med = np.median(e, axis=0) if len(e) else np.full(3, np.nan)
            big = e.max(axis=0) if len(e) else np.full(3, np.nan)
            ms = 1e3 * plant.seconds / max(plant.strides, 1)
            done = "yes" if run.completed else f"no ({run.statuses[-1]} at step {len(run.statuses)})"
            first = fmt(1e3 * np.abs(run.errors[0]), False) if len(run.errors) else "-"
            who = WHO.get(corr, f"split_vs, {corr}")
            lines.append(f"| {100 * lm:g} % | {who} | {done} | {first} | {fmt(med, False)} | {fmt(big, False)} "
                         f"| {ms:.0f} |")
            runs[(lm, corr)] = run
            print(lines[-1], flush=True)
    if args.planner:
        lines += planner_section(args.planner)
    (out / "mismatch.md").write_text("\n".join(lines) + "\n")
    _figure(runs, out / "tracking.png")
    print("\n".join(lines))


def planner_section(n: int) -> list[str]:
    """The SLIP planner's runs on the MuJoCo hopper, as it is and compensated (module docstring)."""
    from slipopt.planning.core.montecarlo import sample_starts
    from slipopt.planning.planner import Planner

    planner = Planner("rough", hopper="slip")
    free = Deadbeat("free", "exact").prepare()
    lines = ["", "## The reactive SLIP planner on the hopper over `rough`, starts from its global domain (seed 1)", "",
             "| goal | leg mass | strides flown by | reached | 95 % interval | failures | s per run |",
             "|---|---|---|---|---|---|---|"]
    for goal in PLANNER_GOALS:
        order = planner.order(goal)
        try:
            starts = sample_starts(order, planner.policies, n, 1, planner.world())
        except ValueError as e:
            lines.append(f"| {goal} | | | {e} | | | |")
            continue
        lines += _planner_rows(planner, order, goal, starts, free)
    return lines


def _planner_rows(planner, order, goal, starts, free) -> list[str]:
    from slipopt.planning.core.montecarlo import wilson
    from slipopt.plants import compensated_for_leg

    lines, n = [], len(starts)
    for lm in (0.01, 0.05, 0.1):
        for how in ("the hopper", "the hopper, compensated"):
            t0, got, fails = time.perf_counter(), 0, {}
            for s in starts:
                plant = MujocoHopper(leg_mass=lm, terrain="rough")
                if how.endswith("compensated"):
                    plant = compensated_for_leg(plant, lm, free)
                r = planner.run(order, s, plant=plant)
                if r.status == "reached":
                    got += 1
                else:
                    fails[r.reason] = fails.get(r.reason, 0) + 1
            lo, hi = wilson(got, n)
            lines.append(f"| {goal} | {100 * lm:g} % | {how} | {got} of {n} | {100 * lo:.0f}-{100 * hi:.0f} % | "
                         f"{', '.join(f'{k} {v}' for k, v in sorted(fails.items())) or '-'} | "
                         f"{(time.perf_counter() - t0) / n:.1f} |")
            print(lines[-1], flush=True)
    return lines


def _figure(runs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for ax, (i, name, unit) in zip(axes.flat[:3], [(APEX.x, "x", "mm"), (APEX.y, "y", "mm"), (APEX.vx, "vx", "mm/s")],
                                   strict=True):
        for corr, style in (("none", "-"), ("bias", "--"), ("ratio", "-"), ("model", ":"), ("swing", "-.")):
            run = runs[(0.05, corr)]
            ax.semilogy(np.arange(1, len(run.errors) + 1), 1e3 * np.abs(run.errors[:, i]) + 1e-3, style,
                        label={"model": "leg model (latch)", "swing": "leg model (latch, swing)"}.get(corr, corr),
                        lw=1.5 if corr in ("ratio", "swing") else 1.0)
        ax.set_xlabel("step")
        ax.set_ylabel(f"|miss in {name}| [{unit}]")
        ax.set_title(f"5 % leg mass: miss in {name}")
        ax.legend(title="correction")
    ax = axes.flat[3]
    run = runs[(0.05, "swing")]
    for s in run.strides[:6]:
        tr = s.trajectory
        if tr is None or s.x_toe is None:
            continue
        ax.plot(tr.x, tr.y, "k-", lw=0.8)
        stance = np.flatnonzero((tr.phase == 1) | (tr.phase == 2))
        for i, colour in ((stance[0], "tab:red"), (stance[-1], "tab:green")):
            ax.plot([tr.x[i], s.x_toe], [tr.y[i], 0.0], "-", color=colour, lw=1.2)
    ax.plot([a.x for a in run.apexes[:7]], [a.y for a in run.apexes[:7]], "o", color="tab:blue", ms=4, label="apex")
    ax.plot([], [], "k-", label="body (MuJoCo, 5 %, leg model, no correction)")
    ax.plot([], [], "-", color="tab:red", label="leg at touchdown")
    ax.plot([], [], "-", color="tab:green", label="leg at liftoff")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_ylim(-0.05, 1.6)
    ax.set_title("the first six strides")
    ax.legend(fontsize=8, loc="upper right", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
