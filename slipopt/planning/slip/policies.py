"""The SLIP hopper's single-step policies on one terrain (the planner's, i.e. the sensed one):
the planning core's ``PolicySet``, its domains and feasible goal sets computed numerically by
``slip.templates`` (module docstring there for the coordinates and the guarantee).

A policy lands on one cell from a domain that is a box in the cell's descent coordinates
``(zeta, z, vx)``: one ``zeta`` slice of its speed band's width at the policy's offset from the
cell, its band's speeds and its level's heights. Its goal set is a union of lattice boxes in
the cell's ascent coordinates ``(zeta_g, z_g, vx_g)``. Both inclusion tests are vectorised:
the coordinates of every state for every cell height at once (one CasADi evaluation each), then
index arithmetic and a sorted-key lookup.

Its control is the deadbeat step over the policy's cell (``slip.strides.Strides.step_on``),
valid only when the exact step puts the toe inside the cell and every path clears the terrain.
"""

from __future__ import annotations

import math

import numpy as np

from ...exact.batch import step_batch
from ...layouts import APEX, CONTROL, FRAME
from ...quantities import Params
from ...terrain import Terrain
from ..core import store
from ..core.protocols import Candidates, Controls, Membership, StateBox
from .families import SlipFamilies
from .goal import goal_reached
from .instances import BOXES, Instances, instantiate
from .manoeuvres import Manoeuvres
from .templates import ascent_zeta, build, descent_zeta, goal_of, state_of

__all__ = ["SlipPolicies"]

#: how far past a bound an inclusion still counts [m, m/s]: rounding
TOL = 1e-9


class SlipPolicies(Manoeuvres):
    """The SLIP's policies on ``terrain`` (a ``PolicySet``); ``families`` a ``SlipFamilies``, a
    planning file or ``None`` (``slip_hopper``). The templates are built or read from the disk
    cache (``slip.templates.build``: ``scheduler`` a Dask address, ``workers`` local processes,
    ``progress`` a bar); the
    instances on the terrain and each goal's goal policies are kept in the planner's disk cache
    (``core.store``), so a second set on the same ground builds nothing."""

    control_layout = CONTROL

    def __init__(self, terrain: Terrain | str, families: SlipFamilies | str | None = None,
                 params: Params | None = None, scheduler: str | None = None, progress: bool = False,
                 workers: int = 1):
        super().__init__(terrain, families, params)
        fam = self.families
        # the instances depend on the families' build, not on the planner's settings
        self._instances_key = store.key_of("slip policies", store.terrain_key(self.terrain), fam.as_key(),
                                           repr(self.params), store.sources_key(__name__))
        #: the disk cache's key of everything these policies answer (``core.store``): the
        #: planner keeps their prepares graph and goal policies under it
        self.cache_key = store.key_of(self._instances_key, repr(fam.settings), repr(fam.ground_error))
        inst, self._origin, self._boxes_along, self.cached = self._instances(scheduler, progress, workers)
        self.instances = inst
        self.cell_of, self.band, self.level, self.offset = inst.cell, inst.band, inst.level, inst.offset
        self.size = int(self.cell_of.size)
        self.keys = inst.keys
        nl = len(fam.levels)
        self.template_of = self.band * nl + self.level
        self.slice = np.array([fam.bands[b].slice for b in self.band])
        self.names = [f"{fam.bands[b].name}/{fam.levels[lv].name}/{1000 * a:+.0f}mm@{c}"
                      for c, b, lv, a in zip(self.cell_of, self.band, self.level, self.offset, strict=True)]
        self._step = FRAME.pack(zeta=fam.step, z=fam.height, vx=fam.speed)
        # the domain's lookup: (cell, band, level, slice index - its least) -> policy
        k = np.rint(2 * self.offset / self.slice).astype(int)  # offsets are whole half-slices
        self._kmin = int(k.min()) if k.size else 0
        nk = int(k.max()) - self._kmin + 1 if k.size else 1
        self._lookup = np.full((len(self.cells), len(fam.bands), nl, nk), -1)
        self._lookup[self.cell_of, self.band, self.level, k - self._kmin] = np.arange(self.size)
        self._by_cell = [np.flatnonzero(self.cell_of == c) for c in range(len(self.cells))]
        self._band_lo, self._band_hi = (np.array(v) for v in zip(*(b.vx for b in fam.bands), strict=True))
        self._level_lo, self._level_hi = (np.array(v) for v in zip(*(lv.z for lv in fam.levels), strict=True))
        self._band_slice = np.array([b.slice for b in fam.bands])
        self._live: np.ndarray | None = None
        self._middles: np.ndarray | None = None
        self._goal_policies: dict[bytes, np.ndarray] = {}
        self._stop_aims: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def _instances(self, scheduler: str | None, progress: bool,
                   workers: int) -> tuple[Instances, np.ndarray, np.ndarray, bool]:
        """The instances, and the goal lattice of every template (``FRAME`` layout: its first
        node and its boxes along each axis; a box's index is ``(i * nz + j) * nv + k``): from
        the disk cache (``cached`` true), else the templates built (``slip.templates.build``)
        and placed on the terrain, then kept there."""
        got = store.load("slip_policies", self._instances_key)
        if got is not None:
            inst = Instances(got["cell"], got["band"], got["level"], got["offset"], got["keys"],
                             int(got["nodes"]), int(got["kept"]))
            return inst, got["origin"], got["boxes_along"], True
        fam = self.families
        templates = build(fam, self.params, scheduler, progress, workers)
        inst = instantiate(templates, fam, self.terrain, self.params)
        by = {(t.band, t.level): t for t in templates}
        lats = [(by[k].delta, by[k].zg, by[k].vg) for k in fam.templates]
        origin = np.array([[ax[0] if ax.size else 0.0 for ax in lat] for lat in lats])
        along = np.array([[max(ax.size - 1, 0) for ax in lat] for lat in lats], dtype=int)
        store.save("slip_policies", self._instances_key,
                   {**{f: np.asarray(getattr(inst, f)) for f in Instances.__dataclass_fields__},
                    "origin": origin, "boxes_along": along})
        return inst, origin, along, False

    def policies_of(self, cell: int) -> np.ndarray:
        return self._by_cell[cell]

    def state_box(self, policies: np.ndarray | None = None) -> StateBox:
        l0 = self.params.l0
        box = StateBox((float(self._x0.min()), float(self._x1.max())),
                       (l0 + float(self._level_lo.min()), l0 + float(self._level_hi.max())),
                       (float(self._band_lo.min()), float(self._band_hi.max())))
        p = None if policies is None else np.unique(np.asarray(policies, dtype=int))
        if p is None or p.size == 0:
            return box
        # a domain is a slice of where the descent crosses l0 (zeta): its apexes lie before or
        # after it by the descent's travel, at most the fastest speed over the longest fall
        # from the highest level to l0 (and the wind's drift over it), with a centimetre over;
        # so before the first cell too, outside the cells' box
        b, lv = self.band[p], self.level[p]
        v = float(np.max(np.maximum(np.abs(self._band_lo[b]), np.abs(self._band_hi[b]))))
        t = math.sqrt(2 * float(np.max(self._level_hi[lv])) / self.params.g)
        travel = v * t + 0.5 * abs(self.params.f_wind) / self.params.m * t**2 + 0.01
        start = self._x0[self.cell_of[p]] + self.offset[p]
        x = (float(np.min(start)) - travel, float(np.max(start + self.slice[p])) + travel)
        return StateBox(x, box.height, (float(np.min(self._band_lo[b])), float(np.max(self._band_hi[b]))))

    def model_world(self):
        from .world import SlipWorld

        return SlipWorld(self.terrain, self.params)

    @staticmethod
    def _index(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The first and the last of the closed ranges ``lo, hi`` (meeting at most at their
        ends) holding each ``v``; -1 for none."""
        inside = (v[:, None] >= lo[None, :] - TOL) & (v[:, None] <= hi[None, :] + TOL)
        any_ = inside.any(axis=1)
        last = inside.shape[1] - 1 - np.argmax(inside[:, ::-1], axis=1)
        return np.where(any_, np.argmax(inside, axis=1), -1), np.where(any_, last, -1)

    # -- eq. 6.1: domains --------------------------------------------------------------------
    def domain(self, X: np.ndarray, depth: bool = True) -> Membership:
        """Every (state, policy) with the state in the policy's domain: the state is one the
        SLIP can be at, and in some cell's frame its ``zeta`` lies in the policy's slice, its
        ``vx`` in the band and its ``z`` in the level. ``depth``: the least of those margins
        over the ``[depth]`` scales (``x`` for ``zeta``), capped at 1."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        pts, pols, deps = [], [], []
        free = np.flatnonzero(self.ground.clear(X, self.params.l0)) if len(X) else np.zeros(0, int)
        if free.size:
            Xf = X[free]
            vx = Xf[:, APEX.vx]
            bands = self._index(vx, self._band_lo, self._band_hi)
            n = len(Xf)
            # the descents over every height of the ground in one evaluation (height-major)
            every = descent_zeta(np.tile(Xf, (len(self._heights), 1)), np.repeat(self._heights, n), self.params)
            for j, h in enumerate(self._heights):
                d = {k: v[j * n:(j + 1) * n] for k, v in every.items()}
                levels = self._index(d["z"], self._level_lo, self._level_hi)
                # a state on a shared edge of two bands or levels is in both
                for b in {a.tobytes(): a for a in bands}.values():
                    for lv in {a.tobytes(): a for a in levels}.values():
                        got = self._members(d, vx, b, lv, np.flatnonzero(self._h == h), depth)
                        if got is not None:
                            row, policy, deep = got
                            pts.append(free[row])
                            pols.append(policy)
                            deps.append(deep)
        if not pts:
            return Membership(np.zeros(0, int), np.zeros(0, int), np.zeros(0))
        pt, pol, dep = np.concatenate(pts), np.concatenate(pols), np.concatenate(deps)
        _, first = np.unique(pt.astype(np.int64) * self.size + pol, return_index=True)
        return Membership(pt[first], pol[first], dep[first])

    def _members(self, d: dict, vx: np.ndarray, b: np.ndarray, lv: np.ndarray, cells: np.ndarray,
                 depth: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``domain``'s (state row, policy, depth) over the cells ``cells`` (of one height, whose
        descent coordinates are ``d``), for the states' band ``b`` and level ``lv``."""
        row = np.flatnonzero((b >= 0) & (lv >= 0) & (d["z"] > 0))
        if row.size == 0:
            return None
        s = self._band_slice[b[row]][:, None]
        rel = d["zeta"][row][:, None] - self._x0[cells][None, :]
        # the half-slice offsets whose (closed) slices hold rel: two, three on an edge
        top = np.floor(2 * rel / s + TOL).astype(int)
        rs, cs, ks = [], [], []
        for k in (top, top - 1, top - 2):
            kk = k - self._kmin
            a = k * s / 2
            r, c = np.nonzero((kk >= 0) & (kk < self._lookup.shape[3]) & (rel >= a - TOL) & (rel <= a + s + TOL))
            rs.append(r)
            cs.append(c)
            ks.append(k[r, c])
        r, c, k = np.concatenate(rs), np.concatenate(cs), np.concatenate(ks)
        p = self._lookup[cells[c], b[row][r], lv[row][r], k - self._kmin]
        keep = p >= 0
        r, c, p, k = r[keep], c[keep], p[keep], k[keep]
        i = row[r]
        if not depth:
            return i, p, np.zeros(p.size)
        ds = self.settings.depth_scale
        a = k * s[r, 0] / 2
        mx = np.minimum(rel[r, c] - a, a + s[r, 0] - rel[r, c]) / ds.x
        mz = np.minimum(d["z"][i] - self._level_lo[lv[i]], self._level_hi[lv[i]] - d["z"][i]) / ds.height
        mv = np.minimum(vx[i] - self._band_lo[b[i]], self._band_hi[b[i]] - vx[i]) / ds.speed
        return i, p, np.clip(np.minimum(np.minimum(mx, mz), mv), 0.0, 1.0)

    # -- eq. 6.2: feasible goal sets ---------------------------------------------------------
    def _boxes(self, goal: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """The goal key of each (point, policy) pair, ``goal (..., 3)`` in ``FRAME`` over the
        policy's cell broadcast against ``policy``; -1 outside the policy's lattice."""
        t = self.template_of[policy]
        origin = self._origin[t].copy()
        origin[..., FRAME.zeta] += self._x0[self.cell_of[policy]] + self.offset[policy]
        ijk = np.floor((goal - origin) / self._step + TOL).astype(int)
        n = self._boxes_along[t]
        ok = np.all((ijk >= 0) & (ijk < n), axis=-1)
        i, j, k = (ijk[..., a] for a in range(FRAME.size))
        nz, nv = n[..., FRAME.z], n[..., FRAME.vx]
        return np.where(ok, policy * BOXES + (i * nz + j) * nv + k, -1)

    def _box_frames(self, keys: np.ndarray) -> np.ndarray:
        """The least corner ``(n, 3)`` (``FRAME``) of the goal box of each key."""
        p, box = keys // BOXES, keys % BOXES
        t = self.template_of[p]
        nz, nv = self._boxes_along[t, FRAME.z], self._boxes_along[t, FRAME.vx]
        ijk = np.column_stack([box // (nz * nv), (box // nv) % nz, box % nv])
        lo = self._origin[t] + ijk * self._step
        lo[:, FRAME.zeta] += self._x0[self.cell_of[p]] + self.offset[p]
        return lo

    def _has(self, key: np.ndarray) -> np.ndarray:
        at = np.searchsorted(self.keys, key)
        at = np.minimum(at, max(self.keys.size - 1, 0))
        return (key >= 0) & (self.keys.size > 0) & (self.keys[at] == key) if self.keys.size else key < -1

    def in_goal(self, X: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """Whether each ``X[i]`` lies in a goal box of ``policy[i]`` (eq. 6.2)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        p = np.broadcast_to(np.asarray(policy, dtype=int), (len(X),))
        h = self._h[self.cell_of[p]]
        goal = FRAME.stack(zeta=ascent_zeta(X, h, self.params), z=X[:, APEX.y] - h - self.params.l0,
                           vx=X[:, APEX.vx])
        out = self._has(self._boxes(goal, p)) & (goal[:, FRAME.z] > 0)
        return out

    def goal_policies(self, goal: np.ndarray) -> np.ndarray:
        """Table 6.2's FindGoalPolicies: the policies whose goal set holds the global goal apex
        ``goal`` (``APEX``), increasing: those of a goal box holding it (``in_goal``), and
        those that reach it from their whole domain by eq. 6.2 solved at the point
        (``slip.goal``; a few hundred to a few thousand deadbeat solves, once per goal)."""
        goal = np.asarray(goal, dtype=float).reshape(APEX.size)
        key = goal.tobytes()
        if key not in self._goal_policies:
            got = store.load("slip_goal", store.key_of(self.cache_key, key.hex()))
            if got is not None:
                self._goal_policies[key] = got["policies"]
                return got["policies"]
            n = self.size
            box = self.in_goal(np.repeat(goal[None, :], n, axis=0), np.arange(n))
            c = self.cell_of
            point = goal_reached(self.families, self.params, self.ground, self._x0[c] + self.offset,
                                 self._x0[c], self._x1[c], self._h[c], self.band, self.level, goal)
            self._goal_policies[key] = np.flatnonzero(box | point)
            store.save("slip_goal", store.key_of(self.cache_key, key.hex()),
                       {"policies": self._goal_policies[key]})
        return self._goal_policies[key]

    def goal_candidates(self, cell: int) -> Candidates:
        """The centres of the goal boxes of the cell's policies (each box once), and which of
        the cell's goal sets hold each. Depth bound 1 and no extra cost: the build has checked
        every box's ascent against the terrain."""
        pol = self.policies_of(cell)
        if pol.size == 0:
            z = np.zeros((0, APEX.size))
            return Candidates(z, pol, np.zeros((0, 0), bool), np.zeros((0, 0)), np.zeros((0, 0)))
        lo, hi = np.searchsorted(self.keys, pol * BOXES), np.searchsorted(self.keys, (pol + 1) * BOXES)
        keys = np.concatenate([self.keys[a:b] for a, b in zip(lo, hi, strict=True)])
        centre = self._box_frames(keys) + self._step / 2
        # the boxes of one cell share one lattice (offsets and nodes are whole steps): each
        # centre once
        q = np.unique(np.rint(2 * centre / self._step).astype(np.int64), axis=0) * self._step / 2
        X = goal_of(q, self._h[cell], self.params)
        mask = self._has(self._boxes(q[:, None, :], pol[None, :]))
        n, m = mask.shape
        return Candidates(X, pol, mask, np.ones((n, m)), np.zeros((n, m)))

    def goal_boxes(self, policy: int) -> tuple[np.ndarray, np.ndarray]:
        """The goal set of ``policy`` as boxes ``(lo, hi)``, each ``(n, 3)`` in the cell's ascent
        coordinates ``zeta_g, z_g, vx_g`` [m, m, m/s] (``slip.templates.goal_of`` makes apexes
        of them)."""
        a, b = np.searchsorted(self.keys, [policy * BOXES, (policy + 1) * BOXES])
        lo = self._box_frames(self.keys[a:b])
        return lo, lo + self._step

    def robustness(self, X: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """How well the step of ``policy[i]`` to goal ``X[i]`` absorbs a wrong map of the ground
        it lands on (``[robust] ground`` [m], 1 everywhere when 0): from the middle of the
        policy's domain, the deadbeat control to ``X[i]`` flown by the exact batch simulator on
        the cell's ground that much higher and lower; 1 when both apexes are in the domain of a
        policy that can go on (``live``: one with a goal point deep in some domain), else
        ``min_depth``. Membership, not depth: the SLIP's slices are a few centimetres wide, and a
        wrong ground moves a stride by more, so the reactive layer needs a policy to go on, not a
        deep one. A step that is not robust stays in the graph at the least depth a plan takes,
        costing ``cost.depth (1 - min_depth)`` more (one stride with the shipped costs): the
        order goes round it where it can, and through it where every way is such (on
        ``rough_sensed`` some corridors have no robust step at all)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n = len(X)
        p = np.broadcast_to(np.asarray(policy, dtype=int), (n,))
        delta = self.families.ground_error
        out = np.ones(n)
        if delta == 0 or n == 0:
            return out
        pr = self.params
        cell = self.cell_of[p]
        h = self._h[cell]
        lift = np.zeros((n, APEX.size))
        lift[:, APEX.y] = h
        start = self.middles[p]
        u = self._deadbeat(start - lift, X - lift)
        found = np.isfinite(u).all(axis=1)
        floor = self.settings.min_depth
        out[~found] = floor
        live = self.live
        rows = np.flatnonzero(found)
        for d in (delta, -delta):
            if rows.size == 0:
                break
            e = step_batch(start[rows] - lift[rows], u[rows], pr, y_ground=d)
            best = np.full(rows.size, floor)
            ok = np.flatnonzero(e.ok)
            if ok.size:
                m = self.domain(e.apex[ok] + lift[rows[ok]], depth=False)
                best[ok[m.point[live[m.policy]]]] = 1.0
            out[rows] = np.minimum(out[rows], best)
        return out

    @property
    def live(self) -> np.ndarray:
        """``(size,)`` bool: the policies with a goal point at least ``min_depth`` deep in some
        policy's domain (those the prepares graph can give an edge; computed once)."""
        if self._live is None:
            live = np.zeros(self.size, dtype=bool)
            for c in range(len(self.cells)):
                cand = self.goal_candidates(c)
                useful = np.flatnonzero(cand.mask.any(axis=1))
                if useful.size == 0:
                    continue
                m = self.domain(cand.points[useful])
                deep = np.unique(m.point[m.depth >= self.settings.min_depth])
                live[cand.policies[cand.mask[useful[deep]].any(axis=0)]] = True
            self._live = live
        return self._live

    # -- the deadbeat controller -------------------------------------------------------------
    def control(self, X: np.ndarray, goal: np.ndarray, policy: np.ndarray) -> Controls:
        """The deadbeat control of each policy from ``X[i]`` to ``goal[i]`` (module docstring);
        ``x_td`` the exact step's toe."""
        X, goal = np.atleast_2d(np.asarray(X, dtype=float)), np.atleast_2d(np.asarray(goal, dtype=float))
        p = np.broadcast_to(np.asarray(policy, dtype=int), (len(X),))
        u, ok, x_td, _ = self.step_on(X, goal, self.cell_of[p])
        return Controls(u, ok, x_td)

    @property
    def middles(self) -> np.ndarray:
        """``(size, 3)``: the apex at the middle of every policy's domain (its slice's, its
        band's and its level's middles; computed once)."""
        if self._middles is None:
            h = self._h[self.cell_of]
            mid = FRAME.stack(zeta=self._x0[self.cell_of] + self.offset + self.slice / 2,
                              z=(self._level_lo[self.level] + self._level_hi[self.level]) / 2,
                              vx=(self._band_lo[self.band] + self._band_hi[self.band]) / 2)
            self._middles = state_of(mid, h, self.params)
        return self._middles
