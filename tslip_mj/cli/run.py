"""`tslip run`: the periodic gait of one condition, as a table or one JSON object; `--out` saves it.

Exit 0: a periodic gait was found (whether it is locally stable is the `stable` field: largest |Floquet
multiplier| < 1 with the reported gains); 1: no gait (the status and reason say why); 2: bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import sys
import time

from ..controllers.limits import DEFAULT_LEAN_DEG
from ..core.condition import Condition
from ..core.params import DAMPING_LAWS, TSLIPParams
from .common import InputError, finite_float, out_folder
from .rerun_args import add_rerun_arguments, logger_from_args, rerun_wanted


def add_condition_arguments(p: argparse.ArgumentParser) -> None:
    """The options that name one condition (`tslip run`, `tslip robust`)."""
    p.add_argument("--speed", type=finite_float("--speed"), required=True, help="target apex speed, m/s")
    p.add_argument("--r-vp", type=finite_float("--r-vp"), required=True, help="VP radius, m (< 0: below CoM)")
    p.add_argument("--c", type=finite_float("--c"), default=None, help="damping coefficient (default per speed)")
    p.add_argument("--damping", choices=DAMPING_LAWS, default="bilinear")
    p.add_argument(
        "--lean-deg",
        type=finite_float("--lean-deg"),
        default=None,
        help="desired forward lean, deg (default 10; 0 walking)",
    )


WALK_LEAN_DEG = 0.0  # deg: walking upright by default (running: the paper's 10 deg forward lean)
WALK_C = 0.0  # walking is undamped: nothing in the template replaces a damper's loss in walking
OPTION_OF_FIELD = {"speed": "--speed", "r_vp": "--r-vp", "lean_deg": "--lean-deg", "c": "--c", "damping": "--damping"}


def condition_of(args: argparse.Namespace) -> Condition:
    """The checked condition of `add_condition_arguments` (the messages name the option, not the field)."""
    walking = getattr(args, "gait", "run") == "walk"
    lean = args.lean_deg if args.lean_deg is not None else (WALK_LEAN_DEG if walking else DEFAULT_LEAN_DEG)
    c = args.c if args.c is not None or not walking else WALK_C  # walking is undamped (docs/conventions.md)
    try:
        cond = Condition(args.speed, args.r_vp, lean, args.damping, c)
        cond.damping_c  # noqa: B018 - a speed without a tabulated default damping is bad input too
    except ValueError as e:
        text = str(e)
        field = text.split(" = ", 1)[0]
        raise InputError(OPTION_OF_FIELD.get(field, field) + text[len(field) :]) from None
    return cond


def condition_params(args: argparse.Namespace) -> tuple[TSLIPParams, float]:
    """The checked condition of `add_condition_arguments`: (params with c, desired pitch theta_des in rad)."""
    cond = condition_of(args)
    return cond.params(), cond.theta_des


def add_gait_arguments(p: argparse.ArgumentParser) -> None:
    add_condition_arguments(p)
    p.add_argument("--method", choices=("orbit", "controller"), default="orbit")
    p.add_argument("--model", choices=("monopod", "biped"), default="monopod", help="the robot (default monopod)")
    p.add_argument("--gait", choices=("run", "walk"), default="run", help="run, or walk (the biped only)")
    p.add_argument(
        "--attack-deg",
        type=finite_float("--attack-deg"),
        default=None,
        help="walking: the angle of attack, deg from the ground (default 69)",
    )


def section_of(args: argparse.Namespace):
    """The model and gait of `add_gait_arguments` (walking needs the biped)."""
    from ..analysis.section import Section

    if args.gait == "walk" and args.model != "biped":
        raise InputError("--gait walk needs --model biped (the monopod can only run)")
    if args.attack_deg is not None and args.gait != "walk":
        raise InputError("--attack-deg sets the walking gait's angle of attack: give it with --gait walk")
    if args.attack_deg is not None and not 30.0 <= args.attack_deg <= 89.0:
        raise InputError(f"--attack-deg = {args.attack_deg} deg is out of range: allowed [30, 89] deg")
    return Section(args.model, args.gait)


def add_parser(sub) -> None:
    run = sub.add_parser(
        "run",
        help="find the periodic gait of one condition and print its metrics",
        description="Find the periodic gait of one condition. Exit 0: a periodic gait (`stable` says whether it is "
        "locally stable: largest |Floquet multiplier| < 1 with the reported gains); 1: no gait; 2: bad input.",
    )
    add_gait_arguments(run)
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--out", default=None, help="folder for result.json and the steady step's series")
    add_rerun_arguments(run, transient=True)
    run.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from .. import fileio
    from ..analysis.records import gait_record, save_series
    from ..study.storage import RESULT_FILE, SERIES_FILE

    section = section_of(args)
    params, theta_des = condition_params(args)
    out = out_folder("--out", args.out, files=(RESULT_FILE, SERIES_FILE))  # checked before solving
    logger = None
    if rerun_wanted(args):
        # with --method controller, the controller's transient is logged step by step beside the steady gait
        prefixes = ("transient/", "") if args.method == "controller" else ("",)
        logger = logger_from_args(args, prefixes=prefixes)
    try:
        if args.method == "orbit":
            from ..analysis.orbit import solve_orbit

            guess = None
            if section.walking:
                import math

                from ..analysis.gait import initial_guess

                apex, td = initial_guess(args.speed, theta_des, section)
                if args.attack_deg is not None:
                    td = math.radians(args.attack_deg)
                guess = (apex, td, -theta_des if args.r_vp > 0 else 0.0)
            gait = solve_orbit(params, args.speed, args.r_vp, theta_des, guess=guess, section=section)
        else:
            from ..analysis.controller_run import run_controller

            on_sample = logger.on_sample if logger is not None else None
            if section.walking:
                import math

                from ..analysis.gait import WALK_TOUCHDOWN_DEG
                from ..analysis.walking_design import run_walking_controller

                attack = math.radians(args.attack_deg if args.attack_deg is not None else WALK_TOUCHDOWN_DEG)
                gait = run_walking_controller(params, args.speed, args.r_vp, theta_des, attack, on_sample=on_sample)
            else:
                with controller_progress(args.r_vp) as on_step:
                    gait = run_controller(
                        params, args.speed, args.r_vp, theta_des, on_sample=on_sample, on_step=on_step, section=section
                    )
        if logger is not None:
            logger.log_gait(gait)  # a failed gait logs its reason and history
        rec = gait_record(gait)
        if out is not None:
            fileio.write_json(out / RESULT_FILE, rec)
            if gait.ok:
                save_series(out / SERIES_FILE, gait)
        print(json.dumps(rec, indent=2) if args.json else format_record(rec), flush=True)  # before any serving
    finally:
        if logger is not None:
            logger.close()  # with --rerun-serve: serves until Ctrl-C (or --rerun-serve-seconds)
    return 0 if gait.ok else 1


def step_budget(r_vp: float, stages: int = 1) -> tuple[int, str]:
    """The most steps one attempt of the designed controller may take (its limits, `TwoPhaseParams`), and how
    it is made up. At r_VP = 0 the run ends with phase 1."""
    from ..analysis.design import COM_STAGE_STEPS
    from ..controllers.two_phase import TwoPhaseParams

    limits = {f.name: f.default for f in dataclasses.fields(TwoPhaseParams)}
    stage, adapt = int(limits["max_steps_stage"]), int(limits["max_steps_adapt"])
    if r_vp == 0.0:
        return stages * COM_STAGE_STEPS, f"at most {COM_STAGE_STEPS} per VP + PID stage"
    return stages * stage + adapt, f"at most {stage} per VP + PID stage + {adapt} of VP adaptation"


@contextlib.contextmanager
def controller_progress(r_vp: float, stream=None):
    """A progress bar on stderr for a controller run: steps against the step budget of the attempt, phase, apex
    speed, and the time left if the run took its whole budget (an upper bound: runs stop when they settle)."""
    from tqdm import tqdm

    total, what = step_budget(r_vp)
    fmt = "{desc}: {n}/{total} steps of the step budget{postfix}"
    bar = tqdm(total=total, desc="controller", file=stream or sys.stderr, bar_format=fmt)
    bar.set_postfix_str(f"budget: {what}; designing the controller", refresh=True)
    state = {"attempt": 1, "last": 0, "stages": 1, "t0": time.monotonic()}

    def on_step(entry: dict) -> None:
        step = int(entry["step"])
        if step <= state["last"]:  # a new attempt (another design) starts from the documented start
            state.update(attempt=state["attempt"] + 1, stages=1, t0=time.monotonic())
            bar.reset()
        state["last"] = step
        stages = int(entry.get("stage", 0)) + 1
        if stages > state["stages"]:
            state["stages"] = stages
        bar.total, budget_what = step_budget(r_vp, state["stages"])
        rate = step / max(time.monotonic() - state["t0"], 1e-9)
        left = (bar.total - step) / rate
        bar.desc = f"controller (attempt {state['attempt']})" if state["attempt"] > 1 else "controller"
        bar.set_postfix_str(
            f"budget: {budget_what}; phase {entry['phase']}, apex speed {entry['x_dot']:.4f} m/s, "
            f"at most {left:.0f} s left",
            refresh=False,
        )
        bar.update(step - bar.n)

    try:
        yield on_step
    finally:
        bar.close()


def _fixed(v: float, decimals: int) -> str:
    """A number with `decimals` decimals and no negative zero ('-0.000' reads as a sign where there is none)."""
    return f"{round(v, decimals) + 0.0:.{decimals}f}"


def stability_text(rec: dict) -> str:
    """'locally stable: largest |Floquet multiplier| 0.9731 < 1 with the gains below' (or not, or unknown)."""
    fl = rec.get("floquet_abs_max")
    if fl is None:
        return "stability not known (no Floquet multipliers)"
    word = "locally stable" if rec.get("stable") else "not locally stable"
    gains = "the walking law" if (rec.get("procedure") or {}).get("variant") == "walk-lqr" else "the gains below"
    return f"{word}: largest |Floquet multiplier| {_fixed(fl, 4)} {'<' if fl < 1.0 else '>='} 1 with {gains}"


def format_record(rec: dict) -> str:
    """A readable table of one condition, with units."""
    from ..analysis.metrics import UNITS

    p = rec["params"]
    unit_c = "N s/m^2" if p["damping"] == "bilinear" else "N s/m"
    lines = [
        f"speed {p['speed']:g} m/s, r_vp {p['r_vp']:+g} m, lean {p['lean_deg']:g} deg forward, "
        f"{p['damping']} damping c = {p['c']:g} {unit_c}",
    ]
    if rec["status"] == "ok":
        lines.append(f"status: ok, a periodic gait ({rec['method']}); {stability_text(rec)}")
        a = rec["apex"]
        lines.append(
            f"apex: y {_fixed(a['y'], 4)} m, x_dot {_fixed(a['x_dot'], 4)} m/s, theta {_fixed(a['theta_deg'], 3)} deg, "
            f"theta_dot {_fixed(a['theta_dot_deg_s'], 3)} deg/s"
        )
        lines.append(
            f"touch-down angle {_fixed(rec['theta_td_deg'], 3)} deg, VP angle {_fixed(rec['theta_vp_deg'], 3)} deg"
        )
        g = rec.get("gains")
        if g:
            lines.append(
                f"gains ({rec.get('controller_variant') or 'grid'}): k_vp {g['k_vp']:g}, Raibert k_xdot0 "
                f"{g['k_xdot0']:g}, k_xdot {g['k_xdot']:g}, k_y {g['k_y']:g}"
                + (f", k_w {g['k_w']:g}" if g.get("k_w") else "")
            )
        proc = rec.get("procedure") or {}
        if proc.get("variant") == "walk-lqr":
            d = proc.get("distance_to_orbit") or {}
            lines.append(
                f"walking law (walk-lqr): {rec['controller_steps']} steps from the neutral gait; the reached gait is "
                f"{d.get('state_max', float('nan')):.2g} (section state) and {d.get('theta_td_deg', float('nan')):.2g} "
                "deg (touch-down angle) from the design's orbit"
            )
        lines.append(f"{'metric':<28}{'value':>14}  unit")
        for k, v in rec["metrics"].items():
            lines.append(f"{k:<28}{'-' if v is None else format(v, '.5g'):>14}  {UNITS.get(k, '')}")
    else:
        lines.append(f"status: {rec['status']}, no gait" + (f" ({rec['reason']})" if rec["reason"] else ""))
    return "\n".join(lines)
