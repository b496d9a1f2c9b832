"""Study definitions: the grid of initial states and controls, validity filters, methods.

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

    [methods]
    names = ["geyer", "schwind", "schwind_quartic", "gravity", "momentum"]
    [methods.options.schwind]
    iterations = 10
    [methods.options.schwind_quartic]  # a label: another reading of the same map
    method = "schwind"
    iterations = 10
    bottom = "quartic"

    [bins]                           # optional bin edges for the summary
    rel_angle = [-0.4, -0.3, ...]
    k_ratio = [...]

    [thesis]                         # optional: the thesis's counts, reported beside ours
    samples = 25500
    valid = 10264

Samples are the product of the axes in the order above (``rel_angle`` fastest).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exact.neutral import DEFINITIONS
from ..maps import ITERATIVE, METHODS
from ..model import Params, read_toml

__all__ = ["Study", "AXES", "load_study"]

AXES = ("apex_height", "speed", "k_c", "k_ratio", "rel_angle")
_TOP = {"name", "description", "neutral", "chunk", "params", "grid", "validity", "methods", "bins",
        "thesis"}


@dataclass(frozen=True)
class Study:
    """A parsed study (see module docstring); ``axes`` maps each of ``AXES`` to its values."""

    name: str
    axes: dict
    neutral: str = "symmetric"
    params: Params = field(default_factory=Params)
    min_apex_height: float = 1.0
    max_compression: float = 0.25
    methods: tuple = ("geyer", "schwind", "gravity", "momentum")
    options: dict = field(default_factory=dict)
    bins: dict = field(default_factory=dict)
    chunk: int = 5000
    description: str = ""
    thesis: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return int(np.prod([len(v) for v in self.axes.values()]))

    def samples(self) -> dict[str, np.ndarray]:
        """Every sample of the grid: one array per axis, ``size`` entries each."""
        cols = np.array(list(itertools.product(*[self.axes[a] for a in AXES])), dtype=float)
        return {a: cols[:, i] for i, a in enumerate(AXES)}

    def combos(self) -> dict[str, np.ndarray]:
        """The distinct ``(apex_height, speed, k_c, k_ratio)`` of the grid (neutral angles)."""
        cols = np.array(list(itertools.product(*[self.axes[a] for a in AXES[:4]])), dtype=float)
        return {a: cols[:, i] for i, a in enumerate(AXES[:4])}

    def method_options(self, name: str) -> dict:
        """Options of the method labelled ``name`` (without the ``method`` key)."""
        o = dict(self.options.get(name, {}))
        o.pop("method", None)
        return o

    def method_of(self, name: str) -> str:
        """The stance map behind label ``name`` (itself unless ``method = ...`` renames it)."""
        return self.options.get(name, {}).get("method", name)


def _fail(path, where, why):
    raise ValueError(f"study {str(path)!r}: {where}: {why}")


def _axis(path, name, spec):
    if not isinstance(spec, dict):
        _fail(path, f"grid.{name}", f"must be a table {{start, stop, count}} or {{values}}, got {spec!r}")
    if "values" in spec:
        if set(spec) != {"values"}:
            _fail(path, f"grid.{name}", "give either values or start/stop/count, not both")
        vals = spec["values"]
        if not isinstance(vals, list) or not vals or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            _fail(path, f"grid.{name}.values", f"must be a non-empty list of numbers, got {vals!r}")
        out = np.array(vals, dtype=float)
    else:
        missing = sorted({"start", "stop", "count"} - set(spec))
        if missing:
            _fail(path, f"grid.{name}", f"missing {missing}")
        extra = sorted(set(spec) - {"start", "stop", "count"})
        if extra:
            _fail(path, f"grid.{name}", f"unknown field(s) {extra}")
        c = spec["count"]
        if not isinstance(c, int) or isinstance(c, bool) or c < 1:
            _fail(path, f"grid.{name}.count", f"must be a positive integer, got {c!r}")
        for key in ("start", "stop"):
            if not isinstance(spec[key], (int, float)) or isinstance(spec[key], bool):
                _fail(path, f"grid.{name}.{key}", f"must be a number, got {spec[key]!r}")
        out = np.linspace(float(spec["start"]), float(spec["stop"]), c)
    if not np.isfinite(out).all():
        _fail(path, f"grid.{name}", "values must be finite")
    positive = {"apex_height", "k_c", "k_ratio"}
    if name in positive and (out <= 0).any():
        _fail(path, f"grid.{name}", f"values must be positive, got {out.min()!r}")
    if name == "speed" and (out < 0).any():
        _fail(path, f"grid.{name}", "speeds must be >= 0 (forward hopping)")
    return out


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
    grid = data.get("grid")
    if not isinstance(grid, dict):
        _fail(path, "grid", "missing [grid] table")
    unknown = sorted(set(grid) - set(AXES))
    if unknown:
        _fail(path, "grid", f"unknown axis/axes {unknown}; axes are {list(AXES)}")
    missing = [a for a in AXES if a not in grid and a != "k_ratio"]
    if missing:
        _fail(path, "grid", f"missing axis/axes {missing}")
    axes = {a: _axis(path, a, grid.get(a, {"values": [1.0]})) for a in AXES}
    neutral = data.get("neutral", "symmetric")
    if neutral not in DEFINITIONS:
        _fail(path, "neutral", f"must be one of {list(DEFINITIONS)}, got {neutral!r}")
    try:
        params = Params.from_dict(data.get("params"))
    except ValueError as e:
        _fail(path, "params", str(e))
    val = data.get("validity", {})
    if not isinstance(val, dict) or sorted(set(val) - {"min_apex_height", "max_compression"}):
        _fail(path, "validity", "takes only min_apex_height and max_compression")
    min_h = val.get("min_apex_height", params.l0)
    max_c = val.get("max_compression", 0.25)
    for key, v in (("min_apex_height", min_h), ("max_compression", max_c)):
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v) or v < 0:
            _fail(path, f"validity.{key}", f"must be a number >= 0, got {v!r}")
    meth = data.get("methods", {})
    if not isinstance(meth, dict) or sorted(set(meth) - {"names", "options"}):
        _fail(path, "methods", "takes names = [...] and [methods.options.NAME] tables")
    names = meth.get("names", list(Study.__dataclass_fields__["methods"].default))
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        _fail(path, "methods.names", f"must be a non-empty list of names, got {names!r}")
    if len(set(names)) != len(names):
        _fail(path, "methods.names", "names must be distinct")
    options = meth.get("options", {})
    if not isinstance(options, dict) or not all(isinstance(o, dict) for o in options.values()):
        _fail(path, "methods.options", "must be a table of tables")
    for n, o in options.items():
        if n not in names:
            _fail(path, f"methods.options.{n}", "options for a method not in methods.names")
    for n in names:
        o = dict(options.get(n, {}))
        base = o.pop("method", n)
        if base not in METHODS:
            where = f"methods.options.{n}.method" if "method" in options.get(n, {}) else "methods.names"
            _fail(path, where, f"unknown method {base!r}; known: {', '.join(METHODS)} (a label "
                               "needs method = \"NAME\" in its [methods.options.LABEL] table)")
        if o and base not in ITERATIVE:
            _fail(path, f"methods.options.{n}", f"{base!r} takes no options, got {sorted(o)}")
        try:
            METHODS[base](**o)
        except (TypeError, ValueError) as e:
            _fail(path, f"methods.options.{n}", str(e))
        if axes["k_ratio"].tolist() != [1.0] and not METHODS[base].two_phase:
            _fail(path, "methods.names", f"{n!r} is single-stiffness but grid.k_ratio is not [1]")
    bins = data.get("bins", {})
    if not isinstance(bins, dict):
        _fail(path, "bins", "must be a table of edge lists")
    for b, edges in bins.items():
        if b not in AXES:
            _fail(path, f"bins.{b}", f"unknown axis; axes are {list(AXES)}")
        if (not isinstance(edges, list) or len(edges) < 2
                or not all(isinstance(e, (int, float)) for e in edges) or np.any(np.diff(edges) <= 0)):
            _fail(path, f"bins.{b}", "must be an increasing list of at least two numbers")
    thesis = data.get("thesis", {})
    if not isinstance(thesis, dict) or not all(isinstance(v, int) for v in thesis.values()):
        _fail(path, "thesis", "must be a table of integer counts (samples, valid)")
    chunk = data.get("chunk", 5000)
    if not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1:
        _fail(path, "chunk", f"must be a positive integer, got {chunk!r}")
    return Study(name=name, axes=axes, neutral=neutral, params=params,
                 min_apex_height=float(min_h), max_compression=float(max_c),
                 methods=tuple(names), options={k: dict(v) for k, v in options.items()},
                 bins={k: np.array(v, dtype=float) for k, v in bins.items()}, chunk=chunk,
                 description=str(data.get("description", "")), thesis=dict(thesis))
