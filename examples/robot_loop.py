"""A robot's control loop in C: a tracking scenario of ``problems/deadbeat/`` run step after step
by the generated deadbeat solver, warm-started, on the exact simulator.

Writes the standalone C of ``--model`` and ``--mode`` (``slipopt codegen``), builds its library
(``make lib``) and ``examples/robot_loop/robot_loop.c`` against it, and feeds it the scenario:
the start apex, then the targets. At every apex the C program solves for the next target
(``slipopt_db_solve_warm``, from the answer of the step before), flies the control on the exact
simulator compiled beside the solver (``slipopt_db_simulate``) and starts the next step from
the apex the dynamics reached; it prints the achieved apex error of each step. Needs a C
compiler and make. About 20 s (the code generation and the compiler)::

    python examples/robot_loop.py [--model exact] [--mode LSC] [--scenario speed_up] [--cold]

The flat-ground scenarios only: the generated solver's ground is flat at height 0.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from slipopt.codegen import generate
from slipopt.control.modes import MODES
from slipopt.studies.tracking import Scenario

HERE = Path(__file__).resolve().parent


def lines(scenario: Scenario, llc: bool) -> str:
    """The program's input: the start apex, then each target (with LLC's stiffness)."""
    s = scenario.start
    out = [f"{s.x!r} {s.y!r} {s.vx!r}"]
    out += [f"{t.x!r} {t.y!r} {t.vx!r}" + (f" {scenario.k!r}" if llc else "") for t in scenario.targets]
    return "\n".join(out) + "\n"


def build(model: str, mode: str, folder: Path) -> Path:
    """Generate the solver into ``folder``, build its library and the loop; the program's path."""
    generate(model, mode, folder)
    cc = os.environ.get("CC", "cc")
    subprocess.run(["make", "-s", "-j2", "-C", str(folder), "lib"], check=True)
    exe = folder / "robot_loop"
    subprocess.run([cc, "-O2", "-I", str(folder), str(HERE / "robot_loop" / "robot_loop.c"),
                    "-L", str(folder), "-lslipopt_db", "-lm", "-o", str(exe)], check=True)
    return exe


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="exact", help="a stance map or exact (default)")
    ap.add_argument("--mode", default="LSC", choices=list(MODES))
    ap.add_argument("--scenario", default="speed_up", help="a flat scenario of problems/deadbeat/")
    ap.add_argument("--cold", action="store_true", help="solve every step cold")
    ap.add_argument("--out", help="folder for the generated C (default: a temporary one)")
    args = ap.parse_args(argv)
    if shutil.which("make") is None:
        print("robot_loop: needs make and a C compiler", file=sys.stderr)
        return 2
    scenario = Scenario.load(args.scenario)
    if any(seg.height != 0 for seg in scenario.terrain.segments):
        print(f"robot_loop: scenario {args.scenario!r} is not on flat ground at height 0, which "
              "is the generated solver's", file=sys.stderr)
        return 2
    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="slipopt-robot-"))
    exe = build(args.model, args.mode, folder)
    llc = MODES[args.mode].takes_k
    cmd = [str(exe)] + (["--cold"] if args.cold else ["--warm"]) + (["--llc"] if llc else [])
    run = subprocess.run(cmd, input=lines(scenario, llc), capture_output=True, text=True)
    print(f"{scenario.name}: {args.mode} on {args.model}, {'cold' if args.cold else 'warm'} starts, "
          f"the exact simulator as the plant")
    print(run.stdout, end="")
    if not args.out:
        shutil.rmtree(folder, ignore_errors=True)
    return run.returncode


if __name__ == "__main__":
    raise SystemExit(main())
