"""The 2012 baseline (Arslan and Saranli, IEEE T-RO): the ball hopper's plan flown by the SLIP.
The policies, domains, goal sets, prepares graph and order are the ball's
(``ball.policies.BallPolicies``); only the control differs: at every apex the SLIP's deadbeat
takes the ball's goal point of the chosen policy as its own next apex target.

How a ball goal becomes a SLIP target: both hoppers' states are the body's apex ``x, y, vx`` over
the same ground, so the ball's goal apex is the SLIP's target as it is; the SLIP's stance is
placed on the ball policy's cell (the toe constrained inside it by the deadbeat on a terrain of
that one segment, ``margin`` inside its ends) at the cell's height. The control is LSC, then
TPSC, on the stance map of ``slip_hopper`` (``split_vs``), within that file's ``U``; it is valid
when a mode answers ``ok`` (confirmed by the map's own forward step) with the toe in the cell.
"""

from __future__ import annotations

import numpy as np

from ...control import Deadbeat
from ...layouts import CONTROL
from ...quantities import Apex, Params
from ...terrain import Segment, Terrain
from ..ball.policies import BallFamilies, BallPolicies
from ..core.protocols import Controls
from ..slip.families import SlipFamilies

__all__ = ["BallOnSlip"]


class BallOnSlip(BallPolicies):
    """``BallPolicies`` whose ``control`` is the SLIP's deadbeat to the ball's goal point (module
    docstring) and whose model world is the SLIP's; ``slip`` the SLIP's families (its map,
    modes and ``U``)."""

    control_layout = CONTROL

    def __init__(self, terrain: Terrain | str, families: object = None, params: Params | None = None,
                 slip: SlipFamilies | str = "slip_hopper"):
        super().__init__(terrain, families if families is None or isinstance(families, BallFamilies)
                         else str(families), params)
        self.slip = slip if isinstance(slip, SlipFamilies) else SlipFamilies.load(slip)
        bounds = self.slip.control_bounds(self.params)
        self._controllers = [Deadbeat(m, self.slip.model, self.params, bounds, margin=self.slip.margin / 2,
                                      max_candidates=1) for m in self.slip.modes]

    def model_world(self):
        from ..slip.world import SlipWorld

        return SlipWorld(self.terrain, self.params)

    def control(self, X: np.ndarray, goal: np.ndarray, policy: np.ndarray) -> Controls:
        """The SLIP's deadbeat from each ``X[i]`` to the ball's goal point ``goal[i]`` with the
        toe on ``policy[i]``'s cell (module docstring); ``x_td`` the toe."""
        X, goal = np.atleast_2d(X), np.atleast_2d(goal)
        n = len(X)
        p = np.broadcast_to(np.asarray(policy, dtype=int), (n,))
        u = np.full((n, CONTROL.size), np.nan)
        ok = np.zeros(n, dtype=bool)
        x_td = np.full(n, np.nan)  # the ball's planned touchdown does not apply
        for i in range(n):
            cell = self.cells[int(self.cell_of[p[i]])]
            # the cell alone, between holes at its height: the toe must land on it
            far = 50.0
            ground = Terrain([Segment(cell.x0 - far, cell.x0, cell.height, False),
                              Segment(cell.x0, cell.x1, cell.height, True),
                              Segment(cell.x1, cell.x1 + far, cell.height, False)])
            for ctrl in self._controllers:
                r = ctrl.make_step(Apex.from_array(X[i]), Apex.from_array(goal[i]), terrain=ground)
                if r.status == "ok" and r.control is not None:
                    u[i], ok[i] = r.control.as_list(), True
                    break
        return Controls(u, ok, x_td)
