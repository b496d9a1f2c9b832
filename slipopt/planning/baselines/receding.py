"""A receding-horizon foothold planner, the baseline without precomputed policies (in the style
of Rutschmann, Satzinger, Byl and Byl, 2012: a two-step lookahead over foothold candidates with
the deadbeat, replanned at every apex): ``slip.lookahead``'s decision at every apex, towards
the global goal (its module docstring for the candidates and the cost).

A stop goal's last stance and its hold are ``Strides.finish``, as the SLIP planner's. Nothing is
built ahead: no domain, goal set or order. To run in the planning core's executors (the same
runs, statuses and tallies as the policies' planners), it poses as a policy set of one policy
(``"receding"``) whose domain is every apex the hopper can be at and whose control is the
lookahead's first stride (``Controls.target``: the apex it was solved for); ``order(goal)`` is
that policy aimed at the goal.
"""

from __future__ import annotations

import numpy as np

from ...layouts import APEX, CONTROL
from ...quantities import Params
from ...terrain import Terrain
from ..core.graph import Order
from ..core.protocols import Controls, Membership, StateBox
from ..slip.families import SlipFamilies
from ..slip.lookahead import MODES, Lookahead

__all__ = ["RecedingHorizon"]


class RecedingHorizon(Lookahead):
    """The receding-horizon planner of the SLIP of ``families`` (default ``slip_hopper``: its
    map, ``U``, margins and run settings) on ``terrain`` (module docstring). Its stop's last
    stance and hold are solved in the lookahead's modes (``lookahead.MODES``)."""

    control_layout = CONTROL
    size = 1
    names = ["receding"]

    def __init__(self, terrain: Terrain | str, families: SlipFamilies | str | None = None,
                 params: Params | None = None):
        super().__init__(terrain, families, params)
        self.modes = MODES
        self.cell_of = np.zeros(1, dtype=int)
        self.cached = False

    # -- the policy set of one policy -----------------------------------------------------
    def order(self, goal: object) -> Order:
        """The one policy aimed at ``goal`` (``APEX``): what the executors take."""
        g = np.asarray(goal, dtype=float).reshape(APEX.size)
        return Order(g, np.zeros(1, int), np.zeros(1), g[None, :].copy(), np.full(1, -1), np.zeros(1, int), 0.0)

    def policies_of(self, cell: int) -> np.ndarray:
        return np.zeros(1, int) if cell == 0 else np.zeros(0, int)

    def domain(self, X: np.ndarray, depth: bool = True) -> Membership:
        """Every apex the hopper can be at (at least ``l0`` above the ground) is in the one
        domain, at depth 1: the lookahead is solved from the state itself."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        pts = np.flatnonzero(self.ground.clear(X, self.params.l0))
        return Membership(pts, np.zeros(pts.size, int), np.ones(pts.size) if depth else np.zeros(pts.size))

    def state_box(self) -> StateBox:
        raise NotImplementedError("the receding horizon has no domains to sample starts from")

    def model_world(self):
        from ..slip.world import SlipWorld

        return SlipWorld(self.terrain, self.params)

    def control(self, X: np.ndarray, goal: np.ndarray, policy: np.ndarray) -> Controls:
        """The lookahead's first stride from each ``X[i]`` towards ``goal[i]`` (``policy`` is
        the one policy): valid when a pair was found; ``target`` the apex it was solved for."""
        X, goal = np.atleast_2d(np.asarray(X, dtype=float)), np.atleast_2d(np.asarray(goal, dtype=float))
        n = len(X)
        u, ok = np.full((n, CONTROL.size), np.nan), np.zeros(n, dtype=bool)
        x_td, target = np.full(n, np.nan), np.full((n, APEX.size), np.nan)
        for i in range(n):
            got = self.lookahead(X[i], goal[i])
            if got is not None:
                u[i], target[i], x_td[i] = got.u, got.target, got.x_td
                ok[i] = True
        return Controls(u, ok, x_td, target)
