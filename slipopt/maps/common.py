"""SX building blocks shared by the analytic stance maps.

Every map works on the polar touchdown (or bottom) state ``q = [theta, theta_dot, r, r_dot]``
about the toe, with the ground of the toe at height 0 (eq. 2.7's frame), and returns states in
the same coordinates. The pieces here are the formulas that several maps share, each written once:

* the radial sinusoid of Geyer et al. (eqs. 2.15 to 2.22): ``r = l0 (1 + a + b sin(phi))``
  with phase ``phi = omega_hat_0 t``;
* the Hamiltonian energy (eq. 2.23's ``H``) and its inverse ``H_dagger`` (eq. 2.23, with the
  square root closed as in spec-notes erratum 3);
* a ``Guard`` that clips ``sqrt`` and ``asin`` arguments into their domains and records whether
  clipping was needed, so every map returns a validity flag instead of NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from ..dynamics.stance import stance_energy
from ..layouts import POLAR

__all__ = ["Guard", "Arc", "arc", "arc_through", "sweep", "sweep_cos", "mean_radius", "radius",
           "radial_rate", "phase_touchdown", "phase_liftoff", "PHASE_BOTTOM", "energy",
           "geyer_energy", "h_dagger", "momentum", "bottom_energy_residual"]

#: Phase of the bottom on the sinusoid, eq. 2.18.
PHASE_BOTTOM = 1.5 * math.pi


class Guard:
    """Collects domain conditions of ``sqrt``/``asin`` arguments; ``valid`` is their conjunction."""

    def __init__(self):
        self.conditions = []

    def sqrt(self, x):
        self.conditions.append(x >= 0)
        return ca.sqrt(ca.fmax(x, 0))

    def asin(self, z):
        self.conditions.append(ca.logic_and(z >= -1, z <= 1))
        return ca.asin(ca.fmin(ca.fmax(z, -1), 1))

    def positive(self, x):
        self.conditions.append(x > 0)
        return x

    @property
    def valid(self):
        v = ca.SX(1)
        for c in self.conditions:
            v = ca.logic_and(v, c)
        return v


@dataclass(frozen=True)
class Arc:
    """Parameters of one sinusoidal radial arc: ``rho = a + b sin(phi)``, ``phi = w_hat t``.

    ``omega = p_theta / (m l0^2)`` [rad/s] is the (assumed constant) scaled angular momentum.
    """

    a: object
    b: object
    w_hat: object
    omega: object


def momentum(q, m):
    """Angular momentum about the toe, ``p_theta = m r^2 theta_dot`` [kg m^2/s]."""
    return m * q[POLAR.r] ** 2 * q[POLAR.theta_dot]


def energy(q, k, m, l0, g):
    """Hamiltonian energy of the stance (eq. 2.23's H, toe ground at 0) [J]: the exact
    simulator's stance energy, inlined."""
    return stance_energy()(q, k, 0, m, l0, g)


def geyer_energy(q, p, k, m, l0, g):
    """Energy of eq. 2.14 (``cos(theta) ~ 1``) with angular momentum ``p`` [J]."""
    r, rd = q[POLAR.r], q[POLAR.r_dot]
    return m * rd**2 / 2 + p**2 / (2 * m * r**2) + k * (l0 - r) ** 2 / 2 + m * g * r


def h_dagger(guard, r, th, p, E, k, m, l0, g):
    """Radial momentum magnitude ``|p_r| = H_dagger(r, theta, p_theta, E)`` (eq. 2.23)."""
    return guard.sqrt(2 * m * (E - k * (l0 - r) ** 2 / 2 - m * g * r * ca.cos(th)) - p**2 / r**2)


def _linearised(omega, k, m, l0, g_eff, r_lin=None):
    """Frequency ``w_hat`` and offset ``a`` of the radial equation
    ``r'' = p^2/(m^2 r^3) + k (l0 - r)/m - g_eff`` linearised about the leg length ``r_lin``:
    ``w^2 = k/m + 3 p^2 / (m^2 r_lin^4)``, centre ``r_lin + F(r_lin) / w^2``. The default
    ``r_lin = l0`` gives Geyer's ``omega_hat_0`` and ``a`` (eq. 2.16)."""
    if r_lin is None:
        w_hat = ca.sqrt(k / m + 3 * omega**2)
        return w_hat, (omega**2 - g_eff / l0) / w_hat**2
    pm2 = (omega * l0**2) ** 2  # (p / m)^2
    w_hat = ca.sqrt(k / m + 3 * pm2 / r_lin**4)
    force = pm2 / r_lin**3 + k * (l0 - r_lin) / m - g_eff
    return w_hat, (r_lin + force / w_hat**2) / l0 - 1


def arc(guard, omega, eps, k, m, l0, g, g_eff=None):
    """Geyer's arc (eqs. 2.15, 2.16) from ``omega`` and the scaled energy ``eps = 2E/(m l0^2)``.

    ``g_eff`` replaces ``g`` in the offset ``a`` (default ``g``, as printed).
    """
    w_hat, a = _linearised(omega, k, m, l0, g if g_eff is None else g_eff)
    b = guard.sqrt(a**2 + (eps - omega**2 - 2 * g / l0) / w_hat**2)
    return Arc(a, guard.positive(b), w_hat, omega)


def arc_through(guard, omega, rho0, rho_dot0, k, m, l0, g_eff, r_lin=None):
    """The sinusoidal arc through ``(rho0, rho_dot0)`` (``rho_dot0 = r_dot / l0`` [1/s]),
    linearised about ``r_lin`` (``_linearised``; default ``l0``). The amplitude follows from
    the given point, not from an energy, so the arc passes exactly through it.
    """
    w_hat, a = _linearised(omega, k, m, l0, g_eff, r_lin)
    b = ca.sqrt((rho0 - a) ** 2 + (rho_dot0 / w_hat) ** 2)
    return Arc(a, guard.positive(b), w_hat, omega)


def phase_touchdown(guard, arc_, rho_td):
    """Touchdown phase on the arc, eq. 3.6: ``pi - asin((rho_td - a) / b)``."""
    return math.pi - guard.asin((rho_td - arc_.a) / arc_.b)


def phase_liftoff(guard, arc_, rho_lo):
    """Liftoff phase on the arc, eq. 3.12: ``2 pi + asin((rho_lo - a) / b)``."""
    return 2 * math.pi + guard.asin((rho_lo - arc_.a) / arc_.b)


def radius(arc_, phi, l0):
    """Leg length at phase ``phi``, eq. 2.16 [m]."""
    return l0 * (1 + arc_.a + arc_.b * ca.sin(phi))


def radial_rate(arc_, phi, l0):
    """Leg length rate at phase ``phi`` [m/s]."""
    return l0 * arc_.b * arc_.w_hat * ca.cos(phi)


def sweep(arc_, phi0, phi1):
    """Time and leg-angle change between two phases of an arc, eqs. 2.21, 3.5, 3.10.

    Returns ``(dt, dtheta)``: ``dt = (phi1 - phi0) / w_hat`` and
    ``dtheta = omega (1 - 2a) dt + (2 b omega / w_hat) (cos(phi1) - cos(phi0))``.
    """
    dt = (phi1 - phi0) / arc_.w_hat
    return dt, sweep_cos(arc_, dt, ca.cos(phi0), ca.cos(phi1))


def sweep_cos(arc_, dt, cos0, cos1):
    """``dtheta`` of eq. 2.21 from the duration and the cosines of the two phases."""
    return arc_.omega * (1 - 2 * arc_.a) * dt + 2 * arc_.b * arc_.omega / arc_.w_hat * (cos1 - cos0)


def mean_radius(arc_, dphi, cos0, cos1, l0):
    """Time-mean leg length over ``dphi`` of phase (the integral of eq. 2.16, section 3.2.1's
    ``q_rav``) [m]."""
    return l0 * (1 + arc_.a) - arc_.b * l0 * (cos1 - cos0) / dphi


def bottom_energy_residual(r, p, cos_b, E, k, m, l0, g):
    """``f(r) = p^2/(2 m r^2) + k (l0 - r)^2/2 + m g r cos_b - E`` and ``df/dr``: the energy
    balance at a bottom (``r_dot = 0``) of leg length ``r``; ``r^2 f`` is eq. 3.26's quartic."""
    f = p**2 / (2 * m * r**2) + k * (l0 - r) ** 2 / 2 + m * g * r * cos_b - E
    df = -p**2 / (m * r**3) - k * (l0 - r) + m * g * cos_b
    return f, df
