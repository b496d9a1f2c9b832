"""Figures of chapter 6: a run over the terrain with the domain and goal cross-sections at
each apex (Fig. 6.7, 6.8, 6.9), the global domain and goal coverage (Figs. 6.4 to 6.6), and
an animation of a run.

Cross-sections are drawn by evaluating the inclusion tests on a grid of positions and heights
at the apex's own speed (the sets are three-dimensional; the thesis draws the same slices).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...atomic_write import atomic_path
from ...layouts import APEX
from ...terrain import Terrain
from .executor import Run
from .graph import Order
from .protocols import BoundedPolicySet, PolicySet

__all__ = ["run_figure", "coverage_figure", "animate_run", "cross_section"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, plt) -> Path:
    path = Path(path)
    with atomic_path(path, path.suffix) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path


#: the colours and labels of the filled areas, for the legends (matplotlib's fills have no
#: legend entry of their own)
_FILLS = {"foothold": ("0.8", 1.0), "hole": ("0.45", 1.0)}


def _patches(*items: tuple[str, str, float]) -> list:
    """Legend proxies ``(label, colour, alpha)`` for filled areas."""
    from matplotlib.patches import Patch

    return [Patch(facecolor=c, alpha=a, label=label) for label, c, a in items]


def _legend(ax, *fills: tuple[str, str, float], **kw) -> None:
    """The axes' legend: its labelled lines and markers, then the filled areas ``fills`` and
    the ground's."""
    handles, labels = ax.get_legend_handles_labels()
    extra = _patches(*fills, *((f"ground: {k}", c, a) for k, (c, a) in _FILLS.items()))
    ax.legend(handles + extra, labels + [p.get_label() for p in extra], **kw)


def _ground(ax, terrain: Terrain, l0: float, style="-", label="ground", fill=True):
    xs, ys = [], []
    for s in terrain.segments:
        if fill:
            ax.fill_between([s.x0, s.x1], [s.height] * 2, [-1.2] * 2,
                            color=_FILLS["foothold" if s.foothold else "hole"][0], lw=0)
        xs += [s.x0, s.x1]
        ys += [s.height] * 2
    ax.plot(xs, ys, style, color="k", lw=0.9, label=label)
    if fill:
        ax.plot(xs, np.array(ys) + l0, ":", color="0.5", lw=0.8, label="virtual ground (+l0)")


def cross_section(policies: BoundedPolicySet, policy: int, vx: float, which: str = "domain",
                  goal=None, nx: int = 90, ny: int = 60):
    """``(xs, ys, mask)``: the slice at apex speed ``vx`` of one policy's domain or goal set
    (``which``) over the positions and heights near its cell."""
    cell = policies.cells[int(policies.cell_of[policy])]
    box = policies.state_box()
    xs = np.linspace(cell.x0 - 3.0, cell.x1 + 3.0, nx)
    ys = np.linspace(cell.height + box.height[0] - 0.2, cell.height + box.height[1] + 0.2, ny)
    gx, gy = np.meshgrid(xs, ys)
    X = APEX.stack(x=gx.ravel(), y=gy.ravel(), vx=np.full(gx.size, vx))
    if which == "domain":
        m = policies.domain(X)
        mask = np.zeros(len(X), dtype=bool)
        mask[m.point[m.policy == policy]] = True
    else:
        mask = policies.in_goal(X, np.full(len(X), policy))
    return xs, ys, mask.reshape(gx.shape)


def run_figure(path, policies: BoundedPolicySet, order: Order, run: Run, actual: Terrain,
               title: str = "", sections: bool = True) -> Path:
    """The run over the ground (Fig. 6.7): the actual ground (and the planner's, dashed, when
    it differs), the body's path, apexes and footholds, the goal, and at each apex the slice
    of the active policy's domain (green) and of the previous policy's goal set (red)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(13, 4.8))
    pr = policies.params
    _ground(ax, actual, pr.l0)
    if [(s.x0, s.height) for s in actual.segments] != [(s.x0, s.height)
                                                       for s in policies.terrain.segments]:
        _ground(ax, policies.terrain, pr.l0, "--", "sensed ground", fill=False)
    if sections:
        prev = None
        # each policy with the apex it was chosen at (the last apex has none)
        for a, name in zip(run.apexes[:len(run.policies)], run.policies, strict=True):
            if name not in policies.names:  # a recovery stride: no policy's sets to draw
                prev = None
                continue
            p = policies.names.index(name)
            c = APEX.unpack(a)
            xs, ys, m = cross_section(policies, p, c["vx"], "domain")
            if m.any():
                ax.contourf(xs, ys, m.astype(float), levels=[0.5, 1.5], colors=["tab:green"],
                            alpha=0.25)
            if prev is not None:
                xs, ys, m = cross_section(policies, prev, c["vx"], "goal")
                if m.any():
                    ax.contourf(xs, ys, m.astype(float), levels=[0.5, 1.5], colors=["tab:red"],
                                alpha=0.3)
            prev = p
    if len(run.path):
        ax.plot(run.path[:, 0], run.path[:, 1], color="tab:blue", lw=1.2, label="body")
        # the SLIP's leg at each touchdown and lift-off: the first and last points in stance
        toes = _toes(run, actual)
        stance = np.isfinite(toes[:, 0]).astype(int)
        edges = np.flatnonzero(np.diff(np.r_[0, stance, 0]))
        for i in np.r_[edges[0::2], edges[1::2] - 1] if edges.size else []:
            ax.plot([run.path[i, 0], toes[i, 0]], [run.path[i, 1], toes[i, 1]], color="k", lw=1.5,
                    label="leg at touchdown and lift-off" if i == edges[0] else None)
    ap = np.asarray(run.apexes)
    ax.plot(ap[:, APEX.x], ap[:, APEX.y], "o", color="tab:blue", ms=4, label="apexes")
    feet = np.asarray(run.footholds)
    if feet.size:
        ax.plot(feet, [actual.height_at(x) for x in feet], "^", color="tab:orange", ms=6,
                label="footholds")
    g = APEX.unpack(order.global_goal)
    ax.plot([g["x"]], [g["y"]], "*", color="tab:red", ms=14, label="goal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{run.status} ({run.reason}) after {run.steps} steps")
    lo = min(s.x0 for s in actual.segments)
    hi = max(s.x1 for s in actual.segments)
    ax.set_xlim(lo, hi)
    ax.set_ylim(-1.2, max(ap[:, APEX.y].max(), g["y"]) + 0.8)
    ax.set_aspect("equal")
    if run.recoveries:
        rec = [r.step for r in run.recoveries]
        ax.plot(ap[rec, APEX.x], ap[rec, APEX.y], "s", mfc="none", color="tab:purple", ms=9,
                label="recovery step from here")
    fills = (("active policy's domain (slice at the apex's speed)", "tab:green", 0.25),
             ("previous policy's goal set", "tab:red", 0.3)) if sections else ()
    _legend(ax, *fills, loc="upper left", fontsize=7, ncol=4)
    fig.tight_layout()
    return _save(fig, path, plt)


def coverage_figure(path, policies: BoundedPolicySet, order: Order, speeds=(-1.0, 0.0, 1.0),
                    n: int = 120) -> Path:
    """Global domain ``D_g`` (the union of the ordered policies' domains, Figs. 6.4, 6.5) and
    global goal coverage ``G_g = D_g & union of their goal sets`` (Fig. 6.6), as slices at
    the given apex speeds over the whole ground."""
    plt = _plt()
    pr, box = policies.params, policies.state_box()
    x0, x1 = box.x
    y0 = min(c.height for c in policies.cells) + box.height[0] - 0.2
    y1 = max(c.height for c in policies.cells) + box.height[1]
    xs, ys = np.linspace(x0, x1, 2 * n), np.linspace(y0, y1, n)
    gx, gy = np.meshgrid(xs, ys)
    ordered = np.zeros(policies.size, dtype=bool)
    ordered[order.policy] = True
    fig, axes = plt.subplots(len(speeds), 1, figsize=(12, 2.6 * len(speeds)), squeeze=False)
    for ax, v in zip(axes[:, 0], speeds, strict=True):
        X = APEX.stack(x=gx.ravel(), y=gy.ravel(), vx=np.full(gx.size, v))
        m = policies.domain(X)
        keep = ordered[m.policy]
        dom = np.zeros(len(X), dtype=bool)
        dom[m.point[keep]] = True
        # goal coverage: in the domain and in the goal set of some ordered policy of a
        # cell within reach
        goal = np.zeros(len(X), dtype=bool)
        for cell in policies.cells:
            near = np.abs(gx.ravel() - cell.x0) < 2.5
            idx = np.flatnonzero(near & dom & ~goal)
            ps = policies.policies_of(cell.index)
            ps = ps[ordered[ps]]
            if idx.size == 0 or ps.size == 0:
                continue
            # every point against every ordered policy of the cell, in one inclusion test
            hit = policies.in_goal(np.repeat(X[idx], ps.size, axis=0), np.tile(ps, idx.size))
            goal[idx[hit.reshape(idx.size, ps.size).any(axis=1)]] = True
        _ground(ax, policies.terrain, pr.l0)
        ax.contourf(xs, ys, dom.reshape(gx.shape).astype(float), levels=[0.5, 1.5],
                    colors=["tab:green"], alpha=0.35)
        ax.contourf(xs, ys, goal.reshape(gx.shape).astype(float), levels=[0.5, 1.5],
                    colors=["tab:red"], alpha=0.45)
        ax.set_title(f"apex speed {v:+.2f} m/s: global domain (green, {dom.mean():.0%} of the "
                     f"box), goal coverage (red, {goal.mean():.0%})", fontsize=9)
        ax.set_ylabel("y [m]")
        ax.set_xlim(x0, x1)
        ax.set_ylim(-1.2, y1 + 0.2)
        _legend(ax, ("global domain D_g", "tab:green", 0.35), ("goal coverage G_g", "tab:red", 0.45),
                loc="upper right", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("x [m]")
    fig.tight_layout()
    return _save(fig, path, plt)


def _toes(run: Run, actual: Terrain) -> np.ndarray:
    """``(len(run.path), 2)``: the stance toe under each point of the run's path, NaN in flight;
    for a hopper whose controls hold leg lengths (``r_td``, ``r_lo``: the SLIP) the body is in
    stance on a stride's foothold while it is within the longer of the two of it, else NaN
    everywhere."""
    toes = np.full((len(run.path), 2), np.nan)
    if not {"r_td", "r_lo"} <= set(run.control_fields) or not len(run.path):
        return toes
    rows = _apex_rows(run.path, np.asarray(run.apexes))
    ends = list(rows[1:]) + [len(run.path)]
    fields = list(run.control_fields)
    for s, (a, b) in enumerate(zip(rows, ends, strict=True)):
        if s >= len(run.footholds) or s >= len(run.controls):
            break
        u = dict(zip(fields, run.controls[s], strict=True))
        x_toe = run.footholds[s]
        toe = np.array([x_toe, actual.height_at(x_toe)])
        seg = run.path[a:b]
        near = np.linalg.norm(seg - toe, axis=1) <= max(u["r_td"], u["r_lo"]) + 1e-6
        toes[a:b][near] = toe
    return toes


def animate_run(path, policies: PolicySet, run: Run, actual: Terrain,
                frames: int = 150, fps: int = 20) -> Path:
    """A GIF of the run (matplotlib's animation with Pillow): the body and its leg over the
    ground, the path so far, and the active policy's domain slice at each apex."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    pr = policies.params
    fig, ax = plt.subplots(figsize=(10, 3.6))
    _ground(ax, actual, pr.l0)
    ap = np.asarray(run.apexes)
    lo = min(s.x0 for s in actual.segments)
    hi = max(s.x1 for s in actual.segments)
    ax.set_xlim(lo, hi)
    ax.set_ylim(-1.2, ap[:, APEX.y].max() + 0.6)
    ax.set_aspect("equal")
    path_xy = run.path if len(run.path) else ap[:, :2]
    idx = np.linspace(0, len(path_xy) - 1, min(frames, len(path_xy))).astype(int)
    trail, = ax.plot([], [], color="tab:blue", lw=1)
    body, = ax.plot([], [], "o", color="tab:blue", ms=9)
    leg, = ax.plot([], [], color="k", lw=2)
    # the active policy at each point of the path: the one chosen at the last apex passed
    stride = np.searchsorted(np.flatnonzero(np.isin(np.arange(len(path_xy)),
                                                    _apex_rows(path_xy, ap))), idx, "right") - 1
    sections = {}
    shade = [None]
    toes = _toes(run, actual) if len(run.path) else np.full((len(path_xy), 2), np.nan)

    def draw(k):
        i = idx[k]
        trail.set_data(path_xy[: i + 1, 0], path_xy[: i + 1, 1])
        x, y = path_xy[i]
        body.set_data([x], [y])
        if np.isfinite(toes[i, 0]):  # the SLIP in stance: the leg to its toe
            leg.set_data([x, toes[i, 0]], [y, toes[i, 1]])
        else:
            leg.set_data([x, x], [y, max(y - pr.l0, actual.height_at(x))])
        s = int(np.clip(stride[k], 0, len(run.policies) - 1)) if run.policies else -1
        if s >= 0 and s not in sections:
            if run.policies[s] in policies.names:  # not a recovery stride, which has no domain
                p = policies.names.index(run.policies[s])
                sections[s] = cross_section(policies, p, APEX.unpack(ap[min(s, len(ap) - 1)])["vx"],
                                            nx=60, ny=40)
            else:
                sections[s] = None
        if s >= 0:
            if shade[0] is not None:
                for c in shade[0].collections if hasattr(shade[0], "collections") else [shade[0]]:
                    c.remove()
            shade[0] = None
            if sections[s] is not None:
                xs, ys, m = sections[s]
                shade[0] = ax.contourf(xs, ys, m.astype(float), levels=[0.5, 1.5],
                                       colors=["tab:green"], alpha=0.25) if m.any() else None
        return trail, body, leg

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    path = Path(path)
    with atomic_path(path, path.suffix) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


def _apex_rows(path_xy: np.ndarray, apexes: np.ndarray) -> np.ndarray:
    """Rows of the path nearest each apex (where the strides begin)."""
    d = np.linalg.norm(path_xy[None, :, :] - apexes[:, None, :2], axis=2)
    return d.argmin(axis=1)
