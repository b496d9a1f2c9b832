"""What the planning core needs of a hopper: its policy set and its world, as
``typing.Protocol``s, and the small results they return. The prepares graph, the order, the
executors, the Monte-Carlo and the figures use these and nothing else; the ball hopper
(``ball.policies.BallPolicies``, ``ball.world.BallWorld``) is one implementation, the toy
hoppers of ``tests/test_planning_core.py`` are others.

States are apexes ``X (n, 3)`` in the ``APEX`` layout (``x, y, vx`` [m, m, m/s], absolute
heights); controls are rows of the policy set's own ``control_layout`` (any width). Policies
are numbered ``0 .. size - 1``; ``cell_of[p]`` is the cell policy ``p`` lands on, and a cell
may have any number of policies (``policies_of``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from ...layouts import APEX, Layout
from ...quantities import Apex, Params
from ...terrain import Terrain
from .cells import Cell
from .settings import PlannerSettings

__all__ = ["as_apex", "as_start", "is_stop", "Membership", "Candidates", "Controls", "Flight", "Recovery", "LOOKAHEAD",
           "StateBox", "PolicySet", "BoundedPolicySet", "ModelledPolicySet", "RecoveringPolicySet", "LearningPolicySet",
           "StoppingPolicySet", "TurningPolicySet", "FullPolicySet", "World"]


def as_apex(what: str, value: object) -> np.ndarray:
    """An ``Apex`` or three numbers ``x, y, vx`` as an ``APEX`` array, inside ``Apex``'s
    documented ranges: the planning API's edge. ``ValueError`` naming ``what`` otherwise."""
    if isinstance(value, Apex):
        a = value
    else:
        try:
            v = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            v = np.zeros(0)
        if v.size != APEX.size or not np.isfinite(v).all():
            raise ValueError(f"{what} must be an Apex or three finite numbers x, y, vx; got "
                             f"{value!r}")
        try:
            a = Apex.from_array(v)
        except ValueError as e:
            raise ValueError(f"{what}: {str(e).replace('apex.', '')}") from None
    return np.array(a.as_list())


def as_start(apex: object, free: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``apex`` as an ``APEX`` array (``as_apex``), refused with ``ValueError`` when the
    world's ``free`` (``World.free``: at least ``l0`` above the ground) says the hopper cannot
    be there: ``World.check_start`` of the ball and of the SLIP."""
    s = as_apex("start", apex)
    if not free(s[None, :])[0]:
        raise ValueError(f"start {dict(zip(APEX.fields, s.tolist(), strict=True))} is less "
                         f"than l0 above the ground under it")
    return s


def is_stop(goal: np.ndarray) -> bool:
    """Whether the goal apex (``APEX``) is a stop: speed 0, hopping in place there. A run to a
    stop holds it (``run_reactive``'s ``hold``)."""
    return bool(np.asarray(goal, dtype=float).reshape(APEX.size)[APEX.vx] == 0.0)


@dataclass(frozen=True)
class Membership:
    """Which policies' domains hold which states (``PolicySet.domain``): parallel ``(m,)``
    arrays ``point`` (row of ``X``), ``policy`` and ``depth`` (in [0, 1]: how deep inside,
    1 from one ``depth_scale`` unit in; 0 when not asked for)."""

    point: np.ndarray
    policy: np.ndarray
    depth: np.ndarray


@dataclass(frozen=True)
class Candidates:
    """Goal points the prepares graph tries for one cell's policies
    (``PolicySet.goal_candidates``).

    ``points (n, 3)`` (``APEX``); ``policies (k,)``: the cell's policies, the columns of the
    rest; ``mask (n, k)``: point ``i`` is in the feasible goal set of ``policies[j]``;
    ``depth (n, k)`` in [0, 1]: the hopper's own bound on how safe aiming ``policies[j]`` at
    point ``i`` is (the ball's: its ascent's clearance over walls), which caps the point's
    depth in the next domain; ``cost (n, k) >= 0``: the hopper's own extra cost of that
    instance (the ball's: the risk of lifting off over a neighbouring cell).
    """

    points: np.ndarray
    policies: np.ndarray
    mask: np.ndarray
    depth: np.ndarray
    cost: np.ndarray


@dataclass(frozen=True)
class Controls:
    """Deadbeat controls (``PolicySet.control``): ``u (n, width)`` in the policy set's
    ``control_layout``; ``ok (n,)``: the control is valid (in the policy's ``U``, and for a
    numerical solver, solved); ``x_td (n,)``: the planned touchdown [m] (``nan`` if not
    known); ``target (n, 3)`` (``APEX``), for a policy set whose control aims elsewhere than
    the goal point it was given (the receding horizon's first stride of its lookahead): the
    apex each control was solved for (``None``: the goal points)."""

    u: np.ndarray
    ok: np.ndarray
    x_td: np.ndarray
    target: np.ndarray | None = None


#: ``Recovery.policy`` of a lookahead's stride (the global goal's is -1, a stride to rest's -2)
LOOKAHEAD = -3


@dataclass(frozen=True)
class Recovery:
    """A recovery step (``RecoveringPolicySet.recover``) from a state in no ordered domain:
    the control ``u`` (the policy set's layout) whose step, in the policies' own model, ends at
    the global goal (``policy`` -1), at rest (-2: a turn's first stride), at an apex inside
    the domain of the ordered policy ``policy``, or (-3, ``LOOKAHEAD``) the first stride of a
    lookahead towards the goal, with no domain to aim into (the SLIP's last resort), aimed at
    ``target`` (``APEX``); ``x_td`` the planned touchdown [m]."""

    u: np.ndarray
    target: np.ndarray
    policy: int
    x_td: float


@dataclass(frozen=True)
class Flight:
    """One stride of a world from an apex (``World.stride``): ``status`` ``ok`` with the next
    ``apex`` (``APEX``), or ``crashed`` with its ``reason``; the touchdown ``x_td`` and the
    lift-off ``x_lo`` [m] (``nan`` when not reached); ``path`` the body's positions for
    figures ``(n, 2)``."""

    status: str
    reason: str
    x_td: float = math.nan
    y_td: float = math.nan
    x_lo: float = math.nan
    apex: np.ndarray | None = None
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


class StateBox(NamedTuple):
    """Bounds that hold every domain of a policy set (``PolicySet.state_box``): ``x`` [m],
    ``height`` (the apex height above the ground of the cell it lands on) [m] and ``vx``
    [m/s], each ``(low, high)``."""

    x: tuple[float, float]
    height: tuple[float, float]
    vx: tuple[float, float]


class PolicySet(Protocol):
    """A hopper's single-step policies on one terrain (the planner's: the sensed one).

    ``names[p]`` labels policy ``p``; ``settings`` are the planner's (cost, depth scale, run
    tolerance); ``terrain`` and ``params`` are the planner's model of the world.
    """

    size: int
    names: list[str]
    cells: tuple[Cell, ...]
    cell_of: np.ndarray
    settings: PlannerSettings
    terrain: Terrain
    params: Params
    control_layout: Layout

    def policies_of(self, cell: int) -> np.ndarray:
        """The policies of ``cell``, ``(k,)`` int, increasing."""
        ...

    def domain(self, X: np.ndarray, depth: bool = True) -> Membership:
        """Every (state, policy) with the state in the policy's domain (eq. 6.1)."""
        ...

    def in_goal(self, X: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: ``X[i]`` in the feasible goal set (eq. 6.2) of ``policy[i]``."""
        ...

    def goal_policies(self, goal: np.ndarray) -> np.ndarray:
        """``(k,)`` int, increasing: the policies whose feasible goal set holds the global goal
        apex ``goal`` (Table 6.2's FindGoalPolicies; ``in_goal`` of every policy, or a test at
        that one point)."""
        ...

    def goal_candidates(self, cell: int) -> Candidates:
        """Goal points to try for the cell's policies."""
        ...

    def robustness(self, X: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """``(n,)`` in [0, 1]: the least depth, over the disturbances the policies are built
        to absorb, in some policy's domain of where the step of ``policy[i]`` aimed at goal
        ``X[i]`` may end (1 when the hopper models none)."""
        ...

    def control(self, X: np.ndarray, goal: np.ndarray, policy: np.ndarray) -> Controls:
        """The deadbeat control of ``policy[i]`` from ``X[i]`` to ``goal[i]``."""
        ...



class BoundedPolicySet(PolicySet, Protocol):
    """A ``PolicySet`` that also says the bounds of its state space: what the Monte Carlo's
    samplers draw starts from and the coverage figures span (OMPL keeps a state space's bounds
    apart from its planner in the same way)."""

    def state_box(self, policies: np.ndarray | None = None) -> StateBox:
        """Bounds of every domain (``x``: the cells'), for the samplers and the figures; with
        ``policies`` (their indices), bounds that hold those policies' domains whole (the
        apexes whose descents cross ``l0`` over a cell may lie before or past it; the bounds
        of every domain where the set cannot say tighter)."""
        ...


class ModelledPolicySet(PolicySet, Protocol):
    """A ``PolicySet`` that also gives the world its policies assume: what the open loop plans
    in (a propagation model, as OMPL's)."""

    def model_world(self) -> World:
        """The hopper's world on the planner's own ground, undisturbed: what the open loop
        plans in."""
        ...


class RecoveringPolicySet(PolicySet, Protocol):
    """A ``PolicySet`` that can also try to bring a state in no ordered domain back into one:
    the reactive executor asks it before it gives up (``out_of_every_domain``)."""

    def recover(self, X: np.ndarray, ordered: np.ndarray, goal: np.ndarray) -> Recovery | None:
        """A step from ``X`` (``(3,)``, ``APEX``) to the global ``goal`` or into the domain of
        one of the ``ordered`` policies (best first), or a lookahead's first stride towards the
        goal (``LOOKAHEAD``), confirmed in the policies' own model; None when it finds none."""
        ...


class LearningPolicySet(PolicySet, Protocol):
    """A ``PolicySet`` that learns the ground from the strides a run makes (the SLIP's): the
    reactive executor asks it after every stride and goes on with the set it returns."""

    def learned(self, start: np.ndarray, u: np.ndarray, end: np.ndarray,
                x_td: float) -> tuple[PolicySet, float, float | None]:
        """The set over the ground as the stride of control ``u`` from the apex ``start`` to
        the apex ``end`` (as measured), its toe down at ``x_td`` [m], showed it; the height
        known under the toe before [m] and the height learned (None, with the set itself,
        when the stride showed nothing)."""
        ...


class StoppingPolicySet(PolicySet, Protocol):
    """A ``PolicySet`` whose policies cannot end a stride at rest from a whole domain (the
    SLIP's), so a stop goal is reached in two strides: a policy's stride to an apex from which
    one more stance ends at rest at the goal, then that stance, solved from the apex reached."""

    def stop_aims(self, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For a stop ``goal``: the policies (``(k,)``, increasing) that can end the stride
        before the stop, and the apex each aims at (``(k, 3)``, ``APEX``), from which the last
        stance is confirmed in the policies' own model."""
        ...

    def finish(self, X: np.ndarray, goal: np.ndarray,
               before: tuple[np.ndarray, np.ndarray] | None = None) -> Recovery | None:
        """The last stance from ``X`` to the stop ``goal`` (and, from the goal, the hop in
        place that holds it), confirmed in the policies' own model to end within the run's
        tolerance of it; ``before``, the last stride as measured (the apex it started from
        and the control flown; None at a run's first apex), tells what the world adds to the
        model (a wind). None when there is none from ``X``."""
        ...


class TurningPolicySet(PolicySet, Protocol):
    """A ``PolicySet`` whose policies do not reverse (the SLIP's), with prepares edges through
    a turn that its recovery makes (a stride to rest, then a launch the other way)."""

    def turn_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(source, target, witness, depth)``: the source's stride to the witness (a goal
        point of it), then the turn, ends inside the target's domain at that depth."""
        ...


class FullPolicySet(BoundedPolicySet, ModelledPolicySet, Protocol):
    """Every part: what the shipped hoppers write and ``Planner`` takes (its open loop, the
    Monte Carlo and the figures use the two extras)."""


class World(Protocol):
    """A hopper's true motion over the actual ground (with its disturbances)."""

    terrain: Terrain

    def stride(self, apex: np.ndarray, u: np.ndarray) -> Flight:
        """One stride from ``apex`` with control ``u`` (the policy set's layout)."""
        ...

    def check_start(self, apex: object) -> np.ndarray:
        """``apex`` as an ``APEX`` array; ``ValueError`` naming why when the hopper cannot be
        there (not three finite numbers, out of range, inside the ground)."""
        ...

    def free(self, X: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: the hopper can be at apex ``X[i]`` (not inside the ground)."""
        ...
