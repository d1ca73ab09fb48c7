"""Per-step metrics of a recorded step, exactly as defined in docs/conventions.md, and the GRF decomposition.

All inputs are the series of one apex-to-apex step (`StepResult.series`). Works are integrated over the
physics-step samples, whose piece ends are the located events, by the fourth-order rule of
`tslip_mj.analysis.quadrature`; the leg's spring contributes its energy change. Peaks and extremes (and the time
of min theta) are located between the samples on cubics of the same pieces (`tslip_mj.analysis.extrema`), not
taken as the largest sample: at the default 2 ms step a sample misses a peak by up to 2e-3 relative.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.params import SimConfig, TSLIPParams
from ..core.sim import StepResult
from .extrema import cubic_extrema, hermite_coefficients, located_extrema, stationary_points
from .quadrature import SampleQuadrature, parts_of_grids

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
_LEG_KEYS = ("leg_work_pos", "leg_work_neg", "leg_work_net")
_POWER_KEYS = {  # the powers (of `powers`) integrated by the quadrature, and their metrics
    "hip": ("hip_work_pos", "hip_work_neg", "hip_work_net"),
    "damper": ("damper_work",),
    "hip_vp": ("hip_work_vp",),
    "hip_pid": ("hip_work_pid",),
}
_PEAK_KEYS = (
    "peak_hip_torque",
    "peak_leg_force",
    "max_compression",
    "max_ldot",
    "spring_force_peak",
    "damper_force_peak",
)


def leg_work(
    quad: SampleQuadrature, l: np.ndarray, ldot: np.ndarray, p_damper: np.ndarray, params: TSLIPParams
) -> tuple[float, float, float]:
    """Positive, negative and net work (J) of the leg on the body over the stance samples of `quad`'s grid.

    The stance is cut at the leg's turning points (ldot = 0 on the Hermite cubics of l and ldot, or a piece's
    end) into
    compressions and extensions; the leg force F_a >= 0 in stance, so its power has the sign of ldot on each.
    The spring's work over each is its energy change k/2 (l0 - l)^2 between the ends, exactly; the damper's the
    quadrature of its power. (The recorded ldot and l agree to about 1e-5 of the compression at the default
    timestep, and the spring's gross work is five times its net: integrating k (l0 - l) ldot would leave 2e-4
    of the net in the result.)
    """
    c = hermite_coefficients(quad, l, ldot)
    s = stationary_points(c, include_start=True)
    j, k = np.nonzero(np.isfinite(s))
    sk = s[j, k]
    turn_t = quad.t[quad.left[j]] + sk * quad.h[j]
    turn_l = c[j, 0] + sk * (c[j, 1] + sk * (c[j, 2] + sk * c[j, 3]))
    ends = np.array([i for a, b in quad.pieces for i in (a, b - 1)], dtype=np.int64)  # a piece also ends a run
    t_ends = np.concatenate([quad.t[ends], turn_t])
    order = np.argsort(t_ends, kind="stable")
    t_ends, l_ends = t_ends[order], np.concatenate([l[ends], turn_l])[order]
    spring = 0.5 * params.k * (params.l0 - l_ends) ** 2
    runs = (spring[:-1] - spring[1:]) + np.diff(quad.integral_to(p_damper, t_ends))
    pos, neg = float(np.sum(runs[runs > 0.0])), float(np.sum(runs[runs < 0.0]))
    return pos, neg, pos + neg


def _peaks(
    s: dict[str, np.ndarray], stance: slice, quad: SampleQuadrature, params: TSLIPParams, grf: bool
) -> dict[str, float]:
    """The stance peaks, located between the samples (`tslip_mj.analysis.extrema`): Hermite cubics for l (rate
    ldot) and f_spring = k (l0 - l) (rate -k ldot), the four-sample cubics of the works for the rest."""
    ldot = s["ldot"][stance]
    hermite = np.stack([s["l"][stance], s["f_spring"][stance]])
    fitted = [
        (s["tau_vp"] + s["tau_pid"])[stance],
        ldot,
        s["f_damper"][stance],
        (s["f_spring"] + s["f_damper"])[stance],
    ]
    if grf:
        g = grf_parts(s, params)
        fitted += [g["grf_x"][stance], g["grf_y"][stance]]
    fitted = np.stack(fitted)
    c = np.concatenate(
        [hermite_coefficients(quad, hermite, np.stack([ldot, -params.k * ldot])), quad.coefficients(fitted)]
    )
    (l_min, _), (_, f_sp_max), tau, l_rate, f_dp, (_, f_a_max), *rest = cubic_extrema(
        quad, c, np.concatenate([hermite, fitted])
    )
    out = {
        "peak_hip_torque": max(-tau[0].value, tau[1].value),
        "peak_leg_force": f_a_max.value,
        "max_compression": params.l0 - l_min.value,
        "max_ldot": max(-l_rate[0].value, l_rate[1].value),
        "spring_force_peak": f_sp_max.value,
        "damper_force_peak": max(-f_dp[0].value, f_dp[1].value),
    }
    if grf:
        (gx_min, gx_max), (_, gy_max) = rest
        out |= {"peak_grf_x": gx_max.value, "min_grf_x": gx_min.value, "peak_grf_y": gy_max.value}
    return out


def _checked_series(step: StepResult, caller: str) -> dict[str, np.ndarray]:
    if step.series is None or not step.ok:
        raise ValueError(f"{caller} needs a completed step recorded with record=True")
    return step.series


def _stance_slice(s: dict[str, np.ndarray]) -> slice:
    """The stance samples: contiguous, both ends at the located events."""
    idx = np.flatnonzero(s["stance"] > 0)
    return slice(int(idx[0]), int(idx[-1]) + 1)


def _timing_metrics(step: StepResult, th: np.ndarray, stance: slice) -> dict[str, float]:
    """The metrics of the step's event times and its pitch at touch-down and take-off."""
    t_c = step.t_to - step.t_td
    T = step.t_end
    return {
        "duty_factor": t_c / (2.0 * T),
        "contact_time": t_c,
        "step_time": T,
        "trunk_mean_deg": math.degrees(step.mean_theta),
        "stance_omega_mean_deg_s": math.degrees(float(th[stance.stop - 1] - th[stance.start]) / t_c),
        "theta_td_deg": math.degrees(step.theta_td),
    }


MANY_KEYS = (
    "duty_factor",
    "contact_time",
    "step_time",
    "trunk_mean_deg",
    "stance_omega_mean_deg_s",
    "theta_td_deg",
    "hip_work_pos",
    "hip_work_neg",
    "hip_work_net",
)
"""The metrics `step_metrics_many` gives."""


def step_metrics_many(steps: list[StepResult], keys: tuple[str, ...] = MANY_KEYS) -> list[dict[str, float]]:
    """`step_metrics(step, keys=keys)` of each recorded, completed step, the same bits, for the keys in MANY_KEYS
    (the timing metrics and the hip's works): the hip works of all steps in one pass of the quadrature
    (`tslip_mj.analysis.quadrature.parts_of_grids`). The series may lack the GRF columns (NaN)."""
    unknown = set(keys) - set(MANY_KEYS)
    if unknown:
        raise ValueError(f"step_metrics_many gives {', '.join(MANY_KEYS)}; not {', '.join(sorted(unknown))}")
    out, grids, hip = [], [], []
    works = bool(set(keys) & set(_POWER_KEYS["hip"]))
    for step in steps:
        s = _checked_series(step, "step_metrics_many")
        stance = _stance_slice(s)
        out.append(_timing_metrics(step, s["theta"], stance))
        if works:
            st = s["stance"][stance] > 0
            tau = s["tau_vp"][stance] + s["tau_pid"][stance]
            rate = s["psi_dot"][stance] - s["omega"][stance]  # hip joint rate
            grids.append(s["t"][stance])
            hip.append(np.where(st, tau * rate, 0.0))
    if works:
        for m, parts in zip(out, parts_of_grids(grids, hip), strict=True):
            m |= dict(zip(_POWER_KEYS["hip"], parts, strict=True))
    return [{k: float(m[k]) for k in MANY_KEYS if k in keys} for m in out]


def step_metrics(
    step: StepResult, params: TSLIPParams, config: SimConfig | None = None, keys: tuple[str, ...] | None = None
) -> dict[str, float]:
    """The per-step metrics of a recorded, completed apex-to-apex step (SI units, angles as named).

    `keys` limits the result to those metrics (all of METRIC_KEYS and EXTRA_KEYS by default); each group (trunk
    extrema, leg works, hip and damper works, stance peaks, GRF peaks, VP estimates) is computed only when one of
    its metrics is asked for. The works integrate the stance samples only (every power is zero in flight), from
    the touch-down sample of stance to the take-off one. Against the exact step (tslip_mj.analysis.reference)
    every metric is within 1e-4 at the default timestep (tests/test_reference.py).
    """
    s = _checked_series(step, "step_metrics")
    wanted = set(METRIC_KEYS + EXTRA_KEYS if keys is None else keys)
    t = s["t"]
    stance = _stance_slice(s)
    T = step.t_end
    th = s["theta"]
    m = _timing_metrics(step, th, stance)
    if wanted & {"excursion_deg", "max_flexion_phase_pct"}:
        th_min, th_max = located_extrema(SampleQuadrature(t), th, s["omega"])  # Hermite cubics of theta, omega
        m["excursion_deg"] = math.degrees(th_max.value - th_min.value)
        m["max_flexion_phase_pct"] = ((th_min.t - step.t_td) % T) / (2.0 * T) * 100.0
    quad = SampleQuadrature(t[stance])
    pw = {k: v[stance] for k, v in powers(s).items()}
    if wanted & set(_LEG_KEYS):
        pos, neg, net = leg_work(quad, s["l"][stance], s["ldot"][stance], pw["damper"], params)
        m |= {"leg_work_pos": pos, "leg_work_neg": neg, "leg_work_net": net}
    rows = [name for name, keys in _POWER_KEYS.items() if wanted & set(keys)]
    if rows:
        for name, parts in zip(rows, quad.parts_rows(np.stack([pw[r] for r in rows])), strict=True):
            m |= dict(zip(_POWER_KEYS[name], parts if name == "hip" else parts[2:], strict=True))
    if wanted & set(_PEAK_KEYS + _GRF_KEYS):
        m |= _peaks(s, stance, quad, params, grf=bool(wanted & set(_GRF_KEYS)))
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
    return {k: float(m[k]) for k in (METRIC_KEYS + EXTRA_KEYS) if k in wanted}
