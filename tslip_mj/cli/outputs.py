"""`tslip figures`, `tslip report` and `tslip view`: outputs remade from saved data, no simulation."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..outputs.figures import make_figures
from ..outputs.report import REPORT_HTML, make_report
from ..outputs.rerun import view_results
from .rerun_args import add_rerun_arguments, sinks_from_args


def add_parsers(sub) -> None:
    p = sub.add_parser("figures", help="draw the study's figures (PNG + PDF) from its saved data")
    p.add_argument("dir", help="study folder (made by `tslip study`)")
    p.set_defaults(func=figures_main)

    p = sub.add_parser("report", help="check the paper's claims against a study's saved data (report.md/.html)")
    p.add_argument("dir", help="study folder (made by `tslip study`)")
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
    for path in make_figures(Path(args.dir)):
        print(path)
    return 0


def report_main(args: argparse.Namespace) -> int:
    path = make_report(Path(args.dir))
    print(path)
    print(path.with_name(REPORT_HTML))
    return 0


def view_main(args: argparse.Namespace) -> int:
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
