"""The prepares graph (Definition 2) and the order-based planner of Table 6.2, for any
hopper's ``PolicySet`` (``protocols``).

``PreparesGraph.build(policies)`` runs once per terrain: policy ``j`` can prepare policy ``i``
when a goal point of ``j`` lies in the domain of ``i``; every edge keeps its witness, the
candidate goal point (``PolicySet.goal_candidates``) of least cost, and that cost.

The cost (Table 6.2's ``CostFunction``), documented in ``docs/planning.md``::

    C(j -> i) = cost.step + cost.depth * (1 - depth) + extra,     depth >= cost.min_depth
    depth = min(depth of the witness in i's domain, the candidate's own bound,
                PolicySet.robustness of j aimed at it)

charges one step for every policy run and penalises goal points near the edge of the next
domain, or whose step ends near an edge when the world is not as the map says; ``extra`` is
the hopper's own cost of the instance (``Candidates.cost``; the ball's lift-off risk).
Goal-independent, so it is computed with the graph.

``plan(graph, goal)`` is Table 6.2: the policies whose goal sets hold the global goal get
priority 0 and that goal; backchaining over the edges gives each other policy the priority
``C(j -> i) + P(i)`` of its best successor and that edge's witness as its goal. The FIFO of
Table 6.2 is replaced by a priority queue, which settles each policy once with the same
final priorities (all costs are positive). A goal is accepted only where the hopper can stay:
in some policy's goal set, and in some policy's domain (from there it comes down on a
foothold, clear of walls).
"""

from __future__ import annotations

import dataclasses
import heapq
import time
from dataclasses import dataclass, field

import numpy as np

from ...layouts import APEX
from ...quantities import Apex
from . import store
from .protocols import PolicySet, as_apex, is_stop

__all__ = ["PreparesGraph", "Order", "plan", "TURN_STRIDES"]

#: the strides a turn edge adds to its source's (``TurningPolicySet.turn_edges``): to rest, and
#: the launch the other way
TURN_STRIDES = 2


@dataclass(frozen=True)
class PreparesGraph:
    """Edges ``source -> target`` (``source`` can prepare ``target``), each with its witness
    goal point (``(E, 3)``, ``APEX``), the witness's depth in the target's domain and the
    edge's cost; ``build_time_s`` is how long the build took. ``turn``: the edges through a
    turn (``TurningPolicySet.turn_edges``), which only an order's ``outer`` tier uses."""

    policies: PolicySet
    source: np.ndarray
    target: np.ndarray
    witness: np.ndarray
    depth: np.ndarray
    cost: np.ndarray
    build_time_s: float

    #: read from the planner's disk cache, not built (``build(cache=True)``)
    cached: bool = False
    turn: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    _ARRAYS = ("source", "target", "witness", "depth", "cost", "turn")

    def __post_init__(self) -> None:
        # a graph made without ``turn`` has no turn edge: one flag per edge from here on
        turn = np.zeros(self.source.size, dtype=bool) if self.turn.size == 0 else np.asarray(self.turn, dtype=bool)
        if turn.shape != self.source.shape:
            raise ValueError(f"turn must hold one flag per edge ({self.source.size}); got shape {turn.shape}")
        object.__setattr__(self, "turn", turn)

    @classmethod
    def build(cls, policies: PolicySet, cache: bool = False, turns: bool = False) -> PreparesGraph:
        """Try every candidate goal point of every cell's policies against every domain.
        ``cache``: for a policy set with a ``cache_key`` (the SLIP's), read the graph from the
        planner's disk cache (``store``) when it is there, else keep it there once built;
        ``build_time_s`` is then the time of the read. ``turns``: also the turn edges of a
        ``TurningPolicySet``, marked in ``turn`` (``plan`` keeps them out of an order's first
        tier: docs/planning.md, "Turns: the order's outer tier")."""
        t0 = time.perf_counter()
        key = getattr(policies, "cache_key", None) if cache else None
        if key is not None:
            key = store.key_of(key, store.sources_key(__name__), f"turns={turns}")
            got = store.load("graph", key)
            if got is not None:
                return cls(policies, got["source"], got["target"], got["witness"], got["depth"], got["cost"],
                           time.perf_counter() - t0, cached=True, turn=got["turn"])
        graph = cls._build(policies, t0, turns)
        if key is not None:
            store.save("graph", key, {a: getattr(graph, a) for a in cls._ARRAYS})
        return graph

    @classmethod
    def _build(cls, policies: PolicySet, t0: float, turns: bool) -> PreparesGraph:
        st = policies.settings
        src, tgt, wit, dep, cst, trn = [], [], [], [], [], []
        for cell in range(len(policies.cells)):
            cand = policies.goal_candidates(cell)
            useful = np.flatnonzero(cand.mask.any(axis=1))
            if useful.size == 0:
                continue
            X, mask = cand.points[useful], cand.mask[useful]
            cap, extra = cand.depth[useful], cand.cost[useful]
            k = cand.policies.size
            m = policies.domain(X)
            # every (candidate, source policy of this cell, target policy) it links
            pair, j = np.nonzero(mask[m.point])
            pt = m.point[pair]
            d = np.minimum(m.depth[pair], cap[pt, j])
            # a goal this close to an edge is not safe enough to be planned for
            keep = d >= st.min_depth
            pair, j, pt, d = pair[keep], j[keep], pt[keep], d[keep]
            if pair.size == 0:
                continue
            # the hopper's robustness, once per (candidate, source) that is still in play
            key, inv = np.unique(pt * k + j, return_inverse=True)
            rob = policies.robustness(X[key // k], cand.policies[key % k])
            d = np.minimum(d, rob[inv])
            keep = st.min_depth <= d
            pair, j, pt, d = pair[keep], j[keep], pt[keep], d[keep]
            s = cand.policies[j]
            t = m.policy[pair]
            c = st.cost_step + st.cost_depth * (1.0 - d) + extra[pt, j]
            key = s.astype(np.int64) * policies.size + t
            order = np.lexsort((c, key))
            first = order[np.r_[True, key[order][1:] != key[order][:-1]]] if key.size else order
            src.append(s[first])
            tgt.append(t[first])
            wit.append(X[pt[first]])
            dep.append(d[first])
            cst.append(c[first])
            trn.append(np.zeros(first.size, dtype=bool))
        turn_edges = getattr(policies, "turn_edges", None) if turns else None
        if turn_edges is not None:
            # a turn (TurningPolicySet): two strides more than the source's, to rest and back
            s, t, w, d = turn_edges()
            keep = d >= st.min_depth
            src.append(s[keep])
            tgt.append(t[keep])
            wit.append(w[keep])
            dep.append(d[keep])
            cst.append(st.cost_step * (1 + TURN_STRIDES) + st.cost_depth * (1.0 - d[keep]))
            trn.append(np.ones(int(keep.sum()), dtype=bool))
        if src:
            source, target = np.concatenate(src), np.concatenate(tgt)
            witness, depth = np.concatenate(wit), np.concatenate(dep)
            cost, turn = np.concatenate(cst), np.concatenate(trn)
            # an edge once, the cheapest way (a turn may repeat a step's pair: the step's edge
            # is kept, whatever it costs, so that the first tier loses no edge to a turn)
            key = source.astype(np.int64) * policies.size + target
            order = np.lexsort((cost, turn, key))
            first = order[np.r_[True, key[order][1:] != key[order][:-1]]] if key.size else order
            source, target, witness, depth, cost, turn = (a[first] for a in (source, target, witness, depth, cost,
                                                                              turn))
        else:
            source = target = np.zeros(0, int)
            witness, depth, cost = np.zeros((0, APEX.size)), np.zeros(0), np.zeros(0)
            turn = np.zeros(0, dtype=bool)
        return cls(policies, source, target, witness, depth, cost, time.perf_counter() - t0, turn=turn)

    @property
    def size(self) -> int:
        """Number of edges."""
        return int(self.source.size)


@dataclass(frozen=True)
class Order:
    """The total order of instantiated policies (Table 6.2's result), best first.

    Attributes
    ----------
    global_goal : (3,)
        The goal apex ``X_g`` the order was planned for (``APEX``).
    policy : (n,) int
        Ordered policies; every policy the backchain reached, by increasing priority.
    priority : (n,) float
        ``P``: the cost to go from the policy to the global goal.
    goal : (n, 3)
        ``G_s``: the goal point of each instance (``APEX``).
    successor : (n,) int
        The policy each instance prepares (-1 for goal policies, which aim at the goal).
    rank : (size,) int
        Position of every policy in the order; ``size`` (past the end) for those not in it.
    plan_time_s : float
        Time of the ordering [s].
    outer : Order or None
        The outer tier: the order planned over the graph's turn edges too, for a start in no
        domain of this one (moving away from the goal, or too slow for its domains), until
        one holds the state (``run_reactive``); ``None`` when the graph has no turn edge. Its
        chains leave the domains at each turn (a stride to rest and a launch, with no domain
        of their own), so it is asked only where this order holds nothing.
    """

    global_goal: np.ndarray
    policy: np.ndarray
    priority: np.ndarray
    goal: np.ndarray
    successor: np.ndarray
    rank: np.ndarray
    plan_time_s: float
    outer: Order | None = None

    def __len__(self) -> int:
        return int(self.policy.size)

    def ranks(self, members: np.ndarray) -> np.ndarray:
        """Positions in the order of the policies among ``members`` that it holds, first
        first (the reactive executor's candidates, best first)."""
        r = np.unique(self.rank[np.asarray(members, dtype=int)])
        return r[r < self.policy.size]

    def choose(self, members: np.ndarray) -> int:
        """Position in the order of the first policy among ``members`` (-1 if none)."""
        r = self.ranks(members)
        return int(r[0]) if r.size else -1

    @property
    def goal_apex(self) -> Apex:
        """The global goal as an ``Apex``."""
        return Apex.from_array(self.global_goal)


def plan(graph: PreparesGraph, goal) -> Order:
    """Table 6.2, the order-based policy priority planner, for the global goal apex ``goal``
    (an ``Apex`` or ``x, y, vx``), over the graph's edges but its turns; when it has turn
    edges, the order over all of them is its ``outer`` tier. ``ValueError`` naming why when
    the hopper cannot stay at the goal (in no policy's goal set, or in no policy's domain)."""
    t0 = time.perf_counter()
    pol = graph.policies
    goal = as_apex("goal", goal)
    named = dict(zip(APEX.fields, goal.tolist(), strict=True))
    stop_aims = getattr(pol, "stop_aims", None) if is_stop(goal) else None
    if stop_aims is not None:
        # a stop the policies reach in two strides (StoppingPolicySet): the goal policies are
        # those that end the stride before it, each aimed at its own pre-stop apex
        hits, points = stop_aims(goal)
        aim = {int(j): p for j, p in zip(hits, points, strict=True)}
        if hits.size == 0:
            raise ValueError(f"goal {named} is a stop no policy can make: no policy's stride ends "
                             f"where one more stance comes to rest there")
        rank0 = dict.fromkeys(aim, 0.0)
    else:
        # FindGoalPolicies: every policy whose feasible goal set holds the goal (or, with a
        # goal region, a point of it: aimed at that point)
        hits = pol.goal_policies(goal)
        aim = {int(j): goal for j in hits}
        rank0 = dict.fromkeys(aim, 0.0)
    if pol.settings.goal_region > 0 and stop_aims is None:
        for j, point, d in zip(*_region_policies(pol, goal), strict=True):
            if int(j) not in aim:
                aim[int(j)] = point
                rank0[int(j)] = _REGION_PRIORITY * d
        hits = np.array(sorted(aim), dtype=int)
    if hits.size == 0:
        raise ValueError(f"goal {named} is in no policy's feasible goal set: no policy's "
                         f"stride ends there")
    # and the hopper must be able to stay: some policy can act from the goal, coming down on
    # a foothold clear of walls (at a stop, the hop in place the last stance was confirmed
    # to end at)
    if stop_aims is None and pol.domain(goal[None, :], depth=False).policy.size == 0:
        raise ValueError(f"goal {named} is in no policy's domain: from there the hopper comes "
                         f"down on no foothold (over a hole, past the terrain's ends or into a "
                         f"wall), so it cannot stay there")
    cost = graph.cost + pol.settings.cost_away * _away(pol, graph, goal)
    first = _backchain(graph, np.where(graph.turn, np.inf, cost), hits, rank0, aim, goal, t0)
    if not graph.turn.any():
        return first
    outer = _backchain(graph, cost, hits, rank0, aim, goal, time.perf_counter())
    return dataclasses.replace(first, outer=outer, plan_time_s=time.perf_counter() - t0)


def _backchain(graph: PreparesGraph, cost: np.ndarray, hits: np.ndarray, rank0: dict, aim: dict,
               goal: np.ndarray, t0: float) -> Order:
    """Table 6.2's backchain from the goal policies ``hits`` (each at its priority ``rank0``
    and aimed at ``aim``) over the edges of finite ``cost``."""
    n = graph.policies.size
    prio = np.full(n, np.inf)
    succ = np.full(n, -1)
    edge = np.full(n, -1)
    prio[hits] = [rank0[int(j)] for j in hits]
    # incoming edges of every policy, for backchaining
    order = np.argsort(graph.target, kind="stable")
    starts = np.searchsorted(graph.target[order], np.arange(n + 1))
    heap = [(float(prio[j]), int(j)) for j in hits]
    heapq.heapify(heap)
    done = np.zeros(n, dtype=bool)
    while heap:
        p_i, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        es = order[starts[i]:starts[i + 1]]
        if es.size == 0:
            continue
        es = es[np.isfinite(cost[es])]
        js = graph.source[es]
        c = cost[es] + p_i
        better = c < prio[js]
        for e, j, cj in zip(es[better], js[better], c[better], strict=True):
            if cj < prio[j]:
                prio[j], succ[j], edge[j] = cj, i, e
                heapq.heappush(heap, (float(cj), int(j)))
    reached = np.flatnonzero(np.isfinite(prio))
    ranked = reached[np.lexsort((reached, prio[reached]))]
    own = np.array([aim.get(int(j), goal) for j in ranked]).reshape(-1, APEX.size)
    goals = np.where((edge[ranked] >= 0)[:, None], graph.witness[np.maximum(edge[ranked], 0)], own)
    rank = np.full(n, len(ranked))
    rank[ranked] = np.arange(len(ranked))
    return Order(goal, ranked, prio[ranked], goals, succ[ranked], rank,
                 time.perf_counter() - t0)


#: a goal region's policy's priority per unit of its aim's distance from the goal (in
#: tolerances, the largest over the axes): after the policies that aim at the goal itself, and
#: far below a stride's cost
_REGION_PRIORITY = 0.01
#: points of the goal region per axis tried against the goal sets
_REGION_POINTS = 5
#: how far [m] from the goal a cell's policies are tried for the goal region: a stride's reach
_REGION_REACH = 2.5


def _region_policies(pol: PolicySet, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The policies whose goal sets hold a point of the goal region (``settings.goal_region``
    of the tolerance about ``goal``, a grid of ``_REGION_POINTS`` per axis), each with the
    point nearest the goal (in tolerances, the largest over the axes) and that distance."""
    st = pol.settings
    tol = np.asarray(st.tolerance) * st.goal_region
    axes = [g + t * np.linspace(-1.0, 1.0, _REGION_POINTS) for g, t in zip(goal, tol, strict=True)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, APEX.size)
    dist = np.max(np.abs(pts - goal) / np.asarray(st.tolerance), axis=1)
    near = [c.index for c in pol.cells if abs(0.5 * (c.x0 + c.x1) - goal[APEX.x]) <= _REGION_REACH]
    cand = np.concatenate([pol.policies_of(c) for c in near]) if near else np.zeros(0, int)
    if cand.size == 0:
        return cand, np.zeros((0, APEX.size)), np.zeros(0)
    hit = pol.in_goal(np.repeat(pts, cand.size, axis=0), np.tile(cand, len(pts))).reshape(len(pts), cand.size)
    d = np.where(hit, dist[:, None], np.inf)
    best = d.argmin(axis=0)
    ok = np.isfinite(d[best, np.arange(cand.size)])
    return cand[ok], pts[best[ok]], d[best[ok], np.arange(cand.size)[ok]]


def _away(pol: PolicySet, graph: PreparesGraph, goal: np.ndarray) -> np.ndarray:
    """How far [m] each edge's hop moves away from the goal: from the cell its source lands
    on to the cell its target lands on, against the direction of the goal (0 for a hop
    towards it, or from a cell the goal is over)."""
    mid = np.array([0.5 * (c.x0 + c.x1) for c in pol.cells])[pol.cell_of]
    a, b = mid[graph.source], mid[graph.target]
    side = np.where(np.abs(goal[APEX.x] - a) > pol.settings.tolerance[0],
                    np.sign(goal[APEX.x] - a), 0.0)
    return np.maximum(0.0, -(b - a) * side)


def shortest_strides(graph: PreparesGraph, order: Order) -> np.ndarray:
    """``(size,)``: the fewest strides from each policy to the global goal along the prepares
    graph's edges but its turns (1 for a goal policy, which steps to the goal; -1 where there
    is no path), by breadth-first search back from the goal policies of ``order``."""
    n = graph.policies.size
    out = np.full(n, -1)
    goal = order.policy[order.successor < 0]
    out[goal] = 1
    steps = np.flatnonzero(~graph.turn)
    by_target = steps[np.argsort(graph.target[steps], kind="stable")]
    starts = np.searchsorted(graph.target[by_target], np.arange(n + 1))
    frontier, level = goal, 1
    while frontier.size:
        level += 1
        es = np.concatenate([by_target[starts[i]:starts[i + 1]] for i in frontier])
        src = np.unique(graph.source[es]) if es.size else es
        frontier = src[out[src] < 0]
        out[frontier] = level
    return out
