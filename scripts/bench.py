"""Benchmarks: `python scripts/bench.py [--quick] [--envs] [--vector] [--fidelity] [--study]`, as `tslip bench`.

The measurements live in tslip_mj/bench/.
"""

import sys

from tslip_mj.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
