"""Command line: ``slipopt step``, ``slipopt models``, ``slipopt accuracy``, ``slipopt demo``.

A thin layer over the library: every command calls the public API and formats its answer.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _cmd_step(args) -> int:
    from .jsonl import run_lines

    if args.input and args.input != "-":
        try:
            with open(args.input) as f:
                run_lines(f, sys.stdout)
        except OSError as e:
            print(f"slipopt step: cannot read {args.input!r}: {e.strerror}", file=sys.stderr)
            return 2
    else:
        run_lines(sys.stdin, sys.stdout)
    return 0


def _cmd_models(args) -> int:
    from .models import MODELS

    width = max(len(n) for n in MODELS)
    for name, entry in MODELS.items():
        print(f"{name:<{width}}  {entry.description}")
    return 0


def _cmd_demo(args) -> int:
    from .examples.demo import run_demo

    summary = run_demo(args.out, args.terrain)
    print(f"{summary['steps']} exact steps, last status {summary['last_status']}; "
          f"neutral angle {summary['neutral_angle']:.6f} rad; figure written to {summary['figure']}")
    return 0


def _study_path(arg: str, quick: bool):
    from pathlib import Path

    p = Path(arg)
    if p.suffix != ".toml":
        p = Path("problems/studies") / f"{arg}.toml"
    if quick and not p.stem.endswith("_quick"):
        p = p.with_name(p.stem + "_quick.toml")
    return p


def _cmd_accuracy(args) -> int:
    import time
    from pathlib import Path

    from .accuracy.figures import write_figures
    from .accuracy.run import run_study
    from .accuracy.study import load_study
    from .accuracy.summary import write_summary, write_table

    t0 = time.perf_counter()
    try:
        study = load_study(_study_path(args.study, args.quick))
        out = Path(args.out or f"out/accuracy/{study.name}")
        out.mkdir(parents=True, exist_ok=True)
        result = run_study(study, out / "cache", workers=args.workers, scheduler=args.scheduler)
    except ValueError as e:
        print(f"slipopt accuracy: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("slipopt accuracy: interrupted; run again to resume from the cached chunks",
              file=sys.stderr)
        return 130
    summary = write_summary(result, out / "summary.json")
    write_table(result, out / "samples.csv.gz")
    figs = write_figures(result, out)
    dt = time.perf_counter() - t0
    print(f"{study.name}: {summary['samples']} samples, {summary['valid']} valid "
          f"({dt:.1f} s); results in {out}/")
    width = max(len(m) for m in summary["methods"])

    def pct(x, digits):  # a method valid on no sample has no statistics
        return "-" if x is None else f"{x:.{digits}f}"

    for m, e in summary["methods"].items():
        a, lo = e["pe_ap"], e["pe_lov"]
        print(f"  {m:<{width}}  PE_ap mean {pct(a['mean'], 3)} %  max {pct(a['max'], 2)} %"
              f"   PE_lov mean {pct(lo['mean'], 3)} %  max {pct(lo['max'], 2)} %")
    print(f"  {len(figs)} figures, summary.json, samples.csv.gz")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="slipopt", description="SLIP models, maps and control.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("step", help="answer JSON-lines step requests (stdin or --input)")
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step)
    p = sub.add_parser("models", help="list the step models, one per line")
    p.set_defaults(func=_cmd_models)
    p = sub.add_parser("accuracy", help="run an accuracy study (sections 3.2.2, 3.3.3)")
    p.add_argument("study", help="study name in problems/studies (table3_1, table3_2) or a .toml path")
    p.add_argument("--quick", action="store_true", help="run the study's _quick variant")
    p.add_argument("--out", help="results folder (default out/accuracy/NAME)")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--scheduler", help="address of a Dask scheduler to run the chunks on")
    p.set_defaults(func=_cmd_accuracy)
    p = sub.add_parser("demo", help="hop over a terrain and write a figure")
    p.add_argument("--out", default="demo.png", help="figure file (default demo.png)")
    p.add_argument("--terrain", default="problems/terrains/steps.toml", help="terrain TOML file")
    p.set_defaults(func=_cmd_demo)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
