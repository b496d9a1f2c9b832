"""Single-step policies (section 6.1): a deadbeat controller for one ground segment, with its
domain (eq. 6.1: the apex states it can take to its goal) and its goal set (eq. 6.2).

A policy answers three questions, each vectorised over apex states ``X (n, 3)`` (``APEX``):
``in_domain(X) -> bool (n,)``, ``in_goal(X) -> bool (n,)`` and ``control(X, goal) -> controls``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["Policy"]


class Policy(Protocol):
    """The interface every policy family implements (ball hopper, SLIP hopper)."""

    segment: int

    def in_domain(self, X: np.ndarray) -> np.ndarray: ...

    def in_goal(self, X: np.ndarray) -> np.ndarray: ...

    def control(self, X: np.ndarray, goal: np.ndarray) -> np.ndarray: ...
