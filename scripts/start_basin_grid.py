"""The start basin of the designed procedure at every condition of the paper's grid: from how many of N starts in the
box around the documented start (+-5 cm apex height, +-20 % speed, +-10 deg pitch, +-60 deg/s pitch rate; scrambled
Sobol, seeded) `run_paper_procedure`'s attempts reach the orbit (`tslip_mj.analysis.start_basin`, as
`tslip robust --starts N` at one condition).

    python scripts/start_basin_grid.py --out DIR [--n 8] [--seed 0] [--speeds 4 10] [--r-vp -0.6 0.4]

Each condition is written to DIR/<condition id>.json as it finishes (with the code's source digest); a rerun with
the same --n and --seed skips those and computes the rest. At the end: DIR/start_basin.csv and a table of the
fractions (reached/N) over speed x r_VP, with the count of conditions at or above 95 %.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

from tslip_mj.controllers.limits import DEFAULT_THETA_DES, check_r_vp, check_speed

from tslip_mj import fileio
from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.design import design_controller
from tslip_mj.analysis.start_basin import start_basin
from tslip_mj.core.params import TSLIPParams
from tslip_mj.study.spec import PAPER_R_VP, PAPER_SPEEDS, source_digest
from tslip_mj.study.storage import condition_id

TARGET = 0.95  # the fraction of starts every condition should reach


def run_condition(speed: float, r_vp: float, n: int, seed: int) -> dict:
    """The start basin of one condition, with what produced it and how long it took."""
    t0 = time.perf_counter()
    params = TSLIPParams(c=default_damping(speed))
    design = design_controller(params, speed, r_vp, DEFAULT_THETA_DES)
    basin = start_basin(params, speed, r_vp, DEFAULT_THETA_DES, n=n, seed=seed, design=design)
    return {
        "speed": speed,
        "r_vp": r_vp,
        "c": params.c,
        "source_digest": source_digest(),
        "seconds": time.perf_counter() - t0,
        "start_basin": basin,
    }


def _saved(path: Path, n: int, seed: int) -> dict | None:
    """The condition's saved record if it holds a start basin of this code with these starts, else None (missing,
    damaged, or made by other code or another sample)."""
    try:
        rec = json.loads(path.read_text())
        b = rec["start_basin"]
        ok = rec["source_digest"] == source_digest() and b["n"] == n and b["seed"] == seed and len(b["trials"]) == n
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return rec if ok else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="folder of the per-condition results (resumable)")
    ap.add_argument("--n", type=int, default=8, help="starts per condition (default 8)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speeds", type=float, nargs="+", default=list(PAPER_SPEEDS))
    ap.add_argument("--r-vp", type=float, nargs="+", default=list(PAPER_R_VP))
    a = ap.parse_args()
    if a.n < 1:
        ap.error(f"--n {a.n} must be at least 1")
    try:
        for v in a.speeds:
            check_speed(v, "--speeds")
        for r in a.r_vp:
            check_r_vp(r, "--r-vp")
    except ValueError as e:
        ap.error(str(e))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for speed in a.speeds:
        for r_vp in a.r_vp:
            path = out / f"{condition_id(speed, r_vp)}.json"
            rec = _saved(path, a.n, a.seed)
            if rec is None:
                rec = run_condition(speed, r_vp, a.n, a.seed)
                fileio.write_json(path, rec)
            b = rec["start_basin"]
            k = sum(t["reached"] for t in b["trials"])
            outcomes = ", ".join(f"{c} {s}" for s, c in b["outcomes"].items())
            print(f"{speed:g} m/s, r_VP {r_vp:+.1f} m: {k}/{b['n']} reached ({outcomes}; {rec['seconds']:.0f} s)")
            rows.append({"speed": speed, "r_vp": r_vp, "reached": k, "n": b["n"], "outcomes": outcomes})
    with open(out / "start_basin.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("\nreached / starts (rows: speed, m/s; columns: r_VP, m)")
    print("v    " + " ".join(f"{r:+5.1f}" for r in a.r_vp))
    for speed in a.speeds:
        cells = {r["r_vp"]: f"{r['reached']}/{r['n']}" for r in rows if r["speed"] == speed}
        print(f"{speed:<4g} " + " ".join(f"{cells[r]:>5}" for r in a.r_vp))
    met = sum(r["reached"] >= TARGET * r["n"] for r in rows)
    starts = sum(r["n"] for r in rows)
    reached = sum(r["reached"] for r in rows)
    print(f"{met}/{len(rows)} conditions reach the gait from at least {TARGET:.0%} of their starts; "
          f"{reached}/{starts} starts in all")  # fmt: skip


if __name__ == "__main__":
    main()
