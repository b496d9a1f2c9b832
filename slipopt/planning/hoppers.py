"""The hoppers the planner knows, by name: how to build a hopper's policy set on a terrain and
its world over the actual ground. ``Planner(terrain, hopper="ball")`` looks them up here; a
new hopper is one entry (its ``PolicySet`` and its ``World``, ``protocols``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..model import Params
from ..terrain import Terrain
from .protocols import PolicySet, World

__all__ = ["Hopper", "HOPPERS", "hopper"]


@dataclass(frozen=True)
class Hopper:
    """``policies(terrain, families, params)`` builds the policy set (``families``: the
    hopper's families, a file path, a shipped name or ``None`` for its default); ``world(terrain,
    params, wind)`` its true motion."""

    name: str
    policies: Callable[[Terrain, object, Params], PolicySet]
    world: Callable[[Terrain, Params, float], World]


def _ball_policies(terrain: Terrain, families: object, params: Params) -> PolicySet:
    from .ball_policies import BallFamilies, BallPolicies

    fam = families if families is None or isinstance(families, BallFamilies) else str(families)
    return BallPolicies(terrain, fam, params)


def _ball_world(terrain: Terrain, params: Params, wind: float) -> World:
    from .ball_world import BallWorld

    return BallWorld(terrain, params, wind)


HOPPERS: dict[str, Hopper] = {
    "ball": Hopper("ball", _ball_policies, _ball_world),
}


def hopper(name: str) -> Hopper:
    """The hopper called ``name``; ``ValueError`` listing the known ones otherwise."""
    try:
        return HOPPERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown hopper {name!r}; known: {sorted(HOPPERS)}") from None
