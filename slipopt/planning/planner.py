"""The planner as one object, built once per terrain and hopper and called per goal and per
run::

    planner = Planner("rough_sensed", hopper="ball")   # policies and prepares graph (once)
    order = planner.order(Apex(10.6, 1.7, 0.0))         # Table 6.2 for this goal
    run = planner.run(order, Apex(0.2, 2.2, 0.0), actual="rough", wind=0.02)

``planner.run`` is the reactive executor; ``open_loop=True`` replays the plan instead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from ..layouts import CONTROL
from ..plants.base import Plant
from ..quantities import Apex, Params
from ..runner import check_workers
from ..terrain import Terrain
from .core.executor import HOLD, Disturbance, Run, run_open_loop, run_reactive
from .core.graph import Order, PreparesGraph, plan
from .core.plant_world import PlantWorld
from .core.protocols import FullPolicySet, World, as_apex
from .hoppers import hopper as find_hopper

__all__ = ["Planner", "check_goal"]


def check_goal(terrain: Terrain, goal: Apex | tuple[float, float, float], hopper: str | None = None,
               families: object = None, params: Params | None = None) -> Apex:
    """``goal`` as an ``Apex`` if the ground can hold it and the ``hopper``'s ``families`` may
    end a stride there: ``ValueError`` naming why when it is past the terrain's ends, over a
    hole, inside the solid ground, or (``Hopper.check_goal``) at a speed or height no policy
    of the families reaches. Cheap: made before any policy is built (whether a policy's goal
    set holds it is the planner's ``order``)."""
    g = Apex.from_array(as_apex("goal", goal))
    _check_ground(terrain, g)
    chosen = find_hopper(hopper) if hopper is not None else None
    if chosen is not None and chosen.check_goal is not None:
        chosen.check_goal(terrain, families, params or Params(), g)
    return g


def _check_ground(terrain: Terrain, g: Apex) -> None:
    i = terrain.segment_index(g.x)
    where = f"goal (x = {g.x:g}, y = {g.y:g})"
    if i is None or not math.isfinite(terrain.segments[i].height):
        raise ValueError(f"{where} is past the terrain's ends: there is no ground to stay on")
    seg = terrain.segments[i]
    if not seg.foothold:
        raise ValueError(f"{where} is over a hole ([{seg.x0:g}, {seg.x1:g}) m): the hopper cannot stay there")
    if not g.y > seg.height:
        raise ValueError(f"{where} is inside the solid ground (its top there is at y = {seg.height:g})")


class Planner:
    """A hopper's policies on the planner's terrain (``terrain``: the sensed one when it
    differs from the ground) and their prepares graph. ``hopper`` names the hopper
    (``planning.hoppers``); ``families`` its planning file (default: the hopper's own);
    ``scheduler`` a Dask address where a numerical build runs (the SLIP's); ``report`` is
    told each stage of the build as it starts (``slipopt plan`` on a terminal); ``turns``: the
    prepares graph also has the hopper's turn edges (``PreparesGraph.build``; the SLIP's), so
    that each order has an outer tier through them (``Order.outer``) for the states in none
    of its domains; false: no outer tier (the ablation); ``workers`` the local processes a
    numerical build runs in (``slipopt plan``: one per core; in a script, with its building
    code under ``if __name__ == "__main__":``, since each process imports the script again)."""

    def __init__(self, terrain: Terrain | str, families: object = None,
                 params: Params | None = None, hopper: str = "ball",
                 scheduler: str | None = None, report: Callable[[str], None] | None = None,
                 turns: bool = True, workers: int = 1) -> None:
        say = report or (lambda _: None)
        self.hopper = find_hopper(hopper)
        self.terrain = Terrain.load(terrain)
        self.params = params or Params()
        self.families = families
        t0 = time.perf_counter()
        say(f"building the {self.hopper.name} hopper's policies")
        check_workers(workers)
        self.policies: FullPolicySet = self.hopper.policies(self.terrain, families, self.params,
                                                        scheduler, workers)
        kept = " (from the disk cache)" if getattr(self.policies, "cached", False) else ""
        say(f"{self.policies.size} policies in {time.perf_counter() - t0:.1f} s{kept}; "
            f"their prepares graph")
        self.graph = PreparesGraph.build(self.policies, cache=True, turns=turns)
        kept = " (from the disk cache)" if self.graph.cached else ""
        say(f"{self.graph.size} edges in {self.graph.build_time_s:.1f} s{kept}")

    def order(self, goal: Apex | tuple[float, float, float]) -> Order:
        """The total order of instantiated policies for the global goal apex (Table 6.2);
        ``ValueError`` naming why for a goal the hopper cannot stay at (``check_goal``, then
        the policies' goal sets and domains)."""
        check_goal(self.terrain, goal, self.hopper.name, self.families, self.params)
        return plan(self.graph, goal)

    def world(self, actual: Terrain | str | None = None, wind: float = 0.0) -> World:
        """The true motion over ``actual`` ground (default: the planner's own) in ``wind``."""
        ground = self.terrain if actual is None else Terrain.load(actual)
        return self.hopper.world(ground, self.params, wind)

    def run(self, order: Order, start: Apex | tuple[float, float, float],
            actual: Terrain | str | None = None, wind: float = 0.0, open_loop: bool = False,
            noise: float = 0.0, seed: int = 0, plant: Plant | None = None, hold: int = HOLD) -> Run:
        """One run from the apex ``start`` over ``actual`` ground in ``wind`` [N]: reactive
        (with apex measurement ``noise`` drawn from ``seed``) or the open-loop replay.
        ``plant``: the strides flown by a ``slipopt.plants`` plant over its own ground (the
        MuJoCo hopper) instead of the hopper's world; for hoppers with the SLIP's controls,
        without ``actual`` or ``wind`` (the plant has its own). ``hold``: the strides a stop goal
        (speed 0) is held after it is reached (``run_reactive``)."""
        if plant is not None:
            if actual is not None or wind:
                raise ValueError("a plant flies over its own ground without the planner's wind: "
                                 "give its terrain to the plant, not actual or wind")
            if self.policies.control_layout.fields != CONTROL.fields:
                raise ValueError(f"a plant flies the SLIP's controls; the {self.hopper.name} hopper's are "
                                 f"{', '.join(self.policies.control_layout.fields)}")
            world: World = PlantWorld(plant)
        else:
            world = self.world(actual, wind)
        if open_loop:
            return run_open_loop(order, self.policies, world, start, hopper=self.hopper.name, hold=hold)
        return run_reactive(order, self.policies, world, start,
                            Disturbance(wind=wind, noise=noise, seed=seed),
                            hopper=self.hopper.name, hold=hold)
