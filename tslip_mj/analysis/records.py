"""Plain-data views of a gait: the JSON object of `tslip run --json`, the study's table row, saved series."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import fileio
from ..core.sim import StepResult
from .gait import Gait
from .metrics import EXTRA_KEYS, METRIC_KEYS


def _num(v: float) -> float | None:
    """JSON has no NaN: a missing number is null."""
    v = float(v)
    return v if math.isfinite(v) else None


def _degrees_input(rad: float) -> float:
    """An input angle back in degrees: 12 significant digits undo the radian round trip (59.00000000000001 -> 59)."""
    return float(f"{math.degrees(rad):.12g}") + 0.0


def locally_stable(floquet_abs_max: float | None) -> bool | None:
    """Whether a periodic gait attracts nearby states: largest |Floquet multiplier| < 1 with the gains of the
    record (None: no multipliers, e.g. no gait). At r_VP = 0 the two neutral pitch modes are left out."""
    if floquet_abs_max is None or not math.isfinite(floquet_abs_max):
        return None
    return bool(floquet_abs_max < 1.0)


def gait_record(gait: Gait) -> dict:
    """The documented JSON object of one condition (SI units, angles as named, the spec's signs)."""
    p = gait.params
    apex = gait.apex
    rec = {
        "status": gait.status,
        "reason": gait.reason,
        "method": gait.method,
        "params": {
            "m": p.m,
            "J": p.J,
            "k": p.k,
            "l0": p.l0,
            "r_hc": p.r_hc,
            "c": p.c,
            "damping": p.damping,
            "r_vp": gait.r_vp,
            "speed": gait.speed,
            "lean_deg": _degrees_input(-gait.theta_des),
        },
        "theta_td_deg": _num(math.degrees(gait.theta_td)),
        "theta_vp_deg": _num(math.degrees(gait.theta_vp)),
        "apex": {
            "y": _num(apex.y) if apex else None,
            "x_dot": _num(apex.x_dot) if apex else None,
            "theta_deg": _num(math.degrees(apex.theta)) if apex else None,
            "theta_dot_deg_s": _num(math.degrees(apex.theta_dot)) if apex else None,
        },
        "floquet_abs_max": _num(gait.floquet_abs_max),
        "stable": locally_stable(gait.floquet_abs_max),
        "floquet": [[_num(z.real), _num(z.imag)] for z in gait.floquet],
        "floquet_open_loop_abs_max": _num(np.max(np.abs(gait.floquet_open_loop)))
        if gait.floquet_open_loop.size
        else None,
        "gains": None
        if gait.controller is None
        else {
            "k_vp": gait.controller.k_vp,
            "k_xdot0": gait.controller.steady_raibert.k_xdot0,
            "k_xdot": gait.controller.steady_raibert.k_xdot,
            "k_y": gait.controller.steady_raibert.k_y,
            "k_w": float(getattr(gait.controller, "k_w", 0.0)),  # "+dw" variants (TwoPhaseParams)
        },
        "controller_variant": gait.controller_variant or None,
        "map_evaluations": gait.map_evaluations,
        "controller_steps": gait.controller_steps,
        "residual": _num(gait.residual),
        "metrics": {k: _num(gait.metrics[k]) if k in gait.metrics else None for k in METRIC_KEYS + EXTRA_KEYS},
    }
    if gait.procedure is not None:
        rec["procedure"] = gait.procedure
    if gait.section.model != "monopod":
        _biped_fields(rec, gait)
    return rec


def _biped_fields(rec: dict, gait: Gait) -> None:
    """The biped's additions to the record: its model and gait, the section's vertical speed (walking), the
    per-stride metrics of two legs, and each leg's events in the steady step."""
    from .biped_metrics import BIPED_KEYS

    rec["model"], rec["gait"] = gait.section.model, gait.section.gait
    rec["apex"]["y_dot"] = _num(gait.apex.y_dot) if gait.apex else None
    for k in BIPED_KEYS:
        rec["metrics"][k] = _num(gait.metrics[k]) if k in gait.metrics else None
    step = gait.step
    if step is not None and step.t_td_leg.size > 1:
        from ..core.layout import model_variant

        legs = model_variant(gait.section.model).legs
        rec["legs"] = {
            leg.label: {"touchdown_s": _num(step.t_td_leg[i]), "takeoff_s": _num(step.t_to_leg[i])}
            for i, leg in enumerate(legs)
        }


def series_arrays(step: StepResult) -> dict[str, np.ndarray]:
    """The arrays `save_series` writes: the step's series (SERIES_FIELDS) and its scalars (events, VP)."""
    if step.series is None:
        raise ValueError("the step was not recorded (run_step(record=True))")
    extra = {
        "t_td": step.t_td,
        "t_to": step.t_to,
        "t_end": step.t_end,
        "theta_td": step.theta_td,
        "r_vp": step.vp.r_vp,
        "theta_vp": step.vp.theta_vp,
        "mean_theta": step.mean_theta,
    }
    return {**step.series, **{k: np.float64(v) for k, v in extra.items()}}


def save_series(path: Path, gait: Gait) -> Path:
    """The steady step's time series (and events) as a compressed .npz, written atomically."""
    if gait.step is None or gait.step.series is None:
        raise ValueError("no recorded steady step to save")
    return fileio.save_npz(Path(path), series_arrays(gait.step))
