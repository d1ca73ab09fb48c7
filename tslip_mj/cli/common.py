"""What the sub-commands share: the error type of bad input and the parsers of numbers and lists."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path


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


def bounded_int(name: str, low: int, high: int):
    """An argparse type: an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if not low <= v <= high:
            raise argparse.ArgumentTypeError(f"{name} = {v} is out of range: allowed [{low}, {high}]")
        return v

    return parse


def float_list(name: str, text: str) -> tuple[float, ...]:
    """Comma-separated finite numbers (an option's value), e.g. '4,6,8'; no empty entries."""
    if not text.strip():
        raise InputError(f"{name} = {text!r} is empty: give one or more comma-separated numbers")
    items = [x.strip() for x in text.split(",")]
    if "" in items:
        raise InputError(f"{name} = {text!r} has an empty entry: give comma-separated numbers, e.g. 4,6,8")
    vals = []
    for x in items:
        try:
            v = float(x)
        except ValueError:
            raise InputError(f"{name} = {text!r}: {x!r} is not a number") from None
        if not math.isfinite(v):
            raise InputError(f"{name} = {text!r}: {x!r} is not a finite number")
        vals.append(v)
    return tuple(vals)


def out_folder(name: str, text: str | None, files: tuple[str, ...] = ()) -> Path | None:
    """An output folder option: created now and checked writable, before any work is done; none of the `files`
    the command writes into it may be a folder there."""
    if text is None:
        return None
    if not text.strip():
        raise InputError(f"{name} = {text!r} is empty: give a folder")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise InputError(f"{name} {out}: is a file, not a folder")
    for f in files:
        if (out / f).is_dir():
            raise InputError(
                f"{name} {out}: {out / f} is a folder, where this command writes the file {f} "
                f"({', '.join(files)}); remove it or choose another folder"
            )
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise InputError(f"{name} {out}: cannot write there ({e.strerror})") from None
    return out


def out_file(name: str, text: str) -> Path:
    """An output file option: its folder created and the file checked writable, before any work is done."""
    if not text.strip():
        raise InputError(f"{name} = {text!r} is empty: give a file name")
    path = Path(text)
    if path.is_dir():
        raise InputError(f"{name} {path}: is a folder, give a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        existed = path.exists()
        with open(path, "ab"):
            pass
        if not existed:
            path.unlink()
    except OSError as e:
        raise InputError(f"{name} {path}: cannot write the file ({e.strerror})") from None
    return path


def join_negative_values(argv: list[str]) -> list[str]:
    """Write `--opt -x` as `--opt=-x` when -x is a number argparse would take for an option (-inf, -1e-3, -nan),
    or a comma-separated list of numbers that starts with a negative one (`--r-vp -0.2,0,0.2`).

    argparse recognises only plain negative numbers ('-1', '-0.5') as values; everything else that starts with a
    dash it reads as an option and then reports the option before it as missing its argument.
    """
    out: list[str] = []
    for tok in argv:
        numbers = tok.startswith("-") and all(_is_float(t) for t in tok.split(","))
        if out and out[-1].startswith("--") and "=" not in out[-1] and numbers:
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
