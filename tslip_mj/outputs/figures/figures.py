"""The paper's figures (Figs. 3-10) redrawn from a study folder's saved data alone, no simulation.

`make_figures(root)` reads `root/results.csv`, the condition folders (`result.json`, `steady_step.npz`) and the
comparison gaits in `root/extras/`, and writes one PNG and one PDF per figure into `root/figures/`. Every figure
is one function named after what it shows. A missing input (no extras, a condition without a gait) leaves its
panel empty with a note saying what is missing; it never stops the other figures.

Colours follow the paper: VP above the CoM blue, below red, at the CoM black; darker = larger |r_VP|.
Angles are counter-clockwise positive (backward pitch > 0), as everywhere in the package.
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ...analysis.damping import duty_factor_band
from ...analysis.metrics import cumulative_work, estimate_vp, grf_parts, leg_geometry, powers
from ...core.params import TSLIPParams
from ...study.storage import SavedCondition, StudyData

FIGURES_DIR = "figures"
FIG_SPEED = 5.0  # m/s: the speed of the single-speed figures (the grid speed nearest to it)
FIG_R_VP = 0.4  # m: |r_VP| of the above/below comparison figures (the grid radius nearest to it)

COLOR_ABOVE = "#2166AC"  # the paper's VP_A blue (0.129, 0.400, 0.675)
COLOR_BELOW = "#B2182B"  # the paper's VP_B rose (0.698, 0.094, 0.169)
COLOR_COM = "#252525"
COLOR_CW = (0.5020, 0.8196, 0.8510)  # the paper's clockwise (forward) trunk rotation
COLOR_CCW = (0.9922, 0.6314, 0.4392)  # the paper's counter-clockwise (backward) trunk rotation
_ABOVE_MAP = LinearSegmentedColormap.from_list("vp_above", ["#92C5DE", COLOR_ABOVE, "#053061"])
_BELOW_MAP = LinearSegmentedColormap.from_list("vp_below", ["#F4A582", COLOR_BELOW, "#67001F"])

# The figures' style, applied inside each figure function only (the global rcParams are left alone).
RC = {
    "font.size": 9,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.alpha": 0.25,
    "pdf.fonttype": 42,
}


def _close(a, b, tol: float = 1e-9) -> bool:
    return a is not None and b is not None and abs(float(a) - float(b)) < tol


def stance_mask(series: dict[str, np.ndarray]) -> np.ndarray:
    return np.asarray(series["stance"]) > 0


def stance_phase_pct(series: dict[str, np.ndarray]) -> np.ndarray:
    """Time of each stance sample in % of stance (0 = touch-down, 100 = take-off)."""
    st = stance_mask(series)
    t_td, t_to = float(series["t_td"]), float(series["t_to"])
    return (series["t"][st] - t_td) / (t_to - t_td) * 100.0


def stride_from_touchdown(series: dict[str, np.ndarray], n_steps: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Trunk pitch (rad) over `n_steps` repeats of the periodic apex-to-apex step, from touch-down.

    Returns (phase in % of the stride of two steps, theta). The one-legged template's step repeats, so the
    stride of a biped is two copies of it.
    """
    t, th = np.asarray(series["t"]), np.asarray(series["theta"])
    T, t_td = float(series["t_end"]), float(series["t_td"])
    i_td = int(np.flatnonzero(stance_mask(series))[0])
    tau = np.concatenate([t[i_td:] - t_td, t[1 : i_td + 1] + T - t_td])
    one = np.concatenate([th[i_td:], th[1 : i_td + 1]])
    taus = np.concatenate([tau + k * T for k in range(n_steps)])
    ths = np.tile(one, n_steps)
    return taus / (2.0 * T) * 100.0, ths


def stance_energy(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Cumulative leg and hip work over stance (J) against % of stance, from touch-down."""
    st = stance_mask(series)
    pw = powers(series)
    t = series["t"][st]
    return {
        "phase": stance_phase_pct(series),
        "leg": cumulative_work(pw["leg"][st], t),
        "hip": cumulative_work(pw["hip"][st], t),
        "damper": cumulative_work(pw["damper"][st], t),
    }


def vp_target_hip_frame(series: dict[str, np.ndarray], params: TSLIPParams) -> tuple[float, float]:
    """Mean position (m) of the commanded VP over stance in the non-rotating hip frame."""
    st = stance_mask(series)
    th = series["theta"][st]
    r, th_vp = float(series["r_vp"]), float(series["theta_vp"])
    phi = th + th_vp if r > 0 else np.full_like(th, th_vp)
    vx = params.r_hc * -np.sin(th) + r * -np.sin(phi)
    vy = params.r_hc * np.cos(th) + r * np.cos(phi)
    return float(np.mean(vx)), float(np.mean(vy))


# --- drawing helpers -------------------------------------------------------------------------------------------
def vp_color(r_vp: float, r_max: float = 0.6) -> tuple[float, float, float, float] | str:
    """The paper's colour logic: blue above, red below, black at the CoM; darker for larger |r_VP|."""
    if abs(r_vp) < 1e-9:
        return COLOR_COM
    f = min(abs(r_vp) / max(r_max, 1e-9), 1.0)
    x = float(np.clip((f - 1.0 / 3.0) / (2.0 / 3.0), 0.0, 1.0))
    return (_ABOVE_MAP if r_vp > 0 else _BELOW_MAP)(x)


def vp_label(r_vp: float) -> str:
    where = "at CoM" if abs(r_vp) < 1e-9 else ("above" if r_vp > 0 else "below")
    return rf"$r_\mathrm{{VP}}$ = {r_vp:+.1f} m ({where})"


def _note(ax, text: str) -> None:
    """An empty panel that says what is missing."""
    body = "\n".join(textwrap.fill(part, 44) for part in text.split("; "))
    ax.text(
        0.5, 0.5, "not drawn:\n" + body, ha="center", va="center", transform=ax.transAxes, fontsize=7.5, color="0.35"
    )
    ax.set_xticks([])
    ax.set_yticks([])
    ax.grid(False)
    for side in ax.spines.values():
        side.set_color("0.85")


def _figure(nrows: int, ncols: int, figsize: tuple[float, float], **kw):
    """A new figure (not registered with pyplot: nothing global) and its axes."""
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, **kw)


def _styled(draw: Callable[[StudyData, Path], list[Path]]) -> Callable[[StudyData, Path], list[Path]]:
    """Run a figure function with the figures' rcParams in force (and restored afterwards)."""

    @functools.wraps(draw)
    def run(study: StudyData, out: Path) -> list[Path]:
        with matplotlib.rc_context(RC):
            return draw(study, out)

    return run


def _save(fig, out: Path, name: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.png", out / f"{name}.pdf"]
    fig.savefig(paths[0], dpi=150)
    fig.savefig(paths[1])
    return paths


def _radius_handles(radii: list[float], r_max: float) -> list[Line2D]:
    return [Line2D([], [], color=vp_color(r, r_max), lw=1.8, label=vp_label(r)) for r in sorted(radii, reverse=True)]


def _rmax(study: StudyData) -> float:
    return max((abs(r) for r in study.radii), default=0.6) or 0.6


def _suptitle(fig, text: str, missing: list[str] = ()) -> None:
    """The figure's title; inputs that were missing are listed under it, so a gap is never silent."""
    if missing:
        text += "\n" + textwrap.fill("not drawn: " + "; ".join(missing), 150)
    fig.suptitle(text, fontsize=10)


# --- Fig. 3 -----------------------------------------------------------------------------------------------------
@_styled
def fig_damping_linear_vs_bilinear(study: StudyData, out: Path) -> list[Path]:
    """Fig. 3: leg compression, normalised leg-length velocity and damper force over stance, linear vs bilinear."""
    lin = study.extra("linear_")
    speed = lin.speed if lin is not None else study.nearest_speed(FIG_SPEED)
    bil = study.grid_condition(speed, 0.0) if speed is not None else None
    fig, axes = _figure(1, 3, figsize=(10.0, 3.4))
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
            _note(ax, "; ".join(missing))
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
    _suptitle(fig, f"Fig. 3  Linear vs bilinear leg damping at {speed:g} m/s, VP at the CoM, same duty factor", missing)
    return _save(fig, out, "fig03_damping_linear_vs_bilinear")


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


@_styled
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
                _note(ax, why)
                _note(ax_mag, "no |GRF| either")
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
    _suptitle(fig, "Fig. 4  GRF patterns in the non-rotating hip frame")
    return _save(fig, out, "fig04_grf_patterns_vp")


# --- Fig. 5 -----------------------------------------------------------------------------------------------------
@_styled
def fig_duty_factor_vs_speed(study: StudyData, out: Path) -> list[Path]:
    """Fig. 5: duty factor over the human band, touch-down angle (two readings) and damping vs speed."""

    band = duty_factor_band()
    fig, axes = _figure(1, 3, figsize=(10.8, 3.6))
    r_max = _rmax(study)
    sp = np.array(study.speeds)
    lo, hi = (sp.min() - 0.5, sp.max() + 0.5) if sp.size else (3.5, 10.5)
    keep = (band.speed >= lo - 1) & (band.speed <= hi + 1)
    ax = axes[0]
    ax.fill_between(band.speed[keep], band.low[keep], band.high[keep], color="0.85", label="human band (data file)")
    ax.plot(band.speed[keep], band.mid[keep], color="0.5", ls="--", lw=1, label="human mid line (tuning target)")
    for r in study.radii:
        v, df = _series_vs_speed(study, r, "duty_factor")
        ax.plot(v, df, "o-", color=vp_color(r, r_max), ms=3, lw=1.3)
    ax.set_xlim(lo, hi)
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("duty factor per stride, $t_c / (2 T_{step})$ (–)")
    ax.set_title("(a) duty factor")
    ax.legend(loc="lower left", frameon=False)
    ax = axes[1]
    for r in study.radii:
        v, th = _series_vs_speed(study, r, "theta_td_deg")
        v2, trunk = _series_vs_speed(study, r, "trunk_theta_td_deg")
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
    v, c = _series_vs_speed(study, 0.0, "c") if 0.0 in study.radii else (np.array([]), np.array([]))
    if v.size == 0:
        v, c = _c_per_speed(study)
    if v.size:
        ax.plot(v, c, "o-", color=COLOR_COM, ms=4)
        ax.set_title("(c) damping (same c for every $r_\\mathrm{VP}$)")
        ax.text(
            0.97, 0.95, f"c({v[0]:g}) / c({v[-1]:g}) = {c[0] / c[-1]:.2f}", transform=ax.transAxes, ha="right", va="top"
        )
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel(r"bilinear damping c (N s/m$^2$)" if _damping(study) == "bilinear" else "damping c (N s/m)")
        ax.set_xlim(lo, hi)
    else:
        _note(ax, "no tuned damping in the table")
    fig.legend(handles=_radius_handles(study.radii, r_max), loc="outside right center", frameon=False)
    _suptitle(fig, "Fig. 5  Duty factor, touch-down angle and damping against speed")
    return _save(fig, out, "fig05_duty_factor_vs_speed")


def _damping(study: StudyData) -> str:
    return next((str(r["damping"]) for r in study.rows if r.get("damping")), "bilinear")


def _series_vs_speed(study: StudyData, r: float, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(speeds, values) of one column at one r_VP, over the conditions that have a gait and a value."""
    pts = [
        (float(row["speed"]), float(row[key]))
        for row in study.rows
        if _close(row.get("r_vp"), r) and row.get("status") == "ok" and isinstance(row.get(key), float)
    ]
    pts.sort()
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def _c_per_speed(study: StudyData) -> tuple[np.ndarray, np.ndarray]:
    by = {}
    for row in study.rows:
        if isinstance(row.get("c"), float):
            by[float(row["speed"])] = float(row["c"])
    v = np.array(sorted(by))
    return v, np.array([by[x] for x in v])


# --- Fig. 6 -----------------------------------------------------------------------------------------------------
@_styled
def fig_grf_damping_hip_parts(study: StudyData, out: Path) -> list[Path]:
    """Fig. 6: GRF (x, y) with the damping part and with the hip part subtracted, VP at / above / below."""
    speed = study.nearest_speed(FIG_SPEED)
    radii = [study.nearest_radius(FIG_R_VP), 0.0, study.nearest_radius(-FIG_R_VP)]
    fig, axes = _figure(2, 2, figsize=(8.0, 6.0), sharex=True)
    missing, drawn = [], []
    r_max = _rmax(study)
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
    handles = _radius_handles(drawn, r_max) + [
        Line2D([], [], color="0.3", lw=1.7, label="GRF"),
        Line2D([], [], color="0.3", lw=1.4, ls="--", alpha=0.5, label="GRF minus the part"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, frameon=False)
    _suptitle(
        fig, f"Fig. 6  Damping and hip-torque parts of the GRF at {speed:g} m/s (dotted: 50 % of stance)", missing
    )
    return _save(fig, out, "fig06_grf_damping_hip_parts")


# --- Fig. 7 -----------------------------------------------------------------------------------------------------
@_styled
def fig_trunk_pitch_over_stride(study: StudyData, out: Path) -> list[Path]:
    """Fig. 7: trunk pitch over a stride (two steps, from touch-down) for every r_VP at one speed."""
    speed = study.nearest_speed(FIG_SPEED)
    fig, ax = _figure(1, 1, figsize=(7.5, 4.0))
    r_max = _rmax(study)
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
        _note(ax, "; ".join(missing) or "no conditions")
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
        fig.legend(handles=_radius_handles(drawn, r_max), loc="outside right center", frameon=False)
        ax.text(0.99, 0.02, f"| take-off; shaded: stance at {which}", transform=ax.transAxes, ha="right", fontsize=7)
    _suptitle(fig, f"Fig. 7  Trunk pitch over the stride at {speed:g} m/s (counter-clockwise = backward > 0)", missing)
    return _save(fig, out, "fig07_trunk_pitch_over_stride")


# --- Fig. 8 -----------------------------------------------------------------------------------------------------
@_styled
def fig_excursion_and_rate_vs_speed(study: StudyData, out: Path) -> list[Path]:
    """Fig. 8: trunk excursion, mean stance angular velocity and net stance pitch change vs speed, every r_VP."""
    fig, axes = _figure(1, 3, figsize=(11.5, 3.7))
    r_max = _rmax(study)
    for r in study.radii:
        color = vp_color(r, r_max)
        v, exc = _series_vs_speed(study, r, "excursion_deg")
        axes[0].plot(v, exc, "o-", color=color, ms=3, lw=1.4)
        v, om = _series_vs_speed(study, r, "stance_omega_mean_deg_s")
        axes[1].plot(v, om, "o-", color=color, ms=3, lw=1.4)
        v2, tc = _series_vs_speed(study, r, "contact_time")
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
    fig.legend(handles=_radius_handles(study.radii, r_max), loc="outside right center", frameon=False)
    _suptitle(fig, "Fig. 8  Trunk excursion and angular velocity against speed (★ the paper's reported maxima)")
    return _save(fig, out, "fig08_excursion_and_rate_vs_speed")


# --- Fig. 9 -----------------------------------------------------------------------------------------------------
@_styled
def fig_hip_leg_energy_over_stance(study: StudyData, out: Path) -> list[Path]:
    """Fig. 9: cumulative leg and hip work over stance for every r_VP at one speed."""
    speed = study.nearest_speed(FIG_SPEED)
    fig, axes = _figure(1, 2, figsize=(9.5, 4.0))
    r_max = _rmax(study)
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
            _note(ax, "; ".join(missing) or "no conditions")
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
        fig.legend(handles=_radius_handles(drawn, r_max) + extra, loc="outside right center", frameon=False)
    _suptitle(fig, f"Fig. 9  Leg and hip energy over stance at {speed:g} m/s", missing)
    return _save(fig, out, "fig09_hip_leg_energy_over_stance")


# --- Fig. 10 ----------------------------------------------------------------------------------------------------
@_styled
def fig_work_per_condition(study: StudyData, out: Path) -> list[Path]:
    """Fig. 10: positive, negative and net leg and hip work per step for every condition."""
    fig, axes = _figure(2, 3, figsize=(10.0, 5.6), sharex=True)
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
                    if _close(row.get("speed"), v) and isinstance(row.get(f"{joint}_work_{kind}"), float)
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
    _suptitle(fig, "Fig. 10  Work of the leg and of the hip per step (red band: VP below, blue band: VP above)")
    return _save(fig, out, "fig10_work_per_condition")


FIGURES: tuple[Callable[[StudyData, Path], list[Path]], ...] = (
    fig_damping_linear_vs_bilinear,
    fig_grf_patterns_vp,
    fig_duty_factor_vs_speed,
    fig_grf_damping_hip_parts,
    fig_trunk_pitch_over_stride,
    fig_excursion_and_rate_vs_speed,
    fig_hip_leg_energy_over_stance,
    fig_work_per_condition,
)


def make_figures(root: Path) -> list[Path]:
    """Every figure of the study in `root`, as PNG and PDF in root/figures/; returns the written paths."""
    study = StudyData(root)
    out = study.root / FIGURES_DIR
    paths: list[Path] = []
    for fig in FIGURES:
        paths += fig(study, out)
    return paths
