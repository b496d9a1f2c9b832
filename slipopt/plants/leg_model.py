"""A deadbeat controller that plans for a leg with mass (``LegMassAware``): the leg-mass model of
the exact simulator (``step(..., leg_mass=)``, ``flight.leg_latch``: the leg latched at liftoff
shares the body's momentum) predicts what a control does, and the inner controller is asked
again for a moved target until that prediction lands on the target.

The deadbeat modes' own problems keep the massless leg: LLC, LSC and TPSC fix a control from the
energy change between apexes (eq. 5.3, Tables 5.1, 5.2), and the latch's loss depends on the
liftoff velocity the solve chooses, so the relation would become implicit. Here the model acts
outside the solve, as a fixed point on the target: ``ask <- ask + (target - prediction)``, a few
solves a step (each prediction one exact step)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..exact.reference import step
from ..quantities import Apex, Params, check_leg_mass
from .base import check_controller

__all__ = ["LegMassAware"]


class LegMassAware:
    """``controller`` (a ``Deadbeat``) planning for a leg of mass ``leg_mass`` (a share of the
    body's): its ``make_step`` answers with the inner controller's control for the target it was
    finally asked, and ``predicted`` the leg-mass model's next apex for it. ``ok`` only when that
    prediction is within ``tol`` [m, m/s] of the target (an exact step says so), within
    ``solves`` solves; else the inner status if it is not ok, or ``failed`` with the miss.

    ``swing``: also predict the leg's swing in flight, for a plant that holds its leg at the
    liftoff angle until the next apex and swings it in the descent (the MuJoCo hopper): the
    controller then keeps the leg it predicted at the last liftoff (``leg``) for the next call,
    so its calls must follow one run's strides in turn (``reset`` at a run's start; ``track``
    and ``Compensated`` do)."""

    def __init__(self, controller: Any, leg_mass: float, params: Params | None = None,
                 solves: int = 4, tol: float = 1e-4, swing: bool = False) -> None:
        if isinstance(solves, bool) or not isinstance(solves, int) or not 1 <= solves <= 20:
            raise ValueError(f"solves must be a whole number in [1, 20], got {solves!r}")
        if not (isinstance(tol, (int, float)) and 0 < tol < 1):
            raise ValueError(f"tol must be in (0, 1), got {tol!r}")
        self.inner, self.leg_mass = check_controller(controller), check_leg_mass(leg_mass)
        self.solves, self.tol = solves, float(tol)
        self.params = params or getattr(controller, "params", None) or Params()
        self.swing = bool(swing)
        #: the leg at the apex, ``(r, theta)`` [m, rad] relative to the body (None: placed at the
        #: control's touchdown angle, as after a reset)
        self.leg: tuple[float, float] | None = None

    def reset(self) -> None:
        """A new run: the leg is placed at the first control's touchdown angle."""
        self.leg = None

    def _shifted(self, apex: Apex, u: Any) -> Apex:
        """``apex`` moved by the leg's swing in flight (``swing``): from the leg at the apex to
        ``u``'s touchdown leg, the body moves back by the leg's share of the foot's travel
        (momentum: the centre of mass flies on), ``leg_mass / (1 + leg_mass)`` of it."""
        if not self.swing or self.leg is None:
            return apex
        r, th = self.leg
        share = self.leg_mass / (1 + self.leg_mass)
        dx = share * (r * np.sin(th) - u.r_td * np.sin(u.theta_td))
        dy = share * (-r * np.cos(th) + u.r_td * np.cos(u.theta_td))
        return Apex.computed(apex.x + dx, apex.y + dy, apex.vx)

    def prepare(self) -> LegMassAware:
        if callable(getattr(self.inner, "prepare", None)):
            self.inner.prepare()
        return self

    def make_step(self, apex: Apex, target: Apex, k: float | None = None, terrain: Any = None,
                  guess: Any = None) -> Any:
        goal = np.array(target.as_list())
        ask, res = target, None
        for _ in range(self.solves):
            res = self.inner.make_step(apex, ask, k=k, terrain=terrain)
            if res.control is None:
                return res
            pred = step(self._shifted(apex, res.control), res.control, self.params, terrain,
                        leg_mass=self.leg_mass)
            if not pred.ok or pred.apex is None:
                self.leg = None
                return replace(res, status="failed", predicted=None,
                               message=f"the leg-mass model's step of the control ends {pred.status.value}")
            miss = goal - np.array(pred.apex.as_list())
            res = replace(res, predicted=pred.apex)
            lo = pred.liftoff
            leg = None if lo is None else (float(lo.r), float(lo.theta))
            if np.max(np.abs(miss)) <= self.tol:
                self.leg = leg
                return res
            ask = Apex.computed_from(np.array(ask.as_list()) + miss)
        assert res is not None
        self.leg = leg
        if res.status != "ok":
            return res
        return replace(res, status="failed",
                       message=f"the leg-mass model's prediction misses the target by "
                               f"{np.max(np.abs(miss)):.3g} after {self.solves} solves")

