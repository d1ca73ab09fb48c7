"""The ground: level at y = 0, or a profile of level steps (a curb up, a drop down) for robustness tests.

A `Terrain` is piecewise constant: the ground is at 0 before the first edge, and at heights[i] from edges[i] up to
the next edge. Touch-down happens where the foot meets the ground under it; a foot that meets the vertical face of
a step (its riser) trips, and the step fails. `ground_height` is a plain function of floats, shared by the Python
machine and the native one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..controllers.validation import check_number

MAX_STEP_HEIGHT = 1.0  # m: |height| of a ground level; beyond this no gait of a 1 m leg survives anyway


def ground_height(x: float, edges: np.ndarray, heights: np.ndarray, n: int) -> float:
    """Height (m) of the ground at x for a profile of n edges (ascending) and their levels."""
    h = 0.0
    for i in range(n):
        if x >= edges[i]:
            h = heights[i]
        else:
            break
    return h


@dataclass(frozen=True)
class Terrain:
    """Level steps of the ground: at edges[i] (m, ascending) the ground goes to heights[i] (m)."""

    edges: tuple[float, ...] = ()
    heights: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        edges = tuple(check_number("terrain edge", e, "m") for e in self.edges)
        heights = tuple(check_number("terrain height", h, "m") for h in self.heights)
        if len(edges) != len(heights):
            raise ValueError(f"terrain: {len(edges)} edges but {len(heights)} heights; give one height per edge")
        for e in edges:
            if not math.isfinite(e):
                raise ValueError(f"terrain edge = {e!r} m must be finite")
        for h in heights:
            if not (math.isfinite(h) and abs(h) <= MAX_STEP_HEIGHT):
                raise ValueError(
                    f"terrain height = {h!r} m is out of range: allowed [-{MAX_STEP_HEIGHT:g}, {MAX_STEP_HEIGHT:g}] m"
                )
        if any(b <= a for a, b in zip(edges, edges[1:], strict=False)):
            raise ValueError(f"terrain edges = {edges!r} must be strictly ascending")
        object.__setattr__(self, "edges", edges)
        object.__setattr__(self, "heights", heights)

    @classmethod
    def step(cls, x_edge: float, height: float) -> Terrain:
        """One step: the ground at 0 before x_edge and at `height` (> 0 up, < 0 down) from there on."""
        return cls((x_edge,), (height,))

    @classmethod
    def random_steps(
        cls,
        rng: np.random.Generator,
        n: int = 20,
        spacing: tuple[float, float] = (2.0, 6.0),
        max_step: float = 0.02,
        start: float = 3.0,
    ) -> Terrain:
        """n level steps at random spacings (uniform in `spacing`, m) from x = `start`, each changing the height by
        a uniform amount in [-max_step, max_step] (m): a rough ground for learning (reset option of the envs)."""
        from ..controllers.validation import check_int, check_pair, check_range

        n = check_int("n", n, 0, 10_000)
        lo, hi = check_pair("spacing", spacing, 1e-3, 1e3, "m")
        max_step = check_range("max_step", max_step, 0.0, MAX_STEP_HEIGHT, "m")
        start = check_range("start", start, -1e6, 1e6, "m")
        edges = start + np.cumsum(np.concatenate([[0.0], rng.uniform(lo, hi, max(n - 1, 0))]))[:n]
        heights = np.clip(np.cumsum(rng.uniform(-max_step, max_step, n)), -MAX_STEP_HEIGHT, MAX_STEP_HEIGHT)
        return cls(tuple(float(e) for e in edges), tuple(float(h) for h in heights))

    @property
    def flat(self) -> bool:
        return not self.edges

    def height(self, x: float) -> float:
        """Ground height (m) at x."""
        return ground_height(x, np.asarray(self.edges), np.asarray(self.heights), len(self.edges))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(edges, heights) as float64 arrays (the native machine's form)."""
        return np.asarray(self.edges, dtype=np.float64), np.asarray(self.heights, dtype=np.float64)
