"""`tslip study`: run (or resume) the paper's study, then draw its figures and write its claims report."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from ..core.params import DAMPING_LAWS
from ..core.status import Status
from ..outputs.figures import make_figures
from ..outputs.report import make_report
from ..study.runner import RobustOptions, run_study
from ..study.spec import StudySpec, spec_from_toml
from ..study.storage import read_table
from .common import InputError, bounded_int, float_list


def add_parser(sub) -> None:
    p = sub.add_parser("study", help="run (or resume) the paper's study: table, figures, claims report")
    p.add_argument("--out", default="results/study", help="study folder (default results/study)")
    p.add_argument("--speeds", default=None, help="comma-separated speeds, m/s (default 4..10)")
    p.add_argument("--r-vp", default=None, help="comma-separated VP radii, m (default -0.6..0.6 by 0.2)")
    p.add_argument("--damping", choices=DAMPING_LAWS, default=None)
    p.add_argument("--lean-deg", type=float, default=None, help="desired forward lean, deg (default 10)")
    p.add_argument("--grid", default=None, help="TOML grid file ([grid], [params], [sim])")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="address of a Dask scheduler to run the tasks on")
    p.add_argument("--no-figures", action="store_true", help="only the table (figures/report: tslip figures|report)")
    p.add_argument(
        "--reuse-stale",
        action="store_true",
        help="keep results an older version of tslip-mj computed in this folder (default: compute them again)",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="also the robustness test of every gait: the designed controller's run, its basin, the largest ground "
        "steps (robustness.csv, robust/; minutes)",
    )
    p.add_argument(
        "--robust-trials",
        type=bounded_int("--robust-trials", 1, 100_000),
        default=RobustOptions.trials,
        help=f"kicked apexes per condition for --robust (default {RobustOptions.trials})",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if not args.out.strip():
        raise InputError(f"--out = {args.out!r} is empty: give a folder")
    spec = spec_from_toml(Path(args.grid)) if args.grid else StudySpec()
    changes = {}
    if args.speeds is not None:
        changes["speeds"] = float_list("--speeds", args.speeds)
    if args.r_vp is not None:
        changes["r_vp"] = float_list("--r-vp", args.r_vp)
    if args.damping is not None:
        changes["damping"] = args.damping
    if args.lean_deg is not None:
        changes["lean_deg"] = args.lean_deg
    if args.workers is not None and not 1 <= args.workers <= 512:
        raise InputError(f"--workers = {args.workers} is out of range: allowed [1, 512]")
    spec = dataclasses.replace(spec, **changes)
    t0 = time.monotonic()
    robust = RobustOptions(trials=args.robust_trials) if args.robust else None
    table = run_study(
        spec,
        Path(args.out),
        workers=args.workers,
        scheduler=args.scheduler,
        reuse_stale=args.reuse_stale,
        robust=robust,
    )
    rows = read_table(table)
    ok = sum(r["status"] == Status.OK for r in rows)
    errors = sum(r["status"] == Status.ERROR for r in rows)
    print(f"{table}: {len(rows)} conditions, {ok} with a steady gait, {time.monotonic() - t0:.1f} s wall")
    if not args.no_figures:
        for p in make_figures(Path(args.out)):
            print(p)
        print(make_report(Path(args.out)))
    if errors:
        print(
            f"tslip study: {errors} condition(s) have no result (a task raised); rerun to retry them", file=sys.stderr
        )
        return 1
    return 0
