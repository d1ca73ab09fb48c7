"""The walking law of the biped run at every condition of a walking grid, from the documented start (the neutral
walking gait): which conditions it reaches, in how many steps, how close to the design's orbit. Resumable: one
JSON per condition in OUT; a finished condition is read, not run again. Prints a markdown table and the counts.

    python scripts/walking_controller_table.py --out results/walking-controller [--speeds 0.8,0.9,...]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from tslip_mj import fileio
from tslip_mj.analysis.gait import WALK_TOUCHDOWN_DEG
from tslip_mj.analysis.walking_design import run_walking_controller
from tslip_mj.core.params import TSLIPParams

SPEEDS = (0.8, 0.9, 1.0, 1.1, 1.2)
RADII = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)


def floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(","))


def one(out: Path, v: float, r: float, attack_deg: float) -> dict:
    path = out / f"walk_v{v:.2f}_r{r:+.3f}.json"
    if path.exists():
        return json.loads(path.read_text())
    g = run_walking_controller(TSLIPParams(c=0.0), v, r, 0.0, math.radians(attack_deg))
    proc = g.procedure or {}
    rec = {
        "speed": v,
        "r_vp": r,
        "attack_deg": attack_deg,
        "status": g.status.value,
        "reason": g.reason,
        "steps": g.controller_steps,
        "floquet_abs_max": g.floquet_abs_max if g.ok else None,
        "distance_to_orbit": proc.get("distance_to_orbit"),
    }
    fileio.write_json(path, rec)
    return rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--speeds", type=floats, default=SPEEDS)
    ap.add_argument("--r-vp", type=floats, default=RADII)
    ap.add_argument("--attack-deg", type=float, default=WALK_TOUCHDOWN_DEG)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    recs = [one(a.out, v, r, a.attack_deg) for v in a.speeds for r in a.r_vp]
    print("| v (m/s) | " + " | ".join(f"{r:+.1f}" for r in a.r_vp) + " |")
    print("|---|" + "---|" * len(a.r_vp))
    for v in a.speeds:
        cells = []
        for rec in (x for x in recs if x["speed"] == v):
            if rec["status"] == "ok":
                cells.append(f"{rec['steps']}")
            elif "no walking orbit" in rec["reason"]:
                cells.append("no orbit")
            else:
                cells.append(rec["status"])
        print(f"| {v:.1f} | " + " | ".join(cells) + " |")
    ok = [x for x in recs if x["status"] == "ok"]
    orbits = [x for x in recs if "no walking orbit" not in x["reason"]]
    print(f"\nreached {len(ok)}/{len(orbits)} conditions with a walking orbit ({len(recs)} conditions)")
    if ok:
        steps = sorted(x["steps"] for x in ok)
        worst = max(x["distance_to_orbit"]["theta_td_deg"] for x in ok)
        print(f"steps median {steps[len(steps) // 2]}, max {steps[-1]}; touch-down angle within {worst:.2g} deg")


if __name__ == "__main__":
    main()
