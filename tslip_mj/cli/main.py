"""`tslip` command line: run one gait, its robustness, the paper study, figures, report, viewer, benchmark, tuning.

Exit codes: 0 success (for `run`: a periodic gait, whose `stable` field says whether it is locally stable), 1 no
gait / a failed job, 2 bad input. Each sub-command imports what it uses when it runs.
"""

from __future__ import annotations

import argparse
import sys

from . import bench, export_model, outputs, robust, run, study, tune
from .common import InputError, join_negative_values


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tslip", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run.add_parser(sub)
    robust.add_parser(sub)
    study.add_parser(sub)
    outputs.add_parsers(sub)
    bench.add_parser(sub)
    tune.add_parser(sub)
    export_model.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    try:
        return int(args.func(args) or 0)
    except (InputError, ValueError) as e:
        print(f"tslip {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tslip {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (`tslip run --json | head`): end quietly
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's flush at exit would raise again
        return 141
