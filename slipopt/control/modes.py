"""The deadbeat control modes (chapter 5): which controls each mode frees, and which it fixes
by its energy relation.

=========  ===========================  ==========================================
mode       free                         fixed by
=========  ===========================  ==========================================
``LLC``    ``theta_td``, ``r_td``       ``k`` given; ``r_lo`` from eq. 5.3
``LSC``    ``theta_td``, ``k``          ``k_c = k_d = k``; leg lengths, Table 5.1
``TPSC``   ``theta_td``, ``k_c``        ``r_td = r_lo = l0``; ``k_d``, Table 5.2
``free``   all five controls            an effort cost (slipopt's fourth mode)
=========  ===========================  ==========================================
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Mode", "MODES"]


@dataclass(frozen=True)
class Mode:
    """A deadbeat mode: its name, free controls (``CONTROL`` field names, or ``k`` for one
    stiffness) and whether it needs a two-phase model."""

    name: str
    free: tuple[str, ...]
    two_phase: bool = False
    description: str = ""


MODES: dict[str, Mode] = {m.name: m for m in (
    Mode("LLC", ("theta_td", "r_td"), description="leg length control, eq. 5.3"),
    Mode("LSC", ("theta_td", "k"), description="leg stiffness control, Table 5.1"),
    Mode("TPSC", ("theta_td", "k_c"), True, "two-phase stiffness control, Table 5.2"),
    Mode("free", ("theta_td", "r_td", "r_lo", "k_c", "k_d"), True,
         "all five controls, minimum effort (slipopt)"),
)}
