"""From how many starts around the neutral walking gait the biped's walking law reaches its orbit: scrambled Sobol
starts (seeded) in a box around the neutral gait's section state (the issue box of running's start basin, +-5 cm
apex height, +-20 % speed, +-10 deg pitch, +-60 deg/s pitch rate, times --scale), each run with the law's stages.

    python scripts/walking_start_basin.py --speed 1.0 --r-vp 0.4 [--n 16] [--scale 0.2] [--seed 0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.stats import qmc
from tslip_mj.controllers.walking import WalkingController

from tslip_mj.analysis.loop import Run, drive
from tslip_mj.analysis.walking_design import WALK, walking_orbits, walking_stages
from tslip_mj.core.params import TSLIPParams
from tslip_mj.core.sim import Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", type=float, required=True)
    ap.add_argument("--r-vp", type=float, required=True)
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--scale", type=float, default=1.0, help="the box's half-widths times this (default 1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--attack-deg", type=float, default=69.0)
    a = ap.parse_args()
    if a.n < 1 or not 0.0 < a.scale <= 1.0:
        ap.error(f"--n {a.n} must be at least 1 and --scale {a.scale} in (0, 1]")
    p = TSLIPParams(c=0.0)
    chain = walking_orbits(p, a.speed, a.r_vp, 0.0, math.radians(a.attack_deg), None)
    if not chain[-1].ok:
        raise SystemExit(f"no walking orbit at {a.speed} m/s, r_VP {a.r_vp:+g} m: {chain[-1].reason}")
    stages = walking_stages(chain)
    neutral = chain[0].apex
    box = np.array([0.05, 0.2 * a.speed, math.radians(10.0), math.radians(60.0)]) * a.scale
    outcomes = []
    for d in (qmc.Sobol(4, scramble=True, seed=a.seed).random(a.n) * 2.0 - 1.0) * box:
        start = neutral._replace(
            y=neutral.y + d[0],
            x_dot=neutral.x_dot + d[1],
            theta=neutral.theta + d[2],
            theta_dot=neutral.theta_dot + d[3],
        )
        run = drive(Run(Simulation(p, None, WALK.model, WALK.gait), WalkingController(stages), start, section=WALK))
        outcomes.append("reached" if run.outcome == "done" else run.outcome)
    counts = {o: outcomes.count(o) for o in sorted(set(outcomes))}
    print(f"{a.speed} m/s, r_VP {a.r_vp:+g} m, box x{a.scale:g}: reached {counts.get('reached', 0)}/{a.n} {counts}")


if __name__ == "__main__":
    main()
