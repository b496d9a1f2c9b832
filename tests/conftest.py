"""Fixtures shared by the test files."""

import shutil
import subprocess

import pytest

HAVE_CC = shutil.which("gcc") is not None and shutil.which("make") is not None


@pytest.fixture(scope="session")
def lsc(tmp_path_factory):
    """The standalone C of LSC on momentum_vs (``slipopt codegen``), built with its Makefile."""
    if not HAVE_CC:
        pytest.skip("gcc and make are needed to build generated C")
    from slipopt.codegen import generate

    out = tmp_path_factory.mktemp("lsc")
    generate("momentum_vs", "LSC", out)
    subprocess.run(["make", "-s", "-j2", "-C", str(out)], check=True, capture_output=True)
    return out


@pytest.fixture(scope="session")
def rough():
    """The ball hopper's planner on the rough ground (chapter 6), built once for every test."""
    from slipopt.planning.planner import Planner

    return Planner("rough")


@pytest.fixture(scope="session")
def rough_order(rough):
    """Its order for Fig. 6.7's goal ``(10.6, 1.7, 0)``."""
    return rough.order((10.6, 1.7, 0.0))
