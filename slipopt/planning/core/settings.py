"""The planner's own settings, whatever the hopper: the cost of Table 6.2's ``CostFunction``
(``[cost]``), what counts as one unit of depth inside a domain (``[depth]``) and when a run
has reached its goal (``[run]``). They sit in a hopper's planning file
(``problems/planning/*.toml``) beside the hopper's own family data, which the hopper reads.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, TypeVar

from ...quantities import check_fields, check_finite, check_positive, read_toml

_T = TypeVar("_T")

__all__ = ["DepthScale", "PlannerSettings", "PLANNER_TABLES", "load_planning"]

#: the tables of a planning file that are the planner's, not the hopper's
PLANNER_TABLES = ("cost", "depth", "run")


class DepthScale(NamedTuple):
    """The distances [m, m, m/s, m] that count as one unit of depth (``[depth]``): along the
    ground, in apex height, in apex speed, and of clearance."""

    x: float
    height: float
    speed: float
    clearance: float


def _non_negative(what: str, v: object) -> float:
    x = check_finite(what, v)
    if x < 0:
        raise ValueError(f"{what} must be at least 0, got {x}")
    return x


@dataclass(frozen=True)
class PlannerSettings:
    """``cost_step``: each stride's cost; ``cost_depth``: the weight on ``1 - depth`` of a goal
    point in the next domain; ``min_depth``: goal points less deep are not planned for;
    ``cost_away``: the cost per metre a hop moves away from the goal (goal-dependent, added
    when the order is made); ``depth_scale``: ``DepthScale``; ``tolerance``: a run has reached its goal at an apex
    within ``[x, y, vx]`` of it [m, m, m/s]; ``max_steps``: a run stops after that many
    strides; ``goal_region``: the goal policies are also those whose goal set holds a point
    within this fraction of the ``tolerance`` of the goal, aimed at that point (0: the goal
    point alone), for a hopper whose goal sets are too thin to hold a given point often."""

    cost_step: float = 1.0
    cost_depth: float = 2.0
    min_depth: float = 0.0
    cost_away: float = 0.0
    depth_scale: DepthScale = DepthScale(0.05, 0.1, 0.25, 0.1)
    tolerance: tuple[float, float, float] = (0.05, 0.05, 0.05)
    max_steps: int = 200
    goal_region: float = 0.0

    @classmethod
    def from_dict(cls, d: dict) -> PlannerSettings:
        """From a planning file's ``[cost]``, ``[depth]`` and ``[run]`` tables (the other
        tables are the hopper's)."""
        base = cls()
        cost = check_fields("cost", d.get("cost", {}), ("step", "depth", "min_depth", "away"))
        scale = check_fields("depth", d.get("depth", {}), DepthScale._fields)
        run = check_fields("run", d.get("run", {}), ("tolerance", "max_steps", "goal_region"))
        tol = tuple(check_positive("run tolerance", t) for t in run.get("tolerance", base.tolerance))
        if len(tol) != 3:
            raise ValueError(f"run tolerance must be [x, y, vx], got {run['tolerance']!r}")
        region = check_finite("run goal_region", run.get("goal_region", base.goal_region))
        if not 0 <= region < 1:
            raise ValueError(f"run goal_region must be in [0, 1): a fraction of the tolerance, got {region}")
        steps = run.get("max_steps", base.max_steps)
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
            raise ValueError(f"run max_steps must be a whole number of at least 1, got {steps!r}")
        return cls(
            cost_step=check_positive("cost step", cost.get("step", base.cost_step)),
            cost_depth=check_finite("cost depth", cost.get("depth", base.cost_depth)),
            min_depth=check_finite("cost min_depth", cost.get("min_depth", base.min_depth)),
            cost_away=_non_negative("cost away", cost.get("away", base.cost_away)),
            depth_scale=DepthScale(*(check_positive(f"depth {k}", scale.get(k, v))
                                     for k, v in base.depth_scale._asdict().items())),
            tolerance=(tol[0], tol[1], tol[2]), max_steps=steps, goal_region=region)


def load_planning(spec: str | os.PathLike[str], from_dict: Callable[[dict], _T]) -> _T:
    """A hopper's planning file (a path, or the name of a shipped one in ``problems/planning/``)
    read by its ``from_dict``; ``ValueError`` naming the file and what is wrong in it."""
    from ...resources import resolve

    path = resolve("planning", spec)
    d = read_toml(path, "planning")
    try:
        return from_dict(d)
    except (ValueError, TypeError, KeyError) as e:
        raise ValueError(f"planning file {str(path)!r}: {e}") from None
