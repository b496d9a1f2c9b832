"""The deadbeat control modes (chapter 5): which controls each mode frees, and how its energy
relation fixes the others. Every relation is written once, in SX, for the NLPs, the fixed-
iteration solver and the generated C alike.

=========  ===========================  ==========================================
mode       free (``z``)                 fixed by
=========  ===========================  ==========================================
``LLC``    ``theta_td``, ``s``          ``k`` given; ``r_td``, ``r_lo`` from eq. 5.3
``LSC``    ``theta_td``, ``k``          ``k_c = k_d = k``; leg lengths, Table 5.1
``TPSC``   ``theta_td``, ``k_c``        ``r_td = r_lo = l0``; ``k_d``, Table 5.2
``free``   all five controls            an effort cost (slipopt's fourth mode)
=========  ===========================  ==========================================

``dE = E(target) - E(apex)`` is the change of the apex energy ``E = m vx^2 / 2 + m g y`` the step
must make (eq. 5.3). Table 5.1 is used with the sign of its ``dE < 0`` branch corrected
(spec-notes erratum 4): ``r_lo = l0 - sqrt(-2 dE / k)``. Table 5.2 prints
``k_d = k_c - 2 dE / (l0 - r_b)^2``; with this ``dE`` the energy balance of eq. 3.14 (the step
gains ``(k_d - k_c)(l0 - r_b)^2 / 2``, confirmed by the exact simulator) gives
``k_d = k_c + 2 dE / (l0 - r_b)^2``, which is used (docs/conventions.md, erratum 8).

LLC's second free control is the total leg shortening ``s = (l0 - r_td) + (l0 - r_lo)`` [m]
rather than ``r_td``: eq. 5.3 reads ``(l0 - r_td)^2 - (l0 - r_lo)^2 = c`` with ``c = 2 dE / k``,
so ``l0 - r_td = (s + c / s) / 2`` and ``l0 - r_lo = (s - c / s) / 2``, smooth on the whole box
(both legs grow shorter as ``s`` grows, one to one with ``r_td``). Solved for ``r_lo`` from
``r_td`` instead, the relation has an infinite derivative where ``r_lo`` reaches ``l0``, which
is where the targets of LSC-like steps (one leg at rest length) put the solution.

Every bound a relation puts on a fixed control becomes a bound on the free ones where it can
(``box``: LLC's ``r_lo`` bounds ``r_td``; LSC's leg lengths bound ``k``), so those two modes are
boxes only; TPSC's ``k_d`` depends on the bottom length and stays a constraint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca

from ..dynamics import flight
from ..layouts import CONTROL, Layout

__all__ = ["Mode", "LLC", "LSC", "TPSC", "Free", "MODES", "get_mode", "energy_change", "DB_PARAM"]

#: The parameters of a deadbeat problem: the current apex, the target apex, the fixed stiffness
#: of LLC, the ground height under the step, the physical parameters, and the nominal stiffness
#: of the effort cost (free mode).
DB_PARAM = Layout("DB_PARAM", ("x", "y", "vx", "x_target", "y_target", "vx_target", "k",
                               "y_ground", "m", "l0", "g", "f_wind", "k_nom"))


def energy_change(p) -> ca.SX:
    """``dE = E(target) - E(apex)`` [J] from the parameters ``p`` (``DB_PARAM``), eq. 5.3."""
    P = DB_PARAM.unpack(p)
    E = flight.energy()
    e1 = E.call(dict(y=P["y_target"], vx=P["vx_target"], vy=0, m=P["m"], g=P["g"]))["E"]
    e0 = E.call(dict(y=P["y"], vx=P["vx"], vy=0, m=P["m"], g=P["g"]))["E"]
    return e1 - e0


@dataclass(frozen=True)
class Mode:
    """A deadbeat mode: its name, its free controls ``z`` (``layout``) and whether it needs a
    two-phase model. One subclass per mode; what the controllers ask a mode is an attribute or
    a method here, not a test of its name. The methods are SX: ``control`` the full control
    from ``z``, ``box`` the bounds of ``z`` implied by the bounds ``U`` of every control,
    ``constraints`` what the box cannot say.

    Attributes (class level): ``takes_k`` (the caller gives the stiffness, LLC);
    ``least_effort`` (the controls are free and an effort cost picks one, the free mode: the
    target is the NLP's constraint, not its objective); ``bottom_dependent`` (a fixed control
    depends on the model's bottom length, TPSC's ``k_d``, so the relation is a constraint and
    not a box); ``rest_legs`` (the leg lengths the mode keeps at ``l0``, on some steps at
    least: ``l0`` must be inside their bounds); ``second_is_stiffness`` (the second free
    control is a stiffness: the grid of starting points is geometric in it)."""

    name: str
    free: tuple[str, ...]
    two_phase: bool = False
    description: str = ""

    takes_k: ClassVar[bool] = False
    least_effort: ClassVar[bool] = False
    bottom_dependent: ClassVar[bool] = False
    rest_legs: ClassVar[tuple[str, ...]] = ()

    def given_k(self, k: Any) -> Any:
        """``k`` as the caller gives it: required by a mode that ``takes_k`` (LLC's fixed
        stiffness [N/m], a number or an array, checked by the caller), refused by the others
        (``ValueError`` naming why); None for them."""
        if self.takes_k:
            if k is None:
                raise ValueError(f"mode {self.name} needs the leg stiffness k [N/m]")
            return k
        if k is not None:
            raise ValueError(f"k is LLC's fixed stiffness; mode {self.name} chooses its own")
        return None

    @property
    def layout(self) -> Layout:
        return Layout(f"Z_{self.name}", self.free)

    @property
    def second_is_stiffness(self) -> bool:
        return len(self.free) > 1 and self.free[1].startswith("k")

    @property
    def constraint_labels(self) -> tuple[str, ...]:
        """What each row of ``constraints`` is (the judge's words for it)."""
        return ()

    def control(self, z, p, r_b=None) -> dict:
        """The full control (``CONTROL`` fields) from the free controls ``z`` and the
        parameters ``p``; a ``bottom_dependent`` mode needs the model's bottom length ``r_b``
        [m]."""
        return dict(self.layout.unpack(z))

    def free_of(self, u: dict, p) -> ca.SX:
        """The free controls ``z`` of the full control ``u`` (``CONTROL`` fields; the inverse
        of ``control`` on the controls the mode reaches): a warm start from a control."""
        return ca.vertcat(*[u[f] for f in self.free])

    def box(self, p, ulo, uhi):
        """``(lbz, ubz)``: the bounds of ``z`` implied by the bounds ``ulo``, ``uhi`` of every
        control (``CONTROL`` layout) through the mode's relation."""
        lo, hi = CONTROL.unpack(ulo), CONTROL.unpack(uhi)
        return (ca.vertcat(*[lo[f] for f in self.free]), ca.vertcat(*[hi[f] for f in self.free]))

    def constraints(self, u: dict, ulo, uhi) -> list:
        """``(expression, low, high)`` of every bound the box cannot hold."""
        return []


@dataclass(frozen=True)
class LLC(Mode):
    """Leg length control (eq. 5.3): the stiffness is given, the legs change the energy."""

    takes_k: ClassVar[bool] = True

    def control(self, z, p, r_b=None) -> dict:
        Z, P = self.layout.unpack(z), DB_PARAM.unpack(p)
        l0, dE = P["l0"], energy_change(p)
        k = P["k"]
        # eq. 5.3 as (a - b)(a + b) = c with a + b = s (module docstring); box() keeps
        # s >= sqrt(|c|), and s = 0 only with c = 0 (both legs at l0)
        c = 2 * dE / k
        s = Z["s"]
        q = c / ca.fmax(s, 1e-150 * l0)
        return dict(theta_td=Z["theta_td"], r_td=l0 - (s + q) / 2, r_lo=l0 - (s - q) / 2,
                    k_c=k, k_d=k)

    def free_of(self, u: dict, p) -> ca.SX:
        l0 = DB_PARAM.unpack(p)["l0"]
        return ca.vertcat(u["theta_td"], (l0 - u["r_td"]) + (l0 - u["r_lo"]))

    def box(self, p, ulo, uhi):
        P, lo, hi = DB_PARAM.unpack(p), CONTROL.unpack(ulo), CONTROL.unpack(uhi)
        l0, dE = P["l0"], energy_change(p)
        # a = l0 - r_td = (s + c/s)/2 and b = l0 - r_lo = (s - c/s)/2 both grow with s on
        # s >= sqrt(|c|) (where a, b >= 0): each shortening's interval gives one of s, by the
        # larger roots of s^2 - 2 a s + c = 0 and s^2 - 2 b s - c = 0
        c = 2 * dE / P["k"]
        a_lo, a_hi = ca.fmax(l0 - hi["r_td"], 0), ca.fmax(l0 - lo["r_td"], 0)
        b_lo, b_hi = ca.fmax(l0 - hi["r_lo"], 0), ca.fmax(l0 - lo["r_lo"], 0)
        s_a = lambda a: a + ca.sqrt(ca.fmax(a**2 - c, 0))  # noqa: E731 - a one-line local formula, named for its use
        s_b = lambda b: b + ca.sqrt(ca.fmax(b**2 + c, 0))  # noqa: E731 - a one-line local formula, named for its use
        s_lo = ca.fmax(ca.sqrt(ca.fabs(c)), ca.fmax(s_a(a_lo), s_b(b_lo)))
        s_hi = ca.fmin(s_a(a_hi), s_b(b_hi))
        return (ca.vertcat(lo["theta_td"], s_lo), ca.vertcat(hi["theta_td"], s_hi))


@dataclass(frozen=True)
class LSC(Mode):
    """Leg stiffness control (Table 5.1): one stiffness; one leg at rest length, the other
    changes the energy."""

    rest_legs: ClassVar[tuple[str, ...]] = ("r_td", "r_lo")

    def control(self, z, p, r_b=None) -> dict:
        Z, P = self.layout.unpack(z), DB_PARAM.unpack(p)
        l0, dE = P["l0"], energy_change(p)
        k = Z["k"]
        # Table 5.1 (dE < 0 corrected): the energy goes in at touchdown or out at liftoff;
        # sqrt(2 |dE|) / sqrt(k), with the root kept off 0 (1e-150 changes no leg length),
        # keeps every derivative finite at dE = 0
        d = ca.sqrt(ca.fmax(2 * ca.fabs(dE), 1e-300)) / ca.sqrt(k)
        return dict(theta_td=Z["theta_td"], r_td=ca.if_else(dE > 0, l0 - d, l0),
                    r_lo=ca.if_else(dE > 0, l0, l0 - d), k_c=k, k_d=k)

    def free_of(self, u: dict, p) -> ca.SX:
        return ca.vertcat(u["theta_td"], u["k_c"])

    def box(self, p, ulo, uhi):
        P, lo, hi = DB_PARAM.unpack(p), CONTROL.unpack(ulo), CONTROL.unpack(uhi)
        l0, dE = P["l0"], energy_change(p)
        # the changed leg l0 - sqrt(2 |dE| / k) within its bounds bounds k
        lo_leg = ca.if_else(dE > 0, lo["r_td"], lo["r_lo"])
        hi_leg = ca.if_else(dE > 0, hi["r_td"], hi["r_lo"])
        k_lo = ca.fmax(lo["k_c"], lo["k_d"])
        k_hi = ca.fmin(hi["k_c"], hi["k_d"])
        two_de = 2 * ca.fabs(dE)
        k_lo = ca.fmax(k_lo, two_de / ca.fmax((l0 - lo_leg) ** 2, 1e-300))
        k_hi = ca.if_else(l0 - hi_leg > 0,
                          ca.fmin(k_hi, two_de / ca.fmax((l0 - hi_leg) ** 2, 1e-300)), k_hi)
        return (ca.vertcat(lo["theta_td"], k_lo), ca.vertcat(hi["theta_td"], k_hi))


@dataclass(frozen=True)
class TPSC(Mode):
    """Two-phase stiffness control (Table 5.2): both legs at rest length, the decompression
    stiffness changes the energy."""

    bottom_dependent: ClassVar[bool] = True
    rest_legs: ClassVar[tuple[str, ...]] = ("r_td", "r_lo")

    @property
    def constraint_labels(self) -> tuple[str, ...]:
        return ("k_d",)

    def control(self, z, p, r_b=None) -> dict:
        Z, P = self.layout.unpack(z), DB_PARAM.unpack(p)
        l0, dE = P["l0"], energy_change(p)
        k_c = Z["k_c"]
        # Table 5.2 with its sign corrected (eq. 3.14: the step gains (k_d - k_c)(l0 - r_b)^2 / 2),
        # with the model's own bottom length
        return dict(theta_td=Z["theta_td"], r_td=l0, r_lo=l0, k_c=k_c,
                    k_d=k_c + 2 * dE / ca.fmax((l0 - r_b) ** 2, 1e-12 * l0**2))

    def box(self, p, ulo, uhi):
        lo, hi = CONTROL.unpack(ulo), CONTROL.unpack(uhi)
        return (ca.vertcat(lo["theta_td"], lo["k_c"]), ca.vertcat(hi["theta_td"], hi["k_c"]))

    def constraints(self, u: dict, ulo, uhi) -> list:
        lo, hi = CONTROL.unpack(ulo), CONTROL.unpack(uhi)
        return [(u["k_d"], lo["k_d"], hi["k_d"])]


@dataclass(frozen=True)
class Free(Mode):
    """Every control free; the least effort (``problem.effort``) among those that reach the
    target (slipopt's fourth mode)."""

    least_effort: ClassVar[bool] = True


MODES: dict[str, Mode] = {m.name: m for m in (
    LLC("LLC", ("theta_td", "s"), description="leg length control, eq. 5.3"),
    LSC("LSC", ("theta_td", "k"), description="leg stiffness control, Table 5.1"),
    TPSC("TPSC", ("theta_td", "k_c"), True, "two-phase stiffness control, Table 5.2"),
    Free("free", CONTROL.fields, True, "all five controls, minimum effort (slipopt)"),
)}


def get_mode(name) -> Mode:
    """The mode ``name``; ``ValueError`` listing the modes otherwise."""
    if not isinstance(name, str) or name not in MODES:
        raise ValueError(f"unknown mode {name!r}; modes: {', '.join(MODES)}")
    return MODES[name]
