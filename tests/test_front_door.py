"""The front door: ``import slipopt`` offers the library's main objects, loads nothing until
one is used, lists only public names, and the README's tour runs as printed."""

import importlib.metadata
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import slipopt

ROOT = Path(__file__).resolve().parents[1]
MAIN_OBJECTS = ["Apex", "Control", "Params", "Terrain", "step", "step_batch", "neutral_angle",
                "models", "apex_map_batch", "Deadbeat", "deadbeat_batch", "Planner", "__version__"]


@pytest.mark.parametrize("name", MAIN_OBJECTS)
def test_the_main_objects_import_from_the_front_door(name):
    assert name in dir(slipopt)
    assert getattr(slipopt, name) is not None


def test_dir_lists_only_public_names():
    names = dir(slipopt)
    assert names == sorted(slipopt.__all__)
    assert not [n for n in names if n.startswith("_") and n != "__version__"]
    assert not {"sys", "importlib", "annotations"} & set(names)
    with pytest.raises(AttributeError, match="no attribute 'MOVED'"):
        _ = slipopt.MOVED  # the compatibility layer is gone


def test_the_front_door_objects_are_the_library_s_own():
    from slipopt.control.deadbeat import Deadbeat
    from slipopt.exact.reference import step
    from slipopt.planning.planner import Planner

    assert slipopt.Deadbeat is Deadbeat and slipopt.step is step and slipopt.Planner is Planner
    assert slipopt.models.get("exact").name == "exact"


def test_import_loads_nothing_until_a_name_is_used():
    code = ("import sys, slipopt; print(sorted(m for m in sys.modules "
            "if m.startswith(('slipopt', 'casadi', 'numpy', 'scipy'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['slipopt']"


def test_one_version_everywhere():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" in conf["project"]["dynamic"]
    assert conf["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "slipopt.__version__"}
    assert importlib.metadata.version("slipopt") == slipopt.__version__
    out = subprocess.run([sys.executable, "-m", "slipopt", "--version"], capture_output=True,
                         text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"slipopt {slipopt.__version__}"


def _tour() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## A five-minute tour", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


_NUMBER = r"-?\d+\.\d+(?:e-?\d+)?"


def test_the_readme_tour_runs_as_printed(tmp_path):
    """The snippets, in order, from an empty folder: the lines they print are the README's
    comments (numbers to 1e-9); run again here, their results hold independent checks."""
    snippets = _tour()
    assert len(snippets) == 4
    code = "\n".join(snippets)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    want = [line[2:] for line in code.splitlines() if line.startswith("# ")]
    got = out.stdout.splitlines()
    assert len(got) == len(want)
    for w, g in zip(want, got, strict=True):
        assert re.sub(_NUMBER, "#", g) == re.sub(_NUMBER, "#", w)
        np.testing.assert_allclose([float(v) for v in re.findall(_NUMBER, g)],
                                   [float(v) for v in re.findall(_NUMBER, w)], rtol=1e-9, atol=1e-9)
    ns: dict = {}
    exec(compile(code, "README tour", "exec"), ns)  # the README's own code
    # the map predicts the exact step to a millimetre; the deadbeat control flown by the exact
    # simulator lands within the map's error of its target; the plan reaches its goal
    assert ns["r"].ok and np.allclose(ns["m"].apex.as_list(), ns["r"].apex.as_list(), atol=1e-3)
    assert ns["res"].status == "ok"
    flown = slipopt.step(ns["apex"], ns["res"].control)
    assert np.allclose(flown.apex.as_list(), [1.7, 1.3, 2.5], atol=1e-3)
    assert ns["run"].status == "reached"
