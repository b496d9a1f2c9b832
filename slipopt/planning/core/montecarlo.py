"""Monte-Carlo robustness of a plan (section 6.2.2, measured), for any hopper: start states
drawn two ways (``sample_starts``: uniformly from the global domain; ``sample_box``: uniformly
over a box of positions, heights and speeds, keeping those some ordered policy can act from),
reactive and open-loop runs to one goal, success rates with Wilson intervals, strides beside
the prepares graph's shortest path, and detours."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from ...layouts import APEX
from ...terrain import Terrain
from .executor import Disturbance, Run, run_open_loop, run_reactive
from .graph import Order, PreparesGraph, shortest_strides
from .protocols import BoundedPolicySet, ModelledPolicySet, PolicySet, World

__all__ = ["sample_starts", "sample_box", "BoxSample", "wilson", "Tally", "run_many",
           "detours", "Detours"]

#: rounds of ``4 n`` draws the samplers make at most
_MAX_ROUNDS = 1000


def _ordered_domain(order: Order, policies: PolicySet, X: np.ndarray,
                    world: World | None) -> np.ndarray:
    """Which states some ordered policy's domain holds (and, with ``world``, are free)."""
    ordered = np.zeros(policies.size, dtype=bool)
    ordered[order.policy] = True
    m = policies.domain(X, depth=False)
    inside = np.zeros(len(X), dtype=bool)
    inside[m.point[ordered[m.policy]]] = True
    if world is not None and inside.any():
        inside[inside] = world.free(X[inside])
    return inside


def _draw(order, policies, n, rng, box, world):
    """Rejection sampling of ``n`` states from ``box`` (``x``, ``y``, ``vx`` ranges) inside
    the ordered domains: the states and how many were drawn."""
    if n < 1:
        raise ValueError(f"number of starts must be at least 1, got {n}")
    out: list[np.ndarray] = []
    drawn = 0
    for _ in range(_MAX_ROUNDS):
        if sum(len(o) for o in out) >= n:
            break
        X = APEX.stack(x=rng.uniform(*box[0], 4 * n), y=rng.uniform(*box[1], 4 * n),
                       vx=rng.uniform(*box[2], 4 * n))
        inside = _ordered_domain(order, policies, X, world)
        # count the draws up to the n-th kept one, so that drawn / kept is the true rate
        need = n - sum(len(o) for o in out)
        keep = np.flatnonzero(inside)[:need]
        drawn += (int(keep[-1]) + 1 if keep.size == need else len(X))
        out.append(X[keep])
    got = sum(len(o) for o in out)
    if got < n:
        raise ValueError(f"drew {got} of {n} starts in {_MAX_ROUNDS} rounds: the ordered "
                         "policies' domains are too small a part of the box")
    return np.concatenate(out), drawn


def _y_range(policies: BoundedPolicySet, x: tuple[float, float] | None = None) -> tuple[float, float]:
    box = policies.state_box()
    hs = [c.height for c in policies.cells
          if x is None or (c.x1 > x[0] and c.x0 < x[1])] or [c.height for c in policies.cells]
    return min(hs) + box.height[0], max(hs) + box.height[1]


def sample_starts(order: Order, policies: BoundedPolicySet, n: int, seed: int,
                  world: World | None = None) -> np.ndarray:
    """``n`` apex states drawn uniformly from the global domain ``D_g``, the union of the
    domains of the ordered policies (Fig. 6.4), by rejection from its bounding box
    (``PolicySet.state_box`` over the cells); with ``world``, only states the hopper can be
    at over its (actual) ground. Where ``D_g`` is too small a part of that box to give ``n``
    states in the rounds allowed (a goal near the ground's start, whose few ordered policies
    lie on its first cells, their apexes mostly before the first), from the box of the ordered
    policies' domains (``state_box(order.policy)``), which holds ``D_g`` whole: uniform over
    it. Seeded: the same seed, the same states."""
    box = policies.state_box()
    try:
        starts, _ = _draw(order, policies, n, np.random.default_rng(seed),
                          (box.x, _y_range(policies), box.vx), world)
    except ValueError:
        if n < 1:
            raise
        tight = policies.state_box(order.policy)
        starts, _ = _draw(order, policies, n, np.random.default_rng(seed),
                          (tight.x, _y_range(policies), tight.vx), world)
    return starts


@dataclass(frozen=True)
class BoxSample:
    """``starts (n, 3)`` kept out of ``drawn`` uniform draws from ``box`` (``x``, ``y``,
    ``vx`` ranges [m, m, m/s]); ``dropped = drawn - n``: out of every ordered domain or
    inside the ground."""

    starts: np.ndarray
    drawn: int
    box: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]

    @property
    def dropped(self) -> int:
        return self.drawn - len(self.starts)


def sample_box(order: Order, policies: BoundedPolicySet, n: int, seed: int,
               x: tuple[float, float] = (0.0, 4.0), y: tuple[float, float] | None = None,
               vx: tuple[float, float] | None = None, world: World | None = None) -> BoxSample:
    """``n`` apex states drawn uniformly over the box ``x`` x ``y`` x ``vx`` (default ``y``:
    the policies' apex heights over the cells in ``x``; ``vx``: their speeds), keeping those
    some ordered policy's domain holds (and, with ``world``, that the hopper can be at)."""
    box = policies.state_box()
    xr = _range("x", x)
    lims = (xr, _range("y", y) if y is not None else _y_range(policies, xr),
            _range("vx", vx) if vx is not None else box.vx)
    starts, drawn = _draw(order, policies, n, np.random.default_rng(seed), lims, world)
    return BoxSample(starts, drawn, lims)


def _range(name: str, r: tuple[float, float]) -> tuple[float, float]:
    lo, hi = (float(v) for v in r)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"box {name} must be a finite range low < high, got {(lo, hi)}")
    return lo, hi


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for ``z = 1.96``)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


@dataclass(frozen=True)
class Detours:
    """What a run did that a direct one would not, counting the hops the policies chose (from
    the first foothold on; where the start's own fall lands is not a choice), at the
    resolution of the ground's cells: ``back`` hops that landed on a cell behind the furthest
    cell reached towards the goal, back over ground already left, while the goal lay beyond
    that cell (a start moving away from the goal may brake first: its hops before the first
    one towards the goal are not counted); of those, ``forced`` ones, where every ordered
    policy whose domain held the apex aimed its goal point away from the goal (a run-up:
    nothing in the order went on); and ``holes`` crossed more than once (each counted once
    per extra crossing)."""

    back: int
    forced: int
    holes: int

    @property
    def any(self) -> bool:
        """A detour the order could have avoided."""
        return bool(self.back - self.forced or self.holes)


def detours(run: Run, order: Order, policies: PolicySet, terrain: Terrain) -> Detours:
    """The ``Detours`` of ``run`` towards ``order``'s goal over ``policies``' cells; holes are
    the ``terrain``'s merged non-foothold segments."""
    cells = policies.cells
    goal_x = float(order.global_goal[APEX.x])
    feet = np.asarray(run.footholds, dtype=float)
    x0 = np.array([c.x0 for c in cells])
    x1 = np.array([c.x1 for c in cells])
    cell = np.clip(np.searchsorted(x0, feet, side="right") - 1, 0, len(cells) - 1)
    first, *_ = run.apexes
    vx0, s0 = float(first[APEX.vx]), float(first[APEX.x])
    moved = not vx0 * (goal_x - s0) < 0
    back = forced = 0
    if feet.size:
        furthest = int(cell[0])
        for i, (a, b) in enumerate(pairwise(cell)):
            ahead = 1 if goal_x >= x1[furthest] else (-1 if goal_x < x0[furthest] else 0)
            if moved and ahead and (b - furthest) * ahead < 0:
                back += 1
                # the hop from foothold i was chosen at apex i: what else did the order hold?
                members = policies.domain(run.apexes[i][None, :], depth=False).policy
                aims = order.goal[order.ranks(members)][:, APEX.x] - feet[i]
                forced += bool(aims.size) and bool(np.all(aims * ahead < 0))
            if ahead and (b - a) * ahead > 0:
                moved = True
            if ahead and (b - furthest) * ahead > 0:
                furthest = int(b)
    holes = [(s.x0, s.x1) for s in terrain.merged().segments if not s.foothold]
    crossed = [0] * len(holes)
    for a, b in pairwise(feet):
        lo, hi = min(a, b), max(a, b)
        for j, (h0, h1) in enumerate(holes):
            if lo < h0 and h1 < hi:
                crossed[j] += 1
    return Detours(back, forced, sum(max(0, c - 1) for c in crossed))


@dataclass(frozen=True)
class Tally:
    """Outcomes of many runs: counts by ``status/reason``, successes, decision times [s];
    per run ``reached_mask``, ``strides`` and the prepares graph's ``shortest`` strides from
    the start's policy (-1 where no policy acted); runs with avoidable ``detours``, runs with
    forced ones (``run_ups``, ``Detours.forced``); ``fallbacks``; ``errors`` ``(k, 3)``, every
    stride's ``Run.prediction_errors``; ``recoveries`` (recovery strides, ``Run.recoveries``)
    and ``recovered`` (runs that reached the goal after at least one); ``outer``: the runs
    that began in the order's outer tier (``Run.outer``)."""

    n: int
    reached: int
    outcomes: dict
    decision_times: list
    reached_mask: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    strides: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    shortest: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    detours: int = 0
    run_ups: int = 0
    fallbacks: int = 0
    errors: np.ndarray = field(default_factory=lambda: np.zeros((0, APEX.size)))
    recoveries: int = 0
    recovered: int = 0
    outer: int = 0

    @property
    def rate(self) -> float:
        return self.reached / self.n if self.n else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.reached, self.n)

    def subset(self, mask: np.ndarray) -> tuple[int, int]:
        """``(reached, n)`` over the runs of ``mask``."""
        return int(self.reached_mask[mask].sum()), int(mask.sum())

    def mean_strides(self) -> tuple[float, float]:
        """Mean strides of the runs that reached the goal, and mean shortest path of the
        prepares graph from their starts' policies."""
        ok = self.reached_mask & (self.shortest >= 0)
        if not ok.any():
            return (math.nan, math.nan)
        return float(self.strides[ok].mean()), float(self.shortest[ok].mean())


def run_many(order: Order, policies: ModelledPolicySet, world: World, starts: np.ndarray,
             mode: str = "reactive", disturbance: Disturbance = Disturbance(),
             progress: bool = False, failures: list | None = None,
             graph: PreparesGraph | None = None, recover: bool = True, learn: bool = True) -> Tally:
    """Run every start in ``world`` (``mode``: ``reactive`` or ``open_loop``) and tally; with
    ``graph``, also each run's shortest path in it from the start's policy; ``recover``: the
    reactive runs take the policy set's recovery step and ``learn`` the ground (``run_reactive``)."""
    if mode not in ("reactive", "open_loop"):
        raise ValueError(f"mode must be 'reactive' or 'open_loop', got {mode!r}")
    outcomes: dict[str, int] = {}
    times: list[float] = []
    hops = shortest_strides(graph, order) if graph is not None else None
    index = {name: i for i, name in enumerate(policies.names)}
    reached = np.zeros(len(starts), dtype=bool)
    strides = np.zeros(len(starts), dtype=int)
    shortest = np.full(len(starts), -1)
    n_detours = n_forced = n_falls = n_recs = recovered = n_outer = 0
    errors: list[np.ndarray] = []
    it: Iterable[np.ndarray] = starts
    if progress:
        from tqdm import tqdm

        it = tqdm(starts, desc=mode, leave=False)
    for i, s in enumerate(it):
        if mode == "reactive":
            r: Run = run_reactive(order, policies, world, s, disturbance, recover=recover, learn=learn)
        else:
            r = run_open_loop(order, policies, world, s)
        key = f"{r.status}/{r.reason}"
        outcomes[key] = outcomes.get(key, 0) + 1
        times += r.decision_times
        reached[i] = r.status == "reached"
        strides[i] = r.steps - r.held  # to the goal: a stop's hold is not on the way
        n_falls += len(r.fallbacks)
        n_recs += len(r.recoveries)
        recovered += bool(r.recoveries) and reached[i]
        n_outer += bool(r.outer)
        errors.append(r.prediction_errors)
        if hops is not None and r.policies and r.policies[0] in index:
            shortest[i] = hops[index[r.policies[0]]]
        if reached[i]:
            d = detours(r, order, policies, world.terrain)
            n_detours += d.any
            n_forced += bool(d.forced)
        if failures is not None and r.status != "reached":
            failures.append((i, r))
    return Tally(len(starts), int(reached.sum()), outcomes, times, reached, strides, shortest,
                 n_detours, n_forced, n_falls, np.vstack(errors) if errors else np.zeros((0, APEX.size)),
                 n_recs, int(recovered), n_outer)
