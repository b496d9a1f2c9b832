"""The planner as one object, built once per terrain and hopper and called per goal and per
run::

    planner = Planner("rough_sensed", hopper="ball")   # policies and prepares graph (once)
    order = planner.order(Apex(10.6, 1.7, 0.0))         # Table 6.2 for this goal
    run = planner.run(order, Apex(0.2, 2.2, 0.0), actual="rough", wind=0.02)

``planner.run`` is the reactive executor; ``open_loop=True`` replays the plan instead.
"""

from __future__ import annotations

from ..model import Apex, Params
from ..terrain import Terrain
from .executor import Disturbance, Run, run_open_loop, run_reactive
from .graph import Order, PreparesGraph, plan
from .hoppers import hopper as find_hopper
from .protocols import PolicySet, World

__all__ = ["Planner"]


class Planner:
    """A hopper's policies on the planner's terrain (``terrain``: the sensed one when it
    differs from the ground) and their prepares graph. ``hopper`` names the hopper
    (``planning.hoppers``); ``families`` its planning file (default: the hopper's own);
    ``scheduler`` a Dask address where a numerical build runs (the SLIP's)."""

    def __init__(self, terrain: Terrain | str, families: object = None,
                 params: Params | None = None, hopper: str = "ball",
                 scheduler: str | None = None) -> None:
        self.hopper = find_hopper(hopper)
        self.terrain = Terrain.load(terrain)
        self.params = params or Params()
        self.policies: PolicySet = self.hopper.policies(self.terrain, families, self.params,
                                                        scheduler)
        self.graph = PreparesGraph.build(self.policies)

    def order(self, goal: Apex | tuple[float, float, float]) -> Order:
        """The total order of instantiated policies for the global goal apex (Table 6.2)."""
        return plan(self.graph, goal)

    def world(self, actual: Terrain | str | None = None, wind: float = 0.0) -> World:
        """The true motion over ``actual`` ground (default: the planner's own) in ``wind``."""
        ground = self.terrain if actual is None else Terrain.load(actual)
        return self.hopper.world(ground, self.params, wind)

    def run(self, order: Order, start: Apex | tuple[float, float, float],
            actual: Terrain | str | None = None, wind: float = 0.0, open_loop: bool = False,
            noise: float = 0.0, seed: int = 0) -> Run:
        """One run from the apex ``start`` over ``actual`` ground in ``wind`` [N]: reactive
        (with apex measurement ``noise`` drawn from ``seed``) or the open-loop replay."""
        world = self.world(actual, wind)
        if open_loop:
            return run_open_loop(order, self.policies, world, start, hopper=self.hopper.name)
        return run_reactive(order, self.policies, world, start,
                            Disturbance(wind=wind, noise=noise, seed=seed),
                            hopper=self.hopper.name)
