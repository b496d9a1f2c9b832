"""The disk cache's keys: a compiled kernel (and a SLIP template) is keyed by the sources its
module depends on, so an edit elsewhere leaves it warm and an edit of its own sources does not
(``slipopt.sources``)."""

import shutil

import pytest

from slipopt import sources

MAP_KERNELS = "slipopt.maps.batch"  # the maps' batch kernels
STEP_KERNEL = "slipopt.exact.batch"  # the exact batch simulator
DEADBEAT = "slipopt.control.deadbeat"  # the deadbeat drivers
TEMPLATES = "slipopt.planning.slip.templates"  # the SLIP's policy templates
KERNELS = (MAP_KERNELS, STEP_KERNEL, DEADBEAT, TEMPLATES)


@pytest.fixture
def tree(tmp_path):
    """A copy of the package to edit."""
    root = tmp_path / "slipopt"
    shutil.copytree(sources.ROOT, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def _keys(root):
    sources._hash.cache_clear()
    return {m: sources.sources_hash(m, root) for m in KERNELS}


def _edit(path):
    path.write_text(path.read_text() + "\n# an edit\n")


def test_a_copy_of_the_tree_has_the_same_keys(tree):
    assert _keys(tree) == _keys(sources.ROOT)


@pytest.mark.parametrize("edited, changed", [
    # the planner's core: no kernel, no template
    ("planning/core/graph.py", set()),
    ("planning/core/executor.py", set()),
    # an interface on top
    ("cli/commands.py", set()),
    # a map: its kernels, the deadbeat problems on it and the templates solved with them
    ("maps/momentum.py", {MAP_KERNELS, DEADBEAT, TEMPLATES}),
    # the exact simulator's C loop: its kernel, the deadbeat (whose exact answers it checks)
    # and the templates (every pair flown by it)
    ("exact/step_rows.c", {STEP_KERNEL, DEADBEAT, TEMPLATES}),
    # the deadbeat driver's C
    ("control/slipopt_deadbeat.c", {DEADBEAT, TEMPLATES}),
    # the templates' own stage
    ("planning/slip/templates.py", {TEMPLATES}),
    # the flight formulas: everything
    ("dynamics/flight.py", set(KERNELS)),
])
def test_an_edit_changes_exactly_the_keys_that_depend_on_it(tree, edited, changed):
    before = _keys(tree)
    _edit(tree / edited)
    after = _keys(tree)
    assert {m for m in KERNELS if before[m] != after[m]} == changed


def test_an_import_inside_a_function_is_a_dependency():
    # the deadbeat controller imports the exact batch simulator only inside the method that
    # flies an exact answer: its C loop is still part of the deadbeat's key
    deps = {p.relative_to(sources.ROOT).as_posix() for p in sources.dependencies(DEADBEAT)}
    assert "exact/step_rows.c" in deps and "exact/batch.py" in deps
    assert not any(d.startswith("planning/") for d in deps)


def test_a_new_dependency_joins_the_key(tree):
    # a map that starts importing a module brings that module's edits into the key
    before = _keys(tree)[MAP_KERNELS]
    _edit(tree / "runner.py")
    assert _keys(tree)[MAP_KERNELS] == before
    geyer = tree / "maps" / "geyer.py"
    geyer.write_text(geyer.read_text() + "\n\ndef _late():\n    from .. import runner\n")
    with_import = _keys(tree)[MAP_KERNELS]
    assert with_import != before
    _edit(tree / "runner.py")
    assert _keys(tree)[MAP_KERNELS] != with_import


_GEYER_RUN = """
import sys
import numpy as np
from slipopt.maps.batch import apex_map_batch
rng = np.random.default_rng(7)
n = 64
apex = np.column_stack([np.zeros(n), rng.uniform(1.1, 1.3, n), rng.uniform(2.5, 3.5, n)])
k = rng.uniform(300.0, 600.0, n)
u = np.column_stack([rng.uniform(0.2, 0.3, n), np.ones(n), np.ones(n), k, k])
sys.stdout.write(apex_map_batch("geyer", apex, u).apex.tobytes().hex())
"""


def test_a_library_built_quick_is_its_own_and_computes_the_same_bits(tmp_path):
    """``$SLIPOPT_QUICK_ABOVE`` (the suite's -O0 over 1.1 MB) keys its libraries apart from the
    others' and changes no bit of what they compute: the Geyer map's batch kernel built at -O0
    (over 0 bytes) and at its own -O3 (unset) into one cache gives the same 64 apexes to the
    last bit."""
    import os
    import subprocess
    import sys

    out = {}
    for quick in ("0", ""):
        env = dict(os.environ, SLIPOPT_CACHE=str(tmp_path), SLIPOPT_QUICK_ABOVE=quick)
        p = subprocess.run([sys.executable, "-c", _GEYER_RUN], env=env, capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stderr
        out[quick] = p.stdout
    assert len(list(tmp_path.glob("slipopt_map_geyer_*.so"))) == 2
    assert out["0"] == out[""] and len(out["0"]) == 64 * 3 * 16


@pytest.mark.parametrize("given", ["-1", "1e6", "800 kB", " 800", "8.5"])
def test_a_quick_size_that_is_not_a_whole_number_of_bytes_is_refused_by_name(given, monkeypatch):
    from slipopt import jit

    monkeypatch.setenv("SLIPOPT_QUICK_ABOVE", given)
    with pytest.raises(ValueError, match=f"SLIPOPT_QUICK_ABOVE={given!r}: must be a whole number"):
        jit.cflags(1000)
    monkeypatch.setenv("SLIPOPT_QUICK_ABOVE", "")
    assert "-O1" in jit.cflags(jit.LARGE_SOURCE + 1) and "-O3" in jit.cflags(jit.LARGE_SOURCE)
    monkeypatch.setenv("SLIPOPT_QUICK_ABOVE", "800000")
    assert [jit.cflags(n)[0] for n in (jit.LARGE_SOURCE, 800_000, 800_001)] == ["-O3", "-O1", "-O0"]
