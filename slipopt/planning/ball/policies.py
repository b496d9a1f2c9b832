"""The ball hopper's single-step policies (sections 6.1, 6.2.2): for every ground cell, one
policy per kind (ff, bb, fb, bf, fs, bs) and energy level, with its domain (eq. 6.1), its
feasible goal set (eq. 6.2) and its deadbeat controller; the planning core's ``PolicySet``.

Every inclusion test is analytic (the thesis's domain bounds, section 6.2.1, and the goal
set's gain condition, ``ball.goal_gain``) plus an exact check of the flight against the ground
(``geometry.Ground``), so a state claimed in a set truly is in it. Vectorised over apex states
``X (n, 3)`` in the ``APEX`` layout.

The families (levels, kinds, control limits, candidates, robustness) are data:
``problems/planning/ball_hopper.toml``, beside the planner's own settings.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ...dynamics import flight
from ...layouts import APEX, BALL_CONTROL
from ...quantities import Params, check_fields, check_finite, check_positive
from ...symbolic import evaluate_batch
from ...terrain import Terrain
from ..core import frame
from ..core.cells import cells_of
from ..core.geometry import Ground, raised, span_shifted
from ..core.protocols import Candidates, Controls, Membership, StateBox
from ..core.settings import PLANNER_TABLES, PlannerSettings, load_planning
from . import formulas as ball

__all__ = ["Level", "Kind", "BallFamilies", "BallPolicies", "GoalMask"]

#: how far past a bound an inclusion still counts [m, m/s]: floating-point rounding of an
#: exact deadbeat step, far below any disturbance the executor is tested with
TOL = 1e-9


def _pair(what: str, v: object) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise ValueError(f"{what} must be a pair [low, high], got {v!r}")
    lo, hi = (check_finite(f"{what} bound", x) for x in v)
    if not lo <= hi:
        raise ValueError(f"{what} must have low <= high, got {v!r}")
    return lo, hi


@dataclass(frozen=True)
class Level:
    """An energy level: apex heights ``z`` [m] above the policy's virtual ground."""

    name: str
    z: tuple[float, float]


@dataclass(frozen=True)
class Kind:
    """A kind of policy: apex velocity ranges of its domain (``v_in``, ``R_V``) and of its goal
    set (``v_out``) [m/s], and its lift-off shift ``dx`` [m]."""

    name: str
    v_in: tuple[float, float]
    v_out: tuple[float, float]
    dx: tuple[float, float]


@dataclass(frozen=True)
class GoalMask:
    """Goal-set membership of states for one cell's policies (``BallPolicies.goal_mask``):
    ``mask (n, per_cell)``; and about the ascent to each state, ``climb (n,)`` in [0, 1] (its
    least clearance over walls, in depth units) and ``risk (n,)`` in [0, 1] (how level the
    lift-off is with a neighbouring cell it lifts off over)."""

    mask: np.ndarray
    climb: np.ndarray
    risk: np.ndarray


#: the ball's own top-level fields of a planning file (the rest are ``PLANNER_TABLES``)
_FIELDS = ("cell_length", "height_range", "h_min", "k", "theta", "level", "kind", "candidates",
           "robust")


@dataclass(frozen=True)
class BallFamilies:
    """The ball hopper's policy families (``problems/planning/ball_hopper.toml``); fields as
    there. ``settings`` are the planner's own tables of the same file."""

    cell_length: float
    height_range: tuple[float, float]
    h_min: float
    k: tuple[float, float]
    theta: tuple[float, float]
    levels: tuple[Level, ...]
    kinds: tuple[Kind, ...]
    liftoff: int
    heights: tuple[float, ...]
    speeds: tuple[float, ...]
    cost_liftoff: float
    ground_error: float
    settings: PlannerSettings

    @classmethod
    def load(cls, spec: str | os.PathLike[str] = "ball_hopper") -> BallFamilies:
        """From a file path or the name of a shipped file (``problems/planning/``)."""
        return load_planning(spec, cls.from_dict)

    @classmethod
    def from_dict(cls, d: dict) -> BallFamilies:
        check_fields("planning", d, _FIELDS + PLANNER_TABLES,
                     ("cell_length", "height_range", "h_min", "k", "theta", "level", "kind"))
        levels = tuple(Level(str(v["name"]), _pair(f"level {v['name']} z", v["z"]))
                       for v in d["level"])
        kinds = tuple(Kind(str(v["name"]), _pair(f"kind {v['name']} v_in", v["v_in"]),
                           _pair(f"kind {v['name']} v_out", v["v_out"]),
                           _pair(f"kind {v['name']} dx", v["dx"])) for v in d["kind"])
        k = _pair("k", d["k"])
        if k[0] <= 0:
            raise ValueError(f"k must be positive (the goal set's corner test needs it), got {k}")
        cand = check_fields("candidates", d.get("candidates", {}), ("liftoff", "height", "speed"))
        robust = check_fields("robust", d.get("robust", {}), ("liftoff", "ground"))
        n_lift = cand.get("liftoff", 9)
        if not isinstance(n_lift, int) or isinstance(n_lift, bool) or n_lift < 2:
            raise ValueError(f"candidates liftoff must be a whole number of at least 2, got "
                             f"{n_lift!r}")
        ground = check_finite("robust ground", robust.get("ground", 0.0))
        if ground < 0:
            raise ValueError(f"robust ground must be at least 0 m, got {ground}")
        return cls(
            cell_length=check_positive("cell_length", d["cell_length"]),
            height_range=_pair("height_range", d["height_range"]),
            h_min=check_positive("h_min", d["h_min"]), k=k, theta=_pair("theta", d["theta"]),
            levels=levels, kinds=kinds, liftoff=n_lift,
            heights=tuple(check_positive("candidate height", h)
                          for h in cand.get("height", [0.5, 1.0, 1.5, 2.0, 2.5])),
            speeds=tuple(check_finite("candidate speed", v)
                         for v in cand.get("speed", [-1.5, -0.5, 0.0, 0.5, 1.5])),
            cost_liftoff=check_finite("robust liftoff", robust.get("liftoff", 0.0)),
            ground_error=ground, settings=PlannerSettings.from_dict(d))


class BallPolicies:
    """The ball hopper's policies on one terrain (the planner's, i.e. the sensed one): a
    ``PolicySet``.

    Policy ``p`` lands on cell ``cell_of[p]`` with kind ``kind[p]`` and level ``level[p]``;
    ``p = (cell * n_kinds + kind) * n_levels + level``, ``per_cell`` of them per cell.
    """

    control_layout = BALL_CONTROL

    def __init__(self, terrain: Terrain | str, families: BallFamilies | str | None = None,
                 params: Params | None = None):
        self.terrain = Terrain.load(terrain)
        self.families = fam = (families if isinstance(families, BallFamilies)
                               else BallFamilies.load(families or "ball_hopper"))
        self.settings = fam.settings
        self.params = params or Params()
        self.cells = cells_of(self.terrain, fam.cell_length)
        self.ground = Ground(raised(self.terrain, self.params.l0))
        nk, nl = len(fam.kinds), len(fam.levels)
        self.per_cell = nk * nl
        c, k, lv = np.meshgrid(np.arange(len(self.cells)), np.arange(nk), np.arange(nl),
                               indexing="ij")
        self.cell_of, self.kind, self.level = c.ravel(), k.ravel(), lv.ravel()
        self.size = self.cell_of.size
        self.names = [f"{fam.kinds[k].name}/{fam.levels[lv].name}@{c}"
                      for c, k, lv in zip(self.cell_of, self.kind, self.level, strict=True)]
        self._x0 = np.array([c.x0 for c in self.cells])
        self._x1 = np.array([c.x1 for c in self.cells])
        self._h = np.array([c.height for c in self.cells])
        # per (kind, level) of a cell: domain ranges, and the touchdown-velocity box of eq. 6.2
        z = np.array([lv.z for lv in fam.levels])
        self.z_lo = np.maximum(z[:, 0], fam.h_min)[None, :].repeat(nk, 0).ravel()
        self.z_hi = z[:, 1][None, :].repeat(nk, 0).ravel()
        kinds = fam.kinds
        rep = lambda a: np.repeat(np.array(a), nl, axis=0)  # noqa: E731 - a one-line local formula, named for its use
        self.v_in = rep([kd.v_in for kd in kinds])
        self.v_out = rep([kd.v_out for kd in kinds])
        self.dx = rep([kd.dx for kd in kinds])
        self._box = self._touchdown_box()
        # per merged terrain segment, for _cell_at: its first cell, height, start, cell width
        # and number of cells (-1 and 1 where it has none)
        segs = self.terrain.merged().segments
        first = np.full(len(segs), -1)
        count = np.zeros(len(segs), dtype=int)
        for cl in reversed(self.cells):
            first[cl.segment] = cl.index
            count[cl.segment] += 1
        count = np.maximum(count, 1)
        with np.errstate(invalid="ignore"):
            self._seg_table = np.column_stack([
                first, [sg.height for sg in segs], [sg.x0 for sg in segs],
                np.array([sg.x1 - sg.x0 for sg in segs]) / count, count])
        self._heights = np.unique(self._h)

    def policies_of(self, cell: int) -> np.ndarray:
        return np.arange(cell * self.per_cell, (cell + 1) * self.per_cell)

    def state_box(self, policies: np.ndarray | None = None) -> StateBox:
        # one box for any policies: the ball's domains span its kinds' speeds on every cell
        fam = self.families
        v = np.array([k.v_in for k in fam.kinds])
        return StateBox((float(self._x0.min()), float(self._x1.max())),
                        (self.params.l0 + max(fam.height_range[0], fam.h_min),
                         self.params.l0 + fam.height_range[1]),
                        (float(v[:, 0].min()), float(v[:, 1].max())))

    def model_world(self):
        from .world import BallWorld

        return BallWorld(self.terrain, self.params)

    # -- the model's formulas, vectorised ----------------------------------------------------
    def _pr(self):
        p = self.params
        return dict(m=p.m, g=p.g, f_wind=p.f_wind)

    def _descent(self, X, h):
        """``frame.descent`` of each state onto the virtual ground of height ``h``."""
        c = APEX.columns(X)
        return evaluate_batch(frame.descent(), len(X), x=c["x"], y=c["y"], vx=c["vx"],
                              y_ground=h, l0=self.params.l0, **self._pr())

    def _path(self, x, y, vx, vy):
        out = evaluate_batch(flight.path_coefficients(), len(x), x0=x, y0=y, vx0=vx, vy0=vy,
                             **self._pr())
        return out["cx"].T, out["cy"].T

    def _touchdown_box(self):
        """For each (kind, level): the box of touchdown velocities ``[vx_min, vx_max] x
        [vy_min, vy_max]`` spanned by its domain's apex speeds and heights (its corners'
        touchdowns: with wind the true set is a parallelogram inside this box)."""
        # the corners (z_lo, v_lo), (z_hi, v_lo), (z_lo, v_hi), (z_hi, v_hi) of every box
        y = np.stack([self.z_lo, self.z_hi, self.z_lo, self.z_hi], axis=1).ravel()
        vx = np.stack([self.v_in[:, 0], self.v_in[:, 0], self.v_in[:, 1], self.v_in[:, 1]],
                      axis=1).ravel()
        td = evaluate_batch(flight.apex_to_touchdown(), y.size, x=0.0, y=y, vx=vx, theta_td=0.0,
                            r_td=0.0, y_ground=0.0, **self._pr())
        a, b = td["vx_td"].reshape(-1, 4), td["vy_td"].reshape(-1, 4)
        return np.column_stack([a.min(axis=1), a.max(axis=1), b.min(axis=1), b.max(axis=1)])
    # -- eq. 6.1: domains --------------------------------------------------------------------
    def domain(self, X: np.ndarray, depth: bool = True) -> Membership:
        """Every (state, policy) with the state in the policy's domain (eq. 6.1 with the
        minimum height of section 6.2.1): apex speed in ``v_in``, apex height ``z`` above the
        policy's virtual ground in its level, the touchdown in the policy's cell (the
        thesis's ``y_min, y_max``) and the descent clear of walls over the planner's ground.
        Without ``depth`` (the executor's inclusion test) the depths are left at 0.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        none = Membership(np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        c = APEX.columns(X)
        above = np.flatnonzero(c["y"] - self.ground.height(c["x"]) >= -TOL)
        if above.size == 0:
            return none
        # every state against every height a cell has, in one evaluation
        nh = self._heights.size
        pt = np.repeat(above, nh)
        h = np.tile(self._heights, above.size)
        td = self._descent(X[pt], h)
        x_td, z = td["x_td"], td["drop"]
        seg = self.ground.segment(x_td)
        keep = (z > 0) & (seg >= 0)
        cell = self._cell_at(x_td[keep], seg[keep], h[keep])
        keep[keep] = cell >= 0
        cell = cell[cell >= 0]
        pt, x_td, z, t_fall = (a[keep] for a in (pt, x_td, z, td["t_fall"]))
        if pt.size == 0:
            return none
        # the descent T_D: clear of walls over the planner's ground
        clear, side = self.ground.edge_margin(td["cx"].T[keep], td["cy"].T[keep], t_fall,
                                              sideways=depth)
        keep = clear >= -TOL
        pt, x_td, z, cell = (a[keep] for a in (pt, x_td, z, cell))
        zz, vv = z[:, None], c["vx"][pt][:, None]
        zl, zh = self.z_lo[None, :], self.z_hi[None, :]
        vl, vh = self.v_in[None, :, 0], self.v_in[None, :, 1]
        inside = (zz >= zl - TOL) & (zz <= zh + TOL) & (vv >= vl - TOL) & (vv <= vh + TOL)
        r, q = np.nonzero(inside)
        if not depth:
            return Membership(pt[r], cell[r] * self.per_cell + q, np.zeros(r.size))
        clear, side = clear[keep], side[keep]
        sx, sz, sv, sc = self.settings.depth_scale
        x0, x1 = self._x0[cell], self._x1[cell]
        mx = np.minimum(x_td - x0, x1 - x_td) / sx
        mc = np.minimum(clear / sc, side / sx)
        # the margins of the cell's policies: their levels and speeds
        mz = np.minimum(zz - zl, zh - zz) / sz
        mv = np.minimum(vv - vl, vh - vv) / sv
        d = np.minimum(np.minimum(mz, mv), np.minimum(mx, mc)[:, None])
        return Membership(pt[r], cell[r] * self.per_cell + q, np.clip(d[r, q], 0.0, 1.0))

    def _cell_at(self, x, seg, h):
        """The cell holding each touchdown ``x`` on terrain segment ``seg`` when the ball
        meets the virtual ground of height ``h`` there; -1 when that segment is no foothold
        or has another height."""
        first, h_seg, x0, width, count = self._seg_table[seg].T
        i = np.clip(np.floor((x - x0) / width), 0, count - 1)
        return np.where((first >= 0) & (h_seg == h), first + i, -1).astype(int)

    def in_domain(self, X: np.ndarray) -> np.ndarray:
        """``(n, size)`` boolean: state ``i`` in policy ``p``'s domain."""
        X = np.atleast_2d(X)
        m = self.domain(X)
        out = np.zeros((len(X), self.size), dtype=bool)
        out[m.point, m.policy] = True
        return out

    # -- eq. 6.2: feasible goal sets ---------------------------------------------------------
    def in_goal(self, X: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """Whether each ``X[i]`` is in the feasible goal set of ``policy[i]`` (eq. 6.2): reached
        from every state of the domain with a control in ``U``, the ascent clear.

        Exact for the ball: the touchdown of a domain state can be anywhere on the cell and
        its velocity anywhere in the box of ``_touchdown_box``, so the lift-off point must be
        within ``dx`` of every point of the cell and the gain ``goal_gain`` must hold over the
        whole box (a larger box than the domain's: an inner approximation).
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        p = np.broadcast_to(np.asarray(policy), (len(X),))
        out = np.zeros(len(X), dtype=bool)
        for cell in np.unique(p // self.per_cell):
            sel = np.flatnonzero(p // self.per_cell == cell)
            mask = self.goal_mask(X[sel], int(cell)).mask
            out[sel] = mask[np.arange(sel.size), p[sel] % self.per_cell]
        return out

    def goal_policies(self, goal: np.ndarray) -> np.ndarray:
        """Table 6.2's FindGoalPolicies: the policies whose goal set holds ``goal`` (``in_goal``,
        exact for the ball)."""
        return np.flatnonzero(self.in_goal(np.repeat(np.atleast_2d(goal), self.size, axis=0),
                                           np.arange(self.size)))

    def goal_mask(self, X: np.ndarray, cell: int) -> GoalMask:
        """``mask``, ``(n, per_cell)``: each state in the goal set of each of ``cell``'s
        policies; and two ``(n,)`` arrays in [0, 1] about the ascent to each state:

        * ``climb``: its least height above the walls it passes, over the depth scale
          ``clearance`` (1 from that many metres up);
        * ``risk``: when the ball lifts off over another cell than the one it landed on,
          ``1 - (its height above that cell's virtual ground) / clearance`` (0 from that
          high up, and 0 over its own cell): a lift-off level with a neighbour crashes if
          the neighbour is a little higher than the map says, even where the map gives both
          one height.
        """
        n = len(X)
        out = np.zeros((n, self.per_cell), dtype=bool)
        climb, risk = np.zeros(n), np.ones(n)
        if n == 0:
            return GoalMask(out, climb, risk)
        fam, pr, ds = self.families, self.params, self.settings.depth_scale
        h = self._h[cell]
        c = APEX.columns(X)
        # per point: the lift-off that rises to it, and the ascent T_A clear of the ground
        lo = evaluate_batch(frame.liftoff_for_goal(), n, x_g=c["x"], y_g=c["y"], vx_g=c["vx"],
                            y_ground=h, l0=pr.l0, **self._pr())
        z = c["y"] - h - pr.l0
        x_lo, y_lo = lo["x_lo"], np.full(n, h + pr.l0)
        ok = (lo["valid"] > 0) & (z >= fam.height_range[0] - TOL) & (z <= fam.height_range[1] + TOL)
        lift = y_lo - self.ground.height(x_lo)
        ok &= lift >= -TOL
        if ok.any():
            i = np.flatnonzero(ok)
            cx, cy = self._path(x_lo[i], y_lo[i], lo["vx_lo"][i], lo["vy_lo"][i])
            margin, side = self.ground.edge_margin(cx, cy, lo["t_rise"][i], sideways=True)
            ok[i] = margin >= -TOL
            climb[i] = np.clip(np.minimum(margin / ds.clearance, side / ds.x), 0.0, 1.0)
            other = (x_lo[i] < self.cells[cell].x0) | (x_lo[i] >= self.cells[cell].x1)
            risk[i] = np.where(other, 1.0 - np.clip(lift[i] / ds.clearance, 0.0, 1.0), 0.0)
        # per policy: its outgoing speeds, and a lift-off within dx of all of the cell
        vx = c["vx"][:, None]
        m = ok[:, None] & (vx >= self.v_out[None, :, 0] - TOL) & (vx <= self.v_out[None, :, 1] + TOL)
        m &= x_lo[:, None] >= self._x1[cell] + self.dx[None, :, 0] - TOL
        m &= x_lo[:, None] <= self._x0[cell] + self.dx[None, :, 1] + TOL
        r, q = np.nonzero(m)
        if r.size:
            box = self._box[q]
            gg = evaluate_batch(ball.goal_gain(), r.size, vx_lo=lo["vx_lo"][r],
                                vy_lo=lo["vy_lo"][r], vx_min=box[:, 0], vx_max=box[:, 1],
                                vy_min=box[:, 2], vy_max=box[:, 3], k_min=fam.k[0],
                                k_max=fam.k[1])
            out[r, q] = (gg["low"] >= 0) & (gg["high"] >= 0) & (gg["approach"] > 0)
        return GoalMask(out, climb, risk)

    def goal_candidates(self, cell: int) -> Candidates:
        """Goal points to try for cell ``cell``'s policies: apexes rising from ``liftoff``
        lift-off points spread over the cell and half a cell either side, at the candidate
        heights and speeds (``[candidates]``). Their ``depth`` bound is the ascent's
        ``climb``, their extra ``cost`` the lift-off ``risk`` times ``[robust] liftoff``
        (``goal_mask``)."""
        fam, pr = self.families, self.params
        cl = self.cells[cell]
        half = fam.cell_length / 2
        edge = (cl.x1 - cl.x0 + 2 * half) / (2 * fam.liftoff)
        xs = np.linspace(cl.x0 - half + edge, cl.x1 + half - edge, fam.liftoff)
        grid_z, grid_v = np.meshgrid(fam.heights, fam.speeds, indexing="ij")
        zz, vv = grid_z.ravel(), grid_v.ravel()
        y = cl.height + pr.l0 + zz
        # where an apex at x = 0 lifts off: the shift from lift-off to apex, from the flight
        shift = evaluate_batch(frame.liftoff_for_goal(), zz.size, x_g=0.0, y_g=y, vx_g=vv,
                               y_ground=cl.height, l0=pr.l0, **self._pr())["x_lo"]
        X = APEX.stack(x=(xs[:, None] - shift[None, :]).ravel(), y=np.tile(y, xs.size),
                       vx=np.tile(vv, xs.size))
        g = self.goal_mask(X, cell)
        k = self.per_cell
        return Candidates(X, self.policies_of(cell), g.mask,
                          np.repeat(g.climb[:, None], k, axis=1),
                          np.repeat(fam.cost_liftoff * g.risk[:, None], k, axis=1))

    def robustness(self, X: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """How well the step of ``policy[i]`` to goal ``X[i]`` absorbs a wrong map of the
        ground it lands on: the ground ``[robust] ground`` [m] higher and lower than the map
        says, the least depth in some policy's domain of where the step then ends.

        The step is taken from the domain's middle: a touchdown at the cell's centre with the
        middle of the domain's touchdown-velocity box (``_touchdown_box``), its deadbeat
        control to ``X[i]`` (``ball.inverse``) and the bounce on the shifted ground
        (``ball.apex_map``). The shifted step's lift-off point must also be clear of the
        mapped ground and its ascent too (its clearance over the depth scale caps the
        depth). 1 everywhere when ``ground`` is 0.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n = len(X)
        p = np.broadcast_to(np.asarray(policy), (n,))
        delta = self.families.ground_error
        out = np.ones(n)
        if delta == 0 or n == 0:
            return out
        pr = self.params
        cell, q = p // self.per_cell, p % self.per_cell
        h = self._h[cell]
        box = self._box[q]
        ax, ay = 0.5 * (box[:, 0] + box[:, 1]), 0.5 * (box[:, 2] + box[:, 3])
        x_td = 0.5 * (self._x0[cell] + self._x1[cell])
        # the apex that comes down there with that velocity, by the flight run back
        back = evaluate_batch(flight.ballistic(), n, x0=x_td, y0=h + pr.l0, vx0=ax, vy0=ay,
                              t=ay / pr.g, **self._pr())
        start = dict(x=back["x"], y=back["y"], vx=back["vx"])
        gl = APEX.columns(X)
        u = evaluate_batch(ball.inverse(), n, **start, x_g=gl["x"], y_g=gl["y"], vx_g=gl["vx"],
                           y_ground=h, l0=pr.l0, **self._pr())
        sc = self.settings.depth_scale.clearance
        for c in np.unique(cell):
            rows = np.flatnonzero(cell == c)
            cl, r = self.cells[c], len(rows)
            at = {k: v[rows] for k, v in start.items()}
            for d in (delta, -delta):
                f = evaluate_batch(ball.apex_map(), r, **at, dx=u["dx"][rows],
                                   theta=u["theta"][rows], k=u["k"][rows], y_ground=h[rows] + d,
                                   l0=pr.l0, **self._pr())
                m = self.domain(APEX.stack(x=f["x_apex"], y=f["y_apex"], vx=f["vx_apex"]))
                best = np.zeros(r)
                np.maximum.at(best, m.point, m.depth)
                # in the world where the cell is d off: the lift-off point clear of its ground
                # and the ascent clear of its walls
                g = Ground(raised(span_shifted(self.terrain, cl.x0, cl.x1, d), pr.l0))
                inside = f["y_lo"] < g.height(f["x_lo"]) - TOL
                cx, cy = self._path(f["x_lo"], f["y_lo"], f["vx_lo"], f["vy_lo"])
                up = np.clip(g.edge_margin(cx, cy, f["t_rise"]).height / sc, 0.0, 1.0)
                ok = (f["valid"] > 0) & ~inside
                out[rows] = np.minimum(out[rows], np.where(ok, np.minimum(best, up), 0.0))
        return out

    # -- the deadbeat controller -------------------------------------------------------------
    def control(self, X: np.ndarray, goal: np.ndarray, policy: np.ndarray) -> Controls:
        """The deadbeat control ``u = F_a^-1(X, goal)`` of each policy (section 6.2.1):
        ``u`` ``(n, 3)`` in ``BALL_CONTROL``, the planned touchdown ``x_td``, and ``ok``:
        the control is within the policy's ``U`` (``dx`` of its kind, ``k`` and ``theta`` of
        the families)."""
        X, goal = np.atleast_2d(X), np.atleast_2d(goal)
        n = len(X)
        p = np.broadcast_to(np.asarray(policy), (n,))
        h = self._h[p // self.per_cell]
        q = p % self.per_cell
        c, gl = APEX.columns(X), APEX.columns(goal)
        fam = self.families
        r = evaluate_batch(ball.inverse(), n, x=c["x"], y=c["y"], vx=c["vx"], x_g=gl["x"],
                           y_g=gl["y"], vx_g=gl["vx"], y_ground=h, l0=self.params.l0,
                           **self._pr())
        ok = (r["valid"] > 0) & (r["D"] > 0)
        ok &= (r["k"] >= fam.k[0] - TOL) & (r["k"] <= fam.k[1] + TOL)
        ok &= (r["theta"] >= fam.theta[0]) & (r["theta"] <= fam.theta[1])
        ok &= (r["dx"] >= self.dx[q, 0] - TOL) & (r["dx"] <= self.dx[q, 1] + TOL)
        u = BALL_CONTROL.stack(dx=r["dx"], theta=r["theta"], k=r["k"])
        return Controls(u, ok, r["x_td"])
