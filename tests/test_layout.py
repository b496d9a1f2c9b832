"""The package's layout: every import follows the tree of docs/architecture.md, vector
positions are named in one place, the packaging lists every package, and the repository holds
no binaries outside docs/."""

import ast
import importlib.util
import re
import shutil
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

# The tree of docs/architecture.md: each part of the package and the parts it may import from
# directly (its own modules always; what those parts may import, too). ``exact`` and ``maps``
# sit side by side and never import each other; ``accuracy`` and ``control`` likewise.
VOCABULARY = {"layouts", "quantities", "results", "terrain", "symbolic", "jit", "resources", "atomic_write",
              "runner", "sources", "cache_files", "terminal"}
MAY_IMPORT = {
    **{name: VOCABULARY for name in VOCABULARY},
    "dynamics": VOCABULARY,
    "exact": {"dynamics"},
    "maps": {"dynamics"},
    "models": {"exact", "maps"},
    "accuracy": {"models"},
    "control": {"models"},
    "codegen": {"control"},
    "studies": {"control"},
    "plants": {"control"},
    "planning": {"control", "codegen", "plants"},
    "jsonl": {"planning", "accuracy"},
    "cli": {"jsonl", "examples"},
    "__main__": {"cli"},
    "examples": {"planning", "accuracy", "studies"},
}


def _reachable(part: str) -> set[str]:
    """Every part ``part`` may import: its own, its direct ones and theirs, down the tree."""
    seen, todo = {part}, [part]
    while todo:
        for other in MAY_IMPORT[todo.pop()]:
            if other not in seen:
                seen.add(other)
                todo.append(other)
    return seen


def _defined_in(name: str) -> str:
    if name in MAY_IMPORT:
        return f"slipopt.{name}"
    if name == "__version__":
        return "slipopt"  # the front door's own
    value = getattr(slipopt, name)
    return getattr(value, "__module__", None) or value.__name__


def _imports(path: Path):
    """``slipopt.X...`` modules imported by ``path``, at module level and inside functions."""
    tree = ast.parse(path.read_text())
    inside = ("examples",) if path.parent == ROOT / "examples" else path.relative_to(PKG).parts[:-1]
    package = ["slipopt", *inside]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod == "slipopt":  # the front door: where each name is defined
                yield from (_defined_in(a.name) for a in node.names)
            elif mod.startswith("slipopt."):
                yield mod
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.startswith("slipopt"))


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


# the package's modules (but its front door, which imports nothing at import time) and the
# examples, which install as slipopt.examples
SOURCES = sorted([p for p in PKG.rglob("*.py") if p.name != "__init__.py" or p.parent != PKG]
                 + list((ROOT / "examples").glob("*.py")))


def _part(path: Path) -> str:
    if path.parent == ROOT / "examples":
        return "examples"
    return path.relative_to(PKG).parts[0].removesuffix(".py")


def test_every_part_of_the_package_is_in_the_tree():
    assert {_part(p) for p in SOURCES} == set(MAY_IMPORT)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_import_follows_the_tree(path):
    me = _part(path)
    allowed = _reachable(me)
    for mod in _imports(path):
        assert importlib.util.find_spec(mod) is not None, f"{path.relative_to(ROOT)} imports {mod}: no such module"
        other = _top(mod)
        if other in ("", me):
            continue
        assert other in allowed, f"{path.relative_to(ROOT)} ({me}) imports {mod}, not below it"


def test_the_tree_keeps_siblings_apart():
    # a tree, not a stack: these pairs sit side by side (docs/architecture.md)
    for a, b in (("exact", "maps"), ("accuracy", "control"), ("accuracy", "planning")):
        assert a not in _reachable(b) and b not in _reachable(a)


def _loaded_after(*modules):
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + "print('\\n'.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_maps_load_nothing_of_the_exact_simulators():
    loaded = _loaded_after("slipopt.maps", "slipopt.maps.batch", "slipopt.maps.map_step")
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
        _ = CONTROL.k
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


def test_pyproject_lists_every_package():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(conf["packages"])
    found = {".".join(("slipopt",) + p.parent.relative_to(PKG).parts) for p in PKG.rglob("__init__.py")}
    found |= {f"slipopt.{k.split('.')[-1]}" for k in conf["package-dir"] if k != "slipopt"}
    assert listed == found
    for name, folder in conf["package-dir"].items():
        assert (ROOT / folder / "__init__.py").exists(), name


def _tracked_files() -> list[str]:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True)
    if out.returncode != 0:
        pytest.skip("git cannot list the files")
    return [f for f in out.stdout.decode().split("\0") if f]


def test_no_binary_is_tracked_outside_docs():
    # the figures of docs/ are the only binaries: a wheel, a build output or a cache is not
    binary = []
    for f in _tracked_files():
        if f.startswith("docs/") or not (ROOT / f).is_file():
            continue
        with open(ROOT / f, "rb") as fh:
            if b"\0" in fh.read(8192):
                binary.append(f)
    assert not binary, binary


def test_every_mutant_still_finds_its_text_once():
    """tools/mutation.py plants each mutant by replacing its text: a refactor that moves or
    changes the text must update the mutant, not silently lose it."""
    with open(ROOT / "tools" / "mutants.toml", "rb") as fh:
        mutants = tomllib.load(fh)["mutant"]
    assert len({m["id"] for m in mutants}) == len(mutants)
    for m in mutants:
        path = ROOT / m["file"]
        assert path.is_file(), f"mutant {m['id']}: no file {m['file']}"
        n = path.read_text().count(m["find"])
        assert n == 1, f"mutant {m['id']}: {m['find']!r} occurs {n} times in {m['file']}"


def _cycles(root: Path) -> list[list[str]]:
    """The import cycles among the package's modules (imports anywhere in a file, as
    ``slipopt.sources`` reads them): Tarjan's strongly connected components of two or more."""
    from slipopt import sources

    mods = {}
    for p in root.rglob("*.py"):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    graph = {m: sorted(d for d in sources._imports(p, m, root) if d in mods and d != m) for m, p in mods.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while (w := stack.pop()) != v:
                comp.append(w)
            if comp:
                found.append(sorted([v, *comp]))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_imports_have_no_cycle(tmp_path):
    assert _cycles(PKG) == []
    # the check sees one: the old default of StanceMap.error_chain, which looked the judge up
    # in the catalogue that imports every map
    copy = tmp_path / "slipopt"
    shutil.copytree(PKG, copy, ignore=shutil.ignore_patterns("__pycache__"))
    base = copy / "maps" / "base.py"
    base.write_text(base.read_text() + "\n\ndef _judge():\n    from .catalog import get_map\n")
    assert [c for c in _cycles(copy) if {"slipopt.maps.base", "slipopt.maps.catalog"} <= set(c)]


#: the size of a room (docs/architecture.md): a file holds one concept, the controller only
#: what a step needs (its parts are control/starts, judge, solvers and strategy)
MAX_FILE_LINES = 600
MAX_DEADBEAT_LINES = 300


def test_no_file_outgrows_its_room():
    big = {str(p.relative_to(ROOT)): n for p in SOURCES if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES}
    assert not big, f"over {MAX_FILE_LINES} lines: {big}"
    tree = ast.parse((PKG / "control" / "deadbeat.py").read_text())
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Deadbeat"]
    assert cls.end_lineno - cls.lineno + 1 <= MAX_DEADBEAT_LINES


#: planning/'s rooms (docs/planning.md): the core takes any hopper and imports none; a hopper
#: imports the core, never another hopper; a baseline may combine hoppers; the planner and the
#: hoppers' list on top
PLANNING_MAY_IMPORT = {"core": set(), "ball": {"core"}, "slip": {"core"}, "baselines": {"core", "ball", "slip"},
                       "planner": {"core", "hoppers"}, "hoppers": {"core", "ball", "slip", "baselines"}}


def test_planning_keeps_its_rooms_apart():
    rooms = {p.relative_to(PKG / "planning").parts[0].removesuffix(".py") for p in (PKG / "planning").rglob("*.py")}
    assert rooms - {"__init__"} == set(PLANNING_MAY_IMPORT)
    for path in (PKG / "planning").rglob("*.py"):
        me = path.relative_to(PKG / "planning").parts[0].removesuffix(".py")
        if me == "__init__":
            continue
        for mod in _imports(path):
            parts = mod.split(".")
            if parts[:2] == ["slipopt", "planning"] and len(parts) > 2 and parts[2] != me:
                assert parts[2] in PLANNING_MAY_IMPORT[me], f"{path.relative_to(ROOT)} ({me}) imports {mod}"
