"""Command line: ``slipopt step``, ``slipopt models``, ``slipopt demo``.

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
    from .registry import MODELS

    width = max(len(n) for n in MODELS)
    for name, entry in MODELS.items():
        print(f"{name:<{width}}  {entry.description}")
    return 0


def _cmd_demo(args) -> int:
    from .demo import run_demo

    summary = run_demo(args.out, args.terrain)
    print(f"{summary['steps']} exact steps, last status {summary['last_status']}; "
          f"neutral angle {summary['neutral_angle']:.6f} rad; figure written to {summary['figure']}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="slipopt", description="SLIP models, maps and control.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("step", help="answer JSON-lines step requests (stdin or --input)")
    p.add_argument("--input", help="file of JSON lines (default: standard input)")
    p.set_defaults(func=_cmd_step)
    p = sub.add_parser("models", help="list the step models, one per line")
    p.set_defaults(func=_cmd_models)
    p = sub.add_parser("demo", help="hop over a terrain and write a figure")
    p.add_argument("--out", default="demo.png", help="figure file (default demo.png)")
    p.add_argument("--terrain", default="problems/terrains/steps.toml", help="terrain TOML file")
    p.set_defaults(func=_cmd_demo)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
