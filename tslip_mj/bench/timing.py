"""How the benchmarks time things: best of interleaved rounds, printed as ratios (the machines are shared)."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Line:
    """One measurement and, when it is compared, the value it is compared with (same unit)."""

    label: str
    value: float
    unit: str
    ref: float | None = None
    ref_label: str = ""

    @property
    def ratio(self) -> float:
        return self.value / self.ref if self.ref else math.nan

    def format(self) -> str:
        text = f"{self.label:<62}{self.value:>11.4g} {self.unit:<9}"
        if self.ref is not None and self.ref > 0:
            text += f" = {self.ratio:7.3f} x {self.ref_label} ({self.ref:.4g} {self.unit})"
        return text


def interleaved_best(fns: dict[str, Callable[[], float]], rounds: int) -> dict[str, float]:
    """Each fn returns its own elapsed seconds; run them in alternating order, `rounds` times: the best of each."""
    best = dict.fromkeys(fns, math.inf)
    names = list(fns)
    for i in range(rounds):
        for name in names if i % 2 == 0 else names[::-1]:
            best[name] = min(best[name], fns[name]())
    return best


def rate(fn: Callable[[], None], seconds: float) -> float:
    """Calls of fn per second over about `seconds` of wall time."""
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        el = time.perf_counter() - t0
        if el >= seconds:
            return n / el


def cores() -> str:
    n = os.cpu_count() or 1
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = n
    load = ", load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()) if hasattr(os, "getloadavg") else ""
    return f"{n} cores ({usable} usable{load})"
