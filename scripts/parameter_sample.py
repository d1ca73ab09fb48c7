"""The designed controller at conditions off the study grid: a seeded sample of morphologies (m, J, k, l0, r_HC
each ±30 % of Table I), leans 0-15 deg, both damping laws, speeds 4-10 m/s and the paper's VP radii, each solved and
run from the documented start (`tslip_mj.analysis.parameter_sample`). Resumable: rerun with the same arguments.

    python scripts/parameter_sample.py --n 64 --out results/parameter-sample
"""

from __future__ import annotations

import argparse

from tslip_mj.analysis.parameter_sample import run_sample


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=32, help="sampled conditions (default 32)")
    ap.add_argument("--seed", type=int, default=0, help="Sobol scrambling seed")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--out", default="results/parameter-sample", help="folder (default results/parameter-sample)")
    a = ap.parse_args()
    if a.n < 1 or a.workers < 1:
        ap.error(f"--n {a.n}, --workers {a.workers}: both must be at least 1")

    def done(k: int, o: dict) -> None:
        c = o["condition"]
        if o["reached"]:
            what = "reached"
        elif not o["has_orbit"]:
            what = "no orbit"
        elif not o.get("stabilisable", True):
            what = "no gains of the boxes make its loop stable"
        else:
            back = (o.get("from_orbit") or {}).get("reached")
            what = f"not reached ({o['status']}); from the orbit's apex: {'reached' if back else 'not reached'}"
        print(f"{k:3d}: {c['speed']:.2f} m/s r_vp {c['r_vp']:+.1f} lean {c['lean_deg']:.1f} {c['damping']}: {what}")

    s = run_sample(a.n, a.out, a.seed, a.workers, on_done=done)
    r = s["rates"]
    print(
        f"{r['with_orbit']}/{r['conditions']} conditions have a periodic orbit, {r['stabilisable']} of them one the "
        f"controller's loops can be made stable at; the designed procedure reached {r['reached']}/{r['with_orbit']} "
        f"({r['reached']}/{r['stabilisable']} of the stabilisable; {r['first_attempt']} on the first attempt); of "
        f"the {r['missed_stabilisable']} stabilisable misses, {r['missed_reached_from_orbit']} reached from the "
        f"orbit's own apex; {a.out}"
    )


if __name__ == "__main__":
    main()
