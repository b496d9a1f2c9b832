"""The SLIP hopper's policy families (``problems/planning/slip_hopper.toml``): the speed bands
and energy levels of its domains, the goal lattice of its feasible goal sets, the control
limits ``U(Phi)``, the stance map and modes of its deadbeat, and the planner's own settings.
Read once, validated, frozen; ``SlipFamilies.as_key`` is what the build's cache is keyed by.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import asdict, dataclass

import numpy as np

from ...control import Bounds
from ...control.modes import get_mode
from ...layouts import CONTROL
from ...maps.catalog import get_map
from ...quantities import Params, check_fields, check_finite, check_positive
from ..core.settings import PLANNER_TABLES, PlannerSettings, load_planning

__all__ = ["Band", "Level", "SlipFamilies"]


def _pair(what: str, v: object, positive: bool = False) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise ValueError(f"{what} must be a pair [low, high], got {v!r}")
    lo, hi = ((check_positive if positive else check_finite)(f"{what} bound", x) for x in v)
    if not lo < hi:
        raise ValueError(f"{what} must have low < high, got {v!r}")
    return lo, hi


@dataclass(frozen=True)
class Band:
    """A speed band: the domain's apex speeds ``vx`` [m/s], the width of its ``zeta`` slices
    ``slice`` [m] and where its goals may lie from a slice's start, ``reach`` [m]. A band given
    as ``mirror`` of another runs the other way: ``vx`` negated, the same slice, ``reach``
    mirrored about the slice (``slice - reach``), by the symmetry of the dynamics under
    ``x -> -x``."""

    name: str
    vx: tuple[float, float]
    slice: float
    reach: tuple[float, float]
    #: the index of the band this one is the mirror image of (``mirror = "f2"``): its
    #: templates are that band's mirrored (``templates.mirrored``), not solved
    mirror: int | None = None


@dataclass(frozen=True)
class Level:
    """An energy level: the domain's apex heights ``z`` above ``l0`` over the cell [m]."""

    name: str
    z: tuple[float, float]


_FIELDS = ("cell_length", "model", "modes", "margin", "clearance", "miss", "bounds", "build",
           "band", "level", "robust")
_BUILD = ("shrink", "step", "height", "speed", "z_g", "vx_g", "reach_z", "reach_v", "profile_bin")


def _ground_error(robust: object) -> float:
    r = check_fields("robust", robust, ("ground",))
    g = check_finite("robust ground", r.get("ground", 0.0))
    if g < 0:
        raise ValueError(f"robust ground must be at least 0 m, got {g}")
    return g


def _multiple(what: str, v: float, step: float) -> float:
    n = round(v / step)
    if n < 1 or abs(n * step - v) > 1e-9:
        raise ValueError(f"{what} = {v} must be a whole multiple of the lattice step {step}")
    return v


def _bands(given: object, step: float) -> list[Band]:
    """The ``[[band]]`` tables: each its own ``vx``, ``slice`` and ``reach``, or ``mirror``, the
    name of a band given so (listed anywhere)."""
    if not isinstance(given, list) or not given:
        raise ValueError(f"band must be a list of tables, got {given!r}")
    own: dict[str, Band] = {}
    for v in given:
        check_fields("band", v, ("name", "vx", "slice", "reach", "mirror"), ("name",))
        name = str(v["name"])
        if "mirror" in v:
            if set(v) != {"name", "mirror"}:
                raise ValueError(f"band {name} is a mirror of {v['mirror']!r}: its vx, slice and reach "
                                 f"are that band's mirrored, give none of them")
            continue
        missing = [f for f in ("vx", "slice", "reach") if f not in v]
        if missing:
            raise ValueError(f"band {name} needs {', '.join(missing)} (or mirror, a band's name)")
        vx = _pair(f"band {name} vx", v["vx"])
        if vx[0] < 0 < vx[1]:
            raise ValueError(f"band {name} vx = {list(vx)} crosses 0: a band runs one way")
        own[name] = Band(name, vx, _multiple(f"band {name} slice", check_positive(f"band {name} slice", v["slice"]),
                                             step), _pair(f"band {name} reach", v["reach"]))
    names = [str(v["name"]) for v in given]
    if len(set(names)) != len(names):
        raise ValueError(f"band names must differ, got {names}")
    bands = []
    for v, name in zip(given, names, strict=True):
        if "mirror" not in v:
            bands.append(own[name])
            continue
        of = v["mirror"]
        if of not in own:
            raise ValueError(f"band {name} mirrors {of!r}, which is no band with its own vx, slice and "
                             f"reach (the bands so given: {sorted(own)})")
        b = own[of]
        bands.append(Band(name, (-b.vx[1], -b.vx[0]), b.slice, (b.slice - b.reach[1], b.slice - b.reach[0]),
                          names.index(of)))
    return bands


def _check_symmetric(d: dict, vx_g: tuple[float, float]) -> None:
    """A mirrored band's template is its band's mirrored only when nothing else of the build
    tells the two ways apart: the goal speeds and the touchdown angles' bounds."""
    if abs(vx_g[0] + vx_g[1]) > 1e-12:
        raise ValueError(f"a mirrored band needs the build's vx_g symmetric about 0, got {list(vx_g)}")
    u = Bounds.from_dict(d.get("bounds"))
    lo, hi = u.lo[CONTROL.theta_td], u.hi[CONTROL.theta_td]
    if abs(lo + hi) > 1e-12:
        raise ValueError(f"a mirrored band needs theta_td's bounds symmetric about 0, got [{lo}, {hi}]")


@dataclass(frozen=True)
class SlipFamilies:
    """The SLIP hopper's families; fields as in ``problems/planning/slip_hopper.toml``.
    ``bounds`` is ``U(Phi)`` as ``Bounds.from_dict`` reads it; ``settings`` the planner's."""

    cell_length: float
    model: str
    modes: tuple[str, ...]
    margin: float
    clearance: float
    miss: tuple[float, float, float]
    bounds: dict
    shrink: float
    step: float
    height: float
    speed: float
    z_g: tuple[float, float]
    vx_g: tuple[float, float]
    reach_z: tuple[float, float]
    reach_v: float
    profile_bin: float
    bands: tuple[Band, ...]
    levels: tuple[Level, ...]
    settings: PlannerSettings
    ground_error: float = 0.0

    @classmethod
    def load(cls, spec: str | os.PathLike[str] = "slip_hopper") -> SlipFamilies:
        """From a file path or the name of a shipped file (``problems/planning/``)."""
        return load_planning(spec, cls.from_dict)

    @classmethod
    def from_dict(cls, d: dict) -> SlipFamilies:
        check_fields("planning", d, _FIELDS + PLANNER_TABLES, ("cell_length", "band", "level"))
        b = check_fields("build", d.get("build", {}), _BUILD)
        model = str(d.get("model", "split_vs"))
        method = get_map(model)
        modes = tuple(str(m) for m in d.get("modes", ["LSC", "TPSC"]))
        if not modes:
            raise ValueError("modes must name at least one deadbeat mode")
        for m in modes:
            mode = get_mode(m)
            if mode.takes_k or mode.least_effort:
                raise ValueError(f"mode {m!r}: the SLIP policies use LSC and TPSC (LLC needs a "
                                 f"fixed stiffness, free has no batch solver)")
            if mode.two_phase and not method.two_phase:
                raise ValueError(f"mode {m!r} needs a two-phase map, not {model!r}")
        Bounds.from_dict(d.get("bounds"))  # U must be a valid set of bounds
        step = check_positive("build step", b.get("step", 0.025))
        bands = _bands(d["band"], step)
        vx_g = _pair("build vx_g", b.get("vx_g", [-2.3, 2.3]))
        if any(band.mirror is not None for band in bands):
            _check_symmetric(d, vx_g)
        levels = [Level(str(v["name"]), _pair(f"level {v['name']} z", v["z"], positive=True))
                  for v in d["level"]]
        for what, items, key in (("band", bands, "vx"), ("level", levels, "z")):
            spans = sorted(getattr(x, key) for x in items)
            if any(a[1] > c[0] + 1e-12 for a, c in itertools.pairwise(spans)):
                raise ValueError(f"the {what}s' {key} ranges must not overlap: each state has one "
                                 f"{what}, got {spans}")
        miss = d.get("miss", [0.005, 0.005, 0.01])
        if not isinstance(miss, list) or len(miss) != 3:
            raise ValueError(f"miss must be [x, y, vx], got {miss!r}")
        mx, my, mv = (check_positive("miss", x) for x in miss)
        shrink = check_finite("build shrink", b.get("shrink", 0.02))
        if not 0 <= shrink < 0.5:
            raise ValueError(f"build shrink must be in [0, 0.5), got {shrink}")
        cell = check_positive("cell_length", d["cell_length"])
        margin = check_finite("margin", d.get("margin", 0.02))
        if not 0 <= margin < cell / 2:
            raise ValueError(f"margin must be in [0, cell_length / 2), got {margin}")
        rz = b.get("reach_z", [0.4, 0.7])
        if not isinstance(rz, list) or len(rz) != 2:
            raise ValueError(f"build reach_z must be [below, above], got {rz!r}")
        return cls(
            cell_length=cell, model=model, modes=modes, margin=margin,
            clearance=check_finite("clearance", d.get("clearance", 0.02)),
            miss=(mx, my, mv),
            bounds=dict(d.get("bounds", {})), shrink=shrink, step=step,
            height=check_positive("build height", b.get("height", 0.05)),
            speed=check_positive("build speed", b.get("speed", 0.1)),
            z_g=_pair("build z_g", b.get("z_g", [0.05, 1.2]), positive=True),
            vx_g=vx_g,
            reach_z=(check_positive("build reach_z", rz[0]), check_positive("build reach_z", rz[1])),
            reach_v=check_positive("build reach_v", b.get("reach_v", 0.6)),
            profile_bin=check_positive("build profile_bin", b.get("profile_bin", 0.02)),
            bands=tuple(bands), levels=tuple(levels), settings=PlannerSettings.from_dict(d),
            ground_error=_ground_error(d.get("robust", {})))

    def control_bounds(self, params: Params) -> Bounds:
        """``U(Phi)``: the bounds every applied control keeps."""
        return Bounds.from_dict(self.bounds or None, params)

    def build_bounds(self, params: Params) -> Bounds:
        """``U(Phi)`` shrunk by ``shrink`` of each control's range on either side (the leg
        lengths at their lower end only: LSC and TPSC keep a leg at ``l0``): the build's solves
        keep this margin to the bounds the executor's solves may use."""
        u = self.control_bounds(params)
        span = u.hi - u.lo
        top = np.ones(CONTROL.size)
        top[CONTROL.index("r_td", "r_lo")] = 0.0
        return Bounds(u.lo + self.shrink * span, u.hi - top * self.shrink * span)

    @property
    def templates(self) -> list[tuple[int, int]]:
        """Every (band, level) pair, the build's unit of work."""
        return [(b, lv) for b in range(len(self.bands)) for lv in range(len(self.levels))]

    def as_key(self) -> str:
        """A canonical text of everything the build depends on (not the planner's settings)."""
        d = asdict(self)
        d.pop("settings")
        d.pop("ground_error")  # the graph's, not the templates'

        return json.dumps(d, sort_keys=True, default=list)

    def goal_speeds(self, band: int) -> tuple[float, float]:
        """The goal speeds [m/s] a policy of ``band`` may reach: its band's within ``reach_v``,
        inside the lattice's ``vx_g``."""
        b = self.bands[band]
        return max(self.vx_g[0], b.vx[0] - self.reach_v), min(self.vx_g[1], b.vx[1] + self.reach_v)

    def goal_heights(self, level: int) -> tuple[float, float]:
        """The goal heights [m above ``l0`` over the cell] a policy of ``level`` may reach: its
        level's within ``reach_z``, inside the lattice's ``z_g``."""
        lv = self.levels[level]
        return max(self.z_g[0], lv.z[0] - self.reach_z[0]), min(self.z_g[1], lv.z[1] + self.reach_z[1])

    def refusal(self, z: np.ndarray, vx: float) -> str | None:
        """Why no policy of these families can end a stride at an apex of speed ``vx`` [m/s]
        and height ``z`` above ``l0`` over each cell it may land on (``(n,)`` [m]), or None
        when some may. From the families alone, before anything is built: a necessary
        condition (the goal sets hold less)."""
        speeds = [self.goal_speeds(b) for b in range(len(self.bands))]
        if not any(lo - 1e-9 <= vx <= hi + 1e-9 for lo, hi in speeds):
            span = ", ".join(f"[{lo:g}, {hi:g}]" for lo, hi in sorted(speeds))
            return f"no policy reaches the speed vx = {vx:g} m/s (the families' goals have {span} m/s)"
        heights = [self.goal_heights(lv) for lv in range(len(self.levels))]
        z = np.atleast_1d(np.asarray(z, dtype=float))
        if not any(np.any((z >= lo - 1e-9) & (z <= hi + 1e-9)) for lo, hi in heights):
            lo, hi = min(h[0] for h in heights), max(h[1] for h in heights)
            return (f"no policy reaches that height: {', '.join(f'{v:.3g}' for v in z)} m above l0 over "
                    f"the cells it may land on, the families' goals {lo:g} to {hi:g} m")
        return None

    def lattice(self, lo: float, hi: float, step: float, origin: float = 0.0) -> np.ndarray:
        """The points ``origin + i step`` in ``[lo, hi]`` (to rounding)."""
        i0 = math.ceil((lo - origin) / step - 1e-9)
        i1 = math.floor((hi - origin) / step + 1e-9)
        return origin + step * np.arange(i0, i1 + 1)
