"""The robustness test of one condition with and without the early verdicts of its return set, side by side."""

from __future__ import annotations

import time

from ..analysis.damping import default_damping
from ..analysis.procedure import run_paper_procedure
from ..analysis.robust import robustness
from ..controllers.limits import DEFAULT_THETA_DES
from ..core.params import TSLIPParams
from .timing import Line

SPEED = 7.0  # m/s: the condition `tslip robust` is timed at
R_VP = -0.4  # m


def robust_lines(trials: int = 128, speed: float = SPEED, r_vp: float = R_VP) -> list[Line]:
    """`tslip robust` at one condition (`trials` kicks, as many slice trials, both step limits): the design and
    run of its controller, then the tests on that one controller with the early verdicts and with every trial run
    to its end; whether the two agree (fractions, outcomes, step limits)."""
    params = TSLIPParams(c=default_damping(speed))
    t0 = time.perf_counter()
    procedure = run_paper_procedure(params, speed, r_vp, DEFAULT_THETA_DES)
    design = time.perf_counter() - t0
    runs = {}
    for early in (False, True):
        t0 = time.perf_counter()
        summary, _, _ = robustness(
            params, speed, r_vp, trials=trials, slice_trials=trials, procedure=procedure, early=early
        )
        runs[early] = (time.perf_counter() - t0, summary)
    (fast, s), (full, f) = runs[True], runs[False]
    keys = ("fraction", "n", "outcomes")
    same = all((s[b] or {}).get(k) == (f[b] or {}).get(k) for b in ("basin", "basin_slice") for k in keys) and all(
        s[k] == f[k] for k in ("step_down_max_m", "step_up_max_m")
    )
    early_n = sum((s[b] or {}).get("early_verdicts", 0) for b in ("basin", "basin_slice"))
    where = f"{speed:g} m/s, r_vp {r_vp:+g} m, {trials}+{trials} kicks, step limits"
    lines = [
        Line(f"tslip robust {speed:g} m/s, r_vp {r_vp:+g}: design and run of the controller", design, "s"),
        Line(f"robustness ({where}): early verdicts", fast, "s", full, "every trial to its end"),
        Line(
            f"  {early_n} of {2 * trials} kicks ended early; results {'equal' if same else 'DIFFERENT'}; return set",
            s["seconds"].get("return_set", 0.0),
            "s",
            fast,
            "the early run",
        ),
    ]
    for part in ("basin", "basin_slice", "step_down", "step_up"):
        if part in s["seconds"] and part in f["seconds"]:
            lines.append(Line(f"  {part}: early verdicts", s["seconds"][part], "s", f["seconds"][part], "to its end"))
    return lines
