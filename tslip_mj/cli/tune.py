"""`tslip tune`: the damping per speed at the human duty factor, written as the shipped default table."""

from __future__ import annotations

import argparse

from ..analysis.damping import DEFAULTS_FILE, data_path, write_default_table
from .common import InputError, float_list, out_file


def add_parser(sub) -> None:
    p = sub.add_parser("tune", help="tune the damping per speed to the human duty factor; write the default table")
    p.add_argument("--speeds", default="3,4,5,6,7,8,9,10", help="comma-separated speeds, m/s")
    p.add_argument("--out", default=str(data_path(DEFAULTS_FILE)))
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    speeds = float_list("--speeds", args.speeds)
    if any(not 0 < v <= 20 for v in speeds):
        raise InputError(f"--speeds = {args.speeds!r}: give one or more speeds in (0, 20] m/s")
    write_default_table(out_file("--out", args.out), list(speeds))
    return 0
