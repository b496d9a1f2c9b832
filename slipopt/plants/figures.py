"""The figure of a closed-loop run on a plant (``track_figure``): the body's path over the ground
with the leg at each touchdown and liftoff, and the per-step miss against the targets."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic_write import atomic_path
from ..layouts import APEX
from ..terrain import Terrain
from .track import Track

__all__ = ["track_figure"]


def track_figure(path: str | Path, run: Track, terrain: Terrain, title: str = "") -> Path:
    """Write the figure of ``run`` over ``terrain`` to ``path`` (PNG, whole or not at all)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(11, 7), gridspec_kw={"height_ratios": [3, 2]})
    xs = [a.x for a in run.apexes] + [t.x for t in run.targets]
    lo, hi = min(xs) - 0.5, max(xs) + 0.5
    for seg in terrain.segments:
        x0, x1 = max(seg.x0, lo), min(seg.x1, hi)
        if x1 > x0:
            top.fill_between([x0, x1], [seg.height - 0.3] * 2, [seg.height] * 2,
                             color="0.75" if seg.foothold else "0.35", lw=0)
    for s in run.strides:
        tr = s.trajectory
        if tr is None or len(tr.t) == 0:
            continue
        top.plot(tr.x, tr.y, "k-", lw=0.8)
        stance = np.flatnonzero((tr.phase == 1) | (tr.phase == 2))
        if s.x_toe is not None and stance.size:
            ground = terrain.height_at(s.x_toe)
            for i, colour in ((stance[0], "tab:red"), (stance[-1], "tab:green")):
                top.plot([tr.x[i], s.x_toe], [tr.y[i], ground], "-", color=colour, lw=1.2)
    top.plot([t.x for t in run.targets], [t.y for t in run.targets], "x", color="tab:orange", label="target")
    top.plot([a.x for a in run.apexes], [a.y for a in run.apexes], "o", color="tab:blue", ms=4, label="apex reached")
    top.plot([], [], "k-", label="body")
    top.plot([], [], "-", color="tab:red", label="leg at touchdown")
    top.plot([], [], "-", color="tab:green", label="leg at liftoff")
    top.fill_between([], [], [], color="0.75", label="ground")
    top.fill_between([], [], [], color="0.35", label="hole")
    top.set_xlim(lo, hi)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title(title)
    top.legend(fontsize=8, ncol=4, loc="upper right")
    steps = np.arange(1, len(run.errors) + 1)
    for name, unit in (("x", "m"), ("y", "m"), ("vx", "m/s")):
        bottom.semilogy(steps, np.abs(run.errors[:, getattr(APEX, name)]) + 1e-12, "o-", ms=3,
                        label=f"|miss in {name}| [{unit}]")
    bottom.set_xlabel("step")
    bottom.set_ylabel("|apex - target|")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    with atomic_path(out, out.suffix) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return out
