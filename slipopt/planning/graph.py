"""The prepares graph (Definition 2) and the order-based planner of Table 6.2.

``PreparesGraph.build(policies)`` runs once per terrain: policy ``j`` can prepare policy ``i``
when a goal point of ``j`` lies in the domain of ``i``; every edge keeps its witness, the
candidate goal point (``PolicySet.goal_candidates``) deepest inside the domain of ``i``, and
the cost of instantiating ``j`` with it.

The cost (Table 6.2's ``CostFunction``), documented in ``docs/planning.md``::

    C(j -> i) = cost.step + cost.depth * (1 - depth) + cost.liftoff * risk,
    depth >= cost.min_depth

charges one step for every policy run and penalises goal points near the edge of the next
domain or reached by a risky ascent. ``depth`` in [0, 1] is the least of the witness's
normalised margins inside the domain of ``i`` (``BallPolicies.domain``) and its ascent's
clearance over walls (``climb``); ``risk`` in [0, 1] is how level the lift-off is with a
neighbouring segment it lifts off over (``BallPolicies.goal_candidates``). Each edge keeps
the candidate of least cost. Goal-independent, so it is computed with the graph.

``plan(graph, goal)`` is Table 6.2: the policies whose goal sets hold the global goal get
priority 0 and that goal; backchaining over the edges gives each other policy the priority
``C(j -> i) + P(i)`` of its best successor and that edge's witness as its goal. The FIFO of
Table 6.2 is replaced by a priority queue, which settles each policy once with the same
final priorities (all costs are positive).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass

import numpy as np

from ..layouts import APEX
from .policies import PolicySet

__all__ = ["PreparesGraph", "Order", "plan"]


@dataclass(frozen=True)
class PreparesGraph:
    """Edges ``source -> target`` (``source`` can prepare ``target``), each with its witness
    goal point (``(E, 3)``, ``APEX``), the witness's depth in the target's domain and the
    edge's cost; ``build_time_s`` is how long the build took."""

    policies: PolicySet
    source: np.ndarray
    target: np.ndarray
    witness: np.ndarray
    depth: np.ndarray
    cost: np.ndarray
    build_time_s: float

    @classmethod
    def build(cls, policies: PolicySet) -> PreparesGraph:
        """Try every candidate goal point of every cell's policies against every domain."""
        t0 = time.perf_counter()
        fam = policies.families
        per = policies.per_cell
        src, tgt, wit, dep, cst = [], [], [], [], []
        for cell in range(len(policies.cells)):
            X, goal, climb, risk = policies.goal_candidates(cell)
            useful = np.flatnonzero(goal.any(axis=1))
            if useful.size == 0:
                continue
            X, goal, climb, risk = X[useful], goal[useful], climb[useful], risk[useful]
            m = policies.domain(X)
            # every (candidate, source policy of this cell, target policy) it links
            pair, q = np.nonzero(goal[m.point])
            s = cell * per + q
            t = m.policy[pair]
            d = np.minimum(m.depth[pair], climb[m.point[pair]])
            # a goal this close to an edge is not safe enough to be planned for
            keep = d >= fam.min_depth
            pair, s, t, d = pair[keep], s[keep], t[keep], d[keep]
            c = fam.cost_step + fam.cost_depth * (1.0 - d) + fam.cost_liftoff * risk[m.point[pair]]
            key = s.astype(np.int64) * policies.size + t
            order = np.lexsort((c, key))
            first = order[np.r_[True, key[order][1:] != key[order][:-1]]]
            src.append(s[first])
            tgt.append(t[first])
            wit.append(X[m.point[pair[first]]])
            dep.append(d[first])
            cst.append(c[first])
        if src:
            source, target = np.concatenate(src), np.concatenate(tgt)
            witness, depth = np.concatenate(wit), np.concatenate(dep)
            cost = np.concatenate(cst)
        else:
            source = target = np.zeros(0, int)
            witness, depth, cost = np.zeros((0, APEX.size)), np.zeros(0), np.zeros(0)
        return cls(policies, source, target, witness, depth, cost, time.perf_counter() - t0)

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
    """

    global_goal: np.ndarray
    policy: np.ndarray
    priority: np.ndarray
    goal: np.ndarray
    successor: np.ndarray
    rank: np.ndarray
    plan_time_s: float

    def __len__(self) -> int:
        return int(self.policy.size)

    def choose(self, members: np.ndarray) -> int:
        """Position in the order of the first policy among ``members`` (-1 if none)."""
        if members.size == 0:
            return -1
        r = int(self.rank[members].min())
        return r if r < self.policy.size else -1


def plan(graph: PreparesGraph, goal) -> Order:
    """Table 6.2, the order-based policy priority planner, for the global goal apex ``goal``
    (``x, y, vx``). ``ValueError`` when the goal is in no policy's goal set."""
    t0 = time.perf_counter()
    pol = graph.policies
    goal = np.asarray(goal, dtype=float).reshape(APEX.size)
    if not np.isfinite(goal).all():
        raise ValueError(f"goal must be finite, got {goal.tolist()}")
    n = pol.size
    # FindGoalPolicies: every policy whose feasible goal set holds the goal
    hits = np.flatnonzero(pol.in_goal(np.repeat(goal[None, :], n, axis=0), np.arange(n)))
    if hits.size == 0:
        raise ValueError(f"goal {dict(zip(APEX.fields, goal.tolist(), strict=True))} is in no policy's "
                         f"feasible goal set: no policy can stop there")
    prio = np.full(n, np.inf)
    succ = np.full(n, -1)
    edge = np.full(n, -1)
    prio[hits] = 0.0
    # incoming edges of every policy, for backchaining
    order = np.argsort(graph.target, kind="stable")
    starts = np.searchsorted(graph.target[order], np.arange(n + 1))
    heap = [(0.0, int(j)) for j in hits]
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
        js = graph.source[es]
        c = graph.cost[es] + p_i
        better = c < prio[js]
        for e, j, cj in zip(es[better], js[better], c[better], strict=True):
            if cj < prio[j]:
                prio[j], succ[j], edge[j] = cj, i, e
                heapq.heappush(heap, (float(cj), int(j)))
    reached = np.flatnonzero(np.isfinite(prio))
    ranked = reached[np.lexsort((reached, prio[reached]))]
    goals = np.where((edge[ranked] >= 0)[:, None], graph.witness[np.maximum(edge[ranked], 0)],
                     goal[None, :])
    rank = np.full(n, len(ranked))
    rank[ranked] = np.arange(len(ranked))
    return Order(goal, ranked, prio[ranked], goals, succ[ranked], rank,
                 time.perf_counter() - t0)
