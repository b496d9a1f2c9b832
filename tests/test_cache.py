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
