"""The planner as one object, built once per terrain and called per goal and per run::

    planner = Planner("rough_sensed")            # policies and prepares graph (once)
    order = planner.order((10.6, 1.7, 0.0))      # Table 6.2 for this goal
    run = planner.run(order, (0.2, 2.2, 0.0), actual="rough", wind=0.02)

``planner.run`` is the reactive executor; ``open_loop=True`` replays the plan instead.
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from ..model import Params
from ..terrain import Terrain
from .executor import BallWorld, Disturbance, Run, run_open_loop, run_reactive
from .graph import Order, PreparesGraph, plan
from .policies import BallPolicies, Families

__all__ = ["Planner"]


class Planner:
    """The ball hopper's policies on the planner's terrain (``terrain``: the sensed one when
    it differs from the ground) and their prepares graph."""

    def __init__(self, terrain: Terrain | str, families: Families | str | None = None,
                 params: Params | None = None) -> None:
        fam = families if isinstance(families, Families) else Families.load(families or
                                                                              "ball_hopper")
        self.terrain = Terrain.load(terrain)
        self.params = params or Params()
        self.policies = BallPolicies(self.terrain, fam, self.params)
        self.graph = PreparesGraph.build(self.policies)

    @property
    def families(self) -> Families:
        return self.policies.families

    def order(self, goal: ArrayLike) -> Order:
        """The total order of instantiated policies for the global goal apex (Table 6.2)."""
        return plan(self.graph, goal)

    def world(self, actual: Terrain | str | None = None, wind: float = 0.0) -> BallWorld:
        """The true motion over ``actual`` ground (default: the planner's own) in ``wind``."""
        return BallWorld(self.terrain if actual is None else Terrain.load(actual), self.params, wind)

    def run(self, order: Order, start: ArrayLike, actual: Terrain | str | None = None, wind: float = 0.0,
            open_loop: bool = False, noise: float = 0.0, seed: int = 0) -> Run:
        """One run from the apex ``start`` over ``actual`` ground in ``wind`` [N]: reactive
        (with apex measurement ``noise`` drawn from ``seed``) or the open-loop replay."""
        world = self.world(actual, wind)
        if open_loop:
            return run_open_loop(order, self.policies, world, start)
        return run_reactive(order, self.policies, world, start,
                            Disturbance(wind=wind, noise=noise, seed=seed))
