"""The control bounds ``U`` of a deadbeat controller: an interval for every control.

Default (documented in docs/deadbeat.md): ``theta_td`` in [-1, 1] rad, leg lengths in
[0.8 l0, l0], stiffnesses in [100, 3000] N/m per kg of body mass (so [100, 3000] N/m for the
thesis's m = 1 kg). The nominal stiffness the free mode's effort is measured from, and that the
nested baseline is given, is 500 N/m per kg (``nominal_stiffness``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..layouts import CONTROL
from ..quantities import Params, check_fields, check_finite, check_stiffness, excerpt

__all__ = ["Bounds", "DEFAULT_THETA", "DEFAULT_LEG", "DEFAULT_STIFFNESS", "NOMINAL_STIFFNESS",
           "nominal_stiffness"]

#: touchdown angle [rad]
DEFAULT_THETA = (-1.0, 1.0)
#: leg lengths, in units of l0
DEFAULT_LEG = (0.8, 1.0)
#: stiffness per kg of body mass [N/m/kg]
DEFAULT_STIFFNESS = (100.0, 3000.0)
#: the nominal stiffness per kg of body mass [N/m/kg]
NOMINAL_STIFFNESS = 500.0


def nominal_stiffness(params: Params) -> float:
    """The nominal stiffness ``k_nom`` [N/m] of a body of mass ``params.m``."""
    return params.m * NOMINAL_STIFFNESS


@dataclass(frozen=True, eq=False)
class Bounds:
    """Lower and upper bounds of every control, arrays in the ``CONTROL`` layout. Equal bounds
    compare equal and hash alike (a controller's settings are a dictionary key)."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        lo = np.asarray(self.lo, dtype=float).reshape(CONTROL.size)
        hi = np.asarray(self.hi, dtype=float).reshape(CONTROL.size)
        for i, f in enumerate(CONTROL.fields):
            if not (math.isfinite(lo[i]) and math.isfinite(hi[i])):
                raise ValueError(f"bounds.{f} must be finite, got [{lo[i]:g}, {hi[i]:g}]")
            if lo[i] > hi[i]:
                raise ValueError(f"bounds.{f}: lower bound {lo[i]:g} is above upper bound {hi[i]:g}")
        th = CONTROL.theta_td
        if lo[th] <= -math.pi / 2 or hi[th] >= math.pi / 2:
            raise ValueError("bounds.theta_td must lie inside (-pi/2, pi/2)")
        for f in ("r_td", "r_lo", "k_c", "k_d"):
            if lo[getattr(CONTROL, f)] <= 0:
                raise ValueError(f"bounds.{f} must be positive, got lower bound {lo[getattr(CONTROL, f)]:g}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @classmethod
    def default(cls, params: Params = Params()) -> Bounds:
        """The default ``U`` for ``params`` (module docstring)."""
        l0, m = params.l0, params.m
        iv = {"theta_td": DEFAULT_THETA, "r_td": tuple(l0 * v for v in DEFAULT_LEG),
              "r_lo": tuple(l0 * v for v in DEFAULT_LEG),
              "k_c": tuple(m * v for v in DEFAULT_STIFFNESS), "k_d": tuple(m * v for v in DEFAULT_STIFFNESS)}
        return cls(np.array([iv[f][0] for f in CONTROL.fields]), np.array([iv[f][1] for f in CONTROL.fields]))

    @classmethod
    def from_dict(cls, d: object, params: Params = Params()) -> Bounds:
        """The default bounds with the intervals ``d`` gives replaced: ``{"theta_td": [lo, hi],
        "k_c": [lo, hi], ...}``; ``"r"`` sets both leg lengths and ``"k"`` both stiffnesses."""
        b = cls.default(params)
        if d is None:
            return b
        given = check_fields("bounds", d, CONTROL.fields + ("r", "k"))
        lo, hi = b.lo.copy(), b.hi.copy()
        alias = {"r": ("r_td", "r_lo"), "k": ("k_c", "k_d")}
        for key, v in given.items():
            if not isinstance(v, list) or len(v) != 2:
                raise ValueError(f"bounds.{key} must be [low, high], got {excerpt(v)}")
            a, z = (check_finite(f"bounds.{key}", x) for x in v)
            for f in alias.get(key, (key,)):
                lo[getattr(CONTROL, f)], hi[getattr(CONTROL, f)] = a, z
        bounds = cls(lo, hi)
        bounds.check_against(params)
        return bounds

    def check_against(self, params: Params) -> None:
        """``ValueError`` unless every interval lies in the documented range of its control for
        ``params`` (legs up to ``l0``, stiffnesses in ``STIFFNESS_RANGE`` per kg)."""
        for f in CONTROL.fields:
            a, z = self.lo[getattr(CONTROL, f)], self.hi[getattr(CONTROL, f)]
            if f in ("r_td", "r_lo") and z > params.l0:
                raise ValueError(f"bounds.{f} = [{a:g}, {z:g}] reaches above the leg rest length "
                                 f"l0 = {params.l0:g}")
            if f in ("k_c", "k_d"):  # both ends inside the range every stiffness has
                check_stiffness(f"bounds.{f} low", a, params)
                check_stiffness(f"bounds.{f} high", z, params)

    def _values(self) -> tuple[float, ...]:
        return tuple(float(v) for v in np.r_[self.lo, self.hi])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Bounds) and self._values() == other._values()

    def __hash__(self) -> int:
        return hash(self._values())

    def as_dict(self) -> dict[str, list[float]]:
        return {f: [float(self.lo[i]), float(self.hi[i])] for i, f in enumerate(CONTROL.fields)}
