"""The figures of sections 3.2.2 and 3.3.3, from a study's results (PNG files).

=======================  ==============================================================
file                     thesis figure
=======================  ==============================================================
errors_bar.png           3.3, 3.10: mean (open), max (filled) and std (bar) per method
error_vs_rel_angle.png   3.4, 3.5, 3.11: mean error against the relative touchdown angle
best_method.png          3.6, 3.7: the best method over (relative angle, k_c)
error_vs_k_ratio.png     3.12: mean error against k_d / k_c (two-phase studies)
map2d_<x>_<y>.png        3.13 to 3.16: mean error over two control axes, for the thesis's
                         gravity-corrected map and slipopt's
=======================  ==============================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from ..atomic_write import atomic_path
from .run import StudyResult
from .study import NO_NEUTRAL

__all__ = ["write_figures", "cell_means"]

_LABEL = {"rel_angle": "relative touchdown angle [rad]", "k_c": "k_c [N/m]",
          "k_ratio": "k_d / k_c", "apex_height": "apex height [m]", "speed": "apex speed [m/s]"}
_OURS = ("momentum", "momentum_vs", "split", "split_vs")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def cell_means(result: StudyResult, values: np.ndarray, axes: tuple[str, ...]):
    """Mean and std of ``values`` over valid samples, per cell of each of ``axes`` (a grid
    value, or a bin of a random study: ``Study.cells``).

    Returns ``(cell centres per axis, mean array, std array)``; cells without a valid sample
    are NaN.
    """
    cells = [result.study.cells(a, result.samples[a]) for a in axes]
    grids = [c[0] for c in cells]
    idx = [c[1] for c in cells]
    shape = tuple(len(g) for g in grids)
    ok = result.valid & np.isfinite(values)
    flat = np.ravel_multi_index(tuple(i[ok] for i in idx), shape)
    n = np.bincount(flat, minlength=int(np.prod(shape))).astype(float)
    s1 = np.bincount(flat, weights=values[ok], minlength=n.size)
    s2 = np.bincount(flat, weights=values[ok] ** 2, minlength=n.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / n
        std = np.sqrt(np.maximum(s2 / n - mean**2, 0))
    return grids, mean.reshape(shape), std.reshape(shape)


def _thesis_best(methods):
    for m in ("gravity_vs", "gravity"):
        if m in methods:
            return m
    return methods[0]


@dataclass(frozen=True)
class _Sheet:
    """What every figure of one study shares."""

    plt: ModuleType    # matplotlib.pyplot, imported on first use
    result: StudyResult
    out: Path
    metrics: tuple      # (key, label, errors by method) for PE_ap and PE_lov
    colors: dict        # method -> colour
    thesis_best: str    # the thesis's best map among the methods


def write_figures(result: StudyResult, out) -> list[Path]:
    """Write every figure that applies to this study into ``out``; returns the paths."""
    st = result.study
    methods = list(st.methods)
    sh = _Sheet(_plt(), result, Path(out),
                (("pe_ap", "PE_ap [%]", result.pe_ap), ("pe_lov", "PE_lov [%]", result.pe_lov)),
                {m: f"C{i}" for i, m in enumerate(methods)}, _thesis_best(methods))
    # without a neutral angle (table_u) the rel_angle axis is the touchdown angle itself
    angle = "touchdown angle" if st.neutral == NO_NEUTRAL else "relative touchdown angle"
    paths = [_errors_bar(sh),  # Figs 3.3 / 3.10
             _against(sh.plt, result, sh.metrics, sh.colors, sh.thesis_best, "rel_angle",
                      angle, sh.out / "error_vs_rel_angle.png")]  # 3.4, 3.5, 3.11
    if st.neutral == NO_NEUTRAL and len(np.unique(st.axes["k_c"])) > 1:
        # the control box's soft end is where the closed forms fail
        paths.append(_against(sh.plt, result, sh.metrics, sh.colors, sh.thesis_best, "k_c",
                              "stiffness k_c", sh.out / "error_vs_k_c.png"))
    if len(np.unique(st.axes["k_c"])) > 1:
        paths.append(_best_method(sh))  # Figs 3.6, 3.7
    two_phase = len(np.unique(st.axes["k_ratio"])) > 1
    if two_phase:  # Fig 3.12
        paths.append(_against(sh.plt, result, sh.metrics, sh.colors, sh.thesis_best, "k_ratio",
                              "stiffness ratio", sh.out / "error_vs_k_ratio.png"))
    # Figs 3.13 to 3.16
    pairs = [("k_ratio", "rel_angle"), ("k_ratio", "k_c")] if two_phase else [("k_c", "rel_angle")]
    paths += [_map2d(sh, xa, ya) for xa, ya in pairs]
    return paths


def _errors_bar(sh: _Sheet) -> Path:
    """Mean (open), max (filled) and mean +- std (bar) of each method's errors."""
    plt, result = sh.plt, sh.result
    methods = list(result.study.methods)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    v = result.valid
    for ax, (_, label, e) in zip(axs, sh.metrics, strict=True):
        for i, m in enumerate(methods):
            x = e[m][v]
            x = x[np.isfinite(x)]
            mean, std, mx = x.mean(), x.std(), x.max()
            lo = max(mean - std, mean / 20)  # log axis: clip the bar's foot above zero
            ax.bar(i, mean + std - lo, bottom=lo, width=0.5, color=sh.colors[m], alpha=0.35)
            ax.plot(i, mean, "o", mfc="white", mec=sh.colors[m], ms=8)
            ax.plot(i, mx, "o", color=sh.colors[m], ms=8)
        ax.set_yscale("log")
        ax.set_xticks(range(len(methods)), methods, rotation=20)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{result.study.name}: mean (open), max (filled), mean +- std (bar); "
                 f"{int(v.sum())} valid samples")
    fig.tight_layout()
    return _save(fig, sh.out / "errors_bar.png", plt)


def _method_sets(st) -> list[tuple[str, list[str]]]:
    """The sets of methods compared in the best-method figure, each once."""
    methods = list(st.methods)
    thesis_methods = [m for m in methods if st.method_of(m) not in _OURS]
    printed = [m for m in thesis_methods
               if st.method_of(m) not in ("schwind", "iterative_vs")
               or st.method_options(m).get("bottom") in ("quartic", "geyer")]
    sets = [("thesis's methods, printed readings", printed),
            ("thesis's methods, slipopt's readings",
             [m for m in thesis_methods if m not in printed or st.method_of(m) == m]),
            ("with slipopt's map", methods)]
    return [(t, ms) for i, (t, ms) in enumerate(sets) if ms and ms not in [x[1] for x in sets[:i]]]


def _best_method(sh: _Sheet) -> Path:
    """The method with the lowest mean error in each (relative angle, k_c) cell."""
    plt, result = sh.plt, sh.result
    sets = _method_sets(result.study)
    fig, axs = plt.subplots(2, len(sets), figsize=(5.5 * len(sets), 8), squeeze=False)
    for r, (_, label, e) in enumerate(sh.metrics):
        for c, (title, ms) in enumerate(sets):
            per_method = []
            for m in ms:
                (gx, gy), mean, _ = cell_means(result, e[m], ("rel_angle", "k_c"))
                per_method.append(mean)
            means = np.array(per_method)
            best = np.argmin(np.where(np.isnan(means), np.inf, means), axis=0).astype(float)
            best[np.isnan(means).all(axis=0)] = np.nan
            ax = axs[r, c]
            cmap = _listed([sh.colors[m] for m in ms])
            ax.pcolormesh(gx, gy, best.T, cmap=cmap, vmin=-0.5, vmax=len(ms) - 0.5, shading="nearest")
            for m in ms:
                ax.plot([], [], "s", color=sh.colors[m], label=m)
            ax.set_title(f"best mean {label}, {title}", fontsize=10)
            ax.set_xlabel(_LABEL["rel_angle"])
            ax.set_ylabel(_LABEL["k_c"])
            ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return _save(fig, sh.out / "best_method.png", plt)


def _map2d(sh: _Sheet, xa: str, ya: str) -> Path:
    """Mean errors over two axes, for the thesis's best map and slipopt's."""
    plt, result, st = sh.plt, sh.result, sh.result.study
    shown = [sh.thesis_best] + [m for m in st.methods if st.method_of(m) in _OURS]
    fig, axs = plt.subplots(len(sh.metrics), len(shown), figsize=(5.5 * len(shown), 8), squeeze=False)
    for r, (_, label, e) in enumerate(sh.metrics):
        for c, m in enumerate(shown):
            (gx, gy), mean, _ = cell_means(result, e[m], (xa, ya))
            ax = axs[r, c]
            pc = ax.pcolormesh(gx, gy, mean.T, shading="nearest", cmap="viridis")
            fig.colorbar(pc, ax=ax, label="mean " + label)
            ax.set_xlabel(_LABEL[xa])
            ax.set_ylabel(_LABEL[ya])
            ax.set_title(f"{m}: mean {label}", fontsize=10)
    fig.tight_layout()
    return _save(fig, sh.out / f"map2d_{xa}_{ya}.png", plt)


def _against(plt, result, metrics, colors, gm, axis, words, path):
    """Mean error of every method against one grid axis; std bars for method ``gm``."""
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for ax, (_, label, e) in zip(axs, metrics, strict=True):
        for m in result.study.methods:
            (g,), mean, std = cell_means(result, e[m], (axis,))
            ax.plot(g, mean, "-o", ms=3, color=colors[m], label=m)
            if m == gm:
                ax.errorbar(g, mean, yerr=std, fmt="none", ecolor=colors[m], alpha=0.5, capsize=2)
        ax.set_xlabel(_LABEL[axis])
        ax.set_ylabel("mean " + label)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    fig.suptitle(f"{result.study.name}: mean error against {words} (bars: std of {gm})")
    fig.tight_layout()
    return _save(fig, path, plt)


def _listed(colors):
    from matplotlib.colors import ListedColormap

    return ListedColormap(colors)


def _save(fig, path: Path, plt) -> Path:
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path
