"""The study's units of work; each runs in a worker process and writes its results into the study folder.

- `tune_task`: the damping coefficient of one speed (the r_VP = 0 orbit at the human duty factor).
- `chain_task`: the conditions of one speed and one sign of r_VP, solved outwards from the r_VP = 0 orbit
  (each solved orbit warm-starts the next).
- `extras_task`: the comparison gaits the figures need beyond the grid.

A finished result found in the folder (same inputs) is reused, never recomputed.
"""

from __future__ import annotations

import math
from pathlib import Path

from .. import fileio
from ..analysis.controller_run import run_controller
from ..analysis.damping import default_damping, duty_factor_band, tune_damping
from ..analysis.gait import Gait
from ..analysis.orbit import solve_orbit
from ..analysis.records import gait_record
from ..controllers.state import ApexState
from ..controllers.supervisor import PaperControllerParams
from ..core.status import Status
from . import storage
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
    if gait.ok and gait.step is not None:
        i_td = gait.step.event_rows["touchdown"]
        rec["metrics"]["trunk_theta_td_deg"] = math.degrees(float(gait.step.series["theta"][i_td]))
    rec.update(extra or {})
    return rec


def tuning_failed(spec: StudySpec, speed: float, r_vp: float, reason: str, method: str = "orbit") -> Gait:
    """The non-gait of a condition whose speed has no tuned damping."""
    return Gait(
        Status.TUNING_FAILED, f"damping tuning failed: {reason}", spec.params, speed, r_vp, spec.theta_des, method
    )


def _guess(orbit: dict | None) -> tuple[ApexState, float, float] | None:
    if not orbit:
        return None
    return (
        ApexState(orbit["y"], orbit["x_dot"], orbit["theta"], orbit["theta_dot"]),
        orbit["theta_td"],
        orbit["theta_vp"],
    )


def tune_task(spec: StudySpec, speed: float, root: str) -> dict:
    """Tune c at this speed (r_VP = 0) unless a matching tuning file exists; return the tuning record."""
    root_p = Path(root)
    path = storage.damping_file(root_p, speed)
    h = spec.inputs_hash()
    if path.exists():
        rec = storage.read_json(path)
        if rec is not None and rec.get("inputs_hash") == h:
            return rec
    try:
        c0 = default_damping(speed, spec.damping)
    except ValueError:
        c0 = None
    band = duty_factor_band()
    try:
        c, gait = tune_damping(
            speed, spec.damping, theta_des=spec.theta_des, config=spec.config, c_guess=c0, base=spec.params
        )
        status, reason = Status.OK, ""
    except RuntimeError as e:
        c, gait, status, reason = math.nan, None, Status.TUNING_FAILED, str(e)
    rec = {
        "speed": speed,
        "c": c if math.isfinite(c) else None,
        "df_target": band.target(speed),
        "status": status,
        "reason": reason,
        "inputs_hash": h,
    }
    cid0 = storage.condition_id(speed, 0.0)
    if gait is not None:
        rec["orbit0"] = condition_record(gait, spec, cid0)["orbit"]
        if 0.0 in spec.r_vp:
            storage.write_condition(root_p, cid0, condition_record(gait, spec, cid0), gait)
    elif 0.0 in spec.r_vp:
        storage.write_condition(root_p, cid0, condition_record(tuning_failed(spec, speed, 0.0, reason), spec, cid0))
    fileio.write_json(path, rec)
    return rec


def chain_task(
    spec: StudySpec, speed: float, c: float | None, orbit0: dict | None, radii: list[float], root: str
) -> list[str]:
    """Solve the conditions at `radii` (one sign, by increasing |r|) from the r_VP = 0 orbit outwards."""
    root_p = Path(root)
    h = spec.inputs_hash()
    out = []
    guess = _guess(orbit0)
    r_prev = 0.0
    for r in radii:
        cid = storage.condition_id(speed, r)
        done = storage.read_result(root_p, cid, h)
        if done is not None:
            out.append(cid)
            guess = _guess(done.get("orbit")) or guess
            r_prev = r if done.get("orbit") else r_prev
            continue
        if c is None:
            gait = tuning_failed(spec, speed, r, "no damping coefficient at this speed")
        else:
            params = spec.params.replace(c=c, damping=spec.damping)
            gait = solve_orbit(params, speed, r, spec.theta_des, spec.config, guess=guess)
            # continuation: if the jump from the last solved radius is too far, walk there in halves
            if not gait.ok and guess is not None:
                g_mid = solve_orbit(params, speed, 0.5 * (r + r_prev), spec.theta_des, spec.config, guess=guess)
                if g_mid.ok:
                    gait = solve_orbit(
                        params,
                        speed,
                        r,
                        spec.theta_des,
                        spec.config,
                        guess=(g_mid.apex, g_mid.theta_td, g_mid.theta_vp),
                    )
        rec = condition_record(gait, spec, cid, {"c_source": "tuned at r_vp = 0"})
        storage.write_condition(root_p, cid, rec, gait)
        out.append(cid)
        if gait.ok:
            guess, r_prev = (gait.apex, gait.theta_td, gait.theta_vp), r
    return out


def extras_task(spec: StudySpec, name: str, speed: float, r_vp: float, c: float | None, root: str) -> str:
    """Comparison gaits the figures need beyond the grid, written to extras/<name>_<id>/ like a condition.

    'linear': the linear damper tuned to the same duty factor at r_VP = 0 (Fig. 3);
    'vp_pid_above' / 'vp_pid_below': the settled VP+PID gait before the adaptation phase (Fig. 4).
    """
    root_p = Path(root)
    cid = f"{name}_{storage.condition_id(speed, r_vp)}"
    h = spec.inputs_hash()
    if storage.read_result(root_p, cid, h, folder=storage.EXTRAS_DIR) is not None:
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
