"""``near_exact``: the stance integrated, not approximated, as a map like the others.

The stance ODE (``dynamics.stance.stance_expressions``, the exact simulator's) is integrated in
SX by a fixed number of RK8 steps (``dynamics.tableau``) per subphase, and the bottom
(``r_dot = 0``) and the lift-off (``r = r_lo``, rising) are found by a fixed number of Newton
corrections of the subphase's duration, each one more RK8 step from the last state. The
derivative of the event function along the flow is the ODE itself (``d r_dot / dt = r_ddot``,
``d r / dt = r_dot``), so no differentiation of the integrator is needed.

The first guess of each duration is the linear spring's about gravity's equilibrium
``rho_eq = -m g / k`` (cos(theta) = 1): for the compression the quarter-period phase at which
``rho' = 0``, for the decompression the phase at which ``rho`` returns to ``r_lo - l0``. It is
within a few per cent of the true time over the whole control box, which the corrections then
remove.

Differentiable, vectorised and code-generated like every map; no iteration to convergence at
run time (every loop is unrolled at a fixed length). The stance ignores the wind, as every
map's does. ``valid`` holds where both events are met to ``EVENT_TOL`` after the corrections,
the durations are positive, the leg stays longer than zero and the body leaves the ground
rising: the fallback where a closed form is not good enough.
"""

from __future__ import annotations

import math

import casadi as ca

from ..dynamics.stance import stance_expressions
from ..dynamics.tableau import rk8_step
from ..layouts import POLAR
from .base import StanceMap
from .common import Guard

__all__ = ["NearExact", "STEPS", "NEWTON", "COARSE", "EVENT_TOL"]

#: RK8 steps per subphase of the fine pass (8 keep the apex within 1e-9 of the reference)
STEPS = 8
#: Newton corrections of each event time per pass, one RK8 step each
NEWTON = 2
#: RK8 steps per subphase of the coarse pass that fixes the event time
COARSE = 4
#: how close to its event a subphase must end to be valid [m/s for the bottom, m for lift-off]
EVENT_TOL = 1e-8


def _flow(q, k, par, t, steps):
    """The stance state after ``t`` [s] from ``q``, by ``steps`` equal RK8 steps (no wind)."""
    m, l0, g = par["m"], par["l0"], par["g"]
    h = t / steps
    for _ in range(steps):
        q = rk8_step(lambda y: stance_expressions(y, k, m, l0, g, 0), q, h)
    return q


def _rate(q, k, par):
    return stance_expressions(q, k, par["m"], par["l0"], par["g"], 0)


def _locate(q0, k, par, t, event, coarse, steps, newton):
    """The state and time [s] where ``event(q, q_dot)`` (a value and its rate along the flow)
    crosses zero, from ``q0`` and a first guess ``t``: a coarse pass (``coarse`` RK8 steps and
    ``newton`` corrections of one RK8 step each) fixes the time, and the fine pass
    (``steps`` steps to that time and ``newton`` corrections, now tiny) the state; a
    correction's step is never long enough to lose accuracy."""
    for n in (coarse, steps):
        q = _flow(q0, k, par, t, n)
        for _ in range(newton):
            value, rate = event(q, _rate(q, k, par))
            dt = -value / rate
            q = rk8_step(lambda y: _rate(y, k, par), q, dt)
            t = t + dt
    return q, t


class NearExact(StanceMap):
    """The stance by fixed-step RK8 with Newton-located events (module docstring)."""

    name = "near_exact"
    description = ("the stance ODE integrated in SX (8 RK8 steps a subphase, events by Newton "
                   "corrections): near the exact simulator, the fallback of the closed forms")
    two_phase = True
    guide = "momentum_vs"

    def __init__(self, steps: int = STEPS, newton: int = NEWTON, coarse: int = COARSE):
        self.steps, self.newton, self.coarse = int(steps), int(newton), int(coarse)

    def key(self) -> tuple:
        return (self.name, self.steps, self.newton, self.coarse)

    def error_chain(self) -> list[StanceMap]:
        """Half the steps in both passes: its disagreement bounds this map's error (RK8's
        error falls as ``h^8``); none below one step."""
        if self.steps < 2:
            return []
        return [NearExact(self.steps // 2, self.newton, max(1, self.coarse // 2))]

    def td_to_bottom(self, guard: Guard, q_td, u, par):
        k, m, l0, g = u["k_c"], par["m"], par["l0"], par["g"]
        omega = ca.sqrt(k / m)
        # the linear spring about gravity's equilibrium: rho = rho_eq + A cos + B sin
        a = q_td[POLAR.r] - l0 + m * g / k
        b = q_td[POLAR.r_dot] / omega
        t = ca.atan2(-b, -a) / omega
        t = ca.if_else(t > 0, t, 0.5 * math.pi / omega)
        q, t = _locate(q_td, k, par, t, lambda q, qd: (q[POLAR.r_dot], qd[POLAR.r_dot]),
                       self.coarse, self.steps, self.newton)
        guard.positive(EVENT_TOL - ca.fabs(q[POLAR.r_dot]))
        guard.positive(t)
        guard.positive(q[POLAR.r])
        return q, t

    def bottom_to_lo(self, guard: Guard, q_b, u, par, E=None):
        k, m, l0, g = u["k_d"], par["m"], par["l0"], par["g"]
        omega = ca.sqrt(k / m)
        eq = -m * g / k
        c = (u["r_lo"] - l0 - eq) / ca.fmin(q_b[POLAR.r] - l0 - eq, -1e-12)
        t = ca.acos(ca.fmin(ca.fmax(c, -1), 1)) / omega
        t = ca.if_else(t > 0, t, 0.5 * math.pi / omega)
        q, t = _locate(q_b, k, par, t, lambda q, qd: (q[POLAR.r] - u["r_lo"], qd[POLAR.r]),
                       self.coarse, self.steps, self.newton)
        guard.positive(EVENT_TOL - ca.fabs(q[POLAR.r] - u["r_lo"]))
        guard.positive(t)
        guard.positive(q[POLAR.r_dot])
        return q, t
