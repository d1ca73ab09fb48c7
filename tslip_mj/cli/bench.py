"""`tslip bench`: what the package costs, measured side by side in one run, printed as ratios."""

from __future__ import annotations

import argparse

from .common import InputError


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure what the model, the machine, the envs and the study cost (ratios)")
    p.add_argument("--quick", action="store_true", help="fewer rounds; no orbit timing")
    p.add_argument("--rounds", type=int, default=7, help="interleaved rounds per timing; the best is kept")
    p.add_argument("--envs", action="store_true", help="also the environments against Hopper-v5, and the vector env")
    p.add_argument(
        "--vector", action="store_true", help="also the vector envs against SyncVectorEnv (included in --envs)"
    )
    p.add_argument("--fidelity", action="store_true", help="also the error against the exact ODE over the timestep")
    p.add_argument(
        "--study", action="store_true", help="also `tslip study` end to end: sweep, figures, report, a rerun"
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="also `tslip robust` at 7 m/s, r_vp -0.4 m with and without early verdicts (minutes; --quick: 32 kicks)",
    )
    p.add_argument("--study-large", action="store_true", help="also a 196-condition study (a minute or more)")
    p.add_argument(
        "--study-cold", action="store_true", help="also `tslip study` with a cold compiled-code cache (a new HOME)"
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not 1 <= args.rounds <= 1000:
        raise InputError(f"--rounds = {args.rounds} is out of range: allowed [1, 1000]")
    from ..bench.run import run_bench

    run_bench(
        quick=args.quick,
        rounds=3 if args.quick else args.rounds,
        envs=args.envs,
        vector=args.vector,
        fidelity=args.fidelity,
        study=args.study,
        study_large=args.study_large,
        study_cold=args.study_cold,
        robust=args.robust,
    )
    return 0
