"""Per-step metrics of a recorded step, exactly as defined in docs/conventions.md, and the GRF decomposition.

All inputs are the series of one apex-to-apex step (`StepResult.series`). Works are integrated over the
physics-step samples, whose piece ends are the located events, by the fourth-order rule of
`tslip_mj.analysis.quadrature`.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.params import SimConfig, TSLIPParams
from ..core.sim import StepResult
from .quadrature import SampleQuadrature

METRIC_KEYS = (
    "duty_factor",
    "contact_time",
    "step_time",
    "trunk_mean_deg",
    "excursion_deg",
    "stance_omega_mean_deg_s",
    "max_flexion_phase_pct",
    "leg_work_pos",
    "leg_work_neg",
    "leg_work_net",
    "hip_work_pos",
    "hip_work_neg",
    "hip_work_net",
    "damper_work",
    "peak_hip_torque",
    "peak_leg_force",
    "max_compression",
    "max_ldot",
)
EXTRA_KEYS = (
    "theta_td_deg",
    "spring_force_peak",
    "damper_force_peak",
    "peak_grf_x",
    "min_grf_x",
    "peak_grf_y",
    "hip_work_vp",
    "hip_work_pid",
    "vp_est_hip_x",
    "vp_est_hip_y",
    "vp_est_com_x",
    "vp_est_com_y",
    "vp_est_r",
)

UNITS = {
    "duty_factor": "1",
    "contact_time": "s",
    "step_time": "s",
    "trunk_mean_deg": "deg",
    "excursion_deg": "deg",
    "stance_omega_mean_deg_s": "deg/s",
    "max_flexion_phase_pct": "%",
    "leg_work_pos": "J",
    "leg_work_neg": "J",
    "leg_work_net": "J",
    "hip_work_pos": "J",
    "hip_work_neg": "J",
    "hip_work_net": "J",
    "damper_work": "J",
    "peak_hip_torque": "N m",
    "peak_leg_force": "N",
    "max_compression": "m",
    "max_ldot": "m/s",
    "theta_td_deg": "deg",
    "spring_force_peak": "N",
    "damper_force_peak": "N",
    "peak_grf_x": "N",
    "min_grf_x": "N",
    "peak_grf_y": "N",
    "hip_work_vp": "J",
    "hip_work_pid": "J",
    "vp_est_hip_x": "m",
    "vp_est_hip_y": "m",
    "vp_est_com_x": "m",
    "vp_est_com_y": "m",
    "vp_est_r": "m",
    "trunk_theta_td_deg": "deg",
}
"""Unit of every metric (the study's table adds `trunk_theta_td_deg`, the trunk pitch at touch-down)."""


def leg_geometry(series: dict[str, np.ndarray], params: TSLIPParams) -> tuple[np.ndarray, ...]:
    """Hip position and the leg unit vector e (foot -> hip) and its normal e_perp, per sample."""
    th = series["theta"]
    hx = series["x"] + params.r_hc * np.sin(th)
    hy = series["y"] - params.r_hc * np.cos(th)
    ex = -np.sin(series["psi"])  # e = -(sin psi, -cos psi): the leg points from hip to foot along -e
    ey = np.cos(series["psi"])
    return hx, hy, ex, ey, -ey, ex


def ground_reaction_force(f_spring, f_damper, tau_hip, l, ex, ey):
    """GRF (x, y) in N of the massless leg: F_sp*e + F_dp*e + (tau_H/l)*e_perp, e = (ex, ey) foot -> hip and
    e_perp = (-ey, ex). Floats or arrays alike (the study's metrics and the environments share it)."""
    f_t = tau_hip / l
    return f_spring * ex + f_damper * ex + f_t * -ey, f_spring * ey + f_damper * ey + f_t * ex


def grf_parts(series: dict[str, np.ndarray], params: TSLIPParams) -> dict[str, np.ndarray]:
    """GRF (N) of the template, and its spring, damper and hip parts: F_sp*e, F_dp*e, (tau/l)*e_perp."""
    _, _, ex, ey, px, py = leg_geometry(series, params)
    st = series["stance"] > 0
    tau = np.where(st, series["tau_vp"] + series["tau_pid"], 0.0)
    f_sp, f_dp = series["f_spring"] * st, series["f_damper"] * st
    f_t = tau / series["l"]
    out = {
        "spring_x": f_sp * ex,
        "spring_y": f_sp * ey,
        "damper_x": f_dp * ex,
        "damper_y": f_dp * ey,
        "hip_x": f_t * px,
        "hip_y": f_t * py,
    }
    out["grf_x"], out["grf_y"] = ground_reaction_force(f_sp, f_dp, tau, series["l"], ex, ey)
    return out


def cumulative_work(power: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Running integral of a power series (J), 0 at the first sample, by the rule of the works
    (`tslip_mj.analysis.quadrature`)."""
    return SampleQuadrature(t).cumulative(power)


def powers(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Leg, damper and hip power on the body (W)."""
    st = series["stance"] > 0
    f_a = series["f_spring"] + series["f_damper"]
    tau = series["tau_vp"] + series["tau_pid"]
    rate = series["psi_dot"] - series["omega"]  # hip joint rate
    return {
        "leg": np.where(st, f_a * series["ldot"], 0.0),
        "damper": np.where(st, series["f_damper"] * series["ldot"], 0.0),
        "hip": np.where(st, tau * rate, 0.0),
        "hip_vp": np.where(st, series["tau_vp"] * rate, 0.0),
        "hip_pid": np.where(st, series["tau_pid"] * rate, 0.0),
    }


def mechanical_energy(series: dict[str, np.ndarray], params: TSLIPParams) -> np.ndarray:
    st = series["stance"] > 0
    p = params
    kin = 0.5 * p.m * (series["vx"] ** 2 + series["vy"] ** 2) + 0.5 * p.J * series["omega"] ** 2
    return kin + p.m * p.g * series["y"] + np.where(st, 0.5 * p.k * (p.l0 - series["l"]) ** 2, 0.0)


def estimate_vp(series: dict[str, np.ndarray], params: TSLIPParams, frame: str) -> tuple[float, float]:
    """Least-squares intersection of the stance GRF lines, weighted by |GRF|, relative to the hip or CoM.

    The lines are expressed in a non-rotating frame at the hip (frame='hip') or at the CoM (frame='com'),
    as in the paper's Fig. 4. Returns (x, y) in m, or NaNs if the lines do not determine a point.
    """
    st = series["stance"] > 0
    g = grf_parts(series, params)
    hx, hy, *_ = leg_geometry(series, params)
    ox, oy = (hx, hy) if frame == "hip" else (series["x"], series["y"])
    gx, gy = g["grf_x"][st], g["grf_y"][st]
    mag = np.hypot(gx, gy)
    keep = mag > 1e-3 * (mag.max() if mag.size else 0.0)
    if keep.sum() < 2:
        return math.nan, math.nan
    dx, dy = gx[keep] / mag[keep], gy[keep] / mag[keep]
    px = (series["foot_x"] - ox)[st][keep]
    py = (series["foot_y"] - oy)[st][keep]
    w = mag[keep]
    # sum w (I - d d^T) P = sum w (I - d d^T) p
    a11 = np.sum(w * (1 - dx * dx))
    a12 = np.sum(w * (-dx * dy))
    a22 = np.sum(w * (1 - dy * dy))
    b1 = np.sum(w * ((1 - dx * dx) * px - dx * dy * py))
    b2 = np.sum(w * (-dx * dy * px + (1 - dy * dy) * py))
    det = a11 * a22 - a12 * a12
    if abs(det) < 1e-12 * (a11 * a22 + 1e-300):
        return math.nan, math.nan
    return float((a22 * b1 - a12 * b2) / det), float((a11 * b2 - a12 * b1) / det)


_VP_KEYS = ("vp_est_hip_x", "vp_est_hip_y", "vp_est_com_x", "vp_est_com_y", "vp_est_r")
_GRF_KEYS = ("peak_grf_x", "min_grf_x", "peak_grf_y")


def step_metrics(
    step: StepResult, params: TSLIPParams, config: SimConfig | None = None, keys: tuple[str, ...] | None = None
) -> dict[str, float]:
    """The per-step metrics of a recorded, completed apex-to-apex step (SI units, angles as named).

    `keys` limits the result to those metrics (all of METRIC_KEYS and EXTRA_KEYS by default); the GRF peaks and
    the VP estimates, the dearest, are computed only when asked for. The works integrate the stance samples only
    (every power is zero in flight), from the touch-down sample of stance to the take-off one.
    """
    s = step.series
    if s is None or not step.ok:
        raise ValueError("step_metrics needs a completed step recorded with record=True")
    wanted = set(METRIC_KEYS + EXTRA_KEYS if keys is None else keys)
    t = s["t"]
    st = s["stance"] > 0
    idx = np.flatnonzero(st)
    i0, i1 = int(idx[0]), int(idx[-1])
    stance = slice(i0, i1 + 1)  # contiguous: the stance samples, both ends at the located events
    t_c = step.t_to - step.t_td
    T = step.t_end
    th = s["theta"]
    pw = powers(s)
    quad = SampleQuadrature(t[stance])
    leg = quad.parts(pw["leg"][stance])
    hip = quad.parts(pw["hip"][stance])
    i_min = int(np.argmin(th))
    f_a = s["f_spring"] + s["f_damper"]
    m = {
        "duty_factor": t_c / (2.0 * T),
        "contact_time": t_c,
        "step_time": T,
        "trunk_mean_deg": math.degrees(step.mean_theta),
        "excursion_deg": math.degrees(float(th.max() - th.min())),
        "stance_omega_mean_deg_s": math.degrees(float(th[i1] - th[i0]) / t_c),
        "max_flexion_phase_pct": ((t[i_min] - step.t_td) % T) / (2.0 * T) * 100.0,
        "leg_work_pos": leg[0],
        "leg_work_neg": leg[1],
        "leg_work_net": leg[2],
        "hip_work_pos": hip[0],
        "hip_work_neg": hip[1],
        "hip_work_net": hip[2],
        "peak_hip_torque": float(np.max(np.abs(s["tau_vp"] + s["tau_pid"])[st])),
        "peak_leg_force": float(np.max(f_a[st])),
        "max_compression": float(np.max(params.l0 - s["l"][st])),
        "max_ldot": float(np.max(np.abs(s["ldot"][st]))),
        "theta_td_deg": math.degrees(step.theta_td),
        "spring_force_peak": float(np.max(s["f_spring"][st])),
        "damper_force_peak": float(np.max(np.abs(s["f_damper"][st]))),
    }
    if "damper_work" in wanted:
        m["damper_work"] = quad.parts(pw["damper"][stance])[2]
    if "hip_work_vp" in wanted or "hip_work_pid" in wanted:
        m["hip_work_vp"] = quad.parts(pw["hip_vp"][stance])[2]
        m["hip_work_pid"] = quad.parts(pw["hip_pid"][stance])[2]
    if wanted & set(_GRF_KEYS):
        g = grf_parts(s, params)
        m |= {
            "peak_grf_x": float(np.max(g["grf_x"][st])),
            "min_grf_x": float(np.min(g["grf_x"][st])),
            "peak_grf_y": float(np.max(g["grf_y"][st])),
        }
    if wanted & set(_VP_KEYS):
        hvx, hvy = estimate_vp(s, params, "hip")
        cvx, cvy = estimate_vp(s, params, "com")
        m |= {
            "vp_est_hip_x": hvx,
            "vp_est_hip_y": hvy,
            "vp_est_com_x": cvx,
            "vp_est_com_y": cvy,
            "vp_est_r": math.copysign(math.hypot(cvx, cvy), cvy) if math.isfinite(cvx) else math.nan,
        }
    return {k: m[k] for k in (METRIC_KEYS + EXTRA_KEYS) if k in wanted}
