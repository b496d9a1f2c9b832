"""The hoppers the planner knows, by name: how to build a hopper's policy set on a terrain and
its world over the actual ground. ``Planner(terrain, hopper="ball")`` looks them up here; a
new hopper is one entry (its ``PolicySet`` and its ``World``, ``protocols``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..quantities import Apex, Params
from ..terminal import on_terminal
from ..terrain import Terrain
from .core.protocols import FullPolicySet, World

__all__ = ["Hopper", "HOPPERS", "hopper"]


@dataclass(frozen=True)
class Hopper:
    """``policies(terrain, families, params, scheduler, workers)`` builds the policy set
    (``families``: the hopper's families, a file path, a shipped name or ``None`` for its
    default; ``scheduler``: a Dask address for a hopper whose build is numerical, or ``None``;
    ``workers``: the local processes of such a build);
    ``world(terrain, params, wind)`` its true motion."""

    name: str
    policies: Callable[[Terrain, object, Params, str | None, int], FullPolicySet]
    world: Callable[[Terrain, Params, float], World]
    #: its controls are the SLIP's (``CONTROL``): a plant can fly them (``Planner.run(plant=)``)
    slip_controls: bool = False
    #: ``check_goal(terrain, families, params, goal)``: ``ValueError`` naming why when the
    #: hopper's families cannot end a stride at ``goal`` (an ``Apex``), from the families
    #: alone, before any policy is built; None when it has no such check
    check_goal: Callable[[Terrain, object, Params, Apex], None] | None = None


def _ball_policies(terrain: Terrain, families: object, params: Params,
                   scheduler: str | None = None, workers: int = 1) -> FullPolicySet:
    from .ball.policies import BallFamilies, BallPolicies

    fam = families if families is None or isinstance(families, BallFamilies) else str(families)
    return BallPolicies(terrain, fam, params)


def _ball_world(terrain: Terrain, params: Params, wind: float) -> World:
    from .ball.world import BallWorld

    return BallWorld(terrain, params, wind)


def _slip_policies(terrain: Terrain, families: object, params: Params,
                   scheduler: str | None = None, workers: int = 1) -> FullPolicySet:
    from .slip.families import SlipFamilies
    from .slip.policies import SlipPolicies

    fam = families if families is None or isinstance(families, SlipFamilies) else str(families)
    return SlipPolicies(terrain, fam, params, scheduler=scheduler, progress=on_terminal(), workers=workers)


def _slip_goal(terrain: Terrain, families: object, params: Params, goal: Apex) -> None:
    from .core.cells import cells_of
    from .slip.families import SlipFamilies
    from .slip.stop import refusal as stop_refusal

    fam = families if isinstance(families, SlipFamilies) else SlipFamilies.load(str(families or "slip_hopper"))
    # the height above l0 over every cell height of the ground: a stride may end at the goal
    # from a cell before or after it
    heights = np.unique([c.height for c in cells_of(terrain, fam.cell_length)])
    z = goal.y - heights - params.l0
    why = fam.refusal(z, goal.vx) if goal.vx != 0 else stop_refusal(fam, z)
    if why is not None:
        raise ValueError(f"goal (x = {goal.x:g}, y = {goal.y:g}, vx = {goal.vx:g}): {why}")


def _slip_world(terrain: Terrain, params: Params, wind: float) -> World:
    from .slip.world import SlipWorld

    return SlipWorld(terrain, params, wind)


def _ball_on_slip_policies(terrain: Terrain, families: object, params: Params,
                           scheduler: str | None = None, workers: int = 1) -> FullPolicySet:
    from .baselines.ball_on_slip import BallOnSlip

    return BallOnSlip(terrain, families, params)


HOPPERS: dict[str, Hopper] = {
    "ball": Hopper("ball", _ball_policies, _ball_world),
    "slip": Hopper("slip", _slip_policies, _slip_world, slip_controls=True, check_goal=_slip_goal),
    # the 2012 baseline: the ball's plan, flown by the SLIP's deadbeat (ball_on_slip.py)
    "ball-on-slip": Hopper("ball-on-slip", _ball_on_slip_policies, _slip_world, slip_controls=True),
}


def hopper(name: str) -> Hopper:
    """The hopper called ``name``; ``ValueError`` listing the known ones otherwise."""
    try:
        return HOPPERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown hopper {name!r}; known: {sorted(HOPPERS)}") from None
