"""The checks every change is held to: ruff and mypy pass on the tree (as configured in
pyproject.toml), the package ships py.typed, and the public API is annotated throughout."""

import inspect
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import slipopt

ROOT = Path(__file__).resolve().parents[1]


def _run(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *cmd], cwd=ROOT, capture_output=True, text=True)


def _needs(module: str) -> None:
    if subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True).returncode:
        pytest.skip(f"{module} is not installed (pip install -e '.[test]')")


def test_ruff_passes():
    _needs("ruff")
    out = _run("ruff", "check", ".")
    assert out.returncode == 0, out.stdout + out.stderr


def test_mypy_passes():
    _needs("mypy")
    from slipopt.jit import cache_dir

    # incremental in slipopt's cache folder (not the tree): a warm suite checks only what changed
    out = _run("mypy", "--cache-dir", str(cache_dir() / "tests" / "mypy"))
    assert out.returncode == 0, out.stdout + out.stderr


_TAGS = ("# " + "noqa", "# " + "type: ignore")  # written apart, so this file holds neither


def test_no_ignore_without_a_reason():
    # a `# noqa` or `# type: ignore` says why on its line: "# noqa: E731 - why"
    bare = []
    for path in sorted(ROOT.glob("*/**/*.py")):
        if any(part in ("build", ".venv", "venv") for part in path.parts):
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            for tag in _TAGS:
                at = line.find(tag)
                if at >= 0 and " - " not in line[at:]:
                    bare.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not bare, "\n".join(bare)


def test_the_package_ships_its_type_marker():
    assert (Path(slipopt.__file__).parent / "py.typed").is_file()
    from importlib.resources import files

    assert files("slipopt").joinpath("py.typed").is_file()


def _public_callables():
    for name in slipopt.__all__:
        obj = getattr(slipopt, name)
        if inspect.isclass(obj):
            if inspect.isfunction(obj.__init__) and obj.__init__.__module__.startswith("slipopt"):
                yield name, obj.__init__
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and inspect.isfunction(member):
                    yield f"{name}.{attr}", member
                elif isinstance(member, classmethod):
                    yield f"{name}.{attr}", member.__func__
        elif inspect.isfunction(obj):
            yield name, obj


@pytest.mark.parametrize("name,fn", list(_public_callables()))
def test_the_front_door_is_annotated_throughout(name, fn):
    sig = inspect.signature(fn)
    missing = [p for p, par in sig.parameters.items()
               if p not in ("self", "cls") and par.annotation is inspect.Parameter.empty]
    assert not missing, f"{name}: parameters without annotations: {missing}"
    assert sig.return_annotation is not inspect.Signature.empty, f"{name}: no return annotation"


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_pre_commit_runs_the_same_checks():
    text = (ROOT / ".pre-commit-config.yaml").read_text()
    assert "entry: ruff check" in text and "entry: mypy" in text
