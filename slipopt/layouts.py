"""Named vector layouts: the one place where the positions inside slipopt's vectors are written.

Every vector that crosses a function boundary (a CasADi Function input, a batch array's columns,
a kernel's state) has a layout here; code reads and writes it by field name::

    u[CONTROL.k_c]                  # an SX, DM or numpy vector
    bottom[:, EVENT.r]              # a column of an (n, 9) batch array
    CONTROL.unpack(u)["theta_td"]   # all fields at once
    CONTROL.pack(theta_td=..., r_td=..., ...)

=============  ==============================================================  ============
layout         fields                                                          thesis
=============  ==============================================================  ============
``APEX``       ``x, y, vx`` [m, m, m/s]; ``vy = 0`` at apex                    ``b_a``
``CONTROL``    ``theta_td, r_td, r_lo, k_c, k_d`` [rad, m, m, N/m, N/m]         eq. 5.1
``POLAR``      ``theta, theta_dot, r, r_dot`` about the stance toe              Table 2.1
``BODY``       ``x, y, vx, vy``: the body in cartesian coordinates             eq. 2.6
``VELOCITY``   ``vx, vy``: a velocity (the liftoff velocity of PE_lov)         sec. 3.2.2
``EVENT``      ``t``, then ``BODY``, then ``POLAR``: a step's event state
``STANCE_STATE``  the batch integrator's column: ``POLAR``, ``t, done, code``
``STANCE_PARAM``  its parameters: ``k, h, r_lo, phase, m, l0, g, f_wind``
``BALL_CONTROL``  the ball hopper's stance control ``dx, theta, k`` [m, rad, -]     eq. 6.3
``FRAME``      ``zeta, z, vx``: an apex in a ground cell's frame (the SLIP planner's
               domains and goal sets, ``planning.slip.templates``) [m, m, m/s]
``REACH_APEX`` ``x, y, vx, m, g, f_wind``: a deadbeat step's toe-reach grid, shared
``REACH_POINT`` ``theta_td, r_td, y_ground``: one point of that grid (eq. 2.5)
=============  ==============================================================  ============
"""

from __future__ import annotations

import builtins
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Layout", "APEX", "CONTROL", "POLAR", "BODY", "VELOCITY", "EVENT", "STANCE_STATE",
           "STANCE_PARAM", "PARAMS", "BALL_CONTROL", "FRAME", "REACH_APEX", "REACH_POINT"]

#: the symbolic types a packed vector may hold (then it is an SX or MX column)
_SYMBOLIC = (ca.SX, ca.MX)


class Layout:
    """Field names of a vector, in order; ``layout.FIELD`` is that field's index."""

    def __init__(self, name: str, fields: tuple[str, ...]) -> None:
        if len(set(fields)) != len(fields):
            raise ValueError(f"layout {name}: repeated field in {fields}")
        self.name = name
        self.fields = tuple(fields)
        self._index = {f: i for i, f in enumerate(self.fields)}
        self._names = frozenset(self.fields)

    def __getattr__(self, field: str) -> int:
        try:
            index: dict[str, int] = self.__dict__["_index"]
            return index[field]
        except KeyError:
            raise AttributeError(f"layout {self.__dict__.get('name')} has no field {field!r}") from None

    def __len__(self) -> int:
        return len(self.fields)

    @property
    def size(self) -> int:
        return len(self.fields)

    def index(self, *names: str) -> list[int]:
        """Indices of ``names``, in the order given."""
        return [self._index[n] for n in names]

    def slice(self, first: str, last: str) -> slice:
        """The contiguous fields from ``first`` to ``last``, both included."""
        i, j = self._index[first], self._index[last]
        if j < i:
            raise ValueError(f"layout {self.name}: {last!r} comes before {first!r}")
        return slice(i, j + 1)

    def offset(self, sub: Layout, start: str) -> builtins.slice:
        """Where ``sub``'s fields sit inside this layout, beginning at field ``start``."""
        i = self._index[start]
        if self.fields[i:i + sub.size] != sub.fields:
            raise ValueError(f"layout {self.name} does not hold {sub.name} at {start!r}")
        return slice(i, i + sub.size)

    def unpack(self, v: Any) -> dict[str, Any]:
        """``{field: v[i]}`` for a vector (SX, DM, numpy, list)."""
        return {f: v[i] for i, f in enumerate(self.fields)}

    def columns(self, a: np.ndarray) -> dict[str, np.ndarray]:
        """``{field: a[:, i]}`` for an ``(n, size)`` array."""
        return {f: a[:, i] for i, f in enumerate(self.fields)}

    def pack(self, values: Mapping[str, Any] | None = None, /, **kwargs: Any) -> Any:
        """The vector of ``values`` (a mapping, or keywords) in this layout's order: an SX
        column when any value is symbolic, else a float numpy array."""
        values = dict(values or {}, **kwargs)
        if values.keys() != self._names:
            missing = [f for f in self.fields if f not in values]
            extra = sorted(set(values) - self._names)
            raise ValueError(f"layout {self.name}: missing {missing}, unknown {extra}")
        items = [values[f] for f in self.fields]
        for x in items:
            if isinstance(x, _SYMBOLIC):
                return ca.vertcat(*items)
        return np.array(items, dtype=float)

    def stack(self, values: Mapping[str, ArrayLike] | None = None, /, **kwargs: ArrayLike) -> np.ndarray:
        """``(n, size)`` array from one length-``n`` column per field."""
        values = dict(values or {}, **kwargs)
        return np.column_stack([np.asarray(values[f], dtype=float) for f in self.fields])

    def sym(self, name: str | None = None) -> ca.SX:
        """A symbolic column of this layout's size."""
        return ca.SX.sym(name or self.name.lower(), self.size)

    def __repr__(self) -> str:
        return f"Layout({self.name}: {', '.join(self.fields)})"


APEX = Layout("APEX", ("x", "y", "vx"))
CONTROL = Layout("CONTROL", ("theta_td", "r_td", "r_lo", "k_c", "k_d"))
POLAR = Layout("POLAR", ("theta", "theta_dot", "r", "r_dot"))
BODY = Layout("BODY", ("x", "y", "vx", "vy"))
VELOCITY = Layout("VELOCITY", ("vx", "vy"))
EVENT = Layout("EVENT", ("t",) + BODY.fields + POLAR.fields)
STANCE_STATE = Layout("STANCE_STATE", POLAR.fields + ("t", "done", "code"))
STANCE_PARAM = Layout("STANCE_PARAM", ("k", "h", "r_lo", "phase", "m", "l0", "g", "f_wind"))
#: the physical parameters, in the order the Functions take them (``Params``)
PARAMS = Layout("PARAMS", ("m", "l0", "g", "f_wind"))
#: the ball hopper's control (chapter 6, eq. 6.3): lift-off shift, bounce-surface tilt, gain
BALL_CONTROL = Layout("BALL_CONTROL", ("dx", "theta", "k"))
#: an apex in a ground cell's frame: where its descent (or, for a goal, the ascent to it)
#: crosses the height l0 above the cell, its height above l0 there and its speed
FRAME = Layout("FRAME", ("zeta", "z", "vx"))
#: the toe-reach grid of a deadbeat step on a terrain (``control.candidates``): the apex and
#: the parameters of its flight, shared by the grid's points ...
REACH_APEX = Layout("REACH_APEX", APEX.fields + ("m", "g", "f_wind"))
#: ... and one point: the touchdown angle, the leg length, the ground height
REACH_POINT = Layout("REACH_POINT", ("theta_td", "r_td", "y_ground"))
