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
import os
import signal
import sys
from typing import NoReturn

__all__ = ["main", "parse_state"]


def parse_state(what: str, text: str) -> tuple[float, float, float]:
    """``"X,Y,VX"`` as an apex inside the documented ranges (``slipopt.quantities``); ``ValueError``
    naming ``what`` otherwise."""
    from .quantities import Apex, excerpt

    parts = str(text).split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(v == v and abs(v) != float("inf") for v in vals):
        raise ValueError(f"{what} must be three finite numbers X,Y,VX, got {excerpt(text)}")
    try:
        a = Apex(*vals)
    except ValueError as e:
        raise ValueError(f"{what}: {str(e).replace('apex.', '')}") from None
    return a.x, a.y, a.vx


#: the options whose values may begin with a minus sign (coordinates): argparse would take
#: "-0.2,2.2,0" for an option of its own
_SIGNED = ("--start", "--goal", "--wind", "--noise", "--seed")


def _join_signed(argv: list[str]) -> list[str]:
    """``--start -0.2,2.2,0`` as ``--start=-0.2,2.2,0``, so that it parses as written."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if a in _SIGNED and nxt is not None and nxt.startswith("-") and nxt[1:2] in tuple("0123456789."):
            out.append(f"{a}={nxt}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


class CommandError(Exception):
    """A command cannot run: the message is printed as one line, exit status 2."""


def _interrupted(message: str):
    """A SIGINT handler that ends the process at once with ``message``: no traceback, no
    half-done cleanup; results written so far were written atomically."""
    def handler(signum, frame):
        # what Python still buffers for standard output is dropped, not flushed: a flush into a
        # full pipe could end mid-line (JSON lines go out whole, written by the transport)
        import multiprocessing

        for child in multiprocessing.active_children():
            child.terminate()
        if "slipopt.jit" in sys.modules:  # a compile under way: its compiler goes too
            sys.modules["slipopt.jit"].stop_compilers()
        _remove_temporary()
        os.write(2, (message + "\n").encode())
        os._exit(130)
    return handler


def _say(line: str) -> None:
    """One line on standard error, whatever state standard output is in."""
    try:
        os.write(2, (line + "\n").encode(errors="replace"))
    except OSError:
        pass


def _remove_temporary() -> None:
    from .atomic_write import remove_pending

    remove_pending()


def _os_error(e: OSError, doing: str) -> CommandError:
    from .quantities import excerpt_path

    where = f" {excerpt_path(e.filename)}" if e.filename else ""
    return CommandError(f"cannot {doing}{where}: {e.strerror or e}")


# --- step ---------------------------------------------------------------------------------

def _count_lines(path) -> int | None:
    try:
        if not os.path.isfile(path) or os.path.getsize(path) > (1 << 30):
            return None
        with open(path, "rb") as f:
            return sum(chunk.count(b"\n") for chunk in iter(lambda: f.read(1 << 20), b""))
    except OSError:
        return None


def _shipped_example(path: str) -> str:
    """``path`` itself when it exists; else, for ``examples/NAME`` or a bare ``NAME``, the
    installed copy of that example (``slipopt.examples``), so that the README's commands run
    from any folder."""
    from pathlib import Path

    p = Path(path)
    if p.exists() or p.parent.name not in ("examples", "") or len(p.parts) > 2:
        return path
    from importlib.resources import files

    shipped = files("slipopt.examples").joinpath(p.name)
    return str(shipped) if shipped.is_file() else path


def _cmd_step(args) -> int:
    from .jsonl import DEADBEAT, STEP, serve

    service = DEADBEAT if args.command == "deadbeat" else STEP
    if args.input and args.input != "-":
        args.input = _shipped_example(args.input)
        if os.path.isdir(args.input):
            raise CommandError(f"cannot read {args.input!r}: it is a folder")
        try:
            stream = open(args.input, "rb")
        except OSError as e:
            raise _os_error(e, "read") from None
        with stream:
            serve(stream, sys.stdout, service, total=_count_lines(args.input))
    else:
        if sys.stdin is None:
            raise CommandError("cannot read standard input: it is closed")
        serve(sys.stdin.buffer, sys.stdout, service)
    return 0


def _cmd_models(args) -> int:
    from .models import MODELS

    width = max(len(n) for n in MODELS)
    sys.stdout.write("".join(f"{name:<{width}}  {m.description}\n" for name, m in MODELS.items()))
    sys.stdout.flush()
    return 0


# --- demo ---------------------------------------------------------------------------------

def _writable(what: str, out: str):
    """``out`` as a path if a file can be written there (checked before any work): a name,
    a folder that exists and is writable, and not a folder itself."""
    from pathlib import Path

    from .quantities import excerpt_path as excerpt

    if not out:
        raise CommandError(f"cannot write {what}: the file name is empty")
    p = Path(out)
    folder = p.parent if str(p.parent) else Path(".")
    try:
        if not folder.is_dir():
            raise CommandError(f"cannot write {what} to {excerpt(out)}: folder {excerpt(str(folder))} does not exist")
        if p.is_dir():
            raise CommandError(f"cannot write {what} to {excerpt(out)}: it is a folder")
        if not os.access(folder, os.W_OK):
            raise CommandError(f"cannot write {what} to {excerpt(out)}: folder {excerpt(str(folder))} is not writable")
        if len(p.name.encode()) > os.pathconf(folder, "PC_NAME_MAX"):
            raise CommandError(f"cannot write {what} to {excerpt(out)}: the file name is too long")
    except OSError as e:
        raise CommandError(f"cannot write {what} to {excerpt(out)}: {e.strerror or e}") from None
    return p


def _figure_path(out: str):
    """``out`` if a figure can be written there: its folder exists and its ending is a format
    matplotlib writes."""
    from matplotlib.backend_bases import FigureCanvasBase

    from .quantities import excerpt_path as excerpt

    p = _writable("a figure", out)
    fmt = p.suffix.lstrip(".").lower()
    formats = FigureCanvasBase.get_supported_filetypes()
    if fmt not in formats:
        raise CommandError(f"cannot write a figure to {excerpt(out)}: unknown format {fmt!r}; use one of "
                           f"{', '.join(sorted(formats))}")
    return p


def _cmd_demo(args) -> int:
    import importlib

    from .terrain import Terrain

    # examples/ installs as slipopt.examples (a package-dir mapping the type checker cannot see)
    run_demo = importlib.import_module("slipopt.examples.demo").run_demo

    out = _figure_path(args.out)
    terrain = Terrain.load(args.terrain)
    try:
        summary = run_demo(out, terrain)
    except OSError as e:
        raise _os_error(e, "write the figure") from None
    st = summary["statuses"]
    counts = ", ".join(f"{st.count(s)} {s}" for s in dict.fromkeys(st))
    print(f"{summary['steps']} deadbeat steps on momentum_vs flown by the exact SLIP ({counts}); "
          f"worst miss of an ok step {summary['worst_ok_miss']:.1e} (the map's error); "
          f"figure written to {summary['figure']}")
    return 0


# --- accuracy -----------------------------------------------------------------------------

def _study_path(arg: str, quick: bool):
    from .resources import resolve

    path = resolve("studies", arg)
    if quick and not path.stem.endswith("_quick"):
        quick_path = path.with_name(path.stem + "_quick.toml")
        if not quick_path.is_file():
            raise CommandError(f"study {arg!r} has no quick variant ({str(quick_path)!r})")
        path = quick_path
    return path


def _folder_can_be_made(what: str, out: str) -> None:
    """``CommandError`` unless a folder ``out`` exists and is writable or can be made (its
    nearest existing ancestor a writable folder); nothing is made yet."""
    from pathlib import Path

    from .quantities import excerpt_path as excerpt

    if not out:
        raise CommandError(f"cannot write {what}: the folder name is empty")
    p = Path(out)
    try:
        while not p.exists():
            if p.parent == p:
                break
            p = p.parent
        if not p.is_dir():
            raise CommandError(f"cannot write {what} into {excerpt(out)}: {excerpt(str(p))} is a file, not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise CommandError(f"cannot write {what} into {excerpt(out)}: folder {excerpt(str(p))} is not writable")
    except OSError as e:
        raise CommandError(f"cannot write {what} into {excerpt(out)}: {e.strerror or e}") from None


def _out_folder(out):
    """The results folder, made and checked to be writable before any work starts."""
    from pathlib import Path

    from .atomic_write import atomic_path, remove_stale

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise CommandError(f"cannot write results to {str(out)!r}: it is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with atomic_path(out / ".slipopt-write-check") as tmp:
            tmp.write_text("")
        (out / ".slipopt-write-check").unlink()
        remove_stale(out)
    except OSError as e:
        raise _os_error(e, "write results to") from None
    return out


def _cmd_accuracy(args) -> int:
    import time

    from .accuracy.figures import write_figures
    from .accuracy.run import check_size, run_study
    from .accuracy.study import load_study
    from .accuracy.summary import write_summary, write_table
    from .runner import Runner

    t0 = time.perf_counter()
    study = load_study(_study_path(args.study, args.quick))
    check_size(study, force=args.force)
    runner = Runner(args.workers, args.scheduler)  # a scheduler out of reach: nothing written
    try:
        out = _out_folder(args.out or f"out/accuracy/{study.name}")
    except CommandError:
        runner.close()
        raise
    try:
        result = run_study(study, out / "cache", runner=runner)
        summary = write_summary(result, out / "summary.json")
        write_table(result, out / "samples.csv.gz")
        figs = write_figures(result, out)
    except OSError as e:
        raise _os_error(e, "write") from None
    dt = time.perf_counter() - t0
    lines = [f"{study.name}: {summary['samples']} samples, {summary['valid']} valid "
             f"({dt:.1f} s); results in {out}/"]
    width = max(len(m) for m in summary["methods"])

    def pct(x, digits):  # a method valid on no sample has no statistics
        return "-" if x is None else f"{x:.{digits}f}"

    for m, errors in summary["methods"].items():
        a, lo = errors["pe_ap"], errors["pe_lov"]
        lines.append(f"  {m:<{width}}  PE_ap mean {pct(a['mean'], 3)} %  max {pct(a['max'], 2)} %"
                     f"   PE_lov mean {pct(lo['mean'], 3)} %  max {pct(lo['max'], 2)} %")
    lines.append(f"  {len(figs)} figures, summary.json, samples.csv.gz")
    print("\n".join(lines))
    return 0


# --- codegen ------------------------------------------------------------------------------

def _json_object(what: str, text):
    import json

    if text is None:
        return None
    from .jsonl.transport import MAX_LINE_BYTES
    from .quantities import MAX_NESTING, nesting

    if len(text) > MAX_LINE_BYTES:
        raise CommandError(f"--{what} is longer than {MAX_LINE_BYTES >> 20} MiB")
    try:
        d = json.loads(text)
    except RecursionError:
        d = None
    except ValueError as e:
        raise CommandError(f"--{what} is not JSON: {e}") from None
    if d is None or nesting(d) > MAX_NESTING:
        raise CommandError(f"--{what} nests deeper than {MAX_NESTING} levels")
    if not isinstance(d, dict):
        raise CommandError(f"--{what} must be a JSON object, got {text[:80]!r}")
    return d


def _cmd_codegen(args) -> int:
    from .codegen.standalone import generate
    from .quantities import Params

    params = Params.from_dict(_json_object("params", args.params))
    bounds = _json_object("bounds", args.bounds)
    try:
        written = generate(args.model, args.mode, args.out, params, bounds)
    except OSError as e:
        raise _os_error(e, "write the generated code into") from None
    what = (f"the exact-dynamics {args.mode} deadbeat controller" if args.model == "exact"
            else f"the {args.model} map and its {args.mode} deadbeat solver")
    print(f"wrote {len(written)} files into {args.out}: {what} in C")
    print(f"build and run:  make -C {args.out} && echo '0 1.2 3 1.7 1.3 2.5"
          f"{' 500' if args.mode == 'LLC' else ''}' | {os.path.join(args.out, 'deadbeat')}")
    return 0


# --- plan ---------------------------------------------------------------------------------

#: the largest apex measurement noise a run takes [m, m, m/s] (its standard deviation)
_NOISE_LIMIT = 1.0

def _cmd_plan(args) -> int:
    import json
    from pathlib import Path

    from .planning.figures import animate_run, run_figure
    from .planning.planner import Planner
    from .terrain import Terrain

    start = parse_state("--start", args.start)
    goal = parse_state("--goal", args.goal)
    from .planning.hoppers import hopper
    from .quantities import Params

    try:
        hopper(args.hopper)
    except ValueError as e:
        raise CommandError(f"--hopper: {e}") from None

    if args.wind is not None:
        try:
            Params(f_wind=args.wind)
        except ValueError as e:
            raise CommandError(f"--wind: {e}") from None
    if not (0 <= args.noise <= _NOISE_LIMIT):
        raise CommandError(f"--noise must be a number in the documented range [0, {_NOISE_LIMIT:g}], "
                           f"got {args.noise:g}")
    if args.animate is not None:
        if not args.animate.lower().endswith(".gif"):
            raise CommandError(f"--animate writes a GIF: the file must end in .gif, got {args.animate!r}")
        _writable("the animation (--animate)", args.animate)
    actual = Terrain.load(args.terrain)
    sensed = Terrain.load(args.sensed) if args.sensed else actual
    # everything a run needs is checked before the policies are built (minutes for the SLIP's
    # from empty caches): the output folder, the start over the actual ground, the goal over
    # the sensed one, the size of the ground to plan on
    _folder_can_be_made("the figure (--out)", args.out)
    from .planning.cells import check_plannable
    from .planning.planner import check_goal

    check_plannable(sensed)
    check_goal(sensed, goal)
    hopper(args.hopper).world(actual, Params(), 0.0).check_start(start)
    from .terminal import on_terminal

    report = (lambda what: _say(f"slipopt plan: {what}")) if on_terminal() else None
    try:
        planner = Planner(sensed, args.families, hopper=args.hopper, scheduler=args.scheduler, report=report)
    except ValueError as e:
        raise CommandError(str(e)) from None
    order = planner.order(goal)
    out = _out_folder(args.out)  # made once the input is known to be good
    run = planner.run(order, start, actual, wind=args.wind or 0.0, open_loop=args.open_loop,
                      noise=args.noise, seed=args.seed)
    mode = "open-loop" if args.open_loop else "reactive"
    try:
        fig = run_figure(Path(out) / "plan.png", planner.policies, order, run, actual,
                         title=f"{mode}: {run.status} ({run.reason}) after {run.steps} steps")
        if args.animate:
            animate_run(args.animate, planner.policies, run, actual)
    except OSError as e:
        raise _os_error(e, "write the figure") from None
    if args.json:
        obj = run.to_json()
        obj["plan_time_s"] = planner.graph.build_time_s + order.plan_time_s
        print(json.dumps(obj))
    else:
        print(f"{mode}: {run.status} ({run.reason}) after {run.steps} steps; "
              f"{len(planner.policies.names)} policies, {planner.graph.size} edges, "
              f"{len(order)} ordered; figure written to {fig}")
    return 0


# --- the command line ---------------------------------------------------------------------

def _studies() -> list[str]:
    """The shipped studies' names (``problems/studies/``), their quick variants left out."""
    from importlib.resources import files

    names = (f.name for f in files("slipopt.problems").joinpath("studies").iterdir())
    return sorted(n[:-5] for n in names if n.endswith(".toml") and not n.endswith("_quick.toml"))


def _hoppers() -> list[str]:
    from .planning.hoppers import HOPPERS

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
            from .jsonl.transport import quiet_exit

            quiet_exit(2)  # nothing more is flushed into the stream that failed


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="slipopt", description="SLIP models, maps and control.")
    parser.add_argument("--version", action="version", version=f"slipopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    raw = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("step", help="answer JSON-lines step requests (stdin or --input)",
                       formatter_class=raw, epilog=_STEP_FIELDS)
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step, interrupt="slipopt step: interrupted")
    p = sub.add_parser("deadbeat", help="answer JSON-lines deadbeat requests (stdin or --input)",
                       formatter_class=raw, epilog=_DEADBEAT_FIELDS)
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step, interrupt="slipopt deadbeat: interrupted")
    p = sub.add_parser("models", help="list the step models, one per line")
    p.set_defaults(func=_cmd_models, interrupt="slipopt models: interrupted")
    p = sub.add_parser("accuracy", help="run an accuracy study (sections 3.2.2, 3.3.3)")
    p.add_argument("study", help="name of a shipped study (" + ", ".join(_studies()) + ") or a .toml path")
    p.add_argument("--quick", action="store_true", help="run the study's _quick variant")
    p.add_argument("--out", help="results folder (default out/accuracy/NAME)")
    from .runner import MAX_WORKERS

    p.add_argument("--workers", type=_whole(1, MAX_WORKERS), default=1,
                   help=f"local worker processes, 1 to {MAX_WORKERS} (default 1)")
    p.add_argument("--scheduler", help="address of a Dask scheduler to run the chunks on")
    p.add_argument("--force", action="store_true",
                   help="run a study larger than the size limit (docs/accuracy.md)")
    p.set_defaults(func=_cmd_accuracy,
                   interrupt="slipopt accuracy: interrupted; run again to resume from the cached chunks")
    p = sub.add_parser("codegen", help="write a map and its deadbeat solver (or the exact-dynamics "
                       "controller) as standalone C")
    p.add_argument("--model", required=True, help="a stance map (slipopt models), or exact")
    p.add_argument("--mode", default="LSC", help="LLC, LSC, TPSC or free (default LSC)")
    p.add_argument("--out", required=True, help="folder to write into (created if needed)")
    p.add_argument("--params", help='physical parameters compiled in, JSON: {"m": 1, "l0": 1, ...}')
    p.add_argument("--bounds", help='bounds U compiled in, JSON: {"k": [100, 6000], ...}')
    p.set_defaults(func=_cmd_codegen, interrupt="slipopt codegen: interrupted")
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
    p.add_argument("--wind", type=float, help="constant horizontal force on the body [N]")
    p.add_argument("--open-loop", action="store_true",
                   help="replay the controls planned for the ideal model instead of reacting")
    p.add_argument("--noise", type=float, default=0.0,
                   help="std of the apex measurement noise [m, m, m/s] (default 0)")
    p.add_argument("--seed", type=_whole(0), default=0, help="seed of the noise, a whole number >= 0 (default 0)")
    p.add_argument("--out", default="out/plan", help="folder of the figure (default out/plan)")
    p.add_argument("--json", action="store_true", help="print the run as one JSON object")
    p.add_argument("--animate", help="also write an animation of the run to FILE.gif")
    p.set_defaults(func=_cmd_plan, interrupt="slipopt plan: interrupted")
    p = sub.add_parser("demo", help="hop across a terrain under deadbeat control, write a figure")
    p.add_argument("--out", default="demo.png", help="figure file (default demo.png)")
    p.add_argument("--terrain", default="steps",
                   help="a shipped terrain's name or a terrain TOML file (default steps)")
    p.set_defaults(func=_cmd_demo, interrupt="slipopt demo: interrupted")
    return parser


def main(argv=None) -> int:
    signal.signal(signal.SIGINT, _interrupted("slipopt: interrupted"))
    args = _parser().parse_args(_join_signed(list(sys.argv[1:] if argv is None else argv)))
    signal.signal(signal.SIGINT, _interrupted(args.interrupt))
    from .jsonl.transport import StreamError, quiet_exit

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
        from .quantities import excerpt_path

        what = f"use {excerpt_path(e.filename)}" if e.filename else "write the output"
        _remove_temporary()
        _say(f"slipopt {args.command}: cannot {what}: {e.strerror or e}")
        quiet_exit(2)
    finally:
        # done: a Ctrl-C from now on must not kill the interpreter while it shuts down
        signal.signal(signal.SIGINT, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
