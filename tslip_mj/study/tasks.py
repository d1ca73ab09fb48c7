"""The study's units of work; each runs in a worker process and writes its results into the study folder.

- `tune_task`: the damping coefficient of one speed (the r_VP = 0 orbit at the human duty factor).
- `chain_task`: the conditions of one speed and one sign of r_VP, solved outwards from the r_VP = 0 orbit
  (each solved orbit warm-starts the next).
- `extras_task`: the comparison gaits the figures need beyond the grid.
- `robust_task` (`tslip study --robust`): the designed controller's run, basin and ground-step limits of one
  condition.

A finished result found in the folder (same inputs) is reused, never recomputed.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from .. import fileio
from ..analysis.controller_run import run_controller
from ..analysis.damping import default_damping, duty_factor_band, tune_damping
from ..analysis.gait import Gait, initial_guess
from ..analysis.orbit import solve_orbit
from ..analysis.records import gait_record
from ..controllers.state import ApexState
from ..controllers.supervisor import PaperControllerParams
from ..core.layout import model_variant
from ..core.status import Status
from . import robust_table, schema, storage
from .spec import StudySpec, provenance

EXTRAS_SPEED = 5.0  # m/s: the speed of the comparison runs (the grid speed nearest to it)
EXTRAS_R_VP = 0.4  # m: |r_VP| of the VP+PID gaits of Fig. 4
EXTRAS = (("linear", 0.0), ("vp_pid_above", EXTRAS_R_VP), ("vp_pid_below", -EXTRAS_R_VP))


def condition_record(gait: Gait, spec: StudySpec, cid: str, extra: dict | None = None) -> dict:
    """The JSON record of a condition: the `tslip run --json` object plus id, inputs hash, provenance, orbit."""
    rec = gait_record(gait)
    rec["condition_id"] = cid
    rec["inputs_hash"] = spec.inputs_hash()
    rec["provenance"] = provenance(spec.config)
    rec["orbit"] = (
        {
            "y": gait.apex.y,
            "x_dot": gait.apex.x_dot,
            "theta": gait.apex.theta,
            "theta_dot": gait.apex.theta_dot,
            "theta_td": gait.theta_td,
            "theta_vp": gait.theta_vp,
        }
        if gait.ok
        else None
    )
    if gait.ok and spec.walking:
        rec["orbit"]["y_dot"] = gait.apex.y_dot
    if gait.ok and gait.step is not None:
        lead = model_variant(gait.section.model).legs[gait.step.lead]
        i_td = gait.step.event_rows["touchdown" + lead.suffix]
        rec["metrics"]["trunk_theta_td_deg"] = math.degrees(float(gait.step.series["theta"][i_td]))
    rec.update(extra or {})
    return rec


def tuning_failed(spec: StudySpec, speed: float, r_vp: float, reason: str, method: str = "orbit") -> Gait:
    """The non-gait of a condition whose speed has no tuned damping."""
    return Gait(
        Status.TUNING_FAILED,
        f"damping tuning failed: {reason}",
        spec.params,
        speed,
        r_vp,
        spec.theta_des,
        method,
        section=spec.section,
    )


def _guess(orbit: dict | None) -> tuple[ApexState, float, float] | None:
    if not orbit:
        return None
    return (
        ApexState(orbit["y"], orbit["x_dot"], orbit["theta"], orbit["theta_dot"], y_dot=orbit.get("y_dot", 0.0)),
        orbit["theta_td"],
        orbit["theta_vp"],
    )


def tune_task(spec: StudySpec, speed: float, root: str, accepted_hashes: tuple[str, ...] = ()) -> dict:
    """Tune c at this speed (r_VP = 0) unless a matching tuning file exists; return the tuning record.

    A tuning file that cannot be read is tuned again (the study's log names it).
    """
    root_p = Path(root)
    path = storage.damping_file(root_p, speed)
    h = spec.inputs_hash()
    try:
        rec = storage.read_json(path)
    except storage.UnreadableFile:
        rec = None
    if rec is not None and schema.problems(rec, schema.DAMPING):
        rec = None  # wrong field types: tuned again (the study's log names the file)
    hashes = (h, *accepted_hashes)
    cid0 = storage.condition_id(speed, 0.0)
    # the r_VP = 0 condition is the tuning's own orbit: a missing or broken one is made by tuning again
    zero_done = 0.0 not in spec.r_vp or storage.read_result(root_p, cid0, hashes) is not None
    if rec is not None and rec.get("inputs_hash") in hashes and zero_done:
        return rec
    if spec.walking:
        c, gait, status, reason, df_target = _walking_orbit0(spec, speed)
    else:
        try:
            c0 = default_damping(speed, spec.damping)
        except ValueError:
            c0 = None
        df_target = duty_factor_band().target(speed)
        try:
            c, gait = tune_damping(
                speed,
                spec.damping,
                theta_des=spec.theta_des,
                config=spec.config,
                c_guess=c0,
                base=spec.params,
                section=spec.section,
            )
            status, reason = Status.OK, ""
        except RuntimeError as e:
            c, gait, status, reason = math.nan, None, Status.TUNING_FAILED, str(e)
    rec = {
        "speed": speed,
        "c": c if math.isfinite(c) else None,
        "df_target": df_target,
        "status": status,
        "reason": reason,
        "inputs_hash": h,
    }
    if gait is not None and (gait.ok or spec.walking):
        rec["orbit0"] = condition_record(gait, spec, cid0)["orbit"]
        if 0.0 in spec.r_vp:
            storage.write_condition(root_p, cid0, condition_record(gait, spec, cid0), gait)
    elif 0.0 in spec.r_vp:
        storage.write_condition(root_p, cid0, condition_record(tuning_failed(spec, speed, 0.0, reason), spec, cid0))
    fileio.write_json(path, rec)
    return rec


def _walking_orbit0(spec: StudySpec, speed: float):
    """Walking has no damping to tune (c = 0, docs/conventions.md): the r_VP = 0 orbit at the study's angle of
    attack; (c, gait or None, status, reason, duty-factor target None)."""
    sec = spec.section
    apex, _ = initial_guess(speed, spec.theta_des, sec)
    params = spec.params.replace(c=0.0, damping=spec.damping)
    guess = (apex, math.radians(spec.attack_deg), 0.0)
    gait = solve_orbit(params, speed, 0.0, spec.theta_des, spec.config, guess=guess, section=sec)
    if gait.ok:
        return 0.0, gait, Status.OK, "", None
    return 0.0, gait, gait.status, f"no walking orbit at r_VP = 0: {gait.reason}", None


LADDER_STEP = 0.2  # m: the continuation in r_VP walks out from the r_VP = 0 orbit in steps of at most this
WALK_LADDER_STEP = 0.1  # m: walking's (its orbits change faster with r_VP; the walking controller's stages)


def ladder(r_vp: float, step: float = LADDER_STEP) -> list[float]:
    """The radii a condition's orbit is continued along, from the r_VP = 0 orbit out to r_vp: the multiples of
    `step` below |r_vp| (with its sign), then r_vp. The path depends on r_vp alone, so a condition's result
    does not depend on which other radii are in the grid."""
    sign = 1.0 if r_vp > 0 else -1.0
    k = math.floor(abs(r_vp) / step - 1e-9)  # the ladder points strictly inside |r_vp|
    return [sign * round(i * step, 10) for i in range(1, k + 1)] + [r_vp]


def chain_task(
    spec: StudySpec,
    speed: float,
    c: float | None,
    orbit0: dict | None,
    radii: list[float],
    root: str,
    accepted_hashes: tuple[str, ...] = (),
) -> list[str]:
    """Solve the conditions at `radii` (one sign of r_VP) by continuation from the r_VP = 0 orbit.

    Each radius is solved from the orbit of the radius before it on its `ladder` (ladder points that are not
    conditions of the grid are solved too, and not saved). Finished conditions (also those computed under one of
    `accepted_hashes`) are reused, and their orbits serve as the start of the next radius.
    """
    root_p = Path(root)
    hashes = (spec.inputs_hash(), *accepted_hashes)
    params = spec.params.replace(c=c, damping=spec.damping) if c is not None else None
    start0 = _guess(orbit0)
    memo: dict[float, tuple[ApexState, float, float] | None] = {0.0: start0}

    def start_of(r: float) -> tuple[ApexState, float, float] | None:
        """The orbit (or, if it failed, its own start) of radius r, solved on demand."""
        if r in memo:
            return memo[r]
        path = ladder(r, WALK_LADDER_STEP if spec.walking else LADDER_STEP)
        prev = path[-2] if len(path) > 1 else 0.0
        guess = start_of(prev)
        done = storage.read_result(root_p, storage.condition_id(speed, r), hashes) if r in radii else None
        if done is not None:
            memo[r] = _guess(done.get("orbit")) or guess
            return memo[r]
        gait = solve(r, prev, guess)
        memo[r] = (gait.apex, gait.theta_td, gait.theta_vp) if gait.ok else guess
        if r in radii:
            cid = storage.condition_id(speed, r)
            storage.write_condition(
                root_p, cid, condition_record(gait, spec, cid, {"c_source": "tuned at r_vp = 0"}), gait
            )
        return memo[r]

    def solve(r: float, prev: float, guess: tuple[ApexState, float, float] | None) -> Gait:
        if params is None:
            return tuning_failed(spec, speed, r, "no damping coefficient at this speed")
        sec = spec.section
        if guess is None and spec.walking:  # no r_VP = 0 walking orbit: start from the section's own guess
            apex, _ = initial_guess(speed, spec.theta_des, sec)
            guess = (apex, math.radians(spec.attack_deg), 0.0)
        gait = solve_orbit(params, speed, r, spec.theta_des, spec.config, guess=guess, section=sec)
        if not gait.ok and guess is not None:  # the step from prev is too far: go through the midpoint
            g_mid = solve_orbit(params, speed, 0.5 * (r + prev), spec.theta_des, spec.config, guess=guess, section=sec)
            if g_mid.ok:
                mid = (g_mid.apex, g_mid.theta_td, g_mid.theta_vp)
                gait = solve_orbit(params, speed, r, spec.theta_des, spec.config, guess=mid, section=sec)
        return gait

    for r in sorted(radii, key=abs):
        start_of(r)
    return [storage.condition_id(speed, r) for r in radii]


def extras_id(name: str, speed: float, r_vp: float) -> str:
    """The folder name of a comparison gait under extras/, e.g. 'linear_v05.00_r+0.000'."""
    return f"{name}_{storage.condition_id(speed, r_vp)}"


def extras_task(
    spec: StudySpec,
    name: str,
    speed: float,
    r_vp: float,
    c: float | None,
    root: str,
    accepted_hashes: tuple[str, ...] = (),
) -> str:
    """Comparison gaits the figures need beyond the grid, written to extras/<name>_<id>/ like a condition.

    'linear': the linear damper tuned to the same duty factor at r_VP = 0 (Fig. 3);
    'vp_pid_above' / 'vp_pid_below': the settled VP+PID gait before the adaptation phase (Fig. 4).
    """
    root_p = Path(root)
    cid = extras_id(name, speed, r_vp)
    if storage.read_result(root_p, cid, (spec.inputs_hash(), *accepted_hashes), folder=storage.EXTRAS_DIR):
        return cid
    if c is None:
        gait = tuning_failed(spec, speed, r_vp, "no damping coefficient at this speed", "-")
    elif name == "linear":
        try:
            _, gait = tune_damping(speed, "linear", theta_des=spec.theta_des, config=spec.config, base=spec.params)
        except RuntimeError as e:
            gait = Gait(Status.TUNING_FAILED, str(e), spec.params, speed, r_vp, spec.theta_des, "orbit")
    else:
        params = spec.params.replace(c=c, damping=spec.damping)
        ctrl = PaperControllerParams(
            speed=speed, r_vp=r_vp, theta_des=spec.theta_des, max_steps_adapt=0, max_steps_pid=400
        )
        gait = run_controller(params, speed, r_vp, spec.theta_des, spec.config, controller=ctrl)
    rec = condition_record(gait, spec, cid, {"extra": name})
    storage.write_condition(root_p, cid, rec, gait, folder=storage.EXTRAS_DIR)
    return cid


def robust_key(spec: StudySpec, trials: int, seed: int, inputs_hash: str | None = None) -> str:
    """What a robustness result depends on: the study's inputs (`inputs_hash`, by default this code's) and the
    test's settings."""
    import hashlib
    import json

    from ..analysis import return_set as rs
    from ..analysis import robust

    settings = {
        "inputs": inputs_hash or spec.inputs_hash(),
        "trials": trials,
        "seed": seed,
        "ranges": dataclasses.asdict(robust.BasinRanges()),
        "return": [robust.RETURN_TOL, robust.RETURN_STEPS, robust.MAX_STEPS],
        "return_set": [rs.FD_STEP, list(rs.LEVELS), rs.SAMPLES, rs.CHECK_STEPS, rs.COND_MAX, rs.SEED],
        "steps": [robust.STEP_RESOLUTION, robust.STEP_SCAN, robust.STEP_DOWN_MAX, robust.STEP_UP_MAX],
    }
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]


def robust_task(spec: StudySpec, speed: float, r_vp: float, c: float, root: str, trials: int, seed: int) -> str:
    """The robustness test of one condition (`tslip_mj.analysis.robust.robustness`), written to robust/<id>.json.

    A result with the same key already in the folder is reused."""
    from ..analysis.robust import robustness

    root_p = Path(root)
    cid = storage.condition_id(speed, r_vp)
    key = robust_key(spec, trials, seed)
    if robust_table.read_robust(root_p, cid, key) is not None:
        return cid
    params = spec.params.replace(c=c, damping=spec.damping)
    summary, loop, details = robustness(params, speed, r_vp, spec.theta_des, spec.config, trials, seed)
    rec = robust_record(summary, loop, details)
    rec.update({"condition_id": cid, "robust_key": key, "c": c, "provenance": provenance(spec.config)})
    fileio.write_json(robust_table.robust_path(root_p, cid), rec)
    return cid


def robust_record(summary: dict, loop, details: dict) -> dict:
    """The saved form of a robustness result (`tslip robust --out` and `tslip study --robust` alike)."""
    apex = None
    if loop is not None:
        a = loop.apex
        apex = {
            "y_m": a.y,
            "x_dot_m_s": a.x_dot,
            "theta_deg": math.degrees(a.theta),
            "theta_dot_deg_s": math.degrees(a.theta_dot),
            "theta_td_deg": math.degrees(loop.theta_td),
            "theta_vp_deg": math.degrees(loop.theta_vp),
        }
    return {"summary": summary, "orbit_apex": apex, "details": details}
