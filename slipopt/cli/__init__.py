"""Command line: ``slipopt step``, ``slipopt deadbeat``, ``slipopt models``, ``slipopt accuracy``,
``slipopt codegen``, ``slipopt plan``, ``slipopt demo``.

A thin layer over the library: every command calls the public API and formats its answer. What
every command keeps:

* bad input, a file or folder that cannot be read or written, an unreachable scheduler or an
  unknown figure format is one line on standard error naming it, and exit status 2;
* Ctrl-C (SIGINT) stops the command within a second with one line and exit status 130 (worker
  processes are stopped too; ``slipopt accuracy``'s cache stays resumable);
* JSON-lines commands keep the contract of ``slipopt.jsonl``.
"""

from __future__ import annotations

import argparse
import signal
import sys
from typing import NoReturn

__all__ = ["main", "parse_state"]

from .checks import CommandError, _interrupted, _join_signed, _remove_temporary, _say, parse_state
from .commands import _cmd_accuracy, _cmd_codegen, _cmd_demo, _cmd_models, _cmd_plan, _cmd_step, _cmd_track

# --- the command line ---------------------------------------------------------------------
#: what each command says when Ctrl-C stops it (also before its arguments are parsed)
_INTERRUPT = {
    "step": "slipopt step: interrupted",
    "deadbeat": "slipopt deadbeat: interrupted",
    "models": "slipopt models: interrupted",
    "accuracy": "slipopt accuracy: interrupted; run again to resume from the cached chunks",
    "codegen": "slipopt codegen: interrupted",
    "plan": "slipopt plan: interrupted",
    "track": "slipopt track: interrupted",
    "demo": "slipopt demo: interrupted",
}


def _studies() -> list[str]:
    """The shipped studies' names (``problems/studies/``), their quick variants left out."""
    from importlib.resources import files

    names = (f.name for f in files("slipopt.problems").joinpath("studies").iterdir())
    return sorted(n[:-5] for n in names if n.endswith(".toml") and not n.endswith("_quick.toml"))


def _hoppers() -> list[str]:
    from ..planning.hoppers import HOPPERS

    return sorted(HOPPERS)


def _whole(low: int, high: int | None = None):
    """An argparse type: a whole number of at least ``low`` (and at most ``high``)."""
    span = f"from {low} to {high}" if high is not None else f"of at least {low}"

    def parse(text: str) -> int:
        try:
            v = int(text) if len(text) <= 20 else None
        except ValueError:
            v = None
        if v is None:
            raise argparse.ArgumentTypeError(f"must be a whole number {span}, got {text[:40]!r}")
        if v < low or (high is not None and v > high):
            raise argparse.ArgumentTypeError(f"must be a whole number {span}, got {v}")
        return v
    return parse


_CONTRACT = """
Every non-blank line gets one answer line, in order; a line that cannot be answered gets
{"status": "error", "error": "..."} naming the field. Numbers are JSON numbers.
Example: examples/requests.jsonl (README, "JSON-lines interface")."""


_STEP_FIELDS = """request fields (one JSON object per line):
  apex      {"x", "y", "vx"}  the apex [m, m, m/s] (required)
  control   {"theta_td", "r_td", "r_lo", "k_c", "k_d"}  [rad, m, m, N/m, N/m] (required;
            r_td, r_lo default to l0, k_d to k_c)
  model     "exact" (default) or a stance map (slipopt models)
  params    {"m", "l0", "g", "f_wind"}  default 1 kg, 1 m, 9.81 m/s^2, 0 N
  terrain   a shipped terrain's name, a TOML path or a list of segments (default flat at 0)
  clearance the next apex's height above the ground that counts as a step [m] (default l0)
  error     true: a stance map's error estimate of the next apex
  iterations, bottom  options of the schwind and iterative_vs maps
answers: {"status": "ok", "apex", "touchdown", "bottom", "liftoff", "x_toe", "y_ground",
  "stance_time", "t_apex"}, or a failure's status and "message".""" + _CONTRACT


_DEADBEAT_FIELDS = """request fields (one JSON object per line):
  mode      "LLC", "LSC", "TPSC" or "free" (required)
  apex      {"x", "y", "vx"}  the apex now [m, m, m/s] (required)
  target    {"x", "y", "vx"}  the next apex wanted (required)
  k         LLC's fixed leg stiffness [N/m] (LLC only, required there)
  model     a stance map (default "momentum_vs") or "exact"
  params    {"m", "l0", "g", "f_wind"}
  terrain   a shipped terrain's name, a TOML path or a list of segments (default flat at 0)
  bounds    the bounds U, e.g. {"k_c": [100, 3000]}
  solver    "auto" (default), "gauss_newton", "ipopt" or "sqpmethod"
  margin    how far inside its segment the toe lands on a terrain [m] (default 0.02)
answers: {"status": "ok" | "closest" | "infeasible" | "failed", "control", "predicted",
  "residual", "segment", "iterations", "solve_time_s", "solver"[, "message"]}.""" + _CONTRACT


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line naming the flag, with exit status 2 (``--help`` shows the
    usage); help and the version written to standard output or exit status 2 with one line
    (a full disk, a closed output), never a silent success."""

    def error(self, message: str) -> NoReturn:
        _say(f"{self.prog}: error: {message}")
        self.exit(2)

    def _print_message(self, message: str, file=None) -> None:
        # only help and the version come here (errors go through error): to standard output
        if not message:
            return
        if file is None:  # argparse passes sys.stdout, None when it is closed
            _say(f"{self.prog}: cannot write standard output: it is closed")
            self.exit(2)
        try:
            file.write(message)
            file.flush()
        except OSError as e:
            _say(f"{self.prog}: cannot write standard output: {e.strerror or e}")
            from ..jsonl.transport import quiet_exit

            quiet_exit(2)  # nothing more is flushed into the stream that failed


def _scenarios() -> list[str]:
    from ..resources import names

    return names("deadbeat")


def _plant_arguments(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--plant", choices=("exact", "mujoco"), default=None,
                   help=f"what flies the strides: the exact SLIP or the MuJoCo hopper (default {default})")
    p.add_argument("--leg-mass", type=float, default=None,
                   help="the MuJoCo hopper's leg mass as a share of the body's (default 0.01; --plant mujoco)")


def _parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = _Parser(prog="slipopt", description="SLIP models, maps and control.")
    parser.add_argument("--version", action="version", version=f"slipopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    raw = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("step", help="answer JSON-lines step requests (stdin or --input)",
                       formatter_class=raw, epilog=_STEP_FIELDS)
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step, interrupt=_INTERRUPT["step"])
    p = sub.add_parser("deadbeat", help="answer JSON-lines deadbeat requests (stdin or --input)",
                       formatter_class=raw, epilog=_DEADBEAT_FIELDS)
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step, interrupt=_INTERRUPT["deadbeat"])
    p = sub.add_parser("models", help="list the step models, one per line")
    p.set_defaults(func=_cmd_models, interrupt=_INTERRUPT["models"])
    p = sub.add_parser("accuracy", help="run an accuracy study (sections 3.2.2, 3.3.3)")
    p.add_argument("study", help="name of a shipped study (" + ", ".join(_studies()) + ") or a .toml path")
    p.add_argument("--quick", action="store_true", help="run the study's _quick variant")
    p.add_argument("--out", help="results folder (default out/accuracy/NAME)")
    from ..runner import MAX_WORKERS

    p.add_argument("--workers", type=_whole(1, MAX_WORKERS), default=1,
                   help=f"local worker processes, 1 to {MAX_WORKERS} (default 1)")
    p.add_argument("--scheduler", help="address of a Dask scheduler to run the chunks on")
    p.add_argument("--force", action="store_true",
                   help="run a study larger than the size limit (docs/accuracy.md)")
    p.set_defaults(func=_cmd_accuracy,
                   interrupt=_INTERRUPT["accuracy"])
    p = sub.add_parser("codegen", help="write a map and its deadbeat solver (or the exact-dynamics "
                       "controller) as standalone C")
    p.add_argument("--model", required=True, help="a stance map (slipopt models), or exact")
    p.add_argument("--mode", default="LSC", help="LLC, LSC, TPSC or free (default LSC)")
    p.add_argument("--out", required=True, help="folder to write into (created if needed)")
    p.add_argument("--params", help='physical parameters compiled in, JSON: {"m": 1, "l0": 1, ...}')
    p.add_argument("--bounds", help='bounds U compiled in, JSON: {"k": [100, 6000], ...}')
    p.set_defaults(func=_cmd_codegen, interrupt=_INTERRUPT["codegen"])
    p = sub.add_parser("plan", help="plan footsteps over rough ground and run them (chapter 6)")
    p.add_argument("--terrain", required=True,
                   help="the actual ground: a shipped terrain's name or a terrain TOML file")
    p.add_argument("--start", required=True, help="start apex X,Y,VX [m, m, m/s]")
    p.add_argument("--goal", required=True, help="goal apex X,Y,VX [m, m, m/s]")
    p.add_argument("--sensed", help="the ground as the planner sees it (default: the actual)")
    p.add_argument("--hopper", default="ball",
                   help="the hopper whose policies plan and whose world runs (default ball; "
                        "known: " + ", ".join(_hoppers()) + ")")
    p.add_argument("--families", help="the hopper's planning file: a shipped name "
                                      "(problems/planning/) or a TOML path (default the hopper's own)")
    p.add_argument("--scheduler", help="address of a Dask scheduler to build the SLIP's policies on")
    p.add_argument("--workers", type=_whole(1, MAX_WORKERS), default=None,
                   help=f"local worker processes that build the SLIP's policies, 1 to {MAX_WORKERS} "
                        f"(default one per core)")
    p.add_argument("--wind", type=float, help="constant horizontal force on the body [N]")
    p.add_argument("--open-loop", action="store_true",
                   help="replay the controls planned for the ideal model instead of reacting")
    p.add_argument("--noise", type=float, default=0.0,
                   help="std of the apex measurement noise [m, m, m/s] (default 0)")
    p.add_argument("--seed", type=_whole(0), default=0, help="seed of the noise, a whole number >= 0 (default 0)")
    p.add_argument("--hold", type=_whole(0), default=3,
                   help="strides a stop goal (VX = 0) is held after it is reached, hopping in place "
                        "(default 3)")
    p.add_argument("--out", default="out/plan", help="folder of the figure (default out/plan)")
    p.add_argument("--json", action="store_true", help="print the run as one JSON object")
    p.add_argument("--animate", help="also write an animation of the run to FILE.gif")
    _plant_arguments(p, "the hopper's own world")
    p.add_argument("--raw", action="store_true",
                   help="fly the planner's controls on the MuJoCo hopper as they are (default: compensated, "
                        "each control's SLIP apex solved for on the hopper with the leg-mass model)")
    p.set_defaults(func=_cmd_plan, interrupt=_INTERRUPT["plan"])
    p = sub.add_parser("track", help="track a deadbeat scenario's apex targets on a plant "
                                     "(the exact SLIP or a MuJoCo hopper)")
    p.add_argument("--scenario", required=True,
                   help="a scenario of problems/deadbeat/ (" + ", ".join(_scenarios()) + ") or a TOML path")
    p.add_argument("--mode", default="LSC", help="LLC, LSC, TPSC or free (default LSC)")
    p.add_argument("--model", default="split_vs", help="the controller's model: a stance map or exact "
                                                       "(default split_vs)")
    p.add_argument("--correct", default="ratio", help="the model-mismatch correction: none, bias or ratio "
                                                      "(default ratio)")
    p.add_argument("--out", default="out/track", help="folder of the figure (default out/track)")
    p.add_argument("--json", action="store_true", help="print the run as one JSON object")
    _plant_arguments(p, "exact")
    p.set_defaults(func=_cmd_track, interrupt=_INTERRUPT["track"])
    p = sub.add_parser("demo", help="hop across a terrain under deadbeat control, write a figure")
    p.add_argument("--out", default="demo.png", help="figure file (default demo.png)")
    p.add_argument("--terrain", default="steps",
                   help="a shipped terrain's name or a terrain TOML file (default steps)")
    p.set_defaults(func=_cmd_demo, interrupt=_INTERRUPT["demo"])
    return parser


def main(argv=None) -> int:
    from ..atomic_write import finishing

    finishing(False)
    argv = list(sys.argv[1:] if argv is None else argv)
    # the command's own words from the start: a Ctrl-C may come while the parser is built
    first = next((a for a in argv if not a.startswith("-")), "")
    signal.signal(signal.SIGINT, _interrupted(_INTERRUPT.get(first, "slipopt: interrupted")))
    args = _parser().parse_args(_join_signed(argv))
    signal.signal(signal.SIGINT, _interrupted(args.interrupt))
    from ..jsonl.transport import StreamError, quiet_exit

    try:
        if sys.stdout is None:
            raise CommandError("cannot write standard output: it is closed")
        return args.func(args)
    except (CommandError, ValueError, StreamError) as e:
        _say(f"slipopt {args.command}: {e}")
        return 2
    except BrokenPipeError:
        quiet_exit(141)
    except OSError as e:  # a stream or file the system refuses: one line, nothing flushed after
        from ..quantities import excerpt_path

        what = f"use {excerpt_path(e.filename)}" if e.filename else "write the output"
        _remove_temporary()
        _say(f"slipopt {args.command}: cannot {what}: {e.strerror or e}")
        quiet_exit(2)
    finally:
        # done: a Ctrl-C from now on must not kill the interpreter while it shuts down
        signal.signal(signal.SIGINT, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
