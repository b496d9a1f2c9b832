"""Geyer et al.'s approximate stance map (section 2.2.1) and its two-phase form (section 3.3.1).

Reading of Geyer's ``epsilon``: from the energy of eq. 2.14 (``cos(theta) ~ 1``), evaluated at the
touchdown state, including the spring energy of a precompressed leg. With ``r_td = l0`` this is
``epsilon = r_dot^2/l0^2 + theta_dot^2 + 2 g / l0``, and the arc then passes exactly through the
touchdown radial speed (the explicit touchdown form printed after eq. 2.22).

Liftoff (``r_lo`` possibly below ``l0``) is where the arc reaches ``r_lo`` rising (eq. 3.12);
the liftoff angular rate is ``p_theta / (m r_lo^2)`` (eq. 2.20, momentum conserved) and the
radial rate is the arc's slope there.
"""

from __future__ import annotations

from ..layouts import POLAR
from .base import StanceMap
from .common import (
    PHASE_BOTTOM,
    arc,
    arc_through,
    geyer_energy,
    momentum,
    phase_liftoff,
    phase_touchdown,
    radial_rate,
    radius,
    sweep,
)

__all__ = ["Geyer", "SimpleVS", "geyer_compression", "geyer_decompression"]


def geyer_compression(guard, q_td, p, k, par):
    """Touchdown to bottom on Geyer's arc with momentum ``p`` and stiffness ``k``.

    Returns ``(arc, phi_td, q_b, t_b)``.
    """
    m, l0, g = par["m"], par["l0"], par["g"]
    eps = 2 * geyer_energy(q_td, p, k, m, l0, g) / (m * l0**2)
    a_ = arc(guard, p / (m * l0**2), eps, k, m, l0, g)
    phi_td = phase_touchdown(guard, a_, q_td[POLAR.r] / l0 - 1)
    dt, dth = sweep(a_, phi_td, PHASE_BOTTOM)
    r_b = guard.positive(radius(a_, PHASE_BOTTOM, l0))  # the arc must not bottom out below r = 0
    return a_, phi_td, StanceMap.state(q_td[POLAR.theta] + dth, p / (m * r_b**2), r_b, 0), dt


def geyer_decompression(guard, q_b, p, k, r_lo, par, g_eff=None):
    """Bottom to liftoff on the arc through the bottom state (continuity, eq. 3.22).

    ``a`` comes from eq. 3.16 with momentum ``p`` and stiffness ``k``; ``b = a - rho_b`` makes
    the arc's bottom the given one (``a_ba - b_ba = a_ab - b_ab``). Returns ``(arc, phi_lo, q, t)``.
    """
    m, l0, g = par["m"], par["l0"], par["g"]
    a_ = arc_through(guard, p / (m * l0**2), q_b[POLAR.r] / l0 - 1, 0, k, m, l0,
                     g if g_eff is None else g_eff)
    phi_lo = phase_liftoff(guard, a_, r_lo / l0 - 1)
    dt, dth = sweep(a_, PHASE_BOTTOM, phi_lo)
    q = StanceMap.state(q_b[POLAR.theta] + dth, p / (m * r_lo**2), r_lo, radial_rate(a_, phi_lo, l0))
    return a_, phi_lo, q, dt


class Geyer(StanceMap):
    """Geyer's map: one arc from touchdown to liftoff, momentum conserved (eqs. 2.14-2.22).

    Single stiffness ``k = k_c`` (``k_d`` must equal it; use ``simple_vs`` for TPSC).
    """

    name = "geyer"
    description = "Geyer et al. 2005, conserved angular momentum, one arc (sec. 2.2.1)"

    def td_to_bottom(self, guard, q_td, u, par):
        _, _, q_b, t_b = geyer_compression(guard, q_td, momentum(q_td, par["m"]), u["k_c"], par)
        return q_b, t_b

    def bottom_to_lo(self, guard, q_b, u, par, E=None):
        _, _, q, t = geyer_decompression(guard, q_b, momentum(q_b, par["m"]), self.k_decompression(u),
                                         u["r_lo"], par)
        return q, t

    def td_to_lo(self, guard, q_td, u, par):
        m, l0 = par["m"], par["l0"]
        p = momentum(q_td, m)
        a_, phi_td, _, _ = geyer_compression(guard, q_td, p, u["k_c"], par)
        phi_lo = phase_liftoff(guard, a_, u["r_lo"] / l0 - 1)
        dt, dth = sweep(a_, phi_td, phi_lo)
        r_lo = u["r_lo"]
        return self.state(q_td[POLAR.theta] + dth, p / (m * r_lo**2), r_lo, radial_rate(a_, phi_lo, l0)), dt


class SimpleVS(Geyer):
    """Two-phase stiffness form of Geyer's map (section 3.3.1): ``k_c`` arc to the bottom, then a
    ``k_d`` arc made continuous at the bottom by eq. 3.22. With ``k_c = k_d`` it is Geyer's map."""

    name = "simple_vs"
    description = "two-phase (k_c, k_d) Geyer map, continuity at the bottom by eq. 3.22 (sec. 3.3.1)"
    two_phase = True
    td_to_lo = StanceMap.td_to_lo  # the two arcs joined at the bottom, not Geyer's single arc
