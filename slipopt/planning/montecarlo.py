"""Monte-Carlo robustness of a plan (section 6.2.2, measured): start states drawn from the
global domain, reactive and open-loop runs to one goal, success rates with intervals."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..layouts import APEX
from .executor import BallWorld, Disturbance, Run, run_open_loop, run_reactive
from .graph import Order
from .policies import BallPolicies, PolicySet

__all__ = ["sample_starts", "wilson", "Tally", "run_many"]


#: rounds of ``4 n`` draws ``sample_starts`` makes at most
_MAX_ROUNDS = 1000


def sample_starts(order: Order, policies: BallPolicies, n: int, seed: int,
                  world: BallWorld | None = None) -> np.ndarray:
    """``n`` apex states drawn uniformly from the global domain ``D_g``, the union of the
    domains of the ordered policies (Fig. 6.4), by rejection from its bounding box of
    positions over the cells, heights over the levels and speeds over the kinds; with
    ``world``, only states above its (actual) ground. Seeded: the same seed, the same states.
    """
    if n < 1:
        raise ValueError(f"number of starts must be at least 1, got {n}")
    rng = np.random.default_rng(seed)
    fam, pr = policies.families, policies.params
    x_lo, x_hi = policies.cell_x0.min(), policies.cell_x1.max()
    y_lo = policies.cell_h.min() + pr.l0 + fam.height_range[0]
    y_hi = policies.cell_h.max() + pr.l0 + fam.height_range[1]
    v = np.array([k.v_in for k in fam.kinds])
    v_lo, v_hi = v[:, 0].min(), v[:, 1].max()
    ordered = np.zeros(policies.size, dtype=bool)
    ordered[order.policy] = True
    out: list[np.ndarray] = []
    for _ in range(_MAX_ROUNDS):
        if sum(len(o) for o in out) >= n:
            break
        X = APEX.stack(x=rng.uniform(x_lo, x_hi, 4 * n), y=rng.uniform(y_lo, y_hi, 4 * n),
                       vx=rng.uniform(v_lo, v_hi, 4 * n))
        m = policies.domain(X)
        inside = np.zeros(len(X), dtype=bool)
        inside[m.point[ordered[m.policy]]] = True
        if world is not None:
            c = APEX.columns(X)
            inside &= np.array([not world.virtual.is_solid(x, y) for x, y in zip(c["x"], c["y"], strict=True)])
        out.append(X[inside])
    if sum(len(o) for o in out) < n:
        raise ValueError(f"drew {sum(len(o) for o in out)} of {n} starts in {_MAX_ROUNDS} rounds: "
                         "the ordered policies' domains are too small a part of their box")
    return np.concatenate(out)[:n]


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
class Tally:
    """Outcomes of many runs: counts by ``status/reason``, successes, and decision times [s]."""

    n: int
    reached: int
    outcomes: dict
    decision_times: list

    @property
    def rate(self) -> float:
        return self.reached / self.n if self.n else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.reached, self.n)


def run_many(order: Order, policies: PolicySet, world: BallWorld, starts: np.ndarray,
             mode: str = "reactive", disturbance: Disturbance = Disturbance(),
             progress: bool = False, failures: list | None = None) -> Tally:
    """Run every start in ``world`` (``mode``: ``reactive`` or ``open_loop``) and tally."""
    if mode not in ("reactive", "open_loop"):
        raise ValueError(f"mode must be 'reactive' or 'open_loop', got {mode!r}")
    outcomes: dict[str, int] = {}
    times: list[float] = []
    reached = 0
    it: Iterable[np.ndarray] = starts
    if progress:
        from tqdm import tqdm

        it = tqdm(starts, desc=mode, leave=False)
    for i, s in enumerate(it):
        if mode == "reactive":
            r: Run = run_reactive(order, policies, world, s, disturbance)
        else:
            r = run_open_loop(order, policies, world, s)
        key = f"{r.status}/{r.reason}"
        outcomes[key] = outcomes.get(key, 0) + 1
        times += r.decision_times
        reached += r.status == "reached"
        if failures is not None and r.status != "reached":
            failures.append((i, r))
    return Tally(len(starts), reached, outcomes, times)
