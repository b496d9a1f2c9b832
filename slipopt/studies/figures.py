"""The figures and the table of the apex-sequence tracking runs (section 5.3, Figs. 5.1 to 5.9).

=====================  =================================================================
file                   content
=====================  =================================================================
``<scenario>.png``     one panel per mode (rows) and model (columns): the terrain, the
                       exact SLIP's body path under the controller, the targets (circles),
                       the achieved apexes (crosses) and the toe in stance (triangles);
                       the thesis's figures put an approximate map above its ground truth
``errors.png``         per scenario, the achieved apex errors of every step (log scale):
                       position, height and speed, a line per mode and model
``tracking.md``        the table of ``TrackingRun.summary`` rows (a run each)
``overview.md``        a row per mode and model over all scenarios
``tracking.json``      per run its summary, per step target, control, status, apex
=====================  =================================================================
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_path
from .tracking import Scenario, TrackingRun

__all__ = ["write_tracking", "tracking_table", "overview_table", "scenario_figure", "errors_figure"]

_COLOURS = {"gravity_vs": "tab:orange", "momentum_vs": "tab:blue", "split_vs": "tab:red", "exact": "tab:green"}
_MARKERS = {"LLC": "o", "LSC": "s", "TPSC": "^", "free": "D"}
_ERRORS = (("x", "position |Δx| [m]"), ("y", "height |Δy| [m]"), ("vx", "speed |Δvx| [m/s]"))
# an error of 0 (exactly on target) is drawn at this floor of the log axes
_FLOOR = 1e-16


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path, plt) -> Path:
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path


def _terrain(ax, scenario: Scenario, x0: float, x1: float):
    for s in scenario.terrain.segments:
        a, b = max(s.x0, x0), min(s.x1, x1)
        if a < b:
            ax.fill_between([a, b], [s.height] * 2, [-0.1] * 2, color="0.8" if s.foothold else "0.4",
                            lw=0)
            ax.plot([a, b], [s.height] * 2, color="k", lw=0.8)


def scenario_figure(scenario: Scenario, runs: list[TrackingRun], path) -> Path:
    """``<scenario>.png``: a panel per mode and model (module docstring)."""
    plt = _plt()
    modes = list(dict.fromkeys(r.mode for r in runs))
    models = list(dict.fromkeys(r.model for r in runs))
    xs = [scenario.start.x] + [t.x for t in scenario.targets]
    x0, x1 = min(xs) - 0.5, max(xs) + 0.5
    fig, axes = plt.subplots(len(modes), len(models), figsize=(5.2 * len(models), 1.9 * len(modes) + 0.6),
                             sharex=True, sharey=True, squeeze=False)
    for run in runs:
        ax = axes[modes.index(run.mode)][models.index(run.model)]
        _terrain(ax, scenario, x0, x1)
        for s in run.steps:
            if s.trajectory is not None:
                ax.plot(s.trajectory.x, s.trajectory.y, color=_COLOURS.get(run.model, "k"), lw=1)
            if s.x_toe is not None:
                ax.plot(s.x_toe, s.y_ground, "^", color="k", ms=4)
        ax.plot([t.x for t in scenario.targets], [t.y for t in scenario.targets], "o", mfc="none",
                mec="k", ms=7, label="target")
        got = [s.achieved for s in run.steps if s.achieved is not None]
        ax.plot([a.x for a in got], [a.y for a in got], "x", color="r", ms=6, label="achieved")
        ax.plot(scenario.start.x, scenario.start.y, "*", color="k", ms=8)
        bad = sum(1 for s in run.steps if s.result.status not in ("ok", "closest"))
        closest = sum(1 for s in run.steps if s.result.status == "closest")
        err = max(run.max_error("x"), run.max_error("y"))
        ax.set_title(f"{run.mode} on {run.model}: max error {err:.1e} m"
                     + (f", {closest} closest" if closest else "")
                     + (f", {bad} neither ok nor closest" if bad else "")
                     + ("" if run.completed else f", stopped ({run.steps[-1].exact_status})"
                        if run.steps else ""), fontsize=9)
        ax.set_xlim(x0, x1)
        ax.set_ylim(-0.1, max(t.y for t in scenario.targets) + 0.25)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for row in axes:
        row[0].set_ylabel("y [m]")
    axes[0][0].legend(loc="lower right", fontsize=7)
    fig.suptitle(f"{scenario.name}: {scenario.description}", fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path), plt)


def errors_figure(scenarios: list[Scenario], runs: list[TrackingRun], path) -> Path:
    """``errors.png``: per-step achieved errors per scenario (module docstring)."""
    plt = _plt()
    fig, axes = plt.subplots(len(_ERRORS), len(scenarios), figsize=(3.4 * len(scenarios), 7.5),
                             sharey="row", sharex=True, squeeze=False)
    for j, sc in enumerate(scenarios):
        for run in (r for r in runs if r.scenario == sc.name):
            steps = np.arange(1, len(run.steps) + 1)
            for i, (name, _) in enumerate(_ERRORS):
                e = np.maximum(np.abs([s.error[name] for s in run.steps]), _FLOOR)
                axes[i][j].semilogy(steps, e, marker=_MARKERS.get(run.mode, "."), ms=3, lw=0.8,
                                    color=_COLOURS.get(run.model, "k"),
                                    label=f"{run.mode}, {run.model}")
        axes[0][j].set_title(sc.name, fontsize=10)
        axes[-1][j].set_xlabel("step")
    for i, (_, label) in enumerate(_ERRORS):
        axes[i][0].set_ylabel(label)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, fontsize=7)
    fig.suptitle("Achieved apex errors on the exact SLIP (colour: model, marker: mode)", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 0.97))
    return _save(fig, Path(path), plt)


def _fmt(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.1e}"


def tracking_table(runs: list[TrackingRun]) -> str:
    """The Markdown table of the runs: errors, statuses, iterations and solve times."""
    rows = ["| scenario | mode | model | steps | max \\|Δx\\| [m] | max \\|Δy\\| [m] | "
            "max \\|Δvx\\| [m/s] | statuses | median iterations | median / max solve [ms] |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        s = r.summary()
        st = ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items()))
        rows.append(f"| {s['scenario']} | {s['mode']} | {s['model']} | {s['steps']}/{s['planned']} | "
                    f"{_fmt(s['max_err_x'])} | {_fmt(s['max_err_y'])} | {_fmt(s['max_err_vx'])} | "
                    f"{st} | {s['median_iterations']:g} | {s['median_solve_ms']:.2f} / "
                    f"{s['max_solve_ms']:.1f} |")
    return "\n".join(rows) + "\n"


def overview_table(runs: list[TrackingRun]) -> str:
    """The Markdown table of every mode and model over all scenarios: largest errors, status
    counts, median iterations and solve time per step."""
    rows = ["| mode | model | max \\|Δx\\| [m] | max \\|Δy\\| [m] | max \\|Δvx\\| [m/s] | statuses | "
            "median iterations | median solve [ms] |", "|---|---|---|---|---|---|---|---|"]
    keys = list(dict.fromkeys((r.model, r.mode) for r in runs))
    for model, mode in keys:
        rs = [r for r in runs if (r.model, r.mode) == (model, mode)]
        steps = [s for r in rs for s in r.steps]
        counts: dict = {}
        for s in steps:
            counts[s.result.status] = counts.get(s.result.status, 0) + 1
        err = {f: max(r.max_error(f) for r in rs) for f in ("x", "y", "vx")}
        st = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        rows.append(f"| {mode} | {model} | {_fmt(err['x'])} | {_fmt(err['y'])} | {_fmt(err['vx'])} | "
                    f"{st} | {np.median([s.result.iterations for s in steps]):g} | "
                    f"{1e3 * np.median([s.result.solve_time_s for s in steps]):.2f} |")
    return "\n".join(rows) + "\n"


def write_tracking(scenarios: list[Scenario], runs: list[TrackingRun], out) -> list[Path]:
    """Every figure, ``tracking.md`` and ``tracking.json`` (per run: its summary and per step
    the target, control, status, achieved apex and time) into the folder ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [scenario_figure(sc, [r for r in runs if r.scenario == sc.name], out / f"{sc.name}.png")
             for sc in scenarios]
    paths.append(errors_figure(scenarios, runs, out / "errors.png"))
    with atomic_path(out / "tracking.md", ".md") as tmp:
        tmp.write_text(tracking_table(runs))
    paths.append(out / "tracking.md")
    with atomic_path(out / "overview.md", ".md") as tmp:
        tmp.write_text(overview_table(runs))
    paths.append(out / "overview.md")
    data = [dict(r.summary(), steps=[dict(target=s.target.as_dict(), result=s.result.as_dict(),
                                          achieved=None if s.achieved is None else s.achieved.as_dict(),
                                          exact_status=s.exact_status, error=s.error)
                                     for s in r.steps]) for r in runs]
    with atomic_path(out / "tracking.json", ".json") as tmp:
        tmp.write_text(json.dumps(_finite(data), indent=1, allow_nan=False))
    paths.append(out / "tracking.json")
    return paths


def _finite(v):
    """``v`` with every non-finite number as None (JSON has no NaN)."""
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
