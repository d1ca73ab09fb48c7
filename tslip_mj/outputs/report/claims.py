"""Every claim of the paper that the report checks, in report order, and their evaluation on the rows.

Each evaluator returns a `Claim`: the paper's number, ours, how many conditions (or curves) agree, and the
verdict PASS (all), PARTLY (some), FAIL (none) or N/A (no data). Tolerances for "the same number" are stated
with each evaluator.
"""

from __future__ import annotations

from collections.abc import Callable

from .claim import Claim
from .gait_claims import (
    claim_duty_factor_decreases,
    claim_duty_factor_in_band,
    claim_excursion_below_larger,
    claim_excursion_grows_with_speed,
    claim_magnitudes,
    claim_pitch_direction,
    claim_rate_grows_with_speed,
    claim_table2,
    claim_touchdown_angle,
)
from .hip_claims import (
    claim_energy_extremum_nears_ms,
    claim_flexion_phase,
    claim_hip_above_inject_first,
    claim_hip_sign_change,
    claim_hip_work,
    claim_hip_work_magnitude_grows,
    claim_leg_loading,
    claim_peak_hip_torque_grows,
)

CLAIMS: tuple[Callable[[list[dict]], Claim], ...] = (
    claim_pitch_direction,
    claim_excursion_below_larger,
    claim_excursion_grows_with_speed,
    claim_rate_grows_with_speed,
    claim_magnitudes,
    claim_duty_factor_decreases,
    claim_duty_factor_in_band,
    claim_touchdown_angle,
    claim_table2,
    claim_hip_work,
    claim_hip_sign_change,
    claim_hip_above_inject_first,
    claim_energy_extremum_nears_ms,
    claim_hip_work_magnitude_grows,
    claim_leg_loading,
    claim_peak_hip_torque_grows,
    claim_flexion_phase,
)


def evaluate_claims(rows: list[dict]) -> list[Claim]:
    return [f(rows) for f in CLAIMS]
