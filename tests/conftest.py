"""Fixtures shared by the test files."""

import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None

# The suite builds far more than it solves: the libraries over 1.1 MB of C (the near-exact and
# the free modes' NLPs, 1.1-5.6 MB, solved a few times per test) compile at -O0, 4-6x faster
# than at the -O1 users get, with the same IEEE arithmetic (test_cache.py checks the bits).
# The planner's split_vs solvers (1.0 MB with their guides, solved thousands of times per
# template build, twice as slow at -O0) keep -O1, and so do the exact LLC, LSC and TPSC (0.9 MB).
# The workers and the commands the tests start inherit it, so they share the libraries; set
# SLIPOPT_QUICK_ABOVE (empty: never) to test another split.
os.environ.setdefault("SLIPOPT_QUICK_ABOVE", "1100000")


def built_c(name, build):
    """A folder of generated C, built: ``build(folder)`` generates and compiles into an empty
    folder. It is kept in slipopt's cache folder (``tests/``), keyed by the sources code
    generation writes from (the modules ``slipopt.codegen.standalone`` depends on, its
    templates) and the compiler, so that the suite's workers build it once between them and a
    later run builds it only after such a source changed (as slipopt's own kernels)."""
    from slipopt.jit import cache_dir
    from slipopt.sources import ROOT, sources_hash

    h = hashlib.sha256(sources_hash("slipopt.codegen.standalone").encode())
    for f in sorted((ROOT / "codegen" / "templates").iterdir()):
        h.update(f.name.encode() + f.read_bytes())
    h.update(subprocess.run(["gcc", "--version"], capture_output=True).stdout)
    root = cache_dir() / "tests"
    root.mkdir(exist_ok=True)
    folder = root / f"{name}_{h.hexdigest()[:16]}"
    with open(root / f"{folder.name}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not folder.is_dir():
            tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{name}-"))
            try:
                build(tmp)
                os.replace(tmp, folder)  # whole or not at all
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
    return folder


@pytest.fixture(scope="session")
def lsc():
    """The standalone C of LSC on momentum_vs (``slipopt codegen``), built with its Makefile's
    own flags, as a user builds it (``built_c``)."""
    if not HAVE_CC:
        pytest.skip("gcc and make are needed to build generated C")
    from slipopt.codegen import generate

    def build(out):
        generate("momentum_vs", "LSC", out)
        subprocess.run(["make", "-s", "-j2", "-C", str(out)], check=True, capture_output=True)

    return built_c("lsc", build)


@pytest.fixture(scope="session")
def rough():
    """The ball hopper's planner on the rough ground (chapter 6), built once for every test."""
    from slipopt.planning.planner import Planner

    return Planner("rough")


@pytest.fixture(scope="session")
def rough_order(rough):
    """Its order for Fig. 6.7's goal ``(10.6, 1.7, 0)``."""
    return rough.order((10.6, 1.7, 0.0))
