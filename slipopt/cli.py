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

__all__ = ["main"]


class CommandError(Exception):
    """A command cannot run: the message is printed as one line, exit status 2."""


def _interrupted(message: str):
    """A SIGINT handler that ends the process at once with ``message``: no traceback, no
    half-done cleanup; results written so far were written atomically."""
    def handler(signum, frame):
        try:
            sys.stdout.flush()
        except Exception:  # ending anyway: nothing may stop the exit
            pass
        import multiprocessing

        for child in multiprocessing.active_children():
            child.terminate()
        os.write(2, (message + "\n").encode())
        os._exit(130)
    return handler


def _os_error(e: OSError, doing: str) -> CommandError:
    where = f" {e.filename!r}" if e.filename else ""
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


def _cmd_step(args) -> int:
    from .jsonl import DEADBEAT, STEP, serve

    service = DEADBEAT if args.command == "deadbeat" else STEP
    if args.input and args.input != "-":
        if os.path.isdir(args.input):
            raise CommandError(f"cannot read {args.input!r}: it is a folder")
        try:
            stream = open(args.input, "rb")
        except OSError as e:
            raise _os_error(e, "read") from None
        with stream:
            serve(stream, sys.stdout, service, total=_count_lines(args.input))
    else:
        serve(sys.stdin.buffer, sys.stdout, service)
    return 0


def _cmd_models(args) -> int:
    from .models import MODELS

    width = max(len(n) for n in MODELS)
    sys.stdout.write("".join(f"{name:<{width}}  {m.description}\n" for name, m in MODELS.items()))
    sys.stdout.flush()
    return 0


# --- demo ---------------------------------------------------------------------------------

def _figure_path(out: str):
    """``out`` if a figure can be written there: its folder exists and its ending is a format
    matplotlib writes."""
    from pathlib import Path

    from matplotlib.backend_bases import FigureCanvasBase

    p = Path(out)
    fmt = p.suffix.lstrip(".").lower()
    formats = FigureCanvasBase.get_supported_filetypes()
    if fmt not in formats:
        raise CommandError(f"cannot write a figure to {out!r}: unknown format {fmt!r}; use one of "
                           f"{', '.join(sorted(formats))}")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise CommandError(f"cannot write a figure to {out!r}: folder {str(folder)!r} does not exist")
    if p.is_dir():
        raise CommandError(f"cannot write a figure to {out!r}: it is a folder")
    if not os.access(folder, os.W_OK):
        raise CommandError(f"cannot write a figure to {out!r}: folder {str(folder)!r} is not writable")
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

    t0 = time.perf_counter()
    study = load_study(_study_path(args.study, args.quick))
    check_size(study, force=args.force)
    out = _out_folder(args.out or f"out/accuracy/{study.name}")
    try:
        result = run_study(study, out / "cache", workers=args.workers, scheduler=args.scheduler)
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
    try:
        d = json.loads(text)
    except ValueError as e:
        raise CommandError(f"--{what} is not JSON: {e}") from None
    if not isinstance(d, dict):
        raise CommandError(f"--{what} must be a JSON object, got {text[:80]!r}")
    return d


def _cmd_codegen(args) -> int:
    from .codegen.standalone import generate
    from .model import Params

    params = Params.from_dict(_json_object("params", args.params))
    bounds = _json_object("bounds", args.bounds)
    try:
        written = generate(args.model, args.mode, args.out, params, bounds)
    except OSError as e:
        raise _os_error(e, "write the generated code into") from None
    print(f"wrote {len(written)} files into {args.out}: the {args.model} map and its "
          f"{args.mode} deadbeat solver in C")
    print(f"build and run:  make -C {args.out} && echo '0 1.2 3 1.7 1.3 2.5"
          f"{' 500' if args.mode == 'LLC' else ''}' | {os.path.join(args.out, 'deadbeat')}")
    return 0


# --- plan ---------------------------------------------------------------------------------

def _cmd_plan(args) -> int:
    import json
    from pathlib import Path

    from .planning.figures import animate_run, run_figure
    from .planning.planner import Planner, parse_state
    from .terrain import Terrain

    start = parse_state("--start", args.start)
    goal = parse_state("--goal", args.goal)
    if args.wind is not None and not abs(args.wind) < float("inf"):
        raise CommandError(f"--wind must be a finite number, got {args.wind!r}")
    if not (args.noise >= 0 and args.noise < float("inf")):
        raise CommandError(f"--noise must be a finite number >= 0, got {args.noise!r}")
    if args.animate and not args.animate.lower().endswith(".gif"):
        raise CommandError(f"--animate writes a GIF: the file must end in .gif, got {args.animate!r}")
    actual = Terrain.load(args.terrain)
    sensed = Terrain.load(args.sensed) if args.sensed else actual
    planner = Planner(sensed)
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

def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(prog="slipopt", description="SLIP models, maps and control.")
    parser.add_argument("--version", action="version", version=f"slipopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("step", help="answer JSON-lines step requests (stdin or --input)")
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step, interrupt="slipopt step: interrupted")
    p = sub.add_parser("deadbeat", help="answer JSON-lines deadbeat requests (stdin or --input)")
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step, interrupt="slipopt deadbeat: interrupted")
    p = sub.add_parser("models", help="list the step models, one per line")
    p.set_defaults(func=_cmd_models, interrupt="slipopt models: interrupted")
    p = sub.add_parser("accuracy", help="run an accuracy study (sections 3.2.2, 3.3.3)")
    p.add_argument("study", help="name of a shipped study (table3_1, table3_2, table3_2_random) "
                                 "or a .toml path")
    p.add_argument("--quick", action="store_true", help="run the study's _quick variant")
    p.add_argument("--out", help="results folder (default out/accuracy/NAME)")
    p.add_argument("--workers", type=_positive_int, default=1,
                   help="local worker processes, at least 1 (default 1)")
    p.add_argument("--scheduler", help="address of a Dask scheduler to run the chunks on")
    p.add_argument("--force", action="store_true",
                   help="run a study larger than the size limit (docs/accuracy.md)")
    p.set_defaults(func=_cmd_accuracy,
                   interrupt="slipopt accuracy: interrupted; run again to resume from the cached chunks")
    p = sub.add_parser("codegen", help="write a map and its deadbeat solver as standalone C")
    p.add_argument("--model", required=True, help="a stance map (slipopt models)")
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
    p.add_argument("--wind", type=float, help="constant horizontal force on the body [N]")
    p.add_argument("--open-loop", action="store_true",
                   help="replay the controls planned for the ideal model instead of reacting")
    p.add_argument("--noise", type=float, default=0.0,
                   help="std of the apex measurement noise [m, m, m/s] (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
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
    args = _parser().parse_args(argv)
    signal.signal(signal.SIGINT, _interrupted(args.interrupt))
    try:
        return args.func(args)
    except (CommandError, ValueError) as e:
        print(f"slipopt {args.command}: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        from .jsonl.transport import quiet_exit

        quiet_exit(141)
    finally:
        # done: a Ctrl-C from now on must not kill the interpreter while it shuts down
        signal.signal(signal.SIGINT, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
