"""Mutation testing: plant each mutant of ``tools/mutants.toml`` alone in a copy of the package,
run the fast tests against it, and report which mutants the tests kill.

    python tools/mutation.py [--only ID ...] [--jobs 2] [--timeout 900] [--out FILE]

A mutant is killed when the tests fail (or time out) with it planted; it survives when they all
pass, and the table gives its ``why`` from the list (a mutant no test can or should catch says
so there; one without is a gap in the tests). First the unmutated copy must pass the same tests,
else nothing is reported. A copy runs with no C compiler (``CC`` pointing nowhere): the
formulas run in CasADi's virtual machine, so a mutated formula is what the tests see (a
compiled kernel cached from the unmutated source would hide it), and no mutant pays for
compiling. The fast tests are the suite without the deadbeat, tracking, code generation and
installation tests, which cover the control layers and take minutes each.

A mutant may name its own ``tests`` (the tests of its part: the control layer's mutants run
against the control tests) and ask for ``compiler = true``: a guard that only compiled code
has (the C driver, ``slipopt_deadbeat.c``) or that only the compiled path reaches is tested
with the compiler, in a copy with its own empty cache (so nothing compiled from the unmutated
source is reused), and the unmutated copy passes those tests the same way first. Prints a
markdown table; ``--out`` writes it too.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the fast tests every mutant runs against (docs/testing.md)
FAST = ["tests/test_planning.py", "tests/test_planning_core.py", "tests/test_flight.py",
        "tests/test_terrain.py", "tests/test_maps.py", "tests/test_neutral.py",
        "tests/test_exact.py", "tests/test_batch.py",
        "tests/test_accuracy.py", "tests/test_interfaces.py", "tests/test_cli.py",
        "tests/test_layout.py", "tests/test_front_door.py", "tests/test_split.py"]
#: the sets a mutant's ``tests`` names: the fast tests; the control layer's (its compiled
#: mutants); the SLIP planner's (its templates are solved in compiled code); the ground a
#: SLIP stride showed (the quick families' run, compiled); the receding
#: horizon's (compiled deadbeat solves); the near-exact
#: map's (its deadbeat solve, compiled); the plants' (the ideal and the MuJoCo hopper)
SETS = {"fast": FAST,
        "control": ["tests/test_deadbeat.py", "tests/test_honest_statuses.py", "tests/test_compiled_path.py",
                    "tests/test_codegen.py", "tests/test_robot_c.py", "tests/test_tracking.py"],
        "slip": ["tests/test_slip_policies.py"],
        "ground": ["tests/test_slip_ground.py"],
        "receding": ["tests/test_receding.py"],
        "near_exact": ["tests/test_near_exact.py", "tests/test_split.py"],
        "plants": ["tests/test_plants.py", "tests/test_mujoco_plant.py"]}
#: tests left out of mutation runs: one builds a virtual environment; the other checks each
#: mutant's text against the unmutated sources, which a copy with a mutant planted is not
DESELECT = ["tests/test_interfaces.py::test_installed_package_works_from_an_empty_folder",
            "tests/test_layout.py::test_every_mutant_still_finds_its_text_once"]


def load(path: Path) -> list[dict]:
    with open(path, "rb") as f:
        mutants = tomllib.load(f)["mutant"]
    for m in mutants:
        text = (ROOT / m["file"]).read_text()
        n = text.count(m["find"])
        if n != 1:
            raise SystemExit(f"mutant {m['id']}: {m['find']!r} occurs {n} times in {m['file']}")
    return mutants


def run(mutant: dict | None, tests: list[str], timeout: float, compiler: bool = False) -> tuple[str, float, str]:
    """``(outcome, seconds, last line)`` of the tests on a copy with ``mutant`` planted; with
    ``compiler`` the copy compiles its kernels (into its own cache)."""
    with tempfile.TemporaryDirectory(prefix="slipopt-mutant-") as tmp:
        tmp = Path(tmp)
        ignore = shutil.ignore_patterns("__pycache__", "*.so")
        for d in ("slipopt", "tests"):
            shutil.copytree(ROOT / d, tmp / d, ignore=ignore)
        shutil.copy(ROOT / "pyproject.toml", tmp)
        for d in ("problems", "examples", "docs", "benchmarks", "README.md"):
            os.symlink(ROOT / d, tmp / d)
        if mutant is not None:
            f = tmp / mutant["file"]
            f.write_text(f.read_text().replace(mutant["find"], mutant["replace"]))
        env = dict(os.environ, PYTHONPATH=str(tmp), SLIPOPT_CACHE=str(tmp / "cache"),
                   PYTHONDONTWRITEBYTECODE="1", PYTHONWARNINGS="ignore::RuntimeWarning")
        if not compiler:
            env["CC"] = str(tmp / "no-compiler")
        # one process per copy: the jobs run copies side by side
        cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider",
               "-W", "ignore::RuntimeWarning", *tests, *[f"--deselect={d}" for d in DESELECT]]
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return "killed (timeout)", time.perf_counter() - t0, f"over {timeout:.0f} s"
        dt = time.perf_counter() - t0
        lines = [line for line in p.stdout.splitlines() if line.strip()]
        last = lines[-1] if lines else p.stderr.strip().splitlines()[-1:] or [""]
        last = last if isinstance(last, str) else last[0]
        if p.returncode == 0:
            return "survived", dt, last
        if p.returncode == 1:
            failed = next((line for line in lines if line.startswith("FAILED")), last)
            return "killed", dt, failed
        return f"error (exit {p.returncode})", dt, last


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", type=Path, default=ROOT / "tools" / "mutants.toml")
    ap.add_argument("--only", nargs="+", help="mutant ids to run (default: all)")
    ap.add_argument("--tests", nargs="+", default=FAST,
                    help="test files of the mutants that name none (default: the fast tests)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--out", type=Path, help="also write the table here")
    args = ap.parse_args()
    mutants = load(args.list)
    if args.only:
        unknown = set(args.only) - {m["id"] for m in mutants}
        if unknown:
            raise SystemExit(f"unknown mutant ids: {sorted(unknown)}")
        mutants = [m for m in mutants if m["id"] in args.only]
    def plan(m: dict) -> tuple[tuple[str, ...], bool]:
        tests = SETS[m["tests"]] if "tests" in m else args.tests
        return tuple(tests), bool(m.get("compiler", False))

    for tests, compiler in dict.fromkeys(plan(m) for m in mutants):
        outcome, dt, last = run(None, list(tests), args.timeout, compiler)
        how = " with the compiler" if compiler else ""
        print(f"unmutated, {len(tests)} test files{how}: {outcome} in {dt:.0f} s ({last})", flush=True)
        if outcome != "survived":
            raise SystemExit("the unmutated copy must pass the tests first")
    rows = []

    def one(m):
        tests, compiler = plan(m)
        res = run(m, list(tests), args.timeout, compiler)
        print(f"  {m['id']:36s} {res[0]:18s} {res[1]:6.0f} s  {res[2][:90]}", flush=True)
        return m, res

    with ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(one, mutants))
    killed = sum(r[1][0].startswith("killed") for r in rows)
    table = ["| mutant | file | change | outcome | killed by, or why it survives |", "|---|---|---|---|---|"]
    for m, (out, _, last) in rows:
        by = (last.replace("FAILED ", "").split(" - ")[0] if out.startswith("killed")
              else m.get("why", "**no reason recorded: a gap in the tests**"))
        table.append(f"| `{m['id']}` | `{m['file']}` | `{m['find']}` -> `{m['replace']}` | {out} | "
                     f"{by.replace('|', '/')} |")
    table.append("")
    table.append(f"**Score: {killed} of {len(rows)} killed ({100 * killed / max(len(rows), 1):.0f} %).**")
    text = "\n".join(table)
    print("\n" + text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
