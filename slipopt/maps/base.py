"""The interface every analytic stance map implements.

A map is an object with three SX-level methods on the polar state about the toe (toe ground at
height 0); ``slipopt.maps.functions`` turns them into named ``casadi.Function`` objects and
composes the apex return map (eq. 5.1) with the flight maps.

``u`` is a dict of SX with the ``CONTROL`` layout's keys (``theta_td, r_td, r_lo, k_c, k_d``) and
``par`` one with ``m, l0, g``. Each method returns ``(q, t)``: the polar end state in the ``POLAR``
layout and the duration [s]; domain conditions go into the ``Guard``.
"""

from __future__ import annotations

from ..layouts import POLAR
from .common import Guard, energy

__all__ = ["StanceMap"]


class StanceMap:
    """Base class: ``td_to_lo`` defaults to ``bottom_to_lo`` after ``td_to_bottom``."""

    #: the model name: ``slipopt models``, ``"model"`` in JSON, ``slipopt.models.get``
    name = "base"
    #: one line for ``slipopt models``
    description = ""
    #: False for single-stiffness maps: they need ``k_d == k_c``
    two_phase = False
    #: True when the liftoff speed comes from the true energy, so that the predicted apex energy
    #: changes by exactly the spring energies of eqs. 5.3 and 3.14 (no wind): for such a map a
    #: deadbeat target's height and speed are one condition
    energy_consistent = False
    #: a cheaper map whose deadbeat solution starts this map's (``control.guides``; None: the
    #: grid of starting points alone). Worth it only for a map several times dearer to evaluate
    #: than its guide: the guide's own grid then costs a fraction of this map's.
    guide: str | None = None

    def td_to_bottom(self, guard: Guard, q_td, u, par):
        raise NotImplementedError

    def bottom_to_lo(self, guard: Guard, q_b, u, par, E=None):
        """``E``: the decompression's energy when known (eq. 3.15); maps that need it compute
        it from the bottom state otherwise."""
        raise NotImplementedError

    def td_to_lo(self, guard: Guard, q_td, u, par):
        q_b, t_b = self.td_to_bottom(guard, q_td, u, par)
        q_lo, t_d = self.bottom_to_lo(guard, q_b, u, par, self.decompression_energy(q_td, q_b, u, par))
        return q_lo, t_b + t_d

    def k_decompression(self, u):
        """Stiffness after the bottom: ``k_d``, or ``k_c`` for a single-stiffness map."""
        return u["k_d"] if self.two_phase else u["k_c"]

    def decompression_energy(self, q_td, q_b, u, par):
        """``E_ba = E_ab + (k_d - k_c)(l0 - r_b)^2 / 2`` (eqs. 3.14, 3.15), ``E_ab`` the true
        touchdown energy; ``k_d`` is ``k_c`` for single-stiffness maps."""
        m, l0, g = par["m"], par["l0"], par["g"]
        k_d = self.k_decompression(u)
        return energy(q_td, u["k_c"], m, l0, g) + (k_d - u["k_c"]) * (l0 - q_b[POLAR.r]) ** 2 / 2

    def error_chain(self) -> list[StanceMap] | None:
        """Ever more accurate maps whose successive disagreements bound this map's error
        (``functions.error_function_of``): ``|M - C1| + |C1 - C2| + ...`` by the triangle inequality,
        the last map's own error taken as at most its disagreement with the one before (each
        link is several times more accurate than the last; docs/maps.md, "Error estimates").
        ``None`` (the default): the catalogue's judge, ``split_vs`` and its own chain
        (``functions.error_chain``; resolved there, since the catalogue imports every map)."""
        return None

    def key(self) -> tuple:
        """Identifies the symbolic definition (for caching compiled code)."""
        return (self.name,)

    @staticmethod
    def state(th, thd, r, rd):
        """The polar state ``(theta, theta_dot, r, r_dot)`` as an SX column (``POLAR``)."""
        return POLAR.pack(theta=th, theta_dot=thd, r=r, r_dot=rd)
