"""The figures drawn from the saved time series of single gaits (Figs. 3, 4, 6, 7, 9), at one speed.

Each reads the conditions' `steady_step.npz` (and the comparison gaits in `extras/`); a missing gait leaves its
panel empty with a note saying what is missing. Angles are counter-clockwise positive (backward pitch > 0).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ...analysis.metrics import estimate_vp, grf_parts, leg_geometry
from ...study.storage import SavedCondition, StudyData
from .data import stance_energy, stance_mask, stance_phase_pct, stride_from_touchdown, vp_target_hip_frame
from .style import (
    COLOR_ABOVE,
    COLOR_BELOW,
    COLOR_CCW,
    COLOR_CW,
    largest_radius,
    new_figure,
    note,
    radius_handles,
    save,
    styled,
    suptitle,
    vp_color,
)

FIG_SPEED = 5.0  # m/s: the speed of the single-speed figures (the grid speed nearest to it)
FIG_R_VP = 0.4  # m: |r_VP| of the above/below comparison figures (the grid radius nearest to it)


# --- Fig. 3 -----------------------------------------------------------------------------------------------------
@styled
def fig_damping_linear_vs_bilinear(study: StudyData, out: Path) -> list[Path]:
    """Fig. 3: leg compression, normalised leg-length velocity and damper force over stance, linear vs bilinear."""
    lin = study.extra("linear_")
    speed = lin.speed if lin is not None else study.nearest_speed(FIG_SPEED)
    bil = study.grid_condition(speed, 0.0) if speed is not None else None
    fig, axes = new_figure(1, 3, figsize=(10.0, 3.4))
    cases = [
        ("bilinear", bil, "#2B8CBE", "-", "s", "bilinear $F_{dp} = c\\,\\dot l\\,\\Delta l$ (Eq. 5)"),
        ("linear", lin, "#08306B", "--", "^", "linear $F_{dp} = c\\,\\dot l$"),
    ]
    drawn = []
    for name, cond, color, ls, marker, label in cases:
        if cond is None or not cond.ok:
            continue
        s = cond.series
        st = stance_mask(s)
        ph = stance_phase_pct(s)
        dl = cond.params.l0 - s["l"][st]
        ld = s["ldot"][st]
        fdp = s["f_damper"][st]
        unit = "N s/m$^2$" if name == "bilinear" else "N s/m"
        kw = dict(color=color, ls=ls, lw=1.6, label=f"{label}\nc = {cond.params.c:.4g} {unit}")
        axes[0].plot(ph, dl * 100.0, **kw)
        axes[1].plot(ph, ld / np.max(np.abs(ld)), **kw)
        # the force outside stance is zero: draw the jumps at TD and TO explicitly
        axes[2].plot(np.r_[ph[0], ph, ph[-1]], np.r_[0.0, fdp, 0.0], **kw)
        for ax, y in ((axes[1], ld / np.max(np.abs(ld))), (axes[2], fdp)):
            ax.plot([ph[0], ph[-1]], [y[0], y[-1]], marker, color=color, ms=5, ls="none")
        drawn.append(name)
    absent = {
        "bilinear": f"no grid condition at r_VP = 0 m, {speed:g} m/s",
        "linear": "no linear-damping gait in extras/linear_*",
    }
    missing = [c.why_not() if c is not None else absent[n] for n, c, *_ in cases if n not in drawn]
    if not drawn:
        for ax in axes:
            note(ax, "; ".join(missing))
    else:
        for ax in axes:
            ax.axhline(0.0, color="0.6", lw=0.6)
            ax.set_xlabel("stance time (%): TD = 0, TO = 100")
            ax.set_xlim(0, 100)
        axes[0].set_ylabel(r"leg compression $l_0 - l$ (cm)")
        axes[1].set_ylabel(r"leg velocity $\dot l\,/\,\max|\dot l|$ (–)")
        axes[2].set_ylabel("damper force along the leg (N)\n> 0: resists compression")
        axes[0].set_title("(a) leg compression (same length at TD)")
        axes[1].set_title("(b) leg-length velocity, normalised")
        axes[2].set_title("(c) damper force (jumps at TD/TO if linear)")
        axes[0].legend(loc="lower center", frameon=False, fontsize=7)
    suptitle(fig, f"Fig. 3  Linear vs bilinear leg damping at {speed:g} m/s, VP at the CoM, same duty factor", missing)
    return save(fig, out, "fig03_damping_linear_vs_bilinear")


# --- Fig. 4 -----------------------------------------------------------------------------------------------------
def _grf_pattern(ax, ax_mag, cond: SavedCondition, color, n_lines: int = 36) -> None:
    """GRF lines from the foot in the non-rotating hip frame, coloured by the trunk's rotation direction."""
    s, p = cond.series, cond.params
    st = stance_mask(s)
    g = grf_parts(s, p)
    hx, hy, *_ = leg_geometry(s, p)
    fx, fy = (s["foot_x"] - hx)[st], (s["foot_y"] - hy)[st]
    gx, gy, om = g["grf_x"][st], g["grf_y"][st], s["omega"][st]
    mag = np.hypot(gx, gy)
    vex, vey = estimate_vp(s, p, "hip")
    vtx, vty = vp_target_hip_frame(s, p)
    y_top = max(0.45, vey + 0.35 if math.isfinite(vey) else 0.45)
    idx = np.linspace(0, fx.size - 1, n_lines).round().astype(int)
    for i in idx:
        if mag[i] < 1e-3 * mag.max() or gy[i] <= 0:
            continue
        lam = (y_top - fy[i]) / (gy[i] / mag[i])
        ex, ey = fx[i] + lam * gx[i] / mag[i], y_top
        ax.plot([fx[i], ex], [fy[i], ey], color=COLOR_CW if om[i] < 0 else COLOR_CCW, lw=0.7, ls=(0, (2, 1)))
    com = np.mean(p.r_hc * -np.sin(s["theta"][st])), np.mean(p.r_hc * np.cos(s["theta"][st]))
    ax.plot(*com, "o", ms=7, mfc="white", mec="k", mew=1.0, zorder=5)
    ax.plot(0, 0, "s", ms=5, color="0.3", zorder=5)
    ax.plot(vtx, vty, "x", ms=8, mew=1.6, color="k", zorder=6)
    if math.isfinite(vex):
        ax.plot(vex, vey, "o", ms=8, mfc=color, mec="k", mew=1.4, zorder=7)
    ax.set_xlim(-0.65, 0.65)
    ax.set_ylim(-1.02, y_top)
    ax.set_aspect("equal")
    ax.set_xlabel("x from hip (m)")
    ax.set_ylabel("y from hip (m)")
    est = f"est. VP ({vex:+.2f}, {vey:+.2f}) m" if math.isfinite(vex) else "est. VP undefined"
    ax.text(0.02, 0.02, est, transform=ax.transAxes, fontsize=7)
    ph = stance_phase_pct(s)
    ax_mag.plot(ph, mag / (p.m * p.g), color=color, lw=1.5)
    ax_mag.set_xlim(0, 100)
    ax_mag.set_xlabel("stance (%)")
    ax_mag.set_ylabel("|GRF| (body weights)")


@styled
def fig_grf_patterns_vp(study: StudyData, out: Path) -> list[Path]:
    """Fig. 4: GRF patterns in the non-rotating hip frame with the estimated VP, VP+PID vs adapted VP."""
    fig = Figure(figsize=(7.2, 9.4), layout="constrained")
    gs = fig.add_gridspec(4, 2, height_ratios=[3.2, 1, 3.2, 1])
    rows = [("above", 1.0, COLOR_ABOVE), ("below", -1.0, COLOR_BELOW)]
    for k, (where, sign, color) in enumerate(rows):
        pid = study.extra(f"vp_pid_{where}_")
        if pid is not None:
            speed, r = pid.speed, pid.r_vp
        else:
            speed = study.nearest_speed(FIG_SPEED)
            r = study.nearest_radius(sign * FIG_R_VP)
        grid = study.grid_condition(speed, r) if speed is not None and r is not None else None
        for j, (name, cond) in enumerate((("VP+PID (Eq. 6), settled", pid), ("adapted VP, PID off (Eq. 7)", grid))):
            ax = fig.add_subplot(gs[2 * k, j])
            ax_mag = fig.add_subplot(gs[2 * k + 1, j])
            ax.set_title(f"{name}\nVP {where} CoM, $r_\\mathrm{{VP}}$ = {r:+.1f} m, {speed:g} m/s")
            if cond is None or not cond.ok:
                why = cond.why_not() if cond is not None else f"no vp_pid_{where}_* gait in extras/"
                note(ax, why)
                note(ax_mag, "no |GRF| either")
                continue
            _grf_pattern(ax, ax_mag, cond, color)
    handles = [
        Line2D([], [], color=COLOR_CW, ls=(0, (2, 1)), label="GRF, trunk rotating CW (forward)"),
        Line2D([], [], color=COLOR_CCW, ls=(0, (2, 1)), label="GRF, trunk rotating CCW (backward)"),
        Line2D([], [], marker="o", mfc="0.6", mec="k", mew=1.4, ls="none", label="estimated VP (least squares)"),
        Line2D([], [], marker="x", color="k", mew=1.6, ls="none", label="commanded VP (stance mean)"),
        Line2D([], [], marker="o", mfc="white", mec="k", ls="none", label="CoM"),
        Line2D([], [], marker="s", color="0.3", ls="none", label="hip"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, frameon=False)
    suptitle(fig, "Fig. 4  GRF patterns in the non-rotating hip frame")
    return save(fig, out, "fig04_grf_patterns_vp")


# --- Fig. 6 -----------------------------------------------------------------------------------------------------
@styled
def fig_grf_damping_hip_parts(study: StudyData, out: Path) -> list[Path]:
    """Fig. 6: GRF (x, y) with the damping part and with the hip part subtracted, VP at / above / below."""
    speed = study.nearest_speed(FIG_SPEED)
    radii = [study.nearest_radius(FIG_R_VP), 0.0, study.nearest_radius(-FIG_R_VP)]
    fig, axes = new_figure(2, 2, figsize=(8.0, 6.0), sharex=True)
    missing, drawn = [], []
    r_max = largest_radius(study)
    for r in dict.fromkeys(radii):
        cond = study.grid_condition(speed, r) if speed is not None and r is not None else None
        if cond is None or not cond.ok:
            missing.append(cond.why_not() if cond is not None else f"no condition at r_VP = {r:+g} m")
            continue
        drawn.append(r)
        s, p = cond.series, cond.params
        st = stance_mask(s)
        g = grf_parts(s, p)
        ph = stance_phase_pct(s)
        color = vp_color(r, r_max)
        for i, part in enumerate(("damper", "hip")):
            for j, axis in enumerate(("x", "y")):
                ax = axes[i, j]
                total = g[f"grf_{axis}"][st]
                ax.plot(ph, total, color=color, lw=1.7)
                ax.plot(ph, total - g[f"{part}_{axis}"][st], color=color, lw=1.4, ls="--", alpha=0.5)
    titles = [
        ["(a) GRF$_x$, damping part subtracted", "(b) GRF$_y$, damping part subtracted"],
        ["(c) GRF$_x$, hip-torque part subtracted", "(d) GRF$_y$, hip-torque part subtracted"],
    ]
    for i in range(2):
        for j in range(2):
            ax = axes[i, j]
            ax.set_title(titles[i][j])
            ax.axhline(0, color="0.6", lw=0.6)
            ax.axvline(50, color="0.6", lw=0.6, ls=":")
            ax.set_ylabel(f"GRF$_{'xy'[j]}$ (N)")
            if i == 1:
                ax.set_xlabel("stance time (%)")
            ax.set_xlim(0, 100)
    handles = radius_handles(drawn, r_max) + [
        Line2D([], [], color="0.3", lw=1.7, label="GRF"),
        Line2D([], [], color="0.3", lw=1.4, ls="--", alpha=0.5, label="GRF minus the part"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, frameon=False)
    suptitle(fig, f"Fig. 6  Damping and hip-torque parts of the GRF at {speed:g} m/s (dotted: 50 % of stance)", missing)
    return save(fig, out, "fig06_grf_damping_hip_parts")


# --- Fig. 7 -----------------------------------------------------------------------------------------------------
@styled
def fig_trunk_pitch_over_stride(study: StudyData, out: Path) -> list[Path]:
    """Fig. 7: trunk pitch over a stride (two steps, from touch-down) for every r_VP at one speed."""
    speed = study.nearest_speed(FIG_SPEED)
    fig, ax = new_figure(1, 1, figsize=(7.5, 4.0))
    r_max = largest_radius(study)
    missing, drawn, dfs = [], [], {}
    for r in study.radii:
        cond = study.grid_condition(speed, r)
        if cond is None or not cond.ok:
            missing.append(cond.why_not() if cond is not None else f"no condition at r_VP = {r:+g}")
            continue
        ph, th = stride_from_touchdown(cond.series)
        ax.plot(ph, np.degrees(th), color=vp_color(r, r_max), lw=1.6)
        dfs[r] = to = float(cond.record["metrics"]["duty_factor"]) * 100.0
        for a in (0.0, 50.0):
            ax.plot(a + to, np.interp(a + to, ph, np.degrees(th)), "|", color=vp_color(r, r_max), ms=8, mew=1.5)
        drawn.append(r)
    if not drawn:
        note(ax, "; ".join(missing) or "no conditions")
    else:
        # shade the stance of the VP at the CoM if it is there, else the mean stance of the drawn gaits
        df = dfs.get(0.0, float(np.mean(list(dfs.values()))))
        which = "$r_\\mathrm{VP}$ = 0" if 0.0 in dfs else "mean over $r_\\mathrm{VP}$"
        for a, label in ((0.0, "stance"), (50.0, "stance (next step)")):
            ax.axvspan(a, a + df, color="0.92", zorder=0)
            ax.text(a + df / 2, 1.0, label, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7)
        ax.set_xlim(0, 100)
        ax.set_xlabel("stride (%), from touch-down; a stride is two steps of the one-legged model")
        ax.set_ylabel("trunk pitch θ (deg)\n← forward · backward →")
        fig.legend(handles=radius_handles(drawn, r_max), loc="outside right center", frameon=False)
        ax.text(0.99, 0.02, f"| take-off; shaded: stance at {which}", transform=ax.transAxes, ha="right", fontsize=7)
    suptitle(fig, f"Fig. 7  Trunk pitch over the stride at {speed:g} m/s (counter-clockwise = backward > 0)", missing)
    return save(fig, out, "fig07_trunk_pitch_over_stride")


# --- Fig. 9 -----------------------------------------------------------------------------------------------------
@styled
def fig_hip_leg_energy_over_stance(study: StudyData, out: Path) -> list[Path]:
    """Fig. 9: cumulative leg and hip work over stance for every r_VP at one speed."""
    speed = study.nearest_speed(FIG_SPEED)
    fig, axes = new_figure(1, 2, figsize=(9.5, 4.0))
    r_max = largest_radius(study)
    drawn, missing, ms = [], [], []
    for r in study.radii:
        cond = study.grid_condition(speed, r)
        if cond is None or not cond.ok:
            missing.append(cond.why_not() if cond is not None else f"no condition at r_VP = {r:+g}")
            continue
        e = stance_energy(cond.series)
        color = vp_color(r, r_max)
        st = stance_mask(cond.series)
        ms.append(e["phase"][int(np.argmin(cond.series["l"][st]))])
        axes[0].plot(e["phase"], e["leg"], color=color, lw=1.5)
        axes[1].plot(e["phase"], e["hip"], color=color, lw=1.5)
        for ax, w in ((axes[0], e["leg"]), (axes[1], e["hip"])):
            ax.plot(e["phase"][-1], w[-1], "^", color=color, ms=6, mec="k", mew=0.5)
        i_ext = int(np.argmin(e["hip"])) if r < 0 and e["hip"].min() < 0 else int(np.argmax(e["hip"]))
        axes[1].plot(e["phase"][i_ext], e["hip"][i_ext], "o", color=color, ms=5, mec="k", mew=0.5)
        drawn.append(r)
    if not drawn:
        for ax in axes:
            note(ax, "; ".join(missing) or "no conditions")
    else:
        for ax in axes:
            ax.axhline(0, color="0.6", lw=0.6)
            ax.axvline(float(np.mean(ms)), color="0.5", lw=0.8, ls=":")
            ax.set_xlabel("stance time (%)")
            ax.set_xlim(0, 103)
        axes[0].set_ylabel("cumulative leg work (J)")
        axes[1].set_ylabel("cumulative hip work (J)")
        axes[0].set_title("(a) leg energy: spring + damper work on the body")
        axes[1].set_title("(b) hip energy: torque × hip joint rate")
        extra = [
            Line2D([], [], marker="^", color="0.4", ls="none", label="net over the step"),
            Line2D([], [], marker="o", color="0.4", ls="none", label="hip energy extremum"),
            Line2D([], [], color="0.5", ls=":", label="max leg compression (mid-stance)"),
        ]
        fig.legend(handles=radius_handles(drawn, r_max) + extra, loc="outside right center", frameon=False)
    suptitle(fig, f"Fig. 9  Leg and hip energy over stance at {speed:g} m/s", missing)
    return save(fig, out, "fig09_hip_leg_energy_over_stance")
