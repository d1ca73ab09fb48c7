"""`tslip figures`, `tslip report` and `tslip view`: outputs remade from saved data, no simulation."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .rerun_args import add_rerun_arguments, sinks_from_args


def add_parsers(sub) -> None:
    p = sub.add_parser("figures", help="draw the study's figures (PNG + PDF) from its saved data")
    p.add_argument("dir", help="study folder (made by `tslip study`)")
    p.add_argument("--workers", type=int, default=None, help="processes drawing side by side (default: all cores)")
    p.set_defaults(func=figures_main)

    p = sub.add_parser("report", help="check the paper's claims against a study's saved data (report.md/.html)")
    p.add_argument("dir", help="study folder (made by `tslip study`)")
    p.add_argument(
        "--page",
        default=None,
        metavar="FILE",
        help="also write the results page of the documentation (docs/results.md) from this study",
    )
    p.set_defaults(func=report_main)

    p = sub.add_parser(
        "view",
        help="turn saved steady steps (tslip run --out, or a study) into a Rerun recording",
        description="Turn saved steady steps into a Rerun recording without simulating again. Without --rrd, "
        "--rerun or --rerun-serve: open the viewer, or write RESULTS_DIR/recording.rrd when there is no display.",
    )
    p.add_argument("results_dir", metavar="RESULTS_DIR", help="a `tslip run --out` folder or a study folder")
    p.add_argument(
        "--condition",
        action="append",
        default=None,
        metavar="ID|SPEED,R_VP|all",
        help="condition of a study: folder id under conditions/, or speed and r_vp (repeatable)",
    )
    add_rerun_arguments(p)
    p.set_defaults(func=view_main)


def figures_main(args: argparse.Namespace) -> int:
    from ..outputs.figures import figure_functions, make_figures
    from ..study.storage import StudyData
    from .common import InputError

    if args.workers is not None and not 1 <= args.workers <= 64:
        raise InputError(f"--workers = {args.workers} is out of range: allowed [1, 64]")
    study = StudyData(Path(args.dir))  # checked before any worker starts
    n = min(args.workers or os.cpu_count() or 1, len(figure_functions(study)))
    if n <= 1:
        paths = make_figures(study.root)
    else:
        from ..study.workers import make_executor, shutdown_executor

        executor, client = make_executor(n)
        try:
            paths = make_figures(study.root, executor)
        finally:
            shutdown_executor(executor, client)
    for path in paths:
        print(path)
    return 0


def report_main(args: argparse.Namespace) -> int:
    from ..outputs.report import write_report
    from .common import out_file

    page = out_file("--page", args.page) if args.page is not None else None
    report = write_report(Path(args.dir), page)
    print(report.md)
    print(report.html)
    if page is not None:
        print(page)
    print(report.summary(), file=sys.stderr)
    return 0


def view_main(args: argparse.Namespace) -> int:
    from ..outputs.rerun.view import view_results

    conds = view_results(
        args.results_dir,
        args.condition,
        sinks_from_args(args, spawn_default=True),
        decimation=args.rerun_decimation,
        steps=args.rerun_steps,
    )
    ids = ", ".join(c.condition_id for c in conds)
    print(f"logged {len(conds)} condition(s) ({ids}), {args.rerun_steps} step(s) each")
    return 0
