"""Robustness figures, drawn from saved data only: one condition (`tslip robust --out`, its `robust.json`) and the
study's robustness columns (`tslip study --robust`, `results.csv`).

- `fig_robust_condition`: the basin slice (kicked pitch x pitch rate, returned / fell / timed out, the orbit's
  apex marked), the projection of the 4-D basin on the same plane, and the step test (every tried step height
  with its outcome and the steps it took, the limits found by bisection).
- `fig_robustness_vs_radius` (study): basin fraction and the largest step down and up against r_VP, one line per
  speed.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.lines import Line2D

from ...study.robust_table import ROBUST_TABLE_FILE, read_robust_table
from ...study.storage import StudyData
from .style import RC, new_figure, note, save, styled, suptitle

OUTCOME_STYLE = {
    "returned": ("o", "#1B7837", "returned to the orbit"),
    "fell": ("x", "#B2182B", "fell"),
    "timeout": ("s", "#999999", "not back in time"),
}


def _scatter_trials(ax, trials: list[dict], centre: tuple[float, float] | None) -> None:
    for outcome, (marker, colour, label) in OUTCOME_STYLE.items():
        pts = [(t["theta_deg"], t["theta_dot_deg_s"]) for t in trials if t["outcome"] == outcome]
        if pts:
            x, y = np.array(pts).T
            ax.scatter(x, y, marker=marker, c=colour, s=18, lw=1.0, label=f"{label} ({len(pts)})")
    if centre is not None:
        ax.plot(*centre, marker="*", ms=12, color="k", ls="none", label="orbit apex")
    ax.set_xlabel("pitch at the kicked apex (deg)")
    ax.set_ylabel("pitch rate at the kicked apex (deg/s)")
    ax.legend(loc="upper right", fontsize=7, frameon=True, framealpha=0.8)


def fig_robust_condition(result: dict, out: Path) -> list[Path]:
    """The basin slice, the basin's projection and the step test of one condition (module docstring)."""
    with matplotlib.rc_context(RC):
        fig, axes = new_figure(1, 3, figsize=(12.0, 3.9))
        s = result["summary"]
        apex = result.get("orbit_apex")
        centre = None if apex is None else (apex["theta_deg"], apex["theta_dot_deg_s"])
        details = result.get("details", {})
        for ax, key, trials_key, title in (
            (axes[0], "basin_slice", "slice_trials", "(a) basin slice: pitch x pitch rate kicked"),
            (axes[1], "basin", "trials", "(b) basin: height, speed, pitch, rate kicked (projection)"),
        ):
            trials = details.get(trials_key) or []
            if not trials:
                note(ax, f"no {key.replace('_', ' ')} trials saved")
                continue
            _scatter_trials(ax, trials, centre)
            frac = s[key]["fraction"] if s.get(key) else math.nan
            ax.set_title(f"{title}\nreturned {frac:.0%} of {len(trials)}")
        ax = axes[2]
        drawn = False
        for direction, sign in (("down", -1.0), ("up", 1.0)):
            lim = details.get(f"step_{direction}")
            if not lim:
                continue
            for t in lim["tried"]:
                marker, colour, _ = OUTCOME_STYLE[t["outcome"]]
                ax.scatter(sign * t["dh_m"] * 100, t["steps"], marker=marker, c=colour, s=22)
            ax.axvline(sign * lim["largest_m"] * 100, color="k", lw=0.8, ls="--")
            drawn = True
        if drawn:
            down, up = s.get("step_down_max_m"), s.get("step_up_max_m")
            ax.set_title(
                "(c) ground step at the next touch-down\n"
                f"largest: {(down or 0) * 100:.1f} cm down, {(up or 0) * 100:.1f} cm up (dashed)"
            )
            ax.set_xlabel("step height Δh (cm; < 0 down)")
            ax.set_ylabel("apex-to-apex steps (to return, or to the fall)")
            ax.set_yscale("symlog", linthresh=10)
            ax.legend(
                handles=[
                    Line2D([], [], marker=m, color=c, ls="none", label=lab) for m, c, lab in OUTCOME_STYLE.values()
                ],
                loc="upper left",
                fontsize=7,
            )
        else:
            note(ax, "no step test saved")
        suptitle(
            fig,
            f"Robustness at {s['speed']:g} m/s, r_VP = {s['r_vp']:+g} m "
            f"(controller {s.get('controller_variant') or '-'}, max |Floquet multiplier| "
            f"{'-' if s.get('floquet_abs_max') is None else format(s['floquet_abs_max'], '.3f')})",
        )
        return save(fig, out, "robust")


def robustness_rows(study: StudyData) -> list[dict] | None:
    """The rows of the study's robustness.csv (`tslip study --robust`), or None when it has none."""
    path = study.root / ROBUST_TABLE_FILE
    return read_robust_table(path) if path.exists() else None


@styled
def fig_robustness_vs_radius(study: StudyData, out: Path) -> list[Path]:
    """Basin fraction and the largest step down and up against r_VP, one line per speed (study --robust)."""
    rows = robustness_rows(study) or []
    fig, axes = new_figure(1, 4, figsize=(14.0, 3.6))
    cols = (("basin_fraction", "(a) basin: share of kicks that return", "returned (–)", 1.0),
            ("step_down_max_m", "(b) largest step down", "Δh (cm)", 100.0),
            ("step_up_max_m", "(c) largest step up", "Δh (cm)", 100.0),
            ("controller_steps", "(d) controller: steps to reach the gait", "steps", 1.0))  # fmt: skip
    speeds = sorted({float(r["speed"]) for r in rows})
    cmap = matplotlib.colormaps["viridis"]
    for ax, (col, title, ylabel, scale) in zip(axes, cols, strict=True):
        for k, v in enumerate(speeds):
            pts = sorted(
                (float(r["r_vp"]), float(r[col]) * scale)
                for r in rows
                if float(r["speed"]) == v and isinstance(r.get(col), float) and math.isfinite(r[col])
            )
            if pts:
                x, y = np.array(pts).T
                ax.plot(x, y, "o-", ms=3, lw=1.2, color=cmap(k / max(len(speeds) - 1, 1)), label=f"{v:g} m/s")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(r"$r_\mathrm{VP}$ (m; < 0 below the CoM)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
    if speeds:
        axes[0].legend(loc="best", fontsize=7, ncols=2)
    suptitle(fig, "Fig. 11  Robustness of the VP gaits under their designed controller, against r_VP")
    return save(fig, out, "fig11_robustness_vs_radius")
