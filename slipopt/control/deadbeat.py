"""Position-aware deadbeat control (chapter 5): the control that takes the hopper from one apex
to a chosen next apex, as one NLP solve per step.

Every solve answers with a ``DeadbeatResult``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model import Apex, Control

__all__ = ["DeadbeatResult"]


@dataclass(frozen=True)
class DeadbeatResult:
    """The answer of one deadbeat solve.

    Attributes
    ----------
    status : str
        ``"ok"`` (target reached), ``"infeasible"`` (the bounds keep it out of reach; ``control``
        is the closest allowed one) or ``"failed"`` (the solver failed).
    control : Control or None
        The full control ``u`` (eq. 5.1).
    predicted : Apex or None
        The next apex the model predicts for ``control``.
    residual : float
        Weighted distance of ``predicted`` from the target.
    segment : int or None
        Index of the terrain segment the toe lands on.
    iterations : int
        Solver iterations.
    solve_time_s : float
        Wall time of the solve [s].
    """

    status: str
    control: Control | None
    predicted: Apex | None
    residual: float
    segment: int | None = None
    iterations: int = 0
    solve_time_s: float = 0.0
