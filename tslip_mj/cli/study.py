"""`tslip study`: run (or resume) the paper's study, then draw its figures and write its claims report.

Ends with the claims' verdicts, the path of report.html and the command's own wall time (the sweep, the
figures and the report each timed). Exit 0: every condition has a result (a gait or the reason it has none);
1: a task raised, so some conditions have no result (rerun to retry them); 2: bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from ..analysis.gait import WALK_TOUCHDOWN_DEG
from ..analysis.section import GAITS
from ..core.params import DAMPING_LAWS
from ..study.spec import MODELS, RobustOptions, StudySpec, grid_keys, spec_from_toml
from .common import InputError, bounded_int, float_list


def add_parser(sub) -> None:
    p = sub.add_parser("study", help="run (or resume) the paper's study: table, figures, claims report")
    p.add_argument(
        "--out", default=None, help="study folder (default results/study; the biped's results/study-biped-<gait>)"
    )
    p.add_argument("--model", choices=MODELS, default=None, help="the robot (default monopod)")
    p.add_argument("--gait", choices=GAITS, default=None, help="run (default), or walk (the biped only)")
    p.add_argument(
        "--attack-deg",
        type=float,
        default=None,
        help=f"walking: the angle of attack, deg from the ground (default {WALK_TOUCHDOWN_DEG:g})",
    )
    p.add_argument(
        "--speeds", default=None, help="comma-separated speeds, m/s (default 4..10; walking 0.8..1.2 by 0.1)"
    )
    p.add_argument("--r-vp", default=None, help="comma-separated VP radii, m (default -0.6..0.6 by 0.2)")
    p.add_argument("--damping", choices=DAMPING_LAWS, default=None)
    p.add_argument("--lean-deg", type=float, default=None, help="desired forward lean, deg (default 10; walking 0)")
    p.add_argument(
        "--grid", default=None, help="TOML grid file ([grid], [params], [sim]); the options above replace its [grid]"
    )
    p.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="address of a Dask scheduler to run the tasks on")
    p.add_argument("--no-figures", action="store_true", help="only the table (figures/report: tslip figures|report)")
    p.add_argument(
        "--reuse-stale",
        action="store_true",
        help="keep results that other code (another version or other sources of tslip-mj) computed in this folder "
        "(default: compute them again)",
    )
    p.add_argument(
        "--robust",
        action="store_true",
        help="also the robustness test of every gait: the designed controller's run, its basin, the largest ground "
        "steps (robustness.csv, robust/; minutes)",
    )
    p.add_argument(
        "--controller",
        action="store_true",
        help="also what reaches each gait: the designed procedure (both switch rules) and pure Eq. 7 from the "
        "documented start (controller.csv, controller/; minutes)",
    )
    p.add_argument(
        "--robust-trials",
        type=bounded_int("--robust-trials", 1, 100_000),
        default=None,
        help=f"kicked apexes per condition for --robust (default {RobustOptions.trials})",
    )
    p.set_defaults(func=main)


def study_spec(args: argparse.Namespace) -> StudySpec:
    """The study the options name; a grid key an option replaces is said on stderr, never silently."""
    spec = spec_from_toml(Path(args.grid)) if args.grid else StudySpec()
    in_file = grid_keys(Path(args.grid)) if args.grid else set()
    changes = {}
    if args.speeds is not None:
        changes["speeds"] = float_list("--speeds", args.speeds)
    if args.r_vp is not None:
        changes["r_vp"] = float_list("--r-vp", args.r_vp)
    if args.damping is not None:
        changes["damping"] = args.damping
    if args.lean_deg is not None:
        changes["lean_deg"] = args.lean_deg
    for key in ("model", "gait", "attack_deg"):
        if getattr(args, key) is not None:
            changes[key] = getattr(args, key)
    if changes.get("gait", spec.gait) != spec.gait:  # the other gait's defaults, unless given
        for key in ("speeds", "lean_deg"):
            if key not in changes and key not in in_file:
                changes[key] = None
    new = dataclasses.replace(spec, **changes)
    for key in sorted(set(changes) & in_file):
        option = "--" + key.replace("_", "-")
        print(
            f"tslip study: {option} replaces [grid] {key} of --grid {args.grid}: "
            f"{_shown(getattr(spec, key))} -> {_shown(getattr(new, key))}",
            file=sys.stderr,
        )
    return new


def _shown(v) -> str:
    return ", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}" if isinstance(v, float) else str(v)


@dataclasses.dataclass
class StudyRun:
    """What one `tslip study` made: the table, its rows, the report (None with --no-figures) and the wall time
    of each part (s): sweep, figures, report."""

    table: Path
    rows: list[dict]
    report: object | None
    timings: dict[str, float]


def study_command(
    spec: StudySpec,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    reuse_stale: bool = False,
    robust=None,
    figures: bool = True,
    controller: bool = False,
    progress: bool = True,
) -> StudyRun:
    """The sweep (resumable), then the figures side by side in the same workers, then the claims report.

    `StudyRun.timings` holds the wall time of each part: start (the workers started, the modules imported), sweep
    (named "sweep + robustness + controller runs" with what ran with it), figures, report, and stop (the workers
    ended)."""
    t0 = time.monotonic()
    from ..study.layout import check_out
    from ..study.workers import shutdown_executor, start_workers

    check_out(out)  # before any worker starts

    # the workers start (and import) while this process imports, when there is sure to be work for them (the
    # figures); a Dask scheduler is reached before anything is written
    executor, client = start_workers(workers, scheduler, warm=figures)
    from ..study.runner import run_study
    from ..study.tables import read_table

    timings: dict[str, float] = {}
    report = None
    try:
        t = time.monotonic()
        timings["start"] = t - t0
        table = run_study(
            spec,
            out,
            executor=executor,
            reuse_stale=reuse_stale,
            robust=robust,
            progress=progress,
            controller=controller,
        )
        part = " + ".join(["sweep"] + ["robustness"] * (robust is not None) + ["controller runs"] * controller)
        timings[part] = time.monotonic() - t  # "sweep", or what ran with it (the runner does them in one call)
        rows = read_table(table)
        if figures:
            report = outputs(out, executor, timings, progress)
    finally:
        t = time.monotonic()
        shutdown_executor(executor, client)
        timings["stop"] = time.monotonic() - t
    return StudyRun(table, rows, report, timings)


def main(args: argparse.Namespace) -> int:
    started = time.monotonic()
    if args.out is not None and not args.out.strip():
        raise InputError(f"--out = {args.out!r} is empty: give a folder")
    if args.robust_trials is not None and not args.robust:
        raise InputError(
            f"--robust-trials {args.robust_trials} needs --robust (it sets the kicked apexes of the robustness test)"
        )
    if args.workers is not None and not 1 <= args.workers <= 512:
        raise InputError(f"--workers = {args.workers} is out of range: allowed [1, 512]")
    try:
        spec = study_spec(args)
    except ValueError as e:
        raise InputError(str(e)) from None
    if args.out is None:
        args.out = "results/study" if spec.model == "monopod" else f"results/study-{spec.model}-{spec.gait}"
    if spec.model != "monopod" and args.controller:
        raise InputError("--controller runs the monopod's designed controller; the biped's study has no --controller")
    if spec.model != "monopod" and args.robust:
        raise InputError("--robust tests the monopod's designed controller; the biped's study has no --robust yet")
    from ..core.status import Status

    robust = RobustOptions(trials=args.robust_trials or RobustOptions.trials) if args.robust else None
    run = study_command(
        spec,
        Path(args.out),
        args.workers,
        args.scheduler,
        reuse_stale=args.reuse_stale,
        robust=robust,
        figures=not args.no_figures,
        controller=args.controller,
    )
    ok = sum(r["status"] == Status.OK for r in run.rows)
    errors = sum(r["status"] == Status.ERROR for r in run.rows)
    print(f"{run.table}: {len(run.rows)} conditions, {ok} with a periodic gait")
    if run.report is not None:
        print(f"{Path(args.out) / 'figures'}: the figures (PNG and PDF)")
        print(run.report.summary())
        print(f"report: {run.report.html}")
    split = ", ".join(f"{k} {v:.1f} s" for k, v in run.timings.items())
    print(f"tslip study: done in {time.monotonic() - started:.1f} s ({split})")
    if errors:
        print(
            f"tslip study: {errors} condition(s) have no result (a task raised); rerun to retry them", file=sys.stderr
        )
        return 1
    return 0


def outputs(out: Path, executor, timings: dict[str, float], progress: bool = True):
    """The figures (side by side in the study's workers) and the report, with their progress on stderr; None (and
    a notice) for a study that has neither (`why_no_outputs`)."""
    from tqdm import tqdm

    from ..outputs.figures import figure_functions, make_figures, why_no_outputs
    from ..outputs.report import write_report
    from ..study.storage import StudyData

    study = StudyData(out)
    if why_no_outputs(study):
        print(f"tslip study: {why_no_outputs(study)}", file=sys.stderr)
        return None
    t = time.monotonic()
    n = len(figure_functions(study))
    with tqdm(total=n, desc="figures", unit=" figures", file=sys.stderr, disable=not progress) as bar:
        make_figures(out, executor, on_figure=lambda name, _paths: bar.update(1))
    timings["figures"] = time.monotonic() - t
    t = time.monotonic()
    if progress:
        print("tslip study: writing the claims report", file=sys.stderr)
    report = write_report(out)
    timings["report"] = time.monotonic() - t
    return report
