"""`tslip robust`: how robust one condition's gait is under its designed controller.

Designs and runs the paper's controller (`tslip run --method controller`), then the basin of kicked apexes (Sobol
points around the orbit: apex height, speed, pitch, pitch rate), a pitch x pitch-rate slice of it, and the largest
ground step down and up after which the controller returns to the orbit (1 cm scan, then bisection to 1 mm); see
`tslip_mj.analysis.robust`. A trial that enters the loop's return set ends there with an early verdict (the JSON's
`early_verdicts`); `--no-early` runs every trial to its end. With `--starts N`, instead: the start basin, from
how many of N starts in a box around the documented start the designed procedure reaches the gait
(`tslip_mj.analysis.start_basin`). Exit 0: measured; 1: the condition has no gait (or the controller does not
reach it); 2: bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .common import bounded_int, out_folder
from .rerun_args import add_rerun_arguments, logger_from_args, rerun_wanted
from .run import add_condition_arguments, condition_params

MAX_TRIALS = 100_000
FILES = ("robust.json", "robust.png", "robust.pdf")  # what --out holds


def add_parser(sub) -> None:
    p = sub.add_parser("robust", help="basin and ground-step limits of one gait under its designed controller")
    add_condition_arguments(p)
    p.add_argument(
        "--trials", type=bounded_int("--trials", 1, MAX_TRIALS), default=64, help="kicked apexes (default 64)"
    )
    p.add_argument(
        "--slice-trials",
        type=bounded_int("--slice-trials", 0, MAX_TRIALS),
        default=None,
        help="kicked apexes of the pitch x pitch-rate slice (default: as --trials; 0: none)",
    )
    p.add_argument(
        "--starts",
        type=bounded_int("--starts", 1, MAX_TRIALS),
        default=None,
        help="instead of the kicks: N starts of the procedure from the box around the documented start "
        "(+-5 cm apex height, +-20 %% speed, +-10 deg pitch, +-60 deg/s pitch rate)",
    )
    p.add_argument("--seed", type=bounded_int("--seed", 0, 2**32 - 1), default=0, help="Sobol scrambling seed")
    p.add_argument(
        "--no-early",
        action="store_true",
        help="run every trial to its end (by default a trial that enters the loop's return set, a Lyapunov sublevel "
        "set checked on the nonlinear loop, ends there with an early verdict)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default=None, help="folder for robust.json (every trial) and the figure robust.png/pdf")
    add_rerun_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from .. import fileio
    from ..analysis import robust
    from ..study.tasks import robust_record

    params, theta_des = condition_params(args)
    if args.starts is not None:
        return starts_main(args, params, theta_des)
    out = out_folder("--out", args.out, files=FILES)  # checked before the work: a bad path must not lose the result
    slice_trials = args.trials if args.slice_trials is None else args.slice_trials
    logger = logger_from_args(args, prefixes=robust_prefixes()) if rerun_wanted(args) else None
    try:
        summary, loop, details = robust.robustness(
            params,
            args.speed,
            args.r_vp,
            theta_des,
            trials=args.trials,
            seed=args.seed,
            slice_trials=slice_trials,
            on_stage=lambda text: print(f"tslip robust: {text}", file=sys.stderr),
            early=not args.no_early,
        )
        summary.update({"c": params.c, "damping": args.damping, "lean_deg": args.lean_deg})
        if logger is not None and loop is not None:
            _log(logger, loop, details)
        rec = robust_record(summary, loop, details)
        if out is not None:
            fileio.write_json(out / FILES[0], rec)
            from ..outputs.figures.robust_figures import fig_robust_condition
            from ..study.storage import read_json

            for path in fig_robust_condition(read_json(out / FILES[0]), out):  # drawn from the saved file
                print(path, file=sys.stderr)
        print(json.dumps(summary, indent=2) if args.json else format_summary(summary), flush=True)
    finally:
        if logger is not None:
            logger.close()  # with --rerun-serve: serves after the result is printed
    return 0 if loop is not None else 1


START_FILES = ("start_basin.json",)


def starts_main(args: argparse.Namespace, params, theta_des: float) -> int:
    """`tslip robust --starts N`: the start basin of the designed procedure at one condition."""
    from .. import fileio
    from ..analysis.design import design_controller
    from ..analysis.start_basin import start_basin, summary_line

    out = out_folder("--out", args.out, files=START_FILES)
    print("tslip robust: designing the controller", file=sys.stderr)
    design = design_controller(params, args.speed, args.r_vp, theta_des)
    print(f"tslip robust: running {args.starts} starts", file=sys.stderr)
    basin = start_basin(params, args.speed, args.r_vp, theta_des, n=args.starts, seed=args.seed, design=design)
    summary = {
        "speed": args.speed,
        "r_vp": args.r_vp,
        "c": params.c,
        "damping": args.damping,
        "lean_deg": math.degrees(-theta_des),
        "design_failure": design.failure,
        "start_basin": basin,
    }
    if out is not None:
        fileio.write_json(out / START_FILES[0], summary)
    if rerun_wanted(args):
        from ..outputs.rerun.robust import log_start_trials

        logger = logger_from_args(args, prefixes=("",))
        try:
            log_start_trials(logger, basin["trials"])
        finally:
            logger.close()
    if args.json:
        print(json.dumps(summary, indent=2), flush=True)
    else:
        head = f"speed {args.speed:g} m/s, r_vp {args.r_vp:+g} m"
        tail = f" (no controller: {design.failure})" if design.failure else ""
        print(f"{head}: {summary_line(basin)}{tail}", flush=True)
        counts = ", ".join(f"{n} {k}" for k, n in basin["outcomes"].items())
        print(f"  outcomes: {counts}", flush=True)
    return 0 if not design.failure else 1


def robust_prefixes() -> tuple[str, ...]:
    from ..outputs.rerun.robust import STEP_PREFIXES

    return STEP_PREFIXES


def _log(logger, loop, details: dict) -> None:
    """Every basin trial, and the runs after the largest steps down and up that returned (terrain drawn)."""
    from ..analysis import robust
    from ..outputs.rerun.robust import log_step_run, log_trials

    log_trials(logger, details["trials"], details["trial_distances"])
    for direction, prefix in (("down", "step_down/"), ("up", "step_up/")):
        lim = details.get(f"step_{direction}")
        if not lim or lim["largest_m"] <= 0.0:
            continue
        dh = lim["largest_m"] * (-1.0 if direction == "down" else 1.0)
        terrain = robust.step_terrain(loop, dh)
        _, steps = robust.record_run(loop, loop.apex, terrain)
        log_step_run(logger, prefix, loop.params, steps, terrain)


def _fmt(v, unit: str = "", digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}g}{unit}"


def outcome_text(outcomes: dict[str, int]) -> str:
    """'60 returned, 3 fell, 1 not back within the step limit' (every outcome, in a fixed order)."""
    words = {"returned": "returned", "fell": "fell", "timeout": "not back within the step limit"}
    return ", ".join(f"{n} {words.get(k, k)}" for k, n in outcomes.items())


def _early(b: dict) -> str:
    n = b.get("early_verdicts")
    return f"; {n} ended early in the return set" if n else ""


def format_summary(s: dict) -> str:
    """A readable summary of `tslip robust`, with units (metres, as in the JSON)."""
    lines = [
        f"speed {s['speed']:g} m/s, r_vp {s['r_vp']:+g} m: controller {s['status']}"
        + (f" ({s['reason']})" if s["reason"] else "")
        + (f", variant {s['controller_variant']}, {s['controller_steps']} steps" if s["controller_variant"] else ""),
    ]
    b = s.get("basin")
    if b:
        r = b["ranges"]
        lines.append(
            f"basin: {b['fraction']:.1%} of {b['n']} kicked apexes return ({outcome_text(b['outcomes'])}; median "
            f"{_fmt(b['steps_median'])} steps to return{_early(b)})"
        )
        lines.append(
            f"  kicks up to +-{r['y_m']:g} m apex height, +-{r['x_dot_m_s']:.3g} m/s, +-{r['theta_deg']:g} deg pitch, "
            f"+-{r['theta_dot_deg_s']:g} deg/s pitch rate"
        )
    sl = s.get("basin_slice")
    if sl:
        lines.append(
            f"basin slice (pitch x pitch rate): {sl['fraction']:.1%} of {sl['n']} return "
            f"({outcome_text(sl['outcomes'])}{_early(sl)})"
        )
    for d in ("down", "up"):
        v = s.get(f"step_{d}_max_m")
        if v is not None:
            capped = " (the search's maximum: larger not tried)" if s.get(f"step_{d}_capped") else ""
            why = s.get(f"step_{d}_failure")
            lines.append(
                f"largest step {d}: {v:.3f} m{capped}" + (f"; just beyond it: {why}" if why and not capped else "")
            )
    if s.get("seconds"):
        lines.append("time: " + ", ".join(f"{k} {v:.1f} s" for k, v in s["seconds"].items()))
    return "\n".join(lines)
