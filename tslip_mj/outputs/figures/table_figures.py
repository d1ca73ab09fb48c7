"""The figures drawn from the study's table over the whole grid (Figs. 5, 8, 10): one curve per r_VP or speed."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.lines import Line2D

from ...analysis.damping import duty_factor_band
from ...study.storage import StudyData
from .data import column_vs_speed, damping_law, damping_per_speed, same
from .style import (
    COLOR_ABOVE,
    COLOR_BELOW,
    COLOR_COM,
    largest_radius,
    new_figure,
    note,
    radius_handles,
    save,
    styled,
    suptitle,
    vp_color,
)


# --- Fig. 5 -----------------------------------------------------------------------------------------------------
@styled
def fig_duty_factor_vs_speed(study: StudyData, out: Path) -> list[Path]:
    """Fig. 5: duty factor over the human band, touch-down angle (two readings) and damping vs speed."""

    band = duty_factor_band()
    fig, axes = new_figure(1, 3, figsize=(10.8, 3.6))
    r_max = largest_radius(study)
    sp = np.array(study.speeds)
    lo, hi = (sp.min() - 0.5, sp.max() + 0.5) if sp.size else (3.5, 10.5)
    keep = (band.speed >= lo - 1) & (band.speed <= hi + 1)
    ax = axes[0]
    ax.fill_between(band.speed[keep], band.low[keep], band.high[keep], color="0.85", label="human band (data file)")
    ax.plot(band.speed[keep], band.mid[keep], color="0.5", ls="--", lw=1, label="human mid line (tuning target)")
    for r in study.radii:
        v, df = column_vs_speed(study, r, "duty_factor")
        ax.plot(v, df, "o-", color=vp_color(r, r_max), ms=3, lw=1.3)
    ax.set_xlim(lo, hi)
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("duty factor per stride, $t_c / (2 T_{step})$ (–)")
    ax.set_title("(a) duty factor")
    ax.legend(loc="lower left", frameon=False)
    ax = axes[1]
    for r in study.radii:
        v, th = column_vs_speed(study, r, "theta_td_deg")
        v2, trunk = column_vs_speed(study, r, "trunk_theta_td_deg")
        ax.plot(v, th, "o-", color=vp_color(r, r_max), ms=3, lw=1.3)
        if v2.size and v2.size == v.size:
            ax.plot(v, th - trunk, "s--", color=vp_color(r, r_max), ms=2.5, lw=1.0)
    ax.plot([4, 10], [78, 71], color="k", lw=2.2, alpha=0.35, label="paper, Table I: 78° → 71°")
    ax.set_xlim(lo, hi)
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("leg angle at touch-down (deg)")
    ax.set_title("(b) touch-down angle")
    y0, y1 = ax.get_ylim()
    ax.set_ylim(y0 - 0.3 * (y1 - y0), y1)  # room for the legend below the curves
    ax.legend(
        handles=[
            Line2D([], [], color="0.3", marker="o", ms=3, label=r"from the ground, $\theta_L$"),
            Line2D([], [], color="0.3", ls="--", marker="s", ms=2.5, label=r"$\theta_L - \theta_{trunk}$ at TD"),
            Line2D([], [], color="k", lw=2.2, alpha=0.35, label="paper (Table I): 78° → 71°"),
        ],
        loc="lower left",
        frameon=False,
    )
    ax = axes[2]
    v, c = column_vs_speed(study, 0.0, "c") if 0.0 in study.radii else (np.array([]), np.array([]))
    if v.size == 0:
        v, c = damping_per_speed(study)
    if v.size:
        ax.plot(v, c, "o-", color=COLOR_COM, ms=4)
        ax.set_title("(c) damping (same c for every $r_\\mathrm{VP}$)")
        ax.text(
            0.97, 0.95, f"c({v[0]:g}) / c({v[-1]:g}) = {c[0] / c[-1]:.2f}", transform=ax.transAxes, ha="right", va="top"
        )
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel(r"bilinear damping c (N s/m$^2$)" if damping_law(study) == "bilinear" else "damping c (N s/m)")
        ax.set_xlim(lo, hi)
    else:
        note(ax, "no tuned damping in the table")
    fig.legend(handles=radius_handles(study.radii, r_max), loc="outside right center", frameon=False)
    suptitle(fig, "Fig. 5  Duty factor, touch-down angle and damping against speed")
    return save(fig, out, "fig05_duty_factor_vs_speed")


# --- Fig. 8 -----------------------------------------------------------------------------------------------------
@styled
def fig_excursion_and_rate_vs_speed(study: StudyData, out: Path) -> list[Path]:
    """Fig. 8: trunk excursion, mean stance angular velocity and net stance pitch change vs speed, every r_VP."""
    fig, axes = new_figure(1, 3, figsize=(11.5, 3.7))
    r_max = largest_radius(study)
    for r in study.radii:
        color = vp_color(r, r_max)
        v, exc = column_vs_speed(study, r, "excursion_deg")
        axes[0].plot(v, exc, "o-", color=color, ms=3, lw=1.4)
        v, om = column_vs_speed(study, r, "stance_omega_mean_deg_s")
        axes[1].plot(v, om, "o-", color=color, ms=3, lw=1.4)
        v2, tc = column_vs_speed(study, r, "contact_time")
        if v2.size == v.size:
            axes[2].plot(v, om * tc, "o-", color=color, ms=3, lw=1.4)
    paper = [
        (0, 5.0, COLOR_ABOVE, "paper max, above: 5°"),
        (0, 14.0, COLOR_BELOW, "paper max, below: 14°"),
        (1, 38.0, COLOR_ABOVE, "paper max, above: 38°/s"),
        (1, -85.0, COLOR_BELOW, "paper max, below: −85°/s"),
    ]
    for i, y, color, label in paper:
        axes[i].plot(10.0, y, "*", ms=11, mfc=color, mec="k", mew=0.6, ls="none", label=label, zorder=5)
    axes[0].set_ylabel("trunk excursion (deg)\nmax θ − min θ over the step")
    axes[1].set_ylabel("mean trunk angular velocity\nin stance (deg/s), > 0 backward")
    axes[2].set_ylabel("net pitch change over stance (deg)")
    axes[0].set_title("(a) angular excursion")
    axes[1].set_title("(b) mean stance angular velocity")
    axes[2].set_title(r"(c) rate × contact time, $\bar\omega_{stance}\, t_c$")
    for ax in axes:
        ax.set_xlabel("speed (m/s)")
        ax.axhline(0, color="0.6", lw=0.6)
    axes[0].legend(loc="upper left", frameon=False, fontsize=7)
    axes[1].legend(loc="lower left", frameon=False, fontsize=7)
    fig.legend(handles=radius_handles(study.radii, r_max), loc="outside right center", frameon=False)
    suptitle(fig, "Fig. 8  Trunk excursion and angular velocity against speed (★ the paper's reported maxima)")
    return save(fig, out, "fig08_excursion_and_rate_vs_speed")


# --- Fig. 10 ----------------------------------------------------------------------------------------------------
@styled
def fig_work_per_condition(study: StudyData, out: Path) -> list[Path]:
    """Fig. 10: positive, negative and net leg and hip work per step for every condition."""
    fig, axes = new_figure(2, 3, figsize=(10.0, 5.6), sharex=True)
    speeds = study.speeds
    cmap = matplotlib.colormaps["Greys"]
    handles = []
    for k, v in enumerate(speeds):
        color = cmap(0.35 + 0.65 * k / max(len(speeds) - 1, 1))
        for i, joint in enumerate(("leg", "hip")):
            for j, kind in enumerate(("pos", "neg", "net")):
                pts = sorted(
                    (float(row["r_vp"]), float(row[f"{joint}_work_{kind}"]))
                    for row in study.rows
                    if same(row.get("speed"), v) and isinstance(row.get(f"{joint}_work_{kind}"), float)
                )
                if pts:
                    axes[i, j].plot(*zip(*pts, strict=True), "o-", color=color, ms=3, lw=1.2)
        handles.append(Line2D([], [], color=color, marker="o", ms=3, label=f"{v:g} m/s"))
    names = {"pos": "positive", "neg": "negative", "net": "net"}
    r_lo = min(study.radii, default=-0.6) - 0.1
    r_hi = max(study.radii, default=0.6) + 0.1
    for i, joint in enumerate(("leg", "hip")):
        for j, kind in enumerate(("pos", "neg", "net")):
            ax = axes[i, j]
            ax.axvspan(r_lo, 0, color=COLOR_BELOW, alpha=0.07, zorder=0)
            ax.axvspan(0, r_hi, color=COLOR_ABOVE, alpha=0.07, zorder=0)
            ax.set_xlim(r_lo, r_hi)
            ax.axhline(0, color="0.6", lw=0.6)
            ax.set_title(f"({'abcdef'[3 * i + j]}) {names[kind]} {joint} work")
            ax.set_ylabel(f"{joint} work per step (J)")
            if i == 1:
                ax.set_xlabel(r"$r_\mathrm{VP}$ (m)   ← below CoM · above CoM →")
    fig.legend(handles=handles, loc="outside right center", frameon=False, title="speed")
    suptitle(fig, "Fig. 10  Work of the leg and of the hip per step (red band: VP below, blue band: VP above)")
    return save(fig, out, "fig10_work_per_condition")
