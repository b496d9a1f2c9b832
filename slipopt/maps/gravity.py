"""Arslan's gravity correction (section 3.2) and its two-phase form (section 3.3.1, end).

The torque of gravity about the toe changes the angular momentum by ``P_c`` (eq. 3.3)::

    P_c = (t_f - t_i) m g q_rav (sin(theta(t_i)) + sin(theta(t_f))) / 2
    q_rav = l0 (1 + a) - b (cos(w t_f) - cos(w t_i)) / (w (t_f - t_i))

computed on Geyer's uncorrected solution over the interval of interest. Literal reading
(spec-notes): ``p_hat = p_theta + P_c`` then *replaces* ``p_theta`` in all of Geyer's
derivation: in ``omega``, hence ``omega_hat_0``, ``a``, ``b`` (through eq. 2.14's energy, so the
arc still passes through the touchdown radial speed), the phases, ``theta(t)`` and the liftoff
rate ``p_hat / (m r_lo^2)``.

``gravity`` corrects over touchdown -> liftoff for its stance map and apex map; its
``td_to_bottom`` and ``bottom_to_lo`` correct over those sub-intervals. ``gravity_vs``
(two-phase) always uses the two sub-interval corrections ``P_c_ab``, ``P_c_ba``:
``p_ab = p + P_c_ab`` in compression and ``p_ba = p_ab + P_c_ba`` in decompression.
With ``k_c = k_d`` it therefore differs from ``gravity`` (two corrections instead of one);
``tests/test_maps.py`` measures by how much.
"""

from __future__ import annotations

import casadi as ca

from ..layouts import POLAR
from .base import StanceMap
from .common import PHASE_BOTTOM, mean_radius, momentum, phase_liftoff, radial_rate, sweep
from .geyer import geyer_compression, geyer_decompression

__all__ = ["Gravity", "GravityVS", "correction"]


def correction(arc_, phi_i, phi_f, th_i, th_f, par):
    """``P_c`` of eq. 3.3 over the arc between phases ``phi_i`` and ``phi_f`` [kg m^2/s]."""
    m, l0, g = par["m"], par["l0"], par["g"]
    dt = (phi_f - phi_i) / arc_.w_hat
    q_rav = mean_radius(arc_, phi_f - phi_i, ca.cos(phi_i), ca.cos(phi_f), l0)
    return dt * m * g * q_rav * (ca.sin(th_i) + ca.sin(th_f)) / 2


def _corrected_compression(guard, q_td, p, k, par):
    a0, phi0, q_b0, _ = geyer_compression(guard, q_td, p, k, par)
    p_hat = p + correction(a0, phi0, PHASE_BOTTOM, q_td[POLAR.theta], q_b0[POLAR.theta], par)
    return geyer_compression(guard, q_td, p_hat, k, par)[2:]


def _corrected_decompression(guard, q_b, p, k, r_lo, par):
    a0, phi0, q0, _ = geyer_decompression(guard, q_b, p, k, r_lo, par)
    p_hat = p + correction(a0, PHASE_BOTTOM, phi0, q_b[POLAR.theta], q0[POLAR.theta], par)
    return geyer_decompression(guard, q_b, p_hat, k, r_lo, par)[2:]


class Gravity(StanceMap):
    """Geyer's map with the gravity correction over the whole stance (section 3.2).

    Single stiffness ``k = k_c``.
    """

    name = "gravity"
    description = "Arslan's gravity-corrected Geyer map, P_c of eq. 3.3 over the stance (sec. 3.2)"

    def td_to_bottom(self, guard, q_td, u, par):
        return _corrected_compression(guard, q_td, momentum(q_td, par["m"]), u["k_c"], par)

    def bottom_to_lo(self, guard, q_b, u, par, E=None):
        return _corrected_decompression(guard, q_b, momentum(q_b, par["m"]), self.k_decompression(u),
                                        u["r_lo"], par)

    def td_to_lo(self, guard, q_td, u, par):
        m, l0 = par["m"], par["l0"]
        k, r_lo = u["k_c"], u["r_lo"]
        p = momentum(q_td, m)

        def one_arc(p_):
            a_, phi_td, _, _ = geyer_compression(guard, q_td, p_, k, par)
            phi_lo = phase_liftoff(guard, a_, r_lo / l0 - 1)
            dt, dth = sweep(a_, phi_td, phi_lo)
            return a_, phi_td, phi_lo, dt, q_td[POLAR.theta] + dth

        a0, phi_td0, phi_lo0, _, th_lo0 = one_arc(p)
        p_hat = p + correction(a0, phi_td0, phi_lo0, q_td[POLAR.theta], th_lo0, par)
        a1, _, phi_lo1, dt, th_lo = one_arc(p_hat)
        return self.state(th_lo, p_hat / (m * r_lo**2), r_lo, radial_rate(a1, phi_lo1, l0)), dt


class GravityVS(Gravity):
    """Two-phase form: separate corrections ``P_c_ab`` (compression, ``k_c``) and ``P_c_ba``
    (decompression, ``k_d``) on the simple VS map (end of section 3.3.1)."""

    name = "gravity_vs"
    description = "two-phase gravity-corrected map, P_c_ab and P_c_ba (sec. 3.3.1)"
    two_phase = True
    td_to_lo = StanceMap.td_to_lo  # corrected per subphase, not once over the stance
