"""The designed controller at conditions the study grid does not hold: a seeded sample of morphologies, leans,
damping laws, speeds and VP radii, each solved (`solve_orbit`) and run (`run_paper_procedure`) from the documented
start. `scripts/parameter_sample.py` runs a sample into a folder (resumable) and prints the rates.

The box: m, J, k, l0, r_HC each within ±30 % of Table I; the lean 0–15°; the bilinear or the linear damper with
its tabulated c for the speed (`tslip_mj.data.default_damping`); speeds 4–10 m/s; r_VP one of the paper's radii.
A condition without a periodic orbit is reported as such (with the solver's reason) and counted apart: the
controller's rate is over the conditions that have a gait to reach. Of those, a condition whose orbit no gains of
the design's boxes make stable (`design.UNSTABLE`: the linearised loop of phase 1 or of the adaptation keeps a
spectral radius of at least 1) is counted apart again: the controller's laws cannot hold that gait. A stabilisable
condition that the procedure misses from the documented start is run once more from the orbit's own apex and
touch-down angle (`from_orbit`), which tells a start outside the gait's basin from a controller that cannot reach
it at all.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..core.params import SimConfig, TSLIPParams

PAPER_R_VP = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)
ATTEMPT_FIELDS = ("index", "pass", "mode", "variant", "startup_limits", "startup_stage", "status", "reason", "steps")
"""What a sampled condition's record keeps of each attempt of the procedure (`procedure.describe`)."""


@dataclass(frozen=True)
class ParameterBox:
    morphology_frac: float = 0.3  # m, J, k, l0, r_HC each within this fraction of Table I
    lean_deg: tuple[float, float] = (0.0, 15.0)
    speed: tuple[float, float] = (4.0, 10.0)
    dampings: tuple[str, ...] = ("bilinear", "linear")


@dataclass(frozen=True)
class SampleCondition:
    params: TSLIPParams
    speed: float
    r_vp: float
    lean_deg: float

    @property
    def theta_des(self) -> float:
        return -math.radians(self.lean_deg)

    def describe(self) -> dict:
        p = self.params
        values = {"speed": self.speed, "r_vp": self.r_vp, "lean_deg": self.lean_deg, "c": p.c}
        values |= {"m": p.m, "J": p.J, "k": p.k, "l0": p.l0, "r_hc": p.r_hc}
        return {"damping": p.damping, **{k: float(v) for k, v in values.items()}}


def sample_conditions(n: int, seed: int = 0, box: ParameterBox | None = None) -> list[SampleCondition]:
    """n conditions from the box (scrambled Sobol over 9 dimensions, `seed`); values rounded to 4 digits."""
    from scipy.stats import qmc

    from ..data import default_damping

    box = box or ParameterBox()
    base = TSLIPParams()
    u = qmc.Sobol(9, scramble=True, seed=seed).random(n)
    out = []
    for row in u:
        f = [1.0 + box.morphology_frac * (2.0 * float(x) - 1.0) for x in row[:5]]
        speed = round(float(box.speed[0] + row[5] * (box.speed[1] - box.speed[0])), 4)
        lean = round(float(box.lean_deg[0] + row[6] * (box.lean_deg[1] - box.lean_deg[0])), 4)
        damping = box.dampings[min(int(row[7] * len(box.dampings)), len(box.dampings) - 1)]
        r_vp = PAPER_R_VP[min(int(row[8] * len(PAPER_R_VP)), len(PAPER_R_VP) - 1)]
        p = TSLIPParams(
            m=round(base.m * f[0], 4),
            J=round(base.J * f[1], 4),
            k=round(base.k * f[2], 4),
            l0=round(base.l0 * f[3], 4),
            r_hc=round(base.r_hc * f[4], 4),
            damping=damping,
            c=default_damping(speed, damping),
        )
        out.append(SampleCondition(p, speed, r_vp, lean))
    return out


def run_condition(cond: SampleCondition, config: SimConfig | None = None) -> dict:
    """The orbit and the designed procedure at one condition: the outcome as a dict, with the orbit's touch-down
    angle, apex and foot clearance at the apex, the start that ran, and every attempt in order (`steps`: per
    phase-1 stage, then phase 2)."""
    from .orbit import apex_clearance
    from .procedure import run_paper_procedure

    t0 = time.perf_counter()
    res = run_paper_procedure(cond.params, cond.speed, cond.r_vp, cond.theta_des, config)

    orbit = res.orbit
    g = res.gait
    proc = g.procedure or {}
    unstable = unstable_reason(res)
    from_orbit = None
    if orbit.ok and not g.ok and not unstable:
        again = run_paper_procedure(
            cond.params,
            cond.speed,
            cond.r_vp,
            cond.theta_des,
            config,
            start=(orbit.apex, orbit.theta_td),
            design=res.design,
        )
        from_orbit = {
            "reached": bool(again.gait.ok),
            "status": str(again.gait.status),
            "reason": again.gait.reason,
            "variant": again.variant,
            "steps": int(again.gait.controller_steps),
        }
    about_orbit = {"status": str(orbit.status), "reason": orbit.reason}
    if orbit.ok:
        about_orbit |= {
            "theta_td_deg": math.degrees(orbit.theta_td),
            "apex_y_m": float(orbit.apex.y),
            "apex_clearance_mm": 1e3 * apex_clearance(orbit),
        }
    return {
        "condition": cond.describe(),
        "orbit": about_orbit,
        "has_orbit": bool(orbit.ok),
        "stabilisable": bool(orbit.ok) and not unstable,
        "unstable_reason": unstable,
        "reached": bool(g.ok),
        "status": str(g.status),
        "reason": g.reason,
        "variant": res.variant,
        "steps": int(g.controller_steps),
        "first_attempt": bool((g.procedure or {}).get("first_attempt", False)),
        "orbit_error": res.orbit_error or None,
        "start": proc.get("start"),
        "attempts": [{k: a.get(k) for k in ATTEMPT_FIELDS} for a in proc.get("attempts", [])],
        "from_orbit": from_orbit,
        "seconds": round(time.perf_counter() - t0, 2),
    }


def unstable_reason(res) -> str:
    """Why the controller's laws cannot hold this condition's orbit ('' if some designed loop is stable): the
    design's failure, or every attempt without a phase-1 stage, when that is for `design.UNSTABLE`."""
    from .design import UNSTABLE

    if not res.orbit.ok:
        return ""
    if res.design is not None and res.design.failure.startswith(UNSTABLE):
        return res.design.failure
    reasons = [a.get("reason", "") for a in res.attempts]
    if reasons and all(r.startswith(UNSTABLE) for r in reasons):
        return reasons[0]
    return ""


def run_sample(n: int, out, seed: int = 0, workers: int = 1, on_done=None) -> dict:
    """`n` sampled conditions run into folder `out` (one JSON per condition; an interrupted run resumes, reusing
    every finished one), then `out/parameter_sample.json`: the rates and every outcome. Returns that summary."""
    import concurrent.futures as cf
    import json
    from pathlib import Path

    from .. import fileio

    out = Path(out)
    (out / "conditions").mkdir(parents=True, exist_ok=True)
    conds = sample_conditions(n, seed)
    paths = [out / "conditions" / f"{k:03d}.json" for k in range(n)]
    results: list[dict | None] = [None] * n
    for k, (cond, path) in enumerate(zip(conds, paths, strict=True)):
        if path.exists():
            rec = json.loads(path.read_text())
            if rec.get("condition") == cond.describe():
                results[k] = rec
    todo = [k for k in range(n) if results[k] is None]
    with cf.ProcessPoolExecutor(workers) as ex:
        futures = {ex.submit(run_condition, conds[k]): k for k in todo}
        for f in cf.as_completed(futures):
            k = futures[f]
            results[k] = f.result()
            fileio.write_json(paths[k], results[k])
            if on_done is not None:
                on_done(k, results[k])
    from ..study.spec import git_commit

    summary = {"n": n, "seed": seed, "code": git_commit(), "box": _box_dict(), "rates": rates(results)}
    summary["outcomes"] = results
    fileio.write_json(out / "parameter_sample.json", summary)
    return summary


def _box_dict() -> dict:
    from dataclasses import asdict

    return {**asdict(ParameterBox()), "r_vp": list(PAPER_R_VP)}


def rates(outcomes: list[dict]) -> dict:
    """Counts with their denominators: orbits found / conditions, stabilisable / with an orbit, reached / with an
    orbit and / stabilisable, and the stabilisable misses reached from the orbit's own apex."""
    n = len(outcomes)
    with_orbit = [o for o in outcomes if o["has_orbit"]]
    stabilisable = [o for o in with_orbit if o.get("stabilisable", True)]
    reached = [o for o in with_orbit if o["reached"]]
    missed = [o for o in stabilisable if not o["reached"]]
    return {
        "conditions": n,
        "with_orbit": len(with_orbit),
        "stabilisable": len(stabilisable),
        "reached": len(reached),
        "reached_fraction_of_orbits": len(reached) / len(with_orbit) if with_orbit else math.nan,
        "reached_fraction_of_stabilisable": len(reached) / len(stabilisable) if stabilisable else math.nan,
        "first_attempt": sum(o["first_attempt"] for o in reached),
        "missed_stabilisable": len(missed),
        "missed_reached_from_orbit": sum(bool((o.get("from_orbit") or {}).get("reached")) for o in missed),
    }
