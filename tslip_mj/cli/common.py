"""What the sub-commands share: the error type of bad input and the parsers of numbers and lists."""

from __future__ import annotations

import argparse
import math


class InputError(ValueError):
    """Bad input from the command line; reported in one line, exit code 2."""


def finite_float(name: str):
    """An argparse type: a finite number (the message names the option)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v

    return parse


def positive_int(name: str):
    """An argparse type: an integer >= 1."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {v}")
        return v

    return parse


def float_list(name: str, text: str) -> tuple[float, ...]:
    """Comma-separated numbers (an option's value), e.g. '4,6,8'."""
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise InputError(f"{name} = {text!r}: give comma-separated numbers") from None
    if not vals:
        raise InputError(f"{name} = {text!r} is empty: give one or more comma-separated numbers")
    return vals
