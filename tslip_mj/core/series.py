"""Names of the per-physics-step samples of a recorded step (`StepResult.series`, `steady_step.npz`).

Kept apart from `tslip_mj.core.sim` so that modules without MuJoCo (the exact reference) share the same names.
"""

SERIES_FIELDS = (
    "t",
    "x",
    "y",
    "theta",
    "vx",
    "vy",
    "omega",
    "l",
    "ldot",
    "psi",
    "psi_dot",
    "foot_x",
    "foot_y",
    "f_spring",
    "f_damper",
    "tau_vp",
    "tau_pid",
    "grf_x_constraint",
    "grf_y_constraint",
    "stance",
)
