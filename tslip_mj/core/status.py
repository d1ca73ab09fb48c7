"""Outcomes of a step, a gait search, a tuning or a study condition: one vocabulary for the whole package."""

from __future__ import annotations

import enum


class Status(enum.StrEnum):
    """Why a computation ended. The values are what the JSON records and the study table hold."""

    OK = "ok"
    FELL = "fell"  # the trunk pitched past the limit, the hip dropped, or the foot could not clear the ground
    NO_APEX = "no_apex"  # take-off with the CoM not rising: no apex follows
    DIVERGED = "diverged"  # non-finite state, MuJoCo's bad-acceleration warning, absurd velocities
    TIMEOUT = "timeout"  # no apex within SimConfig.max_step_time
    NOT_CONVERGED = "not_converged"  # a solver or the controller ran out of iterations or steps
    TUNING_FAILED = "tuning_failed"  # the damping tuning found no c for this speed
    ERROR = "error"  # the task computing this result raised (a bug, or a broken input file): see the reason
