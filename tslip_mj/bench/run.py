"""`tslip bench`: every measurement, printed line by line as it is made (ratios measured side by side)."""

from __future__ import annotations

import mujoco

from ..core import native
from ..core.params import SimConfig
from .timing import Line, cores


def run_bench(
    quick: bool = False,
    rounds: int = 7,
    envs: bool = False,
    vector: bool = False,
    fidelity: bool = False,
    study: bool = False,
    study_large: bool = False,
    study_cold: bool = False,
    robust: bool = False,
    echo=print,
) -> list[Line]:
    """Run the chosen measurements; print (through `echo`) one line each; return the lines."""
    cfg = SimConfig()
    echo(f"tslip bench: {cores()}, mujoco {mujoco.__version__}, dt {cfg.timestep:g} s {cfg.integrator}")
    reason = native.unavailable_reason()
    if reason is not None:
        echo(f"native code unavailable here ({reason}): nothing to measure")
        return []
    lines: list[Line] = []

    def out(new: list[Line]) -> None:
        for line in new:
            lines.append(line)
            echo(line.format())

    from .physics import physics_lines

    out(physics_lines(rounds, quick=quick))
    from .biped import biped_lines

    out(biped_lines(rounds))
    if fidelity:
        from .fidelity import error_table, margin_lines

        out(margin_lines(error_table(echo=echo)))
    if envs:
        from .envs import env_lines

        out(env_lines(seconds=0.5 if quick else 1.0))
    elif vector:
        from .envs import vector_lines

        out(vector_lines(seconds=0.5 if quick else 1.0))
    from .workloads import gain_grid_line, rerun_line, study_lines

    out([gain_grid_line(), rerun_line()])
    if study or study_large or study_cold:
        out(study_lines(large=study_large, cold=study_cold))
    if robust:
        from .robust import robust_lines

        out(robust_lines(trials=32 if quick else 128))
    return lines
