"""The SLIP hopper's manoeuvres outside its policies: single strides solved at run time from
the state itself, each confirmed by the exact step before it is offered (``SlipPolicies``
takes them from ``Manoeuvres``).

- **Recovery** (``recover``): from a state in no ordered domain, a stride to the goal (at a
  stop, to one of its pre-stop apexes) or into an ordered domain, a turn through rest, the
  lookahead's first stride towards the goal (``slip.lookahead``, when asked), or at last a
  control of a grid flown into an ordered domain: the executor's fallback.
- **Turn** (``turn_edges``): the prepares graph's edges through a stride to rest and a launch
  the other way.
- **Stop** (``stop_aims``; grids in ``slip.stop``): a stop goal's pre-stop apexes in the
  policies' goal sets; the last stance to rest, which also holds the goal, is
  ``Strides.finish``.

Each stance is tried over the cell it would stand on (``Strides.stance_cells``) and solved by
the deadbeat there (``Strides.step_on``). A manoeuvre has no domain or goal set of its own:
no guarantee beyond the one confirmed stride.
"""

from __future__ import annotations

import numpy as np

from ...layouts import APEX
from ..core import store
from ..core.protocols import LOOKAHEAD, Candidates, Membership, Recovery, is_stop
from .lookahead import Lookahead
from .stop import FINISH_REACH, LAUNCH_TOE, LEADS, PRE_STOP_SPEEDS, STOP_LEAD, STOP_REACH, STOP_TOE, launches, pre_stops
from .strides import RECOVERY_BATCH, RECOVERY_TARGETS
from .templates import descent_zeta

__all__ = ["Manoeuvres", "RECOVERY_TARGETS", "RECOVERY_BATCH", "REST", "TO_REST"]

#: a recovery's candidate targets from the state: a stride ahead in x [m], up or down in y
#: [m], faster or slower [m/s] (low, high, points): the reach of one stance
_RECOVERY_GRID = ((0.3, 1.6, 14), (-0.5, 0.5, 11), (-0.6, 0.6, 13))
#: below this apex speed [m/s] a state is at rest: a recovery from it launches towards the goal
REST = 0.05
#: a launch's candidate apexes from rest: heights up or down [m] and speeds [m/s] towards the
#: goal (low, high, points): one stance from rest reaches as fast as one can stop from
_LAUNCH_GRID = ((-0.5, 0.5, 11), (0.5, 1.5, 21))
#: a stop to rest's heights from the state's [m] (the first stride of a turn)
_REST_RISES = (0.0, -0.1, 0.1, -0.2, 0.2)
#: ``Recovery.policy`` of a stride to rest (the global goal's is -1)
TO_REST = -2
#: the prepares graph's turn edges: goal points tried per cell and direction (the slowest),
#: and launches solved from each one's rest (the deepest first)
TURN_POINTS = 3
TURN_LAUNCHES = 12
#: and the heights of the rest from the goal point's [m]
_TURN_RISES = (0.0, -0.1, 0.1)


class Manoeuvres(Lookahead):
    """The recovery, the turns and the stop's aims of ``SlipPolicies`` (module docstring), from
    its single strides (``Strides``), its lookahead (``Lookahead``) and its policies' domains
    and goal sets, declared here as ``SlipPolicies`` defines them."""

    size: int
    cache_key: str
    #: whether the recovery's last resort is the lookahead (``slip.lookahead``); off by default:
    #: a lookahead stride costs about 0.5 s, and a run may take up to ``MAX_LOOKAHEADS`` of them
    #: (docs/planning.md, "The receding-horizon baseline")
    lookahead_recovery: bool = False
    _stop_aims: dict[bytes, tuple[np.ndarray, np.ndarray]]

    def domain(self, X: np.ndarray, depth: bool = True) -> Membership:
        raise NotImplementedError

    def goal_candidates(self, cell: int) -> Candidates:
        raise NotImplementedError

    def recover(self, X: np.ndarray, ordered: np.ndarray, goal: np.ndarray) -> Recovery | None:
        """From a state ``X`` (``APEX``) in no ordered domain, a step to the global ``goal`` or
        into an ordered domain (the reactive executor's fallback before it gives up): the goal
        first, then candidate apexes on a grid a stride ahead of ``X`` (``_RECOVERY_GRID``),
        kept where they lie at least ``min_depth`` deep in the domain of one of the
        ``ordered`` policies, best ordered first, ``RECOVERY_BATCH`` at a time and at most
        ``RECOVERY_TARGETS`` in all. Each is solved by the deadbeat over the cell its stance
        would stand on (``step_on``: valid as ``control``'s), and confirmed by the exact step:
        its apex within the families' ``miss`` of the goal, or inside the domain of the policy
        aimed into. The first that passes; failing all, a stride to rest (a turn's first) and
        (``lookahead_recovery``) the first stride of the lookahead's cheapest pair towards the
        goal (``slip.lookahead``: two strides confirmed ahead; policy ``LOOKAHEAD``), the
        lookahead first when the state moves towards the goal; last, a control of a grid over
        ``U`` flown as it is (``Strides.controls_flown``: for a state above a hole, whose
        nearly symmetric stances all miss their cells) whose exact apex lies in an ordered
        domain, at least ``min_depth`` deep first, then the best ordered policy, then the
        deepest. None when none passes. A
        fallback, not a policy: no domain or goal set of its own, so no guarantee beyond the
        confirmed strides."""
        X = np.asarray(X, dtype=float).reshape(APEX.size)
        ordered = np.asarray(ordered, dtype=int)
        goal = np.asarray(goal, dtype=float).reshape(APEX.size)
        if ordered.size == 0 or not self.cells or not self.ground.clear(X[None, :], self.params.l0)[0]:
            return None
        miss = np.asarray(self.families.miss)
        # the goal, and at a stop the pre-stops the last stance was confirmed from
        first = goal[None, :]
        if is_stop(goal):
            first = np.vstack([first, self.stop_aims(goal)[1]])
        got = self._recover_to(X, first, np.full(len(first), -1),
                               lambda apex, _, target: np.all(np.abs(apex - target) <= miss, axis=1))
        if got is not None:
            return got
        rank = np.full(self.size, ordered.size)
        rank[ordered] = np.arange(ordered.size)
        resting = abs(X[APEX.vx]) <= REST
        if resting:
            grid = self._launches(X, (1.0, -1.0))
        else:
            step, rise, speed = (np.linspace(lo, hi, k) for lo, hi, k in _RECOVERY_GRID)
            way = np.sign(X[APEX.vx])
            grid = np.stack(np.meshgrid(X[APEX.x] + way * step, X[APEX.y] + rise, X[APEX.vx] + speed,
                                        indexing="ij"), axis=-1).reshape(-1, APEX.size)
        m = self.domain(grid)
        keep = (rank[m.policy] < ordered.size) & (m.depth >= self.settings.min_depth)
        pt, pol = m.point[keep], m.policy[keep]
        by = np.lexsort((-m.depth[keep], rank[pol]))
        pt, pol = pt[by], pol[by]
        _, first = np.unique(pt, return_index=True)  # each candidate once, for its best policy
        first = np.sort(first)

        def inside(apex: np.ndarray, policy: np.ndarray, _: np.ndarray) -> np.ndarray:
            hit = self.domain(apex, depth=False)
            out = np.zeros(len(apex), dtype=bool)
            out[hit.point[hit.policy == policy[hit.point]]] = True
            return out

        got = self._recover_to(X, grid[pt[first]], pol[first], inside, toe=LAUNCH_TOE if resting else 0.5)
        # moving towards the goal, the lookahead before a stop to rest; moving away, after it
        toward = X[APEX.vx] * (goal[APEX.x] - X[APEX.x]) > 0
        if got is None and toward:
            got = self._look(X, goal)
        if got is None and not resting:
            # the first stride of a turn: to rest, from where the next recovery launches
            rest = self._rests(X)
            got = self._recover_to(X, rest, np.full(len(rest), TO_REST),
                                   lambda apex, _, target: np.all(np.abs(apex - target) <= miss, axis=1),
                                   STOP_REACH, STOP_TOE)
        if got is None and not toward:
            got = self._look(X, goal)
        if got is None:
            # last: a grid of controls flown as they are, for a state whose nearly symmetric
            # stances all miss their cells (above a hole): the deepest apex of the best policy
            u, toe, apex = self.controls_flown(X)
            m = self.domain(apex)
            keep = np.flatnonzero((rank[m.policy] < ordered.size) & (m.depth > 0))
            if keep.size:
                # at least min_depth deep first, then the best policy, then the deepest
                deep = m.depth[keep] >= self.settings.min_depth
                best = keep[np.lexsort((-m.depth[keep], rank[m.policy[keep]], ~deep))[0]]
                i = m.point[best]
                got = Recovery(u[i], apex[i], int(m.policy[best]), float(toe[i]))
        return got

    def _look(self, X: np.ndarray, goal: np.ndarray) -> Recovery | None:
        """The recovery's last resort: the lookahead's first stride towards the goal, until a
        domain holds the state (the executor asks again at the next apex); None when it offers
        no pair, or ``lookahead_recovery`` is off."""
        c = self.lookahead(X, goal) if self.lookahead_recovery else None
        return Recovery(c.u, c.target, LOOKAHEAD, c.x_td) if c is not None and np.isfinite(c.cost) else None

    def _launches(self, X: np.ndarray, ways: tuple[float, ...]) -> np.ndarray:
        """The apexes one stance from the apex ``X`` near rest may end at, moving each way of
        ``ways`` (+1 forward, -1 backward): ``slip.stop.launches`` over ``_LAUNCH_GRID`` and the
        lead window, over the ground under ``X``."""
        rise, speed = (np.linspace(lo, hi, k) for lo, hi, k in _LAUNCH_GRID)
        y, v, lead = (a.ravel() for a in np.meshgrid(X[APEX.y] + rise, np.outer(ways, speed).ravel(),
                                                     np.asarray(LEADS), indexing="ij"))
        zeta = self._goal_descent(X[None, :], X)
        if not np.isfinite(zeta).all():
            return np.zeros((0, APEX.size))
        stop_x = float(zeta[0] + sum(STOP_LEAD) / 2 * X[APEX.vx])
        return launches(stop_x, y, v, lead, lambda a: self._goal_descent(a, X))

    def turn_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The prepares graph's edges through a turn (``core.graph``; the families have no
        policy that reverses): policy ``j`` can prepare policy ``i`` when from a goal point ``W``
        of ``j`` (``TURN_POINTS`` per cell and direction, its slowest goal-box centres that one
        stance can stop from), one stance to rest (``_rests``) and then one launch the other way
        (``_launches``), each solved by the deadbeat over the cell it stands on and flown by the
        exact step from the one before, end inside the domain of ``i`` at least ``min_depth``
        deep. ``(source, target, witness, depth)``: the executor makes the turn as a recovery
        (``recover``: at ``W`` in no ordered domain, a stride to rest, then the launch)."""
        ws, holders = [], []
        # a turn needs a band the other way to launch into
        ways = [w for w in (1.0, -1.0) if any(b.vx[0] * w < 0 for b in self.families.bands)]
        for cell in range(len(self.cells)):
            cand = self.goal_candidates(cell) if ways else None
            if cand is None or len(cand.points) == 0:
                continue
            v = cand.points[:, APEX.vx]
            for way in ways:
                rows = np.flatnonzero((np.sign(v) == way) & (np.abs(v) <= PRE_STOP_SPEEDS[1])
                                      & cand.mask.any(axis=1))
                if rows.size == 0:
                    continue
                rows = rows[np.lexsort((cand.points[rows, APEX.y], np.abs(v[rows])))]  # slowest first
                for r in rows[np.unique(np.linspace(0, (rows.size - 1) // 3, TURN_POINTS).astype(int))]:
                    ws.append(cand.points[r])
                    holders.append(cand.policies[cand.mask[r]])
        empty = (np.zeros(0, int), np.zeros(0, int), np.zeros((0, APEX.size)), np.zeros(0))
        if not ws:
            return empty
        W = np.array(ws)
        miss = np.asarray(self.families.miss)
        # one stance to rest from each, the first that the exact step confirms
        rests = [self._rests(w, _TURN_RISES) for w in W]
        owner = np.repeat(np.arange(len(W)), [len(r) for r in rests])
        R = np.vstack(rests)
        t, c = self.stance_cells(W[owner], R, STOP_REACH, STOP_TOE)
        _, ok, _, apex = self.step_on(W[owner[t]], R[t], c)
        good = np.flatnonzero(ok & np.all(np.abs(apex - R[t]) <= miss, axis=1))
        at, first = np.unique(owner[t[good]], return_index=True)
        rest = apex[good[first]]
        # from each rest, the deepest launches the other way
        L, lo, lp, ld = [], [], [], []
        for k, ra in zip(at, rest, strict=True):
            cands = self._launches(ra, (-float(np.sign(W[k, APEX.vx])),))
            m = self.domain(cands)
            deep = np.flatnonzero(m.depth >= self.settings.min_depth)
            deep = deep[np.argsort(-m.depth[deep], kind="stable")][:TURN_LAUNCHES]
            L.append(cands[m.point[deep]])
            lo.append(np.full(deep.size, k))
            lp.append(m.policy[deep])
            ld.append(m.depth[deep])
        if not sum(len(x) for x in L):
            return empty
        launch, of, into, depth = np.vstack(L), np.concatenate(lo), np.concatenate(lp), np.concatenate(ld)
        start = dict(zip(at.tolist(), rest, strict=True))
        S = np.array([start[k] for k in of])
        t, c = self.stance_cells(S, launch, None, LAUNCH_TOE)
        _, ok, _, apex = self.step_on(S[t], launch[t], c)
        rows = np.flatnonzero(ok)
        hit = self.domain(apex[rows], depth=False)
        inside = np.zeros(rows.size, dtype=bool)
        inside[hit.point[hit.policy == into[t[rows]][hit.point]]] = True
        src, tgt, wit, dep = [], [], [], []
        for e in np.unique(t[rows[inside]]):
            k = of[e]
            src.append(holders[k])
            tgt.append(np.full(holders[k].size, into[e]))
            wit.append(np.repeat(W[k][None, :], holders[k].size, axis=0))
            dep.append(np.full(holders[k].size, depth[e]))
        if not src:
            return empty
        return np.concatenate(src), np.concatenate(tgt), np.vstack(wit), np.concatenate(dep)

    def _rests(self, X: np.ndarray, rises: tuple[float, ...] = _REST_RISES) -> np.ndarray:
        """Apexes at rest one stance from the moving apex ``X`` may end at: over each height
        of the ground, across the lead window ahead of where its descent crosses ``l0`` there
        (``slip.stop.STOP_LEAD``), at ``rises`` from its height [m]."""
        heights = np.unique(self.known)
        zd = descent_zeta(np.repeat(X[None, :], heights.size, axis=0), heights, self.params)
        h = np.flatnonzero(zd["z"] > 0)
        x = zd["zeta"][h][:, None] + np.asarray(LEADS)[None, :] * X[APEX.vx]
        x, y = (a.ravel() for a in np.meshgrid(x.ravel(), X[APEX.y] + np.asarray(rises), indexing="ij"))
        return APEX.stack(x=x, y=y, vx=np.zeros(x.size))

    # -- stop goals (slip.stop) --------------------------------------------------------------
    def stop_aims(self, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For a stop ``goal`` (speed 0), the policies that can end the stride before the stop
        and where each aims: a pre-stop apex (``slip.stop.pre_stops``) in its goal set from
        which one stance, solved by the deadbeat over the cell it stands on and flown by the
        exact step, ends within the families' ``miss`` of the goal. ``(policies, aims)``,
        increasing policies, each aimed at its most preferred pre-stop; computed once per goal
        and kept in the planner's disk cache."""
        goal = np.asarray(goal, dtype=float).reshape(APEX.size)
        if goal.tobytes() in self._stop_aims:
            return self._stop_aims[goal.tobytes()]
        key = store.key_of(self.cache_key, "stop", goal.tobytes().hex())
        got = store.load("slip_stop", key)
        if got is not None:
            self._stop_aims[goal.tobytes()] = got["policies"], got["aims"]
            return got["policies"], got["aims"]
        # the goal sets' points near the goal that may be pre-stops, each with its policies (of
        # the cells a stride to a pre-stop may land on: 1.5 m, a stride's reach)
        pts, masks, pols = [], [], []
        for cl in self.cells:
            if abs(cl.x0 - goal[APEX.x]) <= FINISH_REACH + 1.5:
                cand = self.goal_candidates(cl.index)
                rows = pre_stops(goal, cand.points, self._goal_descent(cand.points, goal))
                pts.append(cand.points[rows])
                masks.append(cand.mask[rows])
                pols.append(cand.policies)
        pol, aims = np.zeros(0, int), np.zeros((0, APEX.size))
        if pts and sum(len(p) for p in pts):
            # one table: every point against every policy of those cells
            m = np.concatenate(pts)
            cols = np.concatenate(pols)
            hit = np.zeros((len(m), cols.size), dtype=bool)
            r = c = 0
            for p, k in zip(pts, masks, strict=True):
                hit[r:r + len(p), c:c + k.shape[1]] = k
                r, c = r + len(p), c + k.shape[1]
            # the last stance from each, in the order of preference
            by = pre_stops(goal, m, self._goal_descent(m, goal))
            m, hit = m[by], hit[by]
            t, cell = self.stance_cells(m, np.repeat(goal[None, :], len(m), axis=0), STOP_REACH, STOP_TOE)
            _, ok, _, apex = self.step_on(m[t], np.repeat(goal[None, :], t.size, axis=0), cell, run=True)
            good = np.unique(t[ok & np.all(np.abs(apex - goal) <= np.asarray(self.families.miss), axis=1)])
            m, hit = m[good], hit[good]
            held = np.flatnonzero(hit.any(axis=0)) if len(m) else np.zeros(0, int)
            pol, aims = cols[held], m[hit[:, held].argmax(axis=0)]
            by = np.argsort(pol)
            pol, aims = pol[by], aims[by]
        store.save("slip_stop", key, {"policies": pol, "aims": aims})
        self._stop_aims[goal.tobytes()] = pol, aims
        return pol, aims

