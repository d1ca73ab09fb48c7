"""Parameter validation shared by the controllers, the simulation, the study and the environments.

Each check returns the value (numbers as a Python float, -0.0 as 0.0) or raises a ValueError that names the
parameter, the value and what is allowed. Types are strict: a bool is not a number, a string of digits is not a
number, a number is not a bool.
"""

from __future__ import annotations

import math
import numbers
from typing import Any


def check_number(name: str, value: Any, unit: str = "") -> float:
    """`value` as a float if it is a real number (not a bool, not a string), else a ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        u = f" in {unit}" if unit else ""
        raise ValueError(f"{name} = {value!r} must be a number{u}, not {type(value).__name__}")
    return float(value) + 0.0  # + 0.0 turns -0.0 into 0.0


def check_range(
    name: str,
    value: Any,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return `value` as float if it is a number in the range, else raise a ValueError that names all three."""
    v = check_number(name, value, unit)
    ok = math.isfinite(v)
    ok = ok and (v > low if low_open else v >= low)
    ok = ok and (v < high if high_open else v <= high)
    if not ok:
        lo = "(" if low_open else "["
        hi = ")" if high_open else "]"
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} = {value!r}{u} is out of range: allowed {lo}{low:g}, {high:g}{hi}{u}")
    return v


def check_int(name: str, value: Any, low: int, high: int) -> int:
    """An integer (not a bool) in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= value <= high:
        raise ValueError(f"{name} = {value!r} must be an integer in [{low}, {high}]")
    return int(value)


def check_bool(name: str, value: Any) -> bool:
    """True or False (numpy's bool too), nothing else."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ValueError(f"{name} = {value!r} must be True or False")
    return bool(value)


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """Return `value` if it is one of `choices`, else raise a ValueError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} = {value!r} is not allowed: choose one of {', '.join(choices)}")
    return value


def check_pair(name: str, value: Any, low: float, high: float, unit: str = "") -> tuple[float, float]:
    """A (low, high) interval inside [low, high] with value[0] <= value[1], else a ValueError naming it."""
    u = f" {unit}" if unit else ""
    try:
        a, b = value
        a, b = check_number(name, a), check_number(name, b)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} must be a pair (low, high) of numbers{u}") from None
    if not (math.isfinite(a) and math.isfinite(b) and low <= a <= b <= high):
        raise ValueError(f"{name} = {value!r}{u} must satisfy {low:g} <= low <= high <= {high:g}{u}")
    return a, b
