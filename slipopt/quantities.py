"""The SLIP model's parameters, control and apex state, with input validation.

Conventions (docs/conventions.md): planar, x forward, y up; the leg angle ``theta`` is
measured from the vertical and the body sits at ``(x_toe - r sin(theta), y_ground + r cos(theta))``,
so a forward hopper touches down with ``theta_td > 0``. SI units throughout.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Iterable
from dataclasses import MISSING, asdict, dataclass, fields
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .layouts import APEX, CONTROL

__all__ = ["Params", "Control", "Apex", "check_number", "check_finite", "check_positive", "check_leg_mass",
           "LEG_MASS_MAX", "column",
           "check_rows", "check_batch", "check_fields", "check_stiffness", "read_toml", "MAX_FILE_BYTES",
           "MAX_NESTING", "nesting", "excerpt",
           "excerpt_path", "clearance_of",
           "POSITION_LIMIT", "SPEED_LIMIT", "MASS_RANGE", "LEG_RANGE", "GRAVITY_RANGE", "WIND_LIMIT",
           "STIFFNESS_RANGE"]

# The documented physical range of every number a step takes, checked once where the number is
# decoded (docs/conventions.md, "Input ranges"): far beyond any running robot, and inside what
# the integrators resolve (a speed of 1e8 m/s has a stance of nanoseconds, 1e300 none at all).
#: The largest absolute position [m] an apex may have: a double resolves 1.2e-7 m there, and
#: every step is computed relative to its apex, so results do not depend on x below it.
POSITION_LIMIT = 1e9
#: The largest apex speed |vx| [m/s].
SPEED_LIMIT = 100.0
#: Body mass [kg], leg rest length [m] and gravity [m/s^2]: the closed intervals allowed.
MASS_RANGE = (1e-3, 1e4)
LEG_RANGE = (1e-3, 100.0)
GRAVITY_RANGE = (0.1, 100.0)
#: The largest wind force, in body weights: |f_wind| <= WIND_LIMIT * m * g.
WIND_LIMIT = 10.0
#: Leg stiffness per kg of body mass [N/m/kg]: k / m in (low, high].
STIFFNESS_RANGE = (1.0, 1e6)
#: How much of a user's value an error message repeats.
EXCERPT = 60


def excerpt(value: object, limit: int = EXCERPT) -> str:
    """``repr(value)``, cut to about ``limit`` characters: error messages name what they were
    given without echoing a megabyte of it."""
    r = repr(value)
    return r if len(r) <= limit else f"{r[:limit - 12]}...({len(r)} chars)"


def excerpt_path(path: object, limit: int = 100) -> str:
    """A path as an error message names it: whole when short, else its end (the file's own
    name is what tells one path from another), quoted."""
    text = str(path)
    return repr(text) if len(text) <= limit else repr("..." + text[-(limit - 3):])


def check_number(name: str, value: object) -> float:
    """``value`` as a float if it is a real number (not a string, not a boolean), else
    ``ValueError`` naming it; infinities and NaN pass (``check_finite`` refuses them)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {excerpt(value)}")
    try:
        return float(value)
    except OverflowError:  # an integer beyond the double range
        raise ValueError(f"{name} must be finite, got an integer of {len(str(value))} digits") from None


def check_finite(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming it if it is not a finite number."""
    v = check_number(name, value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


#: the largest leg mass the leg-mass model and the MuJoCo hopper take, as a share of the body's
LEG_MASS_MAX = 0.5


def check_leg_mass(value: object, zero: bool = True) -> float:
    """``value`` as a leg's mass, a share of the body's: in ``[0, LEG_MASS_MAX)`` (``(0, ...)``
    without ``zero``); ``ValueError`` naming it otherwise."""
    v = check_finite("leg_mass", value)
    if not (0.0 <= v < LEG_MASS_MAX) or (v == 0.0 and not zero):
        raise ValueError(f"leg_mass is a share of the body's mass in {'[' if zero else '('}0, {LEG_MASS_MAX:g}), "
                         f"got {value!r}")
    return v


def check_positive(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not finite and > 0."""
    v = check_finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be positive, got {v!r}")
    return v


def check_stiffness(name: str, value: object, params: Params) -> float:
    """``value`` as a stiffness [N/m] inside the documented ``STIFFNESS_RANGE`` per kg of
    ``params.m``; ``ValueError`` naming ``name`` and the range otherwise."""
    v = check_finite(name, value)
    lo, hi = (params.m * s for s in STIFFNESS_RANGE)
    if not lo < v <= hi:
        raise ValueError(f"{name} = {v:g} is outside the documented range ({lo:g}, {hi:g}] N/m "
                         f"({STIFFNESS_RANGE[0]:g} to {STIFFNESS_RANGE[1]:g} N/m per kg)")
    return v


#: the largest data file slipopt reads (a terrain, a study, a scenario, a planning file) [bytes]
MAX_FILE_BYTES = 16 << 20
#: how deeply a decoded input may nest its arrays and objects: a JSON line, a data file, a
#: flag's JSON (``nesting``)
MAX_NESTING = 32


def read_toml(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """Parse the TOML file ``path``; ``ValueError`` saying which ``what`` file is missing,
    unreadable, larger than ``MAX_FILE_BYTES``, not TOML, or nested deeper than
    ``MAX_NESTING``."""
    import tomllib
    from pathlib import Path

    path = Path(path)
    too_deep = f"{what} file {str(path)!r} nests tables or arrays deeper than {MAX_NESTING} levels"
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)  # a special file or a huge one is not read whole
        if len(raw) > MAX_FILE_BYTES:
            raise ValueError(f"{what} file {str(path)!r} is larger than {MAX_FILE_BYTES >> 20} MiB, the "
                             "largest data file slipopt reads")
        data = tomllib.loads(raw.decode("utf-8"))
        if nesting(data) > MAX_NESTING:
            raise ValueError(too_deep)
        return data
    except RecursionError:
        raise ValueError(too_deep) from None
    except FileNotFoundError:
        raise ValueError(f"{what} file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"{what} file {str(path)!r} is a folder, not a file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{what} file {str(path)!r} is not UTF-8 text") from None
    except OSError as e:
        raise ValueError(f"{what} file {str(path)!r} cannot be read: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{what} file {str(path)!r} is not valid TOML: {e}") from None


def nesting(value: object) -> int:
    """How deeply the lists and dicts of a decoded value nest (a scalar: 0): a JSON line, a
    TOML file, a flag's JSON. Counted without recursion and only up to one level past
    ``MAX_NESTING``."""
    deepest, todo = 0, [(value, 1)]
    while todo:
        v, d = todo.pop()
        if isinstance(v, (list, dict)):
            deepest = max(deepest, d)
            if deepest > MAX_NESTING:
                return deepest
            todo.extend((c, d + 1) for c in (v.values() if isinstance(v, dict) else v))
    return deepest


def clearance_of(value: object, params: Params) -> float:
    """The clearance of a step [m]: ``value``, or the leg length ``params.l0`` when None."""
    return params.l0 if value is None else check_finite("clearance", value)


def column(name: str, v: ArrayLike, n: int) -> np.ndarray:
    """``v`` as a float array of ``n`` entries (a scalar is broadcast); ``ValueError`` naming the
    first non-finite entry or a wrong shape."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have {n} entries, got shape {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name}[{i}] must be finite, got {float(a[i])!r}")
    return a


def check_rows(name: str, a: np.ndarray, ok: np.ndarray, why: str) -> None:
    """``ValueError`` naming the first entry of ``a`` where ``ok`` is False, and why."""
    if not ok.all():
        i = int(np.argmin(ok))
        raise ValueError(f"{name}[{i}] = {float(a[i])!r}: {why}")


@dataclass(frozen=True)
class _Interval:
    """An open lower bound and an upper bound (open or closed): every control rule's shape."""

    low: float
    high: float
    high_closed: bool
    why: str

    def holds(self, a: ArrayLike) -> np.ndarray:
        """Elementwise test (numbers or arrays; a number gives a numpy boolean)."""
        if isinstance(a, float):  # a number: the same test without an array
            return np.bool_(a > self.low and (a <= self.high if self.high_closed else a < self.high))
        v = np.asarray(a)
        return (v > self.low) & ((v <= self.high) if self.high_closed else (v < self.high))


@lru_cache(maxsize=32)
def _control_rules(params: Params | None) -> dict[str, _Interval]:
    """The bounds of every control field, written once (``Control`` and ``check_batch``). Leg
    lengths and stiffnesses are checked against ``params`` when they are known (``l0``, the
    documented ``STIFFNESS_RANGE`` per kg), else only for being positive. Made once per
    ``params`` (every ``Control`` asks): the dictionary is shared, to be read only."""
    if params is None:
        leg = _Interval(0.0, math.inf, False, "must be positive")
        stiff = _Interval(0.0, math.inf, False, "must be positive")
    else:
        l0, (k_lo, k_hi) = params.l0, (params.m * v for v in STIFFNESS_RANGE)
        leg = _Interval(0.0, l0, True, f"must lie in (0, l0 = {l0:g}]")
        stiff = _Interval(k_lo, k_hi, True, f"must lie in the documented range ({k_lo:g}, {k_hi:g}] N/m "
                                            f"({STIFFNESS_RANGE[0]:g} to {STIFFNESS_RANGE[1]:g} N/m per kg)")
    return {"theta_td": _Interval(-math.pi / 2, math.pi / 2, False, "must lie in (-pi/2, pi/2)"),
            "r_td": leg, "r_lo": leg, "k_c": stiff, "k_d": stiff}


def check_batch(apex: ArrayLike, control: ArrayLike, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """Validate batch inputs: ``apex (n, 3)`` in the ``APEX`` layout and ``control (n, 5)`` in
    the ``CONTROL`` layout (``slipopt.layouts``); returns them as float arrays. ``ValueError``
    names the first bad entry."""
    apex = np.atleast_2d(np.asarray(apex, dtype=float))
    control = np.atleast_2d(np.asarray(control, dtype=float))
    if apex.ndim != 2 or apex.shape[1] != APEX.size:
        raise ValueError(f"apex must have shape (n, {APEX.size}) ({', '.join(APEX.fields)}), "
                         f"got {apex.shape}")
    n = apex.shape[0]
    if control.shape != (n, CONTROL.size):
        raise ValueError(f"control must have shape ({n}, {CONTROL.size}) "
                         f"({', '.join(CONTROL.fields)}), got {control.shape}")
    rules = _control_rules(params)
    # Every rule is an interval, so a column obeys it when its extremes do: one reduction of
    # each array tests everything, and the field by field search only names a failure.
    lo, hi = control.min(axis=0).tolist(), control.max(axis=0).tolist()
    a_lo, a_hi = apex.min(axis=0).tolist(), apex.max(axis=0).tolist()
    fine = (math.isfinite(apex.sum()) and math.isfinite(control.sum())
            and max(-a_lo[APEX.x], a_hi[APEX.x], -a_lo[APEX.y], a_hi[APEX.y]) <= POSITION_LIMIT
            and max(-a_lo[APEX.vx], a_hi[APEX.vx]) <= SPEED_LIMIT
            and all(rules[f].holds(lo[i]) and rules[f].holds(hi[i])
                    for i, f in enumerate(CONTROL.fields)))
    if not fine:
        for f, a in APEX.columns(apex).items():
            column(f"apex.{f}", a, n)
            if f in ("x", "y"):
                check_rows(f"apex.{f}", a, np.abs(a) <= POSITION_LIMIT,
                           f"beyond the documented range |{f}| <= {POSITION_LIMIT:g} m")
            else:
                check_rows(f"apex.{f}", a, np.abs(a) <= SPEED_LIMIT,
                           f"beyond the documented range |{f}| <= {SPEED_LIMIT:g} m/s")
        for f, a in CONTROL.columns(control).items():
            column(f, a, n)
            check_rows(f, a, rules[f].holds(a), rules[f].why)
    return apex, control


@dataclass(frozen=True)
class Params:
    """Physical parameters (Tables 3.1, 3.2).

    Attributes
    ----------
    m : float
        Body mass [kg].
    l0 : float
        Leg rest length [m].
    g : float
        Gravitational acceleration [m/s^2].
    f_wind : float
        Constant horizontal force on the body in every phase [N] (the "wind" of chapter 6);
        positive pushes towards +x.
    """

    m: float = 1.0
    l0: float = 1.0
    g: float = 9.81
    f_wind: float = 0.0

    def __post_init__(self) -> None:
        for name, (lo, hi), unit in (("m", MASS_RANGE, "kg"), ("l0", LEG_RANGE, "m"),
                                     ("g", GRAVITY_RANGE, "m/s^2")):
            v = check_positive(name, getattr(self, name))
            if not lo <= v <= hi:
                raise ValueError(f"{name} = {v:g} is outside the documented range [{lo:g}, {hi:g}] {unit}")
            object.__setattr__(self, name, v)
        w = check_finite("f_wind", self.f_wind)
        if abs(w) > WIND_LIMIT * self.m * self.g:
            raise ValueError(f"f_wind = {w:g} N is outside the documented range |f_wind| <= "
                             f"{WIND_LIMIT:g} m g = {WIND_LIMIT * self.m * self.g:g} N")
        object.__setattr__(self, "f_wind", w)

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> Params:
        """Build from a mapping with keys among ``m, l0, g, f_wind``; unknown keys are an error."""
        return cls(**_known_keys(cls, {} if d is None else d, "params"))

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Control:
    """Per-step control at apex, ``u = [theta_td, r_td, r_lo, k_c, k_d]`` (eq. 5.1).

    Attributes
    ----------
    theta_td : float
        Touchdown leg angle from the vertical [rad], in (-pi/2, pi/2).
    r_td, r_lo : float
        Leg length at touchdown and at liftoff [m], in (0, l0]. ``r_td < l0`` is a
        precompressed leg, ``r_lo < l0`` a leg latched at liftoff (LLC/LSC, eq. 5.3).
    k_c, k_d : float
        Leg stiffness during compression and decompression [N/m] (TPSC, eq. 2.12).
    """

    theta_td: float
    r_td: float
    r_lo: float
    k_c: float
    k_d: float

    def __post_init__(self) -> None:
        for name, rule in _control_rules(None).items():
            v = check_finite(name, getattr(self, name))
            if not rule.holds(v):
                raise ValueError(f"{name} {rule.why}, got {v!r}")
            object.__setattr__(self, name, v)

    @classmethod
    def passive(cls, theta_td: float, k: float, l0: float = 1.0) -> Control:
        """A passive step: rest-length touchdown and liftoff, one stiffness ``k``."""
        return cls(theta_td, l0, l0, k, k)

    @classmethod
    def from_dict(cls, d: dict[str, Any], l0: float = 1.0) -> Control:
        """Build from a mapping; ``r_td``, ``r_lo`` default to ``l0`` and ``k_d`` to ``k_c``."""
        if not isinstance(d, dict):
            raise ValueError(f"control must be an object with fields, got {excerpt(d)}")
        d = dict(d)
        d.setdefault("r_td", l0)
        d.setdefault("r_lo", l0)
        if "k_c" in d:
            d.setdefault("k_d", d["k_c"])
        return cls(**_known_keys(cls, d, "control"))

    def check_against(self, params: Params) -> None:
        """Raise ``ValueError`` if the leg lengths exceed the rest length ``params.l0`` or a
        stiffness is outside the documented range for the mass ``params.m``."""
        for name in ("r_td", "r_lo"):
            v = getattr(self, name)
            if v > params.l0:
                raise ValueError(
                    f"{name} = {v:g} exceeds the leg rest length l0 = {params.l0:g}: "
                    "the spring only pushes"
                )
        rules = _control_rules(params)
        for name in ("k_c", "k_d"):
            v = getattr(self, name)
            if not rules[name].holds(v):
                raise ValueError(f"{name} = {v:g} {rules[name].why}")

    @classmethod
    def from_array(cls, u: ArrayLike) -> Control:
        """From a vector in the ``CONTROL`` layout."""
        return cls(**{f: float(v) for f, v in CONTROL.unpack(u).items()})

    def as_list(self) -> list[float]:
        """The control in the ``CONTROL`` layout."""
        return [getattr(self, f) for f in CONTROL.fields]

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Apex:
    """Apex state ``(x, y, vx)`` with ``vy = 0`` [m, m, m/s]; ``y`` is absolute height."""

    x: float
    y: float
    vx: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "vx"):
            object.__setattr__(self, name, check_finite(f"apex.{name}", getattr(self, name)))
        for name in ("x", "y"):
            v = getattr(self, name)
            if abs(v) > POSITION_LIMIT:
                raise ValueError(f"apex.{name} = {v:g} is beyond the documented range "
                                 f"|{name}| <= {POSITION_LIMIT:g} m")
        if abs(self.vx) > SPEED_LIMIT:
            raise ValueError(f"apex.vx = {self.vx:g} is beyond the documented range "
                             f"|vx| <= {SPEED_LIMIT:g} m/s")

    @classmethod
    def from_dict(cls, d: dict[str, Any], what: str = "apex") -> Apex:
        """From a mapping ``x, y, vx``; messages name the fields ``WHAT.x`` and so on."""
        try:
            return cls(**_known_keys(cls, d, what))
        except ValueError as e:
            if what == "apex":
                raise
            raise ValueError(str(e).replace("apex.", f"{what}.", 1)) from None

    @classmethod
    def from_array(cls, a: ArrayLike) -> Apex:
        """From a vector in the ``APEX`` layout."""
        return cls(**{f: float(v) for f, v in APEX.unpack(a).items()})

    @classmethod
    def computed(cls, x: float, y: float, vx: float) -> Apex:
        """An apex a model computed (the next apex of a step, a prediction): finite, but not
        held to the documented ranges, which bound inputs; a step from inside them can end
        outside (a stride from x = 1e9 - 1 m), and its answer is still its answer."""
        a = object.__new__(cls)
        for name, v in (("x", x), ("y", y), ("vx", vx)):
            object.__setattr__(a, name, check_finite(f"apex.{name}", v))
        return a

    @classmethod
    def computed_from(cls, a: ArrayLike) -> Apex:
        """``computed`` from a vector in the ``APEX`` layout."""
        return cls.computed(**{f: float(v) for f, v in APEX.unpack(a).items()})

    def as_list(self) -> list[float]:
        """The apex in the ``APEX`` layout."""
        return [getattr(self, f) for f in APEX.fields]

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def check_fields(what: str, d: object, allowed: Iterable[str],
                 required: Iterable[str] = ()) -> dict[str, Any]:
    """``d`` if it is a mapping whose keys are among ``allowed`` and include ``required``;
    else ``ValueError`` saying which fields of ``what`` are unknown or missing."""
    if not isinstance(d, dict):
        raise ValueError(f"{what} must be an object with fields, got {excerpt(d)}")
    unknown = sorted(set(d) - set(allowed), key=str)
    if unknown:
        raise ValueError(f"{what}: unknown field(s) {excerpt(unknown)}; expected some of "
                         f"{sorted(allowed)}")
    missing = [f for f in required if f not in d]
    if missing:
        raise ValueError(f"{what}: missing field(s) {missing}")
    return d


def _known_keys(cls: type, d: object, what: str) -> dict[str, Any]:
    return check_fields(what, d, [f.name for f in fields(cls)],
                        [f.name for f in fields(cls) if f.default is MISSING])
