"""The paper's figures (Figs. 3-10) redrawn from a study folder's saved data alone, no simulation.

`make_figures(root)` reads `root/results.csv`, the condition folders (`result.json`, `steady_step.npz`) and the
comparison gaits in `root/extras/`, and writes one PNG and one PDF per figure into `root/figures/`. Every figure
is one function named after what it shows (`FIGURES`). A missing input (no extras, a condition without a gait)
leaves its panel empty with a note saying what is missing; it never stops the other figures.

Colours follow the paper: VP above the CoM blue, below red, at the CoM black; darker = larger |r_VP|.
Angles are counter-clockwise positive (backward pitch > 0), as everywhere in the package.
"""

from __future__ import annotations

from pathlib import Path

from ...study.storage import StudyData
from .data import stance_phase_pct, stride_from_touchdown
from .robust_figures import fig_robustness_vs_radius, robustness_rows
from .series_figures import (
    fig_damping_linear_vs_bilinear,
    fig_grf_damping_hip_parts,
    fig_grf_patterns_vp,
    fig_hip_leg_energy_over_stance,
    fig_trunk_pitch_over_stride,
)
from .style import RC, FigureFunction, vp_color
from .table_figures import fig_duty_factor_vs_speed, fig_excursion_and_rate_vs_speed, fig_work_per_condition

FIGURES_DIR = "figures"

FIGURES: tuple[FigureFunction, ...] = (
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
    if robustness_rows(study) is not None:  # tslip study --robust
        paths += fig_robustness_vs_radius(study, out)
    return paths


__all__ = [
    "FIGURES",
    "FIGURES_DIR",
    "RC",
    "make_figures",
    "stance_phase_pct",
    "stride_from_touchdown",
    "vp_color",
]
