"""The Rerun options of `tslip run` and `tslip view`, and the logger they ask for."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

from ..outputs.rerun import DEFAULT_DECIMATION, DEFAULT_STEPS, FALLBACK_RRD, RerunLogger, SinkOptions
from .common import bounded_int, positive_int

MAX_STEPS = 200  # copies of the steady step in one recording (each about 1 MB at the default decimation)


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--rerun-serve-seconds must be a number, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"--rerun-serve-seconds must be finite and >= 0, got {text!r}")
    return v


def add_rerun_arguments(parser: argparse.ArgumentParser) -> None:
    """The Rerun options of `tslip run` and `tslip view`."""
    g = parser.add_argument_group("Rerun recording (entity paths: tslip_mj.outputs.rerun)")
    g.add_argument("--rrd", metavar="PATH", default=None, help="write a Rerun recording to PATH (headless)")
    g.add_argument("--rerun", action="store_true", help="open the Rerun viewer (no display: write a file instead)")
    g.add_argument("--rerun-serve", action="store_true", help="serve the recording to a browser (until Ctrl-C)")
    g.add_argument(
        "--rerun-serve-seconds", type=_seconds, default=None, metavar="S", help="with --rerun-serve: stop after S s"
    )
    g.add_argument(
        "--rerun-decimation",
        type=positive_int("--rerun-decimation"),
        default=DEFAULT_DECIMATION,
        metavar="N",
        help=f"log every N-th physics sample, events always (default {DEFAULT_DECIMATION})",
    )
    g.add_argument(
        "--rerun-steps",
        type=bounded_int("--rerun-steps", 1, MAX_STEPS),
        default=DEFAULT_STEPS,
        metavar="N",
        help=f"copies of the steady step in the recording (default {DEFAULT_STEPS}, at most {MAX_STEPS}: "
        "about 1 MB each at the default decimation)",
    )


def sinks_from_args(args: argparse.Namespace, spawn_default: bool = False) -> SinkOptions:
    rrd = getattr(args, "rrd", None)
    spawn = bool(getattr(args, "rerun", False))
    serve = bool(getattr(args, "rerun_serve", False))
    if spawn_default and rrd is None and not spawn and not serve:
        spawn = True
    return SinkOptions(
        rrd=Path(rrd) if rrd else None,
        spawn=spawn,
        serve=serve,
        serve_seconds=getattr(args, "rerun_serve_seconds", None),
    )


def logger_from_args(args: argparse.Namespace, prefixes: Sequence[str] = ("",)) -> RerunLogger:
    """The logger that `tslip run` asked for (--rrd / --rerun / --rerun-serve and their options)."""
    out = getattr(args, "out", None)
    fallback = Path(out) / "recording.rrd" if out else Path(FALLBACK_RRD)
    return RerunLogger(
        sinks_from_args(args),
        decimation=getattr(args, "rerun_decimation", DEFAULT_DECIMATION),
        steps=getattr(args, "rerun_steps", DEFAULT_STEPS),
        prefixes=prefixes,
        fallback_rrd=fallback,
    )
