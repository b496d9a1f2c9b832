"""``split_vs`` (and its single-stiffness form ``split``): the momentum map over the whole
control box, by splitting each subphase and extrapolating.

Why ``momentum_vs`` is weak on soft springs and deep compressions: each subphase is one
sinusoidal arc, linearised once (about the first pass's mean leg length, with the mean
``cos(theta)`` and the mean momentum held for the whole subphase). What the arc leaves out (the
radial force's curvature about that length, gravity's and the momentum's change along the
subphase) grows with the square of the subphase's extent: the error of the map cut into ``n``
pieces falls as ``1 / n^2`` (measured over ``table_u``: mean PE_ap 0.277, 0.0696, 0.0318,
0.0183 % for ``n`` = 1 to 4, ratios 3.98, 2.19, 1.74 against 4, 2.25, 1.78). A soft spring's
long stance and a deep compression are exactly where the subphase is long in ``rho`` and in
``theta``.

So ``split_vs`` cuts each subphase into pieces, each the momentum map's two-pass arc refitted
through the state where the last piece ended (``MomentumVS._subphase``, a piece over an equal
share of the phase left on its own arc), and removes the ``1 / n^2`` term by Richardson
extrapolation of the lift-off angle, momentum and time between ``n = 2`` and ``n = 3``
(``LEVELS``): ``X = (9 X_3 - 4 X_2) / 5``. The lift-off radial speed then comes from the true
energy at the extrapolated angle and momentum (eq. 2.23 with eq. 3.15's ``E_ba`` at the
extrapolated bottom), so the map stays energy-consistent. Pieces use one trapezoid interval
for the torque (``nodes = first_nodes = 1``): with short pieces more nodes bought nothing.

Closed form all the same: a fixed number of analytic arcs, no iteration to convergence and no
ODE integration; differentiable, vectorised and code-generated like every map.

Its error estimate (``StanceMap.error_chain``) is its disagreement with the extrapolation one
level down (``n = 1`` and ``2``), whose error is several times its own.
"""

from __future__ import annotations

from ..layouts import POLAR
from .base import StanceMap
from .common import Guard, energy, h_dagger, momentum
from .momentum import MomentumVS

__all__ = ["SplitVS", "Split", "LEVELS"]

#: pieces per subphase of the two evaluations extrapolated (``n1 < n2``)
LEVELS = (2, 3)


class SplitVS(MomentumVS):
    """The momentum map cut into pieces and Richardson-extrapolated (module docstring)."""

    name = "split_vs"
    guide = "momentum_vs"  # a third of the cost, and the same arcs
    description = ("slipopt: the momentum map with each subphase cut into 2 and into 3 refitted "
                   "arcs, Richardson-extrapolated; two-phase (k_c, k_d)")
    two_phase = True
    energy_consistent = True
    nodes = 1
    first_nodes = 1

    def __init__(self, levels: tuple[int, int] = LEVELS):
        n1, n2 = (int(n) for n in levels)
        if not 1 <= n1 < n2:
            raise ValueError(f"levels = {levels!r}: need two piece counts 1 <= n1 < n2")
        self.levels = (n1, n2)
        # X = w1 X_n1 + w2 X_n2 cancels an error c / n^2
        self.w2 = n2**2 / (n2**2 - n1**2)
        self.w1 = 1 - self.w2

    def key(self) -> tuple:
        return (self.name, *self.levels)

    def error_chain(self) -> list[StanceMap]:
        """The extrapolation one level down (``n = 1`` and ``2``), several times less accurate:
        its disagreement bounds this map's error; none below ``n = 1``."""
        n1, n2 = self.levels
        return [type(self)((n1 - 1, n2 - 1))] if n1 > 1 else []

    def _extrapolate(self, a, b):
        return self.w1 * a + self.w2 * b

    def td_to_bottom(self, guard: Guard, q_td, u, par, pieces=None):
        if pieces is not None:
            return super().td_to_bottom(guard, q_td, u, par, pieces)
        (q1, t1), (q2, t2) = (super(SplitVS, self).td_to_bottom(guard, q_td, u, par, n)
                              for n in self.levels)
        return self._extrapolate(q1, q2), self._extrapolate(t1, t2)

    def _liftoff(self, guard, lo1, t1, lo2, t2, E, u, par):
        """The extrapolated lift-off: angle, momentum and time from both levels, the radial
        speed from the energy ``E`` (eq. 2.23)."""
        m, l0, g = par["m"], par["l0"], par["g"]
        r_lo = u["r_lo"]
        th = self._extrapolate(lo1[POLAR.theta], lo2[POLAR.theta])
        p = self._extrapolate(momentum(lo1, m), momentum(lo2, m))
        rd = h_dagger(guard, r_lo, th, p, E, self.k_decompression(u), m, l0, g) / m
        return self.state(th, p / (m * r_lo**2), r_lo, rd), self._extrapolate(t1, t2)

    def td_to_lo(self, guard: Guard, q_td, u, par):
        levels = []
        for n in self.levels:
            q_b, t_b = super().td_to_bottom(guard, q_td, u, par, n)
            q_lo, t_d = self.bottom_to_lo(guard, q_b, u, par,
                                          self.decompression_energy(q_td, q_b, u, par), n)
            levels.append((q_b, q_lo, t_b + t_d))
        (b1, lo1, t1), (b2, lo2, t2) = levels
        E = self.decompression_energy(q_td, self._extrapolate(b1, b2), u, par)
        return self._liftoff(guard, lo1, t1, lo2, t2, E, u, par)

    def bottom_to_lo(self, guard: Guard, q_b, u, par, E=None, pieces=None):
        if pieces is not None:
            return super().bottom_to_lo(guard, q_b, u, par, E, pieces)
        if E is None:
            E = energy(q_b, self.k_decompression(u), par["m"], par["l0"], par["g"])
        (lo1, t1), (lo2, t2) = (super(SplitVS, self).bottom_to_lo(guard, q_b, u, par, E, n)
                                for n in self.levels)
        return self._liftoff(guard, lo1, t1, lo2, t2, E, u, par)


class Split(SplitVS):
    """The single-stiffness form (``k = k_c``) of ``split_vs``."""

    name = "split"
    guide = "momentum"
    description = ("slipopt: the momentum map with each subphase cut into 2 and into 3 refitted "
                   "arcs, Richardson-extrapolated; single stiffness")
    two_phase = False
