"""The status of a deadbeat solution, decided from the solution itself (never from a solver's
own flag): the Python twin of ``db_judge`` in ``slipopt_deadbeat.c``, which decides the same
on flat ground for the generated C and ``deadbeat_batch``.

Statuses (docs/deadbeat.md, "Statuses"):

* ``ok``: the target is reached in the model (weighted residual <= ``TOL``);
* ``closest``: on a model that does not keep the mode's energy balance, the certified
  least-squares minimum inside the bounds, short of the target by its residual;
* ``infeasible``: a certified least-squares minimum held by the bounds ``U``, the toe's segment
  or TPSC's ``k_d`` (or, on an energy-keeping model, a certified interior minimum: the mode's
  controls cannot reach the target), or a target whose speed points the other way;
* ``failed``: none of these could be certified (the solver stopped short, the model left its
  domain, a constraint is violated, the exact stance misses its bottom or liftoff).

A certificate is Gauss-Newton's ``stationarity`` when only box bounds are in play, or the
NLP's KKT conditions with its multipliers' signs (``NLP.certify``) for an NLP answer and
whenever a constraint is on its bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..layouts import APEX
from .modes import DB_PARAM

__all__ = ["Solution", "judge", "Judge", "said", "RANK", "MIRROR", "STATUSES", "TOL", "STATIONARY"]

#: a weighted residual at most this has reached its target (1e-9 m, 3e-9 m/s)
TOL = 1e-9
#: a solution whose ``stationarity`` (the largest cosine between the residual and a free
#: control's column of the Jacobian) is at most this is a least-squares minimum
STATIONARY = 1e-6

#: every status a deadbeat answer can have, best first
STATUSES = ("ok", "closest", "infeasible", "failed")
#: better statuses sort first (``Solution.key``; ``db_better`` in C compares the codes)
RANK = {s: i for i, s in enumerate(STATUSES)}
MIRROR = "the prediction's speed points the other way than the target's (a mirror root of the model)"


@dataclass
class Solution:
    """One solver's answer for one foothold candidate, judged (``judge``).

    ``ev`` holds the evaluation outputs of ``GaussNewton.evaluate`` at ``z``; ``extra`` the
    parameters ``p`` while a solve is under way and the segment once checked."""

    status: str
    z: np.ndarray
    ev: dict
    iterations: int
    solver: str
    message: str = ""
    extra: dict = field(default_factory=dict)
    #: the exact flight cannot follow the plan on the terrain (``candidates.flight_blocked``)
    blocked: bool = False

    @property
    def residual(self) -> float:
        return float(self.ev["target_rnorm"][0, 0])

    @property
    def violates(self) -> bool:
        """Whether a constraint the box cannot hold (k_d, the toe's segment, a stance rule) is
        violated."""
        return self.message.startswith("constraint")

    @property
    def key(self) -> tuple[bool, int, float]:
        """Better solutions sort first: allowed (no violated constraint, a flight that can
        follow the plan), then by status, then by residual."""
        return (self.violates or self.blocked, RANK[self.status], self.residual)


def said(labels: list[str], rows: np.ndarray, k_d: str = "k_d outside its bounds") -> str:
    """What the constraint rows flagged in ``rows`` say (``problem.constraint_labels``), with
    ``k_d`` the words for TPSC's row."""
    words = dict.fromkeys(labels[i] for i in np.flatnonzero(rows))
    return "; ".join(k_d if s == "k_d" else f"the stance rule ({s})" for s in words)


def judge(ev: dict, z: np.ndarray, p: np.ndarray, toe: tuple[float, float], *, consistent: bool,
          least_effort: bool, labels: list[str], iterations: int, solver: str,
          certify: Callable[[], tuple[bool, bool]] | None = None) -> Solution:
    """The status of the solution ``z`` (module docstring) from its evaluation ``ev`` at the
    parameters ``p``, with the toe kept in ``toe`` [m]; ``consistent`` says the model keeps the
    mode's energy balance, ``labels`` name the constraint rows, ``certify`` (an NLP answer's
    ``NLP.certify`` with its multipliers) returns ``(certified, held)``."""
    scalars = {k: float(v[0, 0]) for k, v in ev.items() if v.shape[1] == 1}
    finite = np.isfinite(ev["u"]).all() and np.isfinite(ev["apex_next"]).all() and np.isfinite(
        scalars["rnorm"])
    g, glo, ghi = ev["g"][0], ev["g_lo"][0], ev["g_hi"][0]
    inside = (g >= glo - 1e-9 * np.abs(glo) - 1e-12) & (g <= ghi + 1e-9 * np.abs(ghi) + 1e-12)
    g_ok = bool(np.all(inside))
    zz = np.asarray(z, dtype=float).ravel()

    def answer(status: str, why: str = "") -> Solution:
        return Solution(status, zz, ev, iterations, solver, why)

    if not finite or scalars["valid"] < 0.5:
        # a violated constraint still marks the control as not allowed
        why = "the model leaves its domain at the solution"
        # (a row that is not finite is no more allowed than one outside its bounds)
        return answer("failed", f"constraint: {said(labels, ~inside)}, and {why}" if not g_ok else why)
    x_toe = scalars["x_toe"]
    toe_ok = toe[0] - 1e-12 <= x_toe <= toe[1] + 1e-12
    if not (g_ok and toe_ok):  # violated: only the NLP with its constraints can answer
        return answer("failed", "constraint: " + (said(labels, ~inside) if not g_ok else
                                                 f"the toe at x = {x_toe:.6g} is outside its segment"))
    # the mirror root: a predicted apex moving against the target's speed is never reached
    vt = float(np.asarray(p).ravel()[DB_PARAM.vx_target])
    mirror = vt != 0 and float(ev["apex_next"][0][APEX.vx]) * vt <= 0
    if scalars["rnorm"] <= TOL and not mirror:
        return answer("ok")
    if mirror:
        # a root of the model, not a certificate: another start can find the right one (a
        # step of the bench's tracking was reached by IPOPT after every Gauss-Newton start of
        # the grid found this one), so nothing is claimed about the target
        return answer("failed", MIRROR)
    # the exact model's bottom and liftoff rows: a point that misses them is no stance
    events = math.sqrt(max(scalars["rnorm"] ** 2 - scalars["target_rnorm"] ** 2, 0.0))
    if events > TOL:
        return answer("failed", f"the stance's bottom and liftoff conditions are missed by {events:.3g}")

    def tight(v, b):
        return np.isfinite(b) & (np.abs(v - b) <= 1e-9 * np.maximum(1.0, np.abs(b)))

    on_bound = tight(g, glo) | tight(g, ghi)
    toe_active = bool(tight(x_toe, toe[0]) or tight(x_toe, toe[1]))
    if certify is not None and not least_effort:
        # the NLP's answer: its KKT conditions (with the exact model's events as equalities)
        certified, held = certify()
    elif toe_active or on_bound.any():
        # a constraint on its bound: only the NLP's multipliers say whether it holds the
        # solution there
        return answer("failed", "a constraint is on its bound and no multipliers certify the answer")
    else:
        certified, held = scalars["stationarity"] <= STATIONARY, scalars["n_held"] > 0
    if not certified:
        return answer("failed", "the solver stopped short of the target and of a least-squares minimum")
    if toe_active and held:
        why = (f"the toe's segment (x in [{toe[0]:.6g}, {toe[1]:.6g}] with the margin) keeps the "
               "target out of reach")
    elif on_bound.any() and held:
        why = f"{said(labels, on_bound, 'the bounds of k_d')} keep the target out of reach"
    elif held:
        why = "the bounds keep the target out of reach"
    elif consistent or least_effort:
        why = "the mode cannot reach the target: the closest control it has lies inside the bounds"
    else:
        return answer("closest", "the model does not keep the mode's energy balance: the control is "
                                 "its least-squares minimum, short of the target by the residual")
    return answer("infeasible", why)


class Judge:
    """The judge of one controller's problem: ``judge`` with the problem's evaluation
    (``GaussNewton.evaluate``), bounds, energy balance, constraint labels and, for an NLP
    answer, the NLP's certificate. Called by the solvers (``solvers``) on every point they
    return, and by the controller."""

    def __init__(self, gauss_newton: Any, nlp: Callable[[], Any], bounds: Any, consistent: bool,
                 least_effort: bool, labels: list[str], exact: bool) -> None:
        self.gauss_newton, self._nlp, self.bounds = gauss_newton, nlp, bounds
        self.consistent, self.least_effort, self.labels, self.exact = consistent, least_effort, labels, exact

    def __call__(self, z: np.ndarray, task: Any, iterations: int, solver: str, lam: dict | None,
                 ev: dict | None = None) -> Solution:
        """``judge_at`` for a solver's ``Task``."""
        return self.judge_at(z, task.p, task.candidate, iterations, solver, lam, ev)

    def judge_at(self, z: np.ndarray, p: np.ndarray, c: Any, iterations: int, solver: str,
                 lam: dict | None = None, ev: dict | None = None) -> Solution:
        """The status of a solution ``z`` (``judge``) at the parameters ``p`` for the foothold
        candidate ``c``; ``lam`` the NLP's multipliers of an IPOPT or sqpmethod answer, which
        certify it (``NLP.certify``); ``ev`` the evaluation at ``z`` when the solver made it
        already (``GaussNewton.solve_cold``)."""
        gn, lo, hi = self.gauss_newton, self.bounds.lo, self.bounds.hi
        if ev is None and self.exact:
            # the exact problem's Jacobian is the dearest part of its evaluation, and a reached
            # target's status needs none (only a certificate reads it)
            ev = gn.evaluate(z, p, lo, hi, light=True)
            if not float(ev["rnorm"][0, 0]) <= TOL:
                ev = None
        if ev is None:
            ev = gn.evaluate(z, p, lo, hi)
        zz = np.asarray(z, dtype=float).ravel()

        def certify() -> tuple[bool, bool]:
            result: tuple[bool, bool] = self._nlp().certify(zz, p, lo, hi, lam or {}, c.toe)
            return result

        return judge(ev, zz, p, c.toe, consistent=self.consistent, least_effort=self.least_effort,
                     labels=self.labels, iterations=iterations, solver=solver,
                     certify=certify if lam is not None else None)
