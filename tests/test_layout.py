"""The package's layout: layers import only from below, vector positions are named in one place,
moved modules still import under their earlier names, and the packaging lists every package."""

import ast
import re
import subprocess
import sys
import tomllib
from dataclasses import fields
from pathlib import Path

import pytest

import slipopt
from slipopt.layouts import APEX, CONTROL, EVENT, POLAR, Layout

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "slipopt"

# The layers of docs/architecture.md, bottom up; a module may import from its own layer and
# from the layers below it, never from above. ``exact`` and ``maps`` share a layer but do not
# import each other.
LAYERS = [
    {"layouts", "model", "steps", "terrain", "symbolic", "jit", "resources"},
    {"dynamics"},
    {"exact", "maps"},
    {"models", "accuracy"},
    {"control"},
    {"codegen"},
    {"planning"},
    {"jsonl", "cli", "__main__", "examples"},
]


def _layer(top: str) -> int:
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    raise AssertionError(f"slipopt.{top} is in no layer of docs/architecture.md")


def _imports(path: Path):
    """``slipopt.X...`` modules imported by ``path``, at module level and inside functions."""
    tree = ast.parse(path.read_text())
    package = ["slipopt", *path.relative_to(PKG).parts[:-1]]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod == "slipopt":
                yield from (f"slipopt.{a.name}" for a in node.names)
            elif mod.startswith("slipopt."):
                yield mod
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.startswith("slipopt"))


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


SOURCES = sorted(p for p in PKG.rglob("*.py") if p.name != "__init__.py" or p.parent != PKG)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_import_points_down_the_layers(path):
    me = path.relative_to(PKG).parts[0].removesuffix(".py")
    for mod in _imports(path):
        other = _top(slipopt.MOVED.get(mod, mod))
        if other in ("", me):
            continue
        assert _layer(other) <= _layer(me), f"{path.name} (layer {me}) imports {mod}"
        if {me, other} == {"exact", "maps"}:
            raise AssertionError(f"{path.name}: exact and maps must not import each other ({mod})")


def _loaded_after(*modules):
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + "print('\\n'.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_maps_load_nothing_of_the_exact_simulators():
    loaded = _loaded_after("slipopt.maps", "slipopt.maps.batch", "slipopt.maps.step")
    assert not [m for m in loaded if m.startswith("slipopt.exact")]


def test_only_the_reference_users_load_the_scipy_simulator():
    loaded = _loaded_after("slipopt.exact.batch", "slipopt.exact.neutral", "slipopt.maps",
                           "slipopt.models", "slipopt.accuracy.run", "slipopt.jsonl")
    assert "slipopt.exact.reference" not in loaded and "scipy.integrate" not in loaded


def test_layouts_match_the_result_types():
    from slipopt import Apex, Control, EventState
    assert tuple(f.name for f in fields(Apex)) == APEX.fields
    assert tuple(f.name for f in fields(Control)) == CONTROL.fields
    assert tuple(f.name for f in fields(EventState)) == EVENT.fields
    assert EVENT.fields[EVENT.offset(POLAR, "theta")] == POLAR.fields


def test_layout_pack_and_unpack_round_trip():
    u = CONTROL.pack(theta_td=0.2, r_td=0.9, r_lo=0.95, k_c=400, k_d=500)
    assert CONTROL.unpack(u) == {"theta_td": 0.2, "r_td": 0.9, "r_lo": 0.95, "k_c": 400, "k_d": 500}
    assert u[CONTROL.k_d] == 500 and CONTROL.slice("r_td", "r_lo") == slice(1, 3)
    with pytest.raises(ValueError, match="missing"):
        CONTROL.pack(theta_td=0.2)
    with pytest.raises(AttributeError):
        CONTROL.k
    with pytest.raises(ValueError, match="repeated"):
        Layout("X", ("a", "a"))


# a vector-like name subscripted by an integer literal: what the layouts exist to replace
_POSITIONAL = re.compile(r"\b(u|q\w*|apex\w*|ctrl\w*|control|bottom|liftoff|touchdown|lo_rows|"
                         r"pol|S|P|br\.(apex|touchdown|bottom|liftoff)|ex\.\w+|mb\.(apex|liftoff))"
                         r"\[(-?\d+\]|:, *-?\d|\d+:\d+\])")


@pytest.mark.parametrize("folder", ["slipopt", "tests", "examples", "benchmarks"])
def test_vector_positions_are_written_only_in_the_layouts(folder):
    hits = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        if path.name in ("layouts.py", "test_layout.py"):
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if _POSITIONAL.search(line.split("#")[0]):
                hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)


@pytest.mark.parametrize("old,new", sorted(slipopt.MOVED.items()))
def test_moved_modules_import_under_their_earlier_names(old, new):
    import importlib
    assert importlib.import_module(old) is importlib.import_module(new)


def test_earlier_import_forms_still_work():
    from slipopt import flight
    from slipopt.codegen import BlockFunction
    from slipopt.exact.results import StepResult
    from slipopt.registry import get
    from slipopt.stance.geyer import Geyer
    from slipopt.maps import METHODS
    assert flight.energy().name() == "energy" and BlockFunction and StepResult
    assert get("geyer").name == "geyer" and METHODS["geyer"] is Geyer


def test_pyproject_lists_every_package():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(conf["packages"])
    found = {".".join(("slipopt",) + p.parent.relative_to(PKG).parts) for p in PKG.rglob("__init__.py")}
    found |= {f"slipopt.{k.split('.')[-1]}" for k in conf["package-dir"] if k != "slipopt"}
    assert listed == found
    for name, folder in conf["package-dir"].items():
        assert (ROOT / folder / "__init__.py").exists(), name
