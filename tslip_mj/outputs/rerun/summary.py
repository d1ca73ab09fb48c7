"""What a gait's recording says besides the motion: the `info` panel's Markdown, and the convergence of the
settling controller (`controller/...`, `controller_step` timeline) or of the orbit solver (`solver/residual`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun as rr


def record_markdown(rec: Mapping[str, Any], model: str = "") -> str:
    """A gait's JSON record (analysis.records.gait_record) as the markdown of the `info` panel (`model`: the model
    when not the monopod, `legs.model_label`)."""
    p = rec.get("params", {})
    lines = [
        f"# {p.get('speed', '?')} m/s, r_VP {p.get('r_vp', '?')} m, lean {p.get('lean_deg', '?')} deg forward",
        "",
        *([f"model **{model}**", ""] if model else []),
        f"status **{rec.get('status')}**"
        + (f" ({rec['reason']})" if rec.get("reason") else "")
        + f", method {rec.get('method')}",
        "",
        "| parameter | value |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v} |" for k, v in p.items()]
    for key in ("theta_td_deg", "theta_vp_deg", "floquet_abs_max"):
        if rec.get(key) is not None:
            lines.append(f"| {key} | {rec[key]:.6g} |")
    metrics = rec.get("metrics") or {}
    if metrics:
        lines += ["", "| metric | value |", "|---|---|"]
        lines += [f"| {k} | {'-' if v is None else format(v, '.5g')} |" for k, v in metrics.items()]
    return "\n".join(lines) + "\n"


def log_history(rec: rr.RecordingStream, prefix: str, history: Sequence[Mapping[str, Any]]) -> None:
    """Per-step summaries of the settling controller, or the Newton residuals of the orbit solver."""
    if not history:
        return
    if "iteration" in history[0]:
        _log_solver(rec, prefix, history)
    else:
        _log_controller(rec, prefix, history)


def _log_solver(rec: rr.RecordingStream, prefix: str, history: Sequence[Mapping[str, Any]]) -> None:
    it = np.array([h["iteration"] for h in history], dtype=np.int64)
    res = np.array([h["residual"] for h in history], dtype=np.float64)
    rec.send_columns(
        f"{prefix}solver/residual",
        indexes=[rr.TimeColumn("newton_iteration", sequence=it)],
        columns=rr.Scalars.columns(scalars=res),
    )


def _log_controller(rec: rr.RecordingStream, prefix: str, history: Sequence[Mapping[str, Any]]) -> None:
    """Every numeric key of the steps' summaries as a scalar series, and each phase switch as an event."""
    steps = np.array([h.get("step", i) for i, h in enumerate(history)], dtype=np.int64)
    idx = [rr.TimeColumn("controller_step", sequence=steps)]
    keys = [k for k, v in history[0].items() if k != "step" and isinstance(v, int | float)]
    for k in keys:
        vals = np.array([h.get(k, math.nan) for h in history], dtype=np.float64)
        rec.send_columns(f"{prefix}controller/{k}", indexes=idx, columns=rr.Scalars.columns(scalars=vals))
    last = None
    for st, h in zip(steps, history, strict=True):
        phase = h.get("phase")
        if phase is not None and phase != last:
            rec.set_time("controller_step", sequence=int(st))
            rec.log(f"{prefix}events/controller", rr.TextLog(f"controller phase -> {phase}", level="INFO"))
            last = phase
    rec.reset_time()
