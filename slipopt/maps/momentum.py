"""slipopt's own stance maps: ``momentum`` and its two-phase form ``momentum_vs``.

Closed-form (no iteration to convergence, no ODE integration), built from three observations
on where Geyer's and the gravity-corrected maps lose accuracy on non-symmetric steps:

1. **The sweep depends on the mean angular momentum, the liftoff rate on its final value.**
   Gravity's torque ``m g r sin(theta)`` changes ``p_theta`` through stance. Along each subphase
   the torque is integrated on a fixed set of nodes of the current radial arc (trapezoid rule,
   eq. 3.2's n-point idea carried to the cumulative integral), giving ``p_theta(t)``; the leg
   sweep uses the mean of ``p_theta`` weighted by ``1/r^2`` (exactly the weight of
   ``theta_dot = p_theta / (m r^2)``), and the liftoff rate uses the final ``p_theta``.
2. **The sweep of the radial sinusoid has a closed form without Geyer's Taylor step.**
   With ``1 + rho = A - B cos(x)`` (``x`` the phase from the bottom),
   ``int dt / (1 + rho)^2`` is elementary (``_j2``), so ``theta`` along the arc carries no
   ``|rho| << 1`` error (Geyer's ``theta_dot ~ omega (1 - 2 rho)``, eq. 2.21, does).
3. **The true energy fixes the liftoff radial speed.** ``r_dot_lo`` comes from the Hamiltonian
   (eq. 2.23) at the liftoff angle, momentum and leg length, with ``E_ba = E_ab +
   (k_d - k_c)(l0 - r_b)^2 / 2`` (eq. 3.15); the bottom length is the arc's, refined by one
   Newton step on the same energy at the bottom angle and momentum.

Each subphase is computed twice: once on Geyer's arc with the starting momentum, once on the arc
with the mean momentum and the mean ``cos(theta)`` in place of ``cos = 1`` for gravity along the
leg; the torque is then re-evaluated on the final arc. Arcs pass through the subphase's starting
state (``arc_through``), so touchdown and bottom are met exactly.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca

from ..layouts import POLAR
from .base import StanceMap
from .common import (
    PHASE_BOTTOM,
    Guard,
    arc_through,
    bottom_energy_residual,
    energy,
    h_dagger,
    mean_radius,
    momentum,
    phase_liftoff,
    sweep_cos,
)

__all__ = ["Momentum", "MomentumVS"]

#: nodes per subphase for the torque and mean-momentum quadratures (final pass, first pass)
NODES = 3
FIRST_NODES = 2


def _j2_sc(arc_, sin_x, cos_x):
    """Antiderivative of ``1 / (A - B cos(x))^2`` in ``x`` for ``|x| < pi`` (``A > B > 0``),
    from ``sin(x)`` and ``cos(x)`` (``tan(x/2) = sin / (1 + cos)``)."""
    A, B = 1 + arc_.a, arc_.b
    # kept finite where the arc leaves its domain (A <= B: a leg through zero length, flagged
    # invalid by the subphase), so that a solver never meets NaN; unchanged where A > B
    s2 = ca.fmax(A**2 - B**2, 1e-300)
    j1 = 2 / ca.sqrt(s2) * ca.atan(ca.sqrt((A + B) / ca.fmax(A - B, 1e-300)) * sin_x / (1 + cos_x))
    return B * sin_x / (s2 * (A - B * cos_x)) + A / s2 * j1


def _trap_cum(f, t):
    out = [0]
    for i in range(1, len(f)):
        out.append(out[-1] + (t[i] - t[i - 1]) * (f[i] + f[i - 1]) / 2)
    return out


class _Subphase:
    """One pass over a subphase, or over its share ``frac`` from the current state (a piece of
    ``SplitVS``): arc, nodes, torque, momentum profile.

    The arc passes through the starting state; its phase from the bottom ``x`` (``rho = a -
    b cos(x)``, ``rho_dot = b w_hat sin(x)``) runs from the state's phase to ``x0 + frac (x_end -
    x0)``, ``x_end`` the bottom (``x = 0``) or the lift-off (``rho = rho_end``, rising)."""

    def __init__(self, guard, th0, p0, rho0, rhod0, k, kind, rho_end, par, omega, g_eff,
                 r_lin=None, nodes=None, frac=1.0):
        nodes = NODES if nodes is None else nodes
        m, l0 = par["m"], par["l0"]
        self.arc = a_ = arc_through(guard, omega, rho0, rhod0, k, m, l0, g_eff, r_lin)
        x0 = ca.atan2(rhod0 / a_.w_hat, a_.a - rho0)
        if kind == "c":
            x_end = 0
        else:
            # the lift-off's phase on this arc; a piece short of it need not reach rho_end yet
            # (the last one must, and is guarded): unguarded, its clipped phase is the arc's top
            x_end = phase_liftoff(guard if frac == 1 else Guard(), a_, rho_end) - PHASE_BOTTOM
        guard.conditions.append(1 + a_.a - a_.b > 0)  # the arc stays at positive leg length
        eps = 1e-9
        # kept inside (-pi, pi) where _j2 is continuous
        x0 = ca.fmin(ca.fmax(x0, -math.pi + eps), math.pi - eps)
        x1 = ca.fmin(ca.fmax(x0 + frac * (x_end - x0), -math.pi + eps), math.pi - eps)
        self.x0, self.x1 = x0, x1
        # node sines and cosines by rotation: equally spaced phases need only two trig pairs
        dx = (x1 - x0) / nodes
        cd, sd = ca.cos(dx), ca.sin(dx)
        # the start's own phase, without trigonometry: the arc passes through it
        c, s = [(a_.a - rho0) / a_.b], [rhod0 / (a_.w_hat * a_.b)]
        for _ in range(nodes):
            c, s = c + [c[-1] * cd - s[-1] * sd], s + [s[-1] * cd + c[-1] * sd]
        self.t = [j * dx / a_.w_hat for j in range(nodes + 1)]
        self.r = [l0 * (1 + a_.a - a_.b * cj) for cj in c]
        #: leg length rate at the end [m/s]
        self.r_dot = l0 * a_.b * a_.w_hat * s[-1]
        self.sin_x, self.cos_x = s, c
        self.th0, self.p0, self.par = th0, p0, par

    def nodes_theta_linear(self, p_mean):
        """``theta`` at the nodes on Geyer's linearised sweep (eq. 2.21; ``cos(phi) = sin(x)``):
        cheaper, for the first pass's torque estimate."""
        a_ = replace(self.arc, omega=p_mean / (self.par["m"] * self.par["l0"] ** 2))
        return [self.th0 + sweep_cos(a_, tj, self.sin_x[0], sj) for tj, sj in zip(self.t, self.sin_x, strict=True)]

    def nodes_theta(self, p_mean):
        """``theta`` at the nodes for a constant momentum, exact in ``rho`` (``_j2``)."""
        m, l0 = self.par["m"], self.par["l0"]
        c = p_mean / (m * l0**2 * self.arc.w_hat)
        j = [_j2_sc(self.arc, sj, cj) for sj, cj in zip(self.sin_x, self.cos_x, strict=True)]
        return [self.th0 + c * (jk - j[0]) for jk in j]

    def sweep(self, p_mean):
        """Leg-angle change over the subphase for a constant momentum, exact in ``rho``."""
        m, l0 = self.par["m"], self.par["l0"]
        return p_mean / (m * l0**2 * self.arc.w_hat) * (
            _j2_sc(self.arc, self.sin_x[-1], self.cos_x[-1]) - _j2_sc(self.arc, self.sin_x[0], self.cos_x[0]))

    def momentum(self, th):
        """``p_theta`` at the nodes from the torque on angles ``th``; its ``1/r^2``-weighted mean;
        and the time-mean of ``cos(theta)``."""
        m, g = self.par["m"], self.par["g"]
        tau = [m * g * r * ca.sin(a) for r, a in zip(self.r, th, strict=True)]
        p = [self.p0 + dp for dp in _trap_cum(tau, self.t)]
        w = [1 / r**2 for r in self.r]
        num = _trap_cum([wi * pi for wi, pi in zip(w, p, strict=True)], self.t)[-1]
        den = _trap_cum(w, self.t)[-1]
        T = ca.fmax(self.t[-1], 1e-12)
        cos_mean = _trap_cum([ca.cos(a) for a in th], self.t)[-1] / T
        return p, num / den, cos_mean

    def mean_length(self):
        """Time-mean of the leg length over the subphase [m], exact on the arc."""
        return mean_radius(self.arc, ca.fmax(self.x1 - self.x0, 1e-12), self.sin_x[0],
                           self.sin_x[-1], self.par["l0"])


class MomentumVS(StanceMap):
    """slipopt's mean-momentum, energy-consistent map with two-phase stiffness (module doc)."""

    name = "momentum_vs"
    guide = "simple_vs"  # the two-phase Geyer map: a fifth of the cost
    description = ("slipopt: torque-integrated mean momentum, exact-in-rho sweep, energy-consistent "
                   "liftoff; two-phase (k_c, k_d)")
    two_phase = True
    energy_consistent = True

    #: pieces per subphase (``SplitVS`` splits), nodes of the final and of the first pass
    pieces = 1
    nodes = NODES
    first_nodes = FIRST_NODES

    def _piece(self, guard, th0, p0, rho0, rhod0, k, kind, rho_end, par, frac):
        m, l0, g = par["m"], par["l0"], par["g"]
        first = _Subphase(guard, th0, p0, rho0, rhod0, k, kind, rho_end, par, p0 / (m * l0**2), g,
                          nodes=self.first_nodes, frac=frac)
        _, p_mean, cos_mean = first.momentum(first.nodes_theta_linear(p0))
        final = _Subphase(guard, th0, p0, rho0, rhod0, k, kind, rho_end, par,
                          p_mean / (m * l0**2), g * cos_mean, first.mean_length(),
                          nodes=self.nodes, frac=frac)
        p, p_mean, _ = final.momentum(final.nodes_theta(p_mean))
        return final, th0 + final.sweep(p_mean), p[-1]

    def _subphase(self, guard, q0, k, kind, rho_end, par, pieces=None):
        """The subphase from polar state ``q0`` in ``pieces`` pieces, each over an equal share
        of the phase left on its own arc (``1/pieces``, ``1/(pieces - 1)``, ..., 1): the end's
        ``(theta, p_theta, r, r_dot)`` and the duration [s]."""
        m, l0 = par["m"], par["l0"]
        pieces = self.pieces if pieces is None else pieces
        th, p, r, rd, t = q0[POLAR.theta], momentum(q0, m), q0[POLAR.r], q0[POLAR.r_dot], 0
        for j in range(pieces):
            sub, th, p = self._piece(guard, th, p, r / l0 - 1, rd / l0, k, kind, rho_end, par,
                                     1.0 / (pieces - j))
            r, rd, t = sub.r[-1], sub.r_dot, t + sub.t[-1]
        return th, p, r, rd, t

    def td_to_bottom(self, guard, q_td, u, par, pieces=None):
        m, l0, g = par["m"], par["l0"], par["g"]
        k = u["k_c"]
        th_b, p_b, r, _, t = self._subphase(guard, q_td, k, "c", None, par, pieces)
        E = energy(q_td, k, m, l0, g)
        # one Newton step on the energy at the bottom (r_dot = 0) refines the arc's bottom
        f, df = bottom_energy_residual(r, p_b, ca.cos(th_b), E, k, m, l0, g)
        r_b = ca.if_else(df < 0, r - f / ca.fmin(df, -1e-300), r)
        r_b = guard.positive(ca.fmin(r_b, q_td[POLAR.r]))
        return self.state(th_b, p_b / (m * r_b**2), r_b, 0), t

    def bottom_to_lo(self, guard, q_b, u, par, E=None, pieces=None):
        m, l0, g = par["m"], par["l0"], par["g"]
        k = self.k_decompression(u)
        r_lo = u["r_lo"]
        if E is None:
            E = energy(q_b, k, m, l0, g)
        guard.conditions.append(r_lo > q_b[POLAR.r])
        th_lo, p_lo, _, _, t = self._subphase(guard, q_b, k, "d", r_lo / l0 - 1, par, pieces)
        rd = h_dagger(guard, r_lo, th_lo, p_lo, E, k, m, l0, g) / m
        return self.state(th_lo, p_lo / (m * r_lo**2), r_lo, rd), t


class Momentum(MomentumVS):
    """The single-stiffness form (``k = k_c``) of slipopt's map."""

    name = "momentum"
    guide = "geyer"
    description = ("slipopt: torque-integrated mean momentum, exact-in-rho sweep, energy-consistent "
                   "liftoff; single stiffness")
    two_phase = False
