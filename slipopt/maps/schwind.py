"""Schwind and Koditschek's iterative mean-value stance map (section 2.2.2) and its two-phase
form (section 3.3.2).

Along a subphase the leg length ``q_r`` is the independent variable (eqs. 2.24 to 2.26)::

    dt/dq_r = m / p_r,   dtheta/dq_r = p_theta / (q_r^2 p_r),   dp_theta/dq_r = m^2 g q_r sin(theta) / p_r

with ``|p_r| = H_dagger(q_r, theta, p_theta, E)`` (eq. 2.23, erratum 3); ``p_r < 0`` in
compression, ``> 0`` in decompression. Each integral from the subphase's start ``r_0`` to ``q_r``
is replaced by its integrand at a mean-value point ``xi`` times the interval (eqs. 2.31-2.33),
and iterate ``n + 1`` uses iterate ``n`` at ``xi``::

    theta_{n+1}(q_r) = theta_0 + p_n(xi) (q_r - r_0) / (xi^2 H_n)   (sign of p_r)
    p_{n+1}(q_r)     = p_0 + m^2 g xi sin(theta_n(xi)) (q_r - r_0) / H_n
    t_{n+1}(q_r)     = t_0 + m |q_r - r_0| / H_n,   H_n = H_dagger(xi, theta_n(xi), p_n(xi), E)

so iterate ``n`` evaluates the zeroth iterate at ``n`` nested points (a closed form whose size
grows linearly with ``n``).

Readings taken (all documented in docs/maps.md):

* ``xi``: the thesis's ``xi = 3 q_b / 4 + q_r / 4`` for the bottom-to-liftoff map (Theorem 1,
  weight on the bottom, where ``p_r -> 0``). For touchdown-to-bottom the thesis prints
  ``xi = 3 q_td / 4 + q_r / 4``, weight on touchdown, where nothing is singular;
  ``xi_touchdown="printed"`` keeps that. The default ``"bottom"`` puts the weight on the end
  ``q_r`` of the integral from touchdown, ``xi = 3 q_r / 4 + q_td / 4``, which is the bottom
  when the map is evaluated there, as Theorem 1 asks (the singular end of both integrals is the
  bottom).
* Zeroth iterate: ``zeroth="start"`` (default) holds ``theta`` and ``p_theta`` at their values
  at the subphase's start (touchdown, or the bottom). The nested evaluation points converge to
  that start, so the zeroth iterate is exact where it is evaluated deepest; ``zeroth="geyer"``
  uses Geyer's solution (``theta`` at leg length ``q_r`` on Geyer's arc), the choice section
  3.3.2 suggests. Converged iterates do not depend on the choice.
* Bottom length: ``bottom="quartic"`` solves eq. 3.26 (``cos = 1``, vertical leg at the bottom,
  ``p_theta = p_td``) by safeguarded Newton iterations from a point left of the smaller root,
  where the quartic's energy function is convex and decreasing, so the iterates rise
  monotonically to the root; ``bottom="geyer"`` uses eq. 3.27. The default,
  ``bottom="consistent"``, solves the same energy balance at the bottom with the iterate's own
  bottom angle and momentum in place of those two assumptions (three fixed-point passes). The
  printed choices leave the bottom inconsistent with the energy: the converged map then misses
  a symmetric step by about 2.3 % (quartic), or loses validity from 4 iterations on (eq. 3.27,
  whose bottom lies below the energy's turning point); docs/maps.md has the measurements.
* Energy: the true Hamiltonian at touchdown; in the two-phase form ``E_ba = E_ab +
  (k_d - k_c) (l0 - r_b)^2 / 2`` (eq. 3.15).
* Liftoff radial speed: ``H_dagger`` at the liftoff leg length with the final iterate's angle
  and momentum.
"""

from __future__ import annotations

import casadi as ca

from ..layouts import POLAR
from ..quantities import excerpt
from .base import StanceMap
from .common import (
    PHASE_BOTTOM,
    arc,
    arc_through,
    bottom_energy_residual,
    energy,
    geyer_energy,
    h_dagger,
    momentum,
    phase_liftoff,
    phase_touchdown,
    radius,
    sweep,
)

__all__ = ["Schwind", "IterativeVS", "bottom_length_quartic"]

_NEWTON = 30
_CONSISTENT_PASSES = 3


def bottom_length_quartic(guard, E, p, k, m, l0, g, cos_b=1.0):
    """The bottom leg length of eq. 3.26 [m]: the smaller root of
    ``f(r) = p^2 / (2 m r^2) + k (l0 - r)^2 / 2 + m g r cos_b - E`` (``r^2 f`` is the quartic;
    eq. 3.26 has ``cos_b = 1``, a vertical leg at the bottom).

    ``f`` is convex on ``r > 0`` and positive left of its smaller root; Newton from a point where
    one term alone reaches ``E`` climbs monotonically to that root. The guard records whether
    ``f`` reaches 0 at all.
    """
    r = ca.fmax(ca.fmax(ca.fabs(p) / ca.sqrt(2 * m * ca.fmax(E, 1e-12)),
                        l0 - ca.sqrt(2 * ca.fmax(E, 0) / k)), 1e-6 * l0)
    for _ in range(_NEWTON):
        f, d = bottom_energy_residual(r, p, cos_b, E, k, m, l0, g)
        step = ca.if_else(d < 0, -f / ca.fmin(d, -1e-300), 0)
        r = ca.fmin(r + ca.fmax(step, 0), l0)
    f, _ = bottom_energy_residual(r, p, cos_b, E, k, m, l0, g)
    guard.conditions.append(ca.fabs(f) <= 1e-9 * ca.fmax(ca.fabs(E), 1))
    return r


class IterativeVS(StanceMap):
    """Schwind's iterative map with two-phase stiffness (section 3.3.2).

    Parameters
    ----------
    iterations : int
        Number of mean-value iterations ``n``, 0 to 50 (default 10, as the thesis); 0 is the
        zeroth iterate.
    bottom : {"consistent", "quartic", "geyer"}
        Bottom length (module docstring): default ``"consistent"``, eq. 3.26's energy balance
        with the iterate's own bottom angle and momentum; ``"quartic"`` is eq. 3.26 as printed,
        ``"geyer"`` eq. 3.27.
    xi_touchdown : {"bottom", "printed"}
        Mean-value point of the touchdown-to-bottom map (module docstring), default ``"bottom"``.
    zeroth : {"start", "geyer"}
        Zeroth iterate (module docstring), default ``"start"``.
    """

    name = "iterative_vs"
    description = "two-phase Schwind iterative mean-value map, n iterations (sec. 3.3.2)"
    two_phase = True
    energy_consistent = True

    def __init__(self, iterations: int = 10, bottom: str = "consistent", xi_touchdown: str = "bottom",
                 zeroth: str = "start"):
        if not isinstance(iterations, int) or isinstance(iterations, bool) or not 0 <= iterations <= 50:
            raise ValueError(f"iterations must be an integer in [0, 50], got {excerpt(iterations)}")
        if bottom not in ("quartic", "geyer", "consistent"):
            raise ValueError(f"bottom must be 'quartic', 'geyer' or 'consistent', got {bottom!r}")
        if xi_touchdown not in ("bottom", "printed"):
            raise ValueError(f"xi_touchdown must be 'bottom' or 'printed', got {xi_touchdown!r}")
        if zeroth not in ("start", "geyer"):
            raise ValueError(f"zeroth must be 'start' or 'geyer', got {zeroth!r}")
        self.iterations, self.bottom, self.xi_touchdown = iterations, bottom, xi_touchdown
        self.zeroth = zeroth

    def key(self):
        return (self.name, self.iterations, self.bottom, self.xi_touchdown, self.zeroth)

    def _zeroth(self, q0, p0, arc_, phase_at, phi0):
        """The zeroth iterate ``x -> (theta, p_theta, t)`` of the subphase that starts at
        ``q0`` with momentum ``p0``: its start values (``zeroth="start"``), or Geyer's solution
        on ``arc_``, ``phase_at(x)`` being the arc's phase at leg length ``x`` and ``phi0`` its
        phase at the start."""
        def zeroth(x):
            if self.zeroth == "start":
                return q0[POLAR.theta], p0, 0
            phi = phase_at(x)
            _, dth = sweep(arc_, phi0, phi)
            return q0[POLAR.theta] + dth, p0, (phi - phi0) / arc_.w_hat
        return zeroth

    def _iterate(self, guard, n, x, start, zeroth, E, k, sign, xi_of, par):
        """``(theta_n(x), p_n(x), t_n(x))`` of the subphase that starts at ``start``."""
        m, g = par["m"], par["g"]
        r0, th0, p0, t0 = start
        if n == 0:
            return zeroth(x)
        xi = xi_of(x)
        th_prev, p_prev, _ = self._iterate(guard, n - 1, xi, start, zeroth, E, k, sign, xi_of, par)
        H = guard.positive(h_dagger(guard, xi, th_prev, p_prev, E, k, m, par["l0"], g))
        dr = x - r0
        th = th0 + sign * p_prev * dr / (xi**2 * H)
        p = p0 + sign * m**2 * g * xi * ca.sin(th_prev) * dr / H
        t = t0 + m * ca.fabs(dr) / H
        return th, p, t

    def td_to_bottom(self, guard, q_td, u, par):
        m, l0, g = par["m"], par["l0"], par["g"]
        k = u["k_c"]
        r_td = q_td[POLAR.r]
        p_td = momentum(q_td, m)
        E = energy(q_td, k, m, l0, g)
        # Geyer's arc: the zeroth iterate, and the bottom length of eq. 3.27
        eps = 2 * geyer_energy(q_td, p_td, k, m, l0, g) / (m * l0**2)
        zg = _Guard0()
        a_ = arc(zg, p_td / (m * l0**2), eps, k, m, l0, g)
        if self.bottom == "quartic":
            r_b = bottom_length_quartic(guard, E, p_td, k, m, l0, g)
        else:
            r_b = guard.positive(radius(a_, PHASE_BOTTOM, l0))
        zeroth = self._zeroth(q_td, p_td, a_, lambda x: phase_touchdown(zg, a_, x / l0 - 1),
                              phase_touchdown(zg, a_, r_td / l0 - 1))

        if self.xi_touchdown == "printed":
            xi_of = lambda x: 0.75 * r_td + 0.25 * x  # noqa: E731 - a one-line local formula, named for its use
        else:
            xi_of = lambda x: 0.75 * x + 0.25 * r_td  # noqa: E731 - a one-line local formula, named for its use
        start = (r_td, q_td[POLAR.theta], p_td, 0)
        if self.bottom == "consistent":
            # eq. 3.26 with the iterate's own bottom angle and momentum (instead of theta_b = 0,
            # p_b = p_td), by fixed-point passes: the compression iterates are functions of
            # q_r from touchdown, so only their evaluation point moves
            r_b = bottom_length_quartic(_Guard0(), E, p_td, k, m, l0, g)
            for _ in range(_CONSISTENT_PASSES):
                th, p, _ = self._iterate(_Guard0(), self.iterations, r_b, start, zeroth, E, k, -1,
                                         xi_of, par)
                r_b = bottom_length_quartic(_Guard0(), E, p, k, m, l0, g, ca.cos(th))
        th, p, t = self._iterate(guard, self.iterations, r_b, start, zeroth, E, k, -1, xi_of, par)
        if self.bottom == "consistent":
            # the balance with the final iterate's angle and momentum must still have a root
            bottom_length_quartic(guard, E, p, k, m, l0, g, ca.cos(th))
        return self.state(th, p / (m * r_b**2), r_b, 0), t

    def bottom_to_lo(self, guard, q_b, u, par, E=None):
        m, l0, g = par["m"], par["l0"], par["g"]
        k = self.k_decompression(u)
        r_b, r_lo = q_b[POLAR.r], u["r_lo"]
        p_b = momentum(q_b, m)
        if E is None:  # from a bottom state alone, its own energy (eq. 3.15 in effect)
            E = energy(q_b, k, m, l0, g)
        zg = _Guard0()
        a_ = arc_through(zg, p_b / (m * l0**2), r_b / l0 - 1, 0, k, m, l0, g)
        zeroth = self._zeroth(q_b, p_b, a_, lambda x: phase_liftoff(zg, a_, x / l0 - 1),
                              PHASE_BOTTOM)

        guard.conditions.append(r_lo > r_b)
        th, p, t = self._iterate(guard, self.iterations, r_lo, (r_b, q_b[POLAR.theta], p_b, 0), zeroth, E,
                                 k, 1, lambda x: 0.75 * r_b + 0.25 * x, par)
        rd = h_dagger(guard, r_lo, th, p, E, k, m, l0, g) / m
        return self.state(th, p / (m * r_lo**2), r_lo, rd), t


class Schwind(IterativeVS):
    """Schwind's iterative map (section 2.2.2), single stiffness ``k = k_c``."""

    name = "schwind"
    description = "Schwind & Koditschek iterative mean-value map, n iterations (sec. 2.2.2)"
    two_phase = False


class _Guard0:
    """A guard that records nothing: for the zeroth iterate, whose clipped values are only a
    starting guess and whose domain does not decide validity."""

    conditions: list = []

    def __init__(self):
        self.conditions = []

    def sqrt(self, x):
        return ca.sqrt(ca.fmax(x, 0))

    def positive(self, x):
        return ca.fmax(x, 1e-12)

    def asin(self, z):
        return ca.asin(ca.fmin(ca.fmax(z, -1), 1))
