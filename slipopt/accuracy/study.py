"""Study definitions: the samples of initial states and controls, validity filters, models.

A study is a TOML file (``problems/studies/*.toml``)::

    name = "table3_1"
    neutral = "symmetric"            # or "vertical_bottom" (neutral angle definition)
    chunk = 5000                     # samples per ground-truth chunk on disk

    [params]                         # optional: m, l0, g
    m = 1.0

    [grid]                           # each axis: {start, stop, count} (linspace) or {values}
    apex_height = {start = 1.1, stop = 1.5, count = 5}      # m, above the ground
    speed = {start = 0.0, stop = 8.0, count = 17}           # m/s
    k_c = {start = 125.0, stop = 1000.0, count = 15}        # N/m
    k_ratio = {values = [1.0]}                              # k_d / k_c
    rel_angle = {start = -0.4, stop = 0.4, count = 20}      # rad, from the neutral angle

    [validity]
    min_apex_height = 1.0            # next apex height above the ground [m], >= this
    max_compression = 0.25           # (l0 - r_b) / l0, <= this

    [models]                         # the models compared (``[methods]``, the older name, too)
    names = ["geyer", "schwind", "schwind_quartic", "gravity", "momentum"]
    [models.options.schwind]
    iterations = 10
    [models.options.schwind_quartic] # a label: another reading of the same map
    model = "schwind"
    iterations = 10
    bottom = "quartic"

    [bins]                           # optional bin edges for the summary
    rel_angle = [-0.4, -0.3, ...]
    k_ratio = [...]

    [thesis]                         # optional: the thesis's counts, reported beside ours
    samples = 25500
    valid = 10264

Grid samples are the product of the axes in the order above (``rel_angle`` fastest). A random
study replaces ``[grid]`` by a box and a seeded sample count::

    [sampling]
    kind = "random"
    count = 258570
    seed = 2009

    [box]                            # each axis: [low, high], uniform draws; one value: fixed
    apex_height = [1.1, 1.5]
    k_ratio = [1.0]

Each sample then has its own neutral angle. The draws are ``numpy.random.default_rng(seed)``'s
``uniform(low, high, count)``, one call per axis in the order of ``AXES``; an axis listed in
``[sampling] log = [...]`` is drawn uniformly in its logarithm instead.

Two more axes, ``r_td`` and ``r_lo`` (the leg lengths at touchdown and lift-off [m]), default
to ``l0``. Other lengths need ``neutral = "none"``: the ``rel_angle`` axis is then the
touchdown angle itself, from the vertical (no neutral angle is sought). This is how
``table_u`` draws the whole control box ``U``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np

from ..exact.neutral import DEFINITIONS
from ..maps.catalog import ITERATIVE, MAPS
from ..quantities import Params, read_toml

__all__ = ["Study", "AXES", "load_study"]

AXES = ("apex_height", "speed", "k_c", "k_ratio", "rel_angle", "r_td", "r_lo")
#: axes that fix a neutral angle (the apex, the speed and the stiffnesses)
STATE_AXES = AXES[:4]
#: the axes after the relative angle: the leg lengths (m), l0 unless given
LEG_AXES = AXES[5:]
#: the neutral "definition" of a study whose rel_angle axis is the touchdown angle itself
NO_NEUTRAL = "none"
_TOP = {"name", "description", "neutral", "chunk", "params", "grid", "sampling", "box",
        "validity", "models", "methods", "bins", "thesis"}
_POSITIVE = {"apex_height", "k_c", "k_ratio", "r_td", "r_lo"}
#: equal-width cells per axis of a random study, where it gives no bins
RANDOM_CELLS = 8


#: the default largest compression ``(l0 - r_b) / l0`` of a valid sample (Table 3.1's limit)
MAX_COMPRESSION = 0.25


#: the models a study compares when its file names none (the thesis's and slipopt's)
DEFAULT_MODELS = ("geyer", "schwind", "gravity", "momentum")


@dataclass(frozen=True)
class Study:
    """A parsed study (see module docstring).

    ``axes`` maps each of ``AXES`` to its grid values, or for a random study to its box
    ``[low, high]`` (one value: fixed). ``methods`` are the labels of the models compared.
    """

    name: str
    axes: dict
    neutral: str = "symmetric"
    params: Params = field(default_factory=Params)
    min_apex_height: float = 1.0
    max_compression: float = MAX_COMPRESSION
    methods: tuple = DEFAULT_MODELS
    options: dict = field(default_factory=dict)
    bins: dict = field(default_factory=dict)
    chunk: int = 5000
    description: str = ""
    thesis: dict = field(default_factory=dict)
    sampling: str = "grid"
    count: int | None = None
    seed: int | None = None
    log: tuple = ()

    @property
    def random(self) -> bool:
        return self.sampling == "random"

    @property
    def size(self) -> int:
        if self.random:
            assert self.count is not None  # the loader requires a count for a random study
            return int(self.count)
        return int(np.prod([len(v) for v in self.axes.values()]))

    def samples(self) -> dict[str, np.ndarray]:
        """Every sample: one array per axis, ``size`` entries each (the axes of ``log``
        drawn uniformly in their logarithm)."""
        if self.random:
            rng = np.random.default_rng(self.seed)
            out = {}
            for a in AXES:
                lo, hi = self.box(a)
                out[a] = (np.exp(rng.uniform(np.log(lo), np.log(hi), self.count)) if a in self.log
                          else rng.uniform(lo, hi, self.count))
            return out
        cols = np.array(list(itertools.product(*[self.axes[a] for a in AXES])), dtype=float)
        return {a: cols[:, i] for i, a in enumerate(AXES)}

    def combos(self) -> dict[str, np.ndarray]:
        """The distinct ``(apex_height, speed, k_c, k_ratio)`` of the samples, one neutral
        angle each: the grid's, or every sample's for a random study."""
        if self.random:
            s = self.samples()
            return {a: s[a] for a in STATE_AXES}
        cols = np.array(list(itertools.product(*[self.axes[a] for a in STATE_AXES])), dtype=float)
        return {a: cols[:, i] for i, a in enumerate(STATE_AXES)}

    def combo_of_sample(self) -> np.ndarray:
        """Index into ``combos()`` of every sample."""
        if self.random:
            return np.arange(self.size)
        n_rel = int(np.prod([len(self.axes[a]) for a in AXES[4:]]))
        return np.repeat(np.arange(self.size // n_rel), n_rel)

    def cells(self, axis: str, values: np.ndarray):
        """Cells of ``axis`` for per-cell statistics: ``(centres, cell index of each of
        values)``. A grid axis has a cell per grid value; a random axis the study's bins, or
        ``RANDOM_CELLS`` equal cells over its box."""
        if not self.random:
            grid = np.unique(self.axes[axis])
            return grid, np.searchsorted(grid, values)
        lo, hi = self.box(axis)
        if lo == hi:
            return np.array([lo]), np.zeros(len(values), dtype=int)
        edges = self.bins.get(axis, np.linspace(lo, hi, RANDOM_CELLS + 1))
        idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, len(edges) - 2)
        return (edges[:-1] + edges[1:]) / 2, idx

    def box(self, axis: str) -> tuple[float, float]:
        """The lowest and highest value of ``axis`` (a random study's box)."""
        v = self.axes[axis]
        return float(v.min()), float(v.max())

    def method_options(self, name: str) -> dict:
        """Options of the model labelled ``name`` (without the ``method`` key)."""
        o = dict(self.options.get(name, {}))
        o.pop("method", None)
        return o

    def method_of(self, name: str) -> str:
        """The stance map behind label ``name`` (itself unless the label names another)."""
        return self.options.get(name, {}).get("method", name)


def _fail(path, where: str, why: str) -> NoReturn:
    raise ValueError(f"study {str(path)!r}: {where}: {why}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_range(path, where, name, out):
    if not np.isfinite(out).all():
        _fail(path, where, "values must be finite")
    if name in _POSITIVE and (out <= 0).any():
        _fail(path, where, f"values must be positive, got {float(out.min())!r}")
    if name == "speed" and (out < 0).any():
        _fail(path, where, "speeds must be >= 0 (forward hopping)")
    return out


def _axis(path, name, spec):
    where = f"grid.{name}"
    if not isinstance(spec, dict):
        _fail(path, where, f"must be a table {{start, stop, count}} or {{values}}, got {spec!r}")
    if "values" in spec:
        if set(spec) != {"values"}:
            _fail(path, where, "give either values or start/stop/count, not both")
        vals = spec["values"]
        if not isinstance(vals, list) or not vals or not all(_is_number(v) for v in vals):
            _fail(path, f"{where}.values", f"must be a non-empty list of numbers, got {vals!r}")
        return _check_range(path, where, name, np.array(vals, dtype=float))
    missing = sorted({"start", "stop", "count"} - set(spec))
    if missing:
        _fail(path, where, f"missing {missing}")
    extra = sorted(set(spec) - {"start", "stop", "count"})
    if extra:
        _fail(path, where, f"unknown field(s) {extra}")
    c = spec["count"]
    if not isinstance(c, int) or isinstance(c, bool) or c < 1:
        _fail(path, f"{where}.count", f"must be a positive integer, got {c!r}")
    for key in ("start", "stop"):
        if not _is_number(spec[key]):
            _fail(path, f"{where}.{key}", f"must be a number, got {spec[key]!r}")
    return _check_range(path, where, name, np.linspace(float(spec["start"]), float(spec["stop"]), c))


def _table(path, data, key) -> dict:
    t = data.get(key)
    if not isinstance(t, dict):
        _fail(path, key, f"missing [{key}] table")
    unknown = sorted(set(t) - set(AXES))
    if unknown:
        _fail(path, key, f"unknown axis/axes {unknown}; axes are {list(AXES)}")
    missing = [a for a in AXES if a not in t and a != "k_ratio" and a not in LEG_AXES]
    if missing:
        _fail(path, key, f"missing axis/axes {missing}")
    return t


def _grid(path, data) -> dict:
    grid = _table(path, data, "grid")
    return {a: _axis(path, a, grid.get(a, {"values": [1.0]})) for a in AXES if a in grid
            or a not in LEG_AXES}


def _box(path, data) -> dict:
    box = _table(path, data, "box")
    out = {}
    for a in AXES:
        if a in LEG_AXES and a not in box:
            continue  # l0, filled in once the parameters are known
        v = box.get(a, [1.0])
        if (not isinstance(v, list) or len(v) not in (1, 2) or not all(_is_number(x) for x in v)
                or (len(v) == 2 and not v[0] <= v[1])):
            _fail(path, f"box.{a}", f"must be [low, high] with low <= high, or [value]; got {v!r}")
        out[a] = _check_range(path, f"box.{a}", a, np.array(v, dtype=float))
    return out


def _sampling(path, data) -> dict:
    s = data.get("sampling", {"kind": "grid"})
    if not isinstance(s, dict) or s.get("kind", "grid") not in ("grid", "random"):
        _fail(path, "sampling", "must be a table with kind = \"grid\" or \"random\"")
    if s.get("kind", "grid") == "grid":
        if set(s) - {"kind"} or "box" in data:
            _fail(path, "sampling", "a grid study takes [grid] and no count, seed or [box]")
        return dict(sampling="grid", axes=_grid(path, data))
    if sorted(set(s) - {"kind", "count", "seed", "log"}) or "grid" in data:
        _fail(path, "sampling", "a random study takes count, seed, log and a [box], no [grid]")
    log = s.get("log", [])
    if not isinstance(log, list) or not all(isinstance(a, str) and a in AXES for a in log):
        _fail(path, "sampling.log", f"must be a list of axes drawn log-uniformly, from "
                                    f"{list(AXES)}; got {log!r}")
    for key in ("count", "seed"):
        v = s.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < (1 if key == "count" else 0):
            _fail(path, f"sampling.{key}", f"must be a {'positive' if key == 'count' else 'non-negative'} "
                                           f"integer, got {v!r}")
    axes = _box(path, data)
    for a in log:
        if a in axes and (axes[a] <= 0).any():
            _fail(path, f"box.{a}", "a log-uniform axis needs positive bounds")
    return dict(sampling="random", count=s["count"], seed=s["seed"], axes=axes, log=tuple(log))


def _validity(path, data, params: Params):
    val = data.get("validity", {})
    if not isinstance(val, dict) or sorted(set(val) - {"min_apex_height", "max_compression"}):
        _fail(path, "validity", "takes only min_apex_height and max_compression")
    min_h = val.get("min_apex_height", params.l0)
    max_c = val.get("max_compression", MAX_COMPRESSION)
    for key, v in (("min_apex_height", min_h), ("max_compression", max_c)):
        if not _is_number(v) or not np.isfinite(v) or v < 0:
            _fail(path, f"validity.{key}", f"must be a number >= 0, got {v!r}")
    return float(min_h), float(max_c)


def _models(path, data, two_phase_grid: bool):
    """The labels and options of the models compared, from ``[models]`` (or ``[methods]``);
    options keep the label's map under the key ``method``."""
    if "models" in data and "methods" in data:
        _fail(path, "models", "give [models] or its older name [methods], not both")
    key, rename = ("methods", "method") if "methods" in data else ("models", "model")
    meth = data.get(key, {})
    if not isinstance(meth, dict) or sorted(set(meth) - {"names", "options"}):
        _fail(path, key, f"takes names = [...] and [{key}.options.NAME] tables")
    names = meth.get("names", list(DEFAULT_MODELS))
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        _fail(path, f"{key}.names", f"must be a non-empty list of names, got {names!r}")
    if len(set(names)) != len(names):
        _fail(path, f"{key}.names", "names must be distinct")
    options = meth.get("options", {})
    if not isinstance(options, dict) or not all(isinstance(o, dict) for o in options.values()):
        _fail(path, f"{key}.options", "must be a table of tables")
    for n in options:
        if n not in names:
            _fail(path, f"{key}.options.{n}", f"options for a model not in {key}.names")
    out = {}
    for n in names:
        o = dict(options.get(n, {}))
        if "method" in o and rename != "method":
            _fail(path, f"{key}.options.{n}", f"the map of a label is {rename} = \"NAME\"")
        base = o.pop(rename, n)
        if base not in MAPS:
            where = f"{key}.options.{n}.{rename}" if rename in options.get(n, {}) else f"{key}.names"
            _fail(path, where, f"unknown method {base!r}; known: {', '.join(MAPS)} (a label "
                               f"needs {rename} = \"NAME\" in its [{key}.options.LABEL] table)")
        if o and base not in ITERATIVE:
            _fail(path, f"{key}.options.{n}", f"{base!r} takes no options, got {sorted(o)}")
        try:
            MAPS[base](**o)
        except (TypeError, ValueError) as e:
            _fail(path, f"{key}.options.{n}", str(e))
        if two_phase_grid and not MAPS[base].two_phase:
            _fail(path, f"{key}.names", f"{n!r} is single-stiffness but the k_ratio axis is not [1]")
        if n in options:
            out[n] = dict(o, method=base) if base != n else o
    return tuple(names), out


def _bins(path, data) -> dict:
    bins = data.get("bins", {})
    if not isinstance(bins, dict):
        _fail(path, "bins", "must be a table of edge lists")
    for b, edges in bins.items():
        if b not in AXES:
            _fail(path, f"bins.{b}", f"unknown axis; axes are {list(AXES)}")
        if (not isinstance(edges, list) or len(edges) < 2
                or not all(_is_number(e) for e in edges) or np.any(np.diff(edges) <= 0)):
            _fail(path, f"bins.{b}", "must be an increasing list of at least two numbers")
    return {k: np.array(v, dtype=float) for k, v in bins.items()}


def load_study(path) -> Study:
    """Parse and validate a study TOML file; ``ValueError`` names the offending field."""
    path = Path(path)
    data = read_toml(path, "study")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        _fail(path, "top level", f"unknown field(s) {unknown}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        _fail(path, "name", "must be a non-empty string")
    samp = _sampling(path, data)
    neutral = data.get("neutral", "symmetric")
    if neutral not in (*DEFINITIONS, NO_NEUTRAL):
        _fail(path, "neutral", f"must be one of {[*DEFINITIONS, NO_NEUTRAL]}, got {neutral!r}")
    try:
        params = Params.from_dict(data.get("params"))
    except ValueError as e:
        _fail(path, "params", str(e))
    for a in LEG_AXES:
        if a not in samp["axes"]:
            samp["axes"][a] = np.array([params.l0])
        elif neutral != NO_NEUTRAL and samp["axes"][a].tolist() != [params.l0]:
            _fail(path, a, f'legs other than l0 need neutral = "{NO_NEUTRAL}" (a neutral angle '
                           f"is defined for legs of length l0)")
    min_h, max_c = _validity(path, data, params)
    names, options = _models(path, data, samp["axes"]["k_ratio"].tolist() != [1.0])
    thesis = data.get("thesis", {})
    if not isinstance(thesis, dict) or not all(isinstance(v, int) for v in thesis.values()):
        _fail(path, "thesis", "must be a table of integer counts (samples, valid)")
    chunk = data.get("chunk", 5000)
    if not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1:
        _fail(path, "chunk", f"must be a positive integer, got {chunk!r}")
    return Study(name=name, neutral=neutral, params=params, min_apex_height=min_h,
                 max_compression=max_c, methods=names, options=options, bins=_bins(path, data),
                 chunk=chunk, description=str(data.get("description", "")), thesis=dict(thesis),
                 **samp)
