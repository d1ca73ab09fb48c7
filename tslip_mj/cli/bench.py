"""`tslip bench`: what the controlled model costs, measured side by side, printed as ratios."""

from __future__ import annotations

import argparse

from ..bench.measure import run_bench
from .common import InputError


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure the cost of the controlled model (ratios, with the core count)")
    p.add_argument("--quick", action="store_true", help="skip the slow Python-law steady gait")
    p.add_argument("--repeat", type=int, default=7, help="repetitions per timing; the best is kept")
    p.add_argument("--threads", type=int, default=None, help="threads of the mujoco.batch line (default: cores)")
    p.add_argument("--study", action="store_true", help="also time the default study (about a minute)")
    p.add_argument("--study-large", action="store_true", help="also time a 196-condition study (a few minutes)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not 1 <= args.repeat <= 1000:
        raise InputError(f"--repeat = {args.repeat} is out of range: allowed [1, 1000]")
    if args.threads is not None and not 1 <= args.threads <= 256:
        raise InputError(f"--threads = {args.threads} is out of range: allowed [1, 256]")
    run_bench(
        quick=args.quick,
        repeat=args.repeat,
        batch_threads=args.threads,
        study=args.study or args.study_large,
        study_large=args.study_large,
    )
    return 0
