"""Integrals of sampled series (powers into works), fourth-order accurate, positive and negative parts apart.

The samples of a recorded step lie on the physics-step grid, with the located events in between; an event has
two samples at the same instant (one per phase), where the power may jump. Each smooth piece between such
doubled samples is integrated interval by interval with the cubic through the four nearest samples of the piece
(fewer where the piece is shorter), so a work is exact for powers that are cubic in time and accurate to O(dt^4)
otherwise (the trapezoid rule is O(dt^2), which at the default timestep is as large as the simulation's own
error). An interval whose end samples differ in sign is split at the cubic's root, so the positive and negative
parts are exact in the same sense.
"""

from __future__ import annotations

import functools

import numpy as np

_NEWTON_STEPS = 60  # safeguarded Newton steps: the root of a cubic from its chord's root, to machine precision


class SampleQuadrature:
    """The integration rule of one time grid, reused for every series sampled on it."""

    def __init__(self, t: np.ndarray) -> None:
        t = np.asarray(t, dtype=np.float64)
        self.t = t
        self.n = t.size
        self.pieces = pieces(t)
        """(first, end) sample indices of each smooth piece."""
        ranges = [np.arange(s0, s1 - 1) for s0, s1 in self.pieces]
        self.left = np.concatenate(ranges) if ranges else np.zeros(0, dtype=np.int64)
        """The left sample of each interval [t_i, t_i+1] (the intervals of every piece, in order)."""
        self.h = t[self.left + 1] - t[self.left]

    @functools.cached_property
    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(nodes, inv): the sample indices of each interval's cubic and the matrix from their values to its
        coefficients (built on first use: a grid used only for Hermite cubics never needs it)."""
        return interval_basis(self.t, self.pieces)

    def coefficients(self, p: np.ndarray) -> np.ndarray:
        """(..., intervals, 4): c0 + c1 s + c2 s^2 + c3 s^3 over each interval, s in [0, 1]: the cubic through
        the four samples of the piece nearest to the interval; p is one series (n,) or several (k, n)."""
        nodes, inv = self._basis
        return np.einsum("nij,...nj->...ni", inv, np.asarray(p, dtype=np.float64)[..., nodes])

    def intervals(self, p: np.ndarray) -> np.ndarray:
        """The integral of p over each interval."""
        return self.h * _antiderivative(self.coefficients(p), 1.0)

    def parts(self, p: np.ndarray) -> tuple[float, float, float]:
        """Positive, negative and net integral of p (its sign changes split at the interpolant's roots)."""
        pos, neg, net = self.parts_rows(np.asarray(p, dtype=np.float64)[None, :])[0]
        return float(pos), float(neg), float(net)

    def parts_rows(self, p: np.ndarray) -> np.ndarray:
        """(k, 3): `parts` of each row of p (k, n), in one pass."""
        p = np.asarray(p, dtype=np.float64)
        if self.left.size == 0:
            return np.zeros((p.shape[0], 3))
        pos, neg = _signed_parts(self.coefficients(p).reshape(-1, 4), None)
        pos_sum = np.sum(self.h * pos.reshape(p.shape[0], -1), axis=1)
        neg_sum = np.sum(self.h * neg.reshape(p.shape[0], -1), axis=1)
        return np.stack([pos_sum, neg_sum, pos_sum + neg_sum], axis=1)

    def integral_to(self, p: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The running integral of p from the first sample to each of `times` (inside the grid's span), through
        the interpolant of the interval that holds the time."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        if self.left.size == 0:
            return np.zeros(times.size)
        c = self.coefficients(p)
        j = np.clip(np.searchsorted(self.t[self.left], times, side="right") - 1, 0, self.left.size - 1)
        s = (times - self.t[self.left[j]]) / self.h[j]
        return self._cumulative(c)[self.left[j]] + self.h[j] * _antiderivative(c[j], s)

    def cumulative(self, p: np.ndarray) -> np.ndarray:
        """The running integral of p at every sample, 0 at the first (flat across an event's two samples)."""
        return self._cumulative(self.coefficients(p)) if self.n >= 2 else np.zeros(self.n)

    def _cumulative(self, c: np.ndarray) -> np.ndarray:
        inc = np.zeros(self.n)
        inc[self.left + 1] = self.h * _antiderivative(c, 1.0)
        return np.cumsum(inc)


def interval_basis(t: np.ndarray, piece_list: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """(nodes, inv) of every interval of the pieces, in order: the indices of the (at most four) samples of its
    piece nearest to it, and the matrix from their values to the cubic's coefficients (unused columns: weight 0).

    Each interval's entries are functions of its own samples only, computed for all intervals at once (a grid's
    intervals alone or several grids' side by side give the same bits)."""
    if not piece_list:
        return np.zeros((0, 4), dtype=np.int64), np.zeros((0, 4, 4))
    starts = np.array([a for a, _ in piece_list], dtype=np.int64)
    ends = np.array([b for _, b in piece_list], dtype=np.int64)
    counts = ends - starts - 1  # intervals per piece
    i = np.concatenate([np.arange(a, b - 1) for a, b in piece_list])
    s0, s1 = np.repeat(starts, counts), np.repeat(ends, counts)
    m = np.minimum(s1 - s0, 4)
    lo = np.clip(i - 1, s0, s1 - m)  # the m nodes nearest to each interval, inside the piece
    h = t[i + 1] - t[i]
    nodes = np.zeros((i.size, 4), dtype=np.int64)
    inv = np.zeros((i.size, 4, 4))
    for k in np.unique(m):
        rows = np.flatnonzero(m == k)
        nk = lo[rows][:, None] + np.arange(k)[None, :]
        s = (t[nk] - t[i[rows]][:, None]) / h[rows][:, None]  # node times in units of the interval, 0 and 1 at its ends
        inv[rows, :, :k] = _lagrange_basis(s)
        nodes[rows, :k] = nk
        nodes[rows, k:] = nk[:, :1]  # unused columns (their weights are zero)
    return nodes, inv


def _signed_parts(c: np.ndarray, group: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The positive and negative parts of each cubic's integral over [0, 1] (c: (intervals, 4)), split at the root
    where the end values differ in sign; `group` (ascending ids per interval, or None: one group) says which roots
    are found together (`_root`)."""
    total = _antiderivative(c, 1.0)
    a, b = c[:, 0], c.sum(axis=1)  # the values at the interval's ends (the samples)
    change = (a > 0.0) & (b < 0.0) | (a < 0.0) & (b > 0.0)
    pos = np.where(~change & ((a > 0.0) | (b > 0.0)), total, 0.0)
    neg = np.where(~change & ~((a > 0.0) | (b > 0.0)), total, 0.0)
    if np.any(change):
        cc = c[change]
        r = _root(cc, None if group is None else group[change])
        first = _antiderivative(cc, r)
        second = _antiderivative(cc, 1.0) - first
        starts_positive = cc[:, 0] > 0.0
        pos_c = np.where(starts_positive, first, second)
        neg_c = np.where(starts_positive, second, first)
        pos[change], neg[change] = pos_c, neg_c
    return pos, neg


def parts_of_grids(ts: list[np.ndarray], ps: list[np.ndarray]) -> np.ndarray:
    """(grids, 3): `SampleQuadrature(t).parts(p)` (positive, negative and net integral) of each grid t and its
    series p, the same bits, all grids in one pass (the interval tables side by side, each grid's roots found
    together as its own quadrature finds them, each grid's sums over its own intervals)."""
    out = np.zeros((len(ts), 3))
    offsets, piece_list, grid_of_piece = [0], [], []
    for g, t in enumerate(ts):
        for a, b in pieces(np.asarray(t, dtype=np.float64)) if len(t) >= 2 else []:
            piece_list.append((a + offsets[-1], b + offsets[-1]))
            grid_of_piece.append(g)
        offsets.append(offsets[-1] + len(t))
    if not piece_list:
        return out
    t_all = np.concatenate([np.asarray(t, dtype=np.float64) for t in ts])
    p_all = np.concatenate([np.asarray(p, dtype=np.float64) for p in ps])
    nodes, inv = interval_basis(t_all, piece_list)
    counts = np.array([b - a - 1 for a, b in piece_list], dtype=np.int64)
    group = np.repeat(np.array(grid_of_piece, dtype=np.int64), counts)
    left = np.concatenate([np.arange(a, b - 1) for a, b in piece_list])
    h = t_all[left + 1] - t_all[left]
    c = np.einsum("nij,...nj->...ni", inv, p_all[None, :][..., nodes]).reshape(-1, 4)
    pos, neg = _signed_parts(c, group)
    bounds = np.searchsorted(group, np.arange(len(ts) + 1))
    for g in range(len(ts)):
        j0, j1 = bounds[g], bounds[g + 1]
        if j1 > j0:
            pos_sum = np.sum((h[j0:j1] * pos[j0:j1]).reshape(1, -1), axis=1)
            neg_sum = np.sum((h[j0:j1] * neg[j0:j1]).reshape(1, -1), axis=1)
            out[g] = pos_sum[0], neg_sum[0], (pos_sum + neg_sum)[0]
    return out


def _lagrange_basis(s: np.ndarray) -> np.ndarray:
    """(intervals, 4 coefficients, m nodes): power-basis coefficients of each node's Lagrange polynomial.

    Column j holds c0..c3 of L_j(s) = prod_{k != j} (s - s_k) / (s_j - s_k), built by multiplying out the linear
    factors (no matrix inverse: the nodes of neighbouring intervals are close, their Vandermonde ill-conditioned).
    """
    n, m = s.shape
    out = np.zeros((n, 4, m))
    for j in range(m):
        poly = np.zeros((n, 4))
        poly[:, 0] = 1.0
        denom = np.ones(n)
        for k in range(m):
            if k == j:
                continue
            shifted = np.zeros((n, 4))
            shifted[:, 1:] = poly[:, :-1]  # poly * s
            poly = shifted - poly * s[:, k : k + 1]  # poly * (s - s_k)
            denom = denom * (s[:, j] - s[:, k])
        out[:, :, j] = poly / denom[:, None]
    return out


def pieces(t: np.ndarray) -> list[tuple[int, int]]:
    """(first, end) sample indices of each smooth piece of a time grid with at least two samples: the second
    sample of an event (a repeated instant) starts a new piece."""
    breaks = np.flatnonzero(np.diff(t) <= 0.0) + 1
    starts = np.concatenate([[0], breaks])
    ends = np.concatenate([breaks, [t.size]])
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True) if b - a >= 2]


def _antiderivative(c: np.ndarray, s) -> np.ndarray:
    return c[:, 0] * s + c[:, 1] * s**2 / 2.0 + c[:, 2] * s**3 / 3.0 + c[:, 3] * s**4 / 4.0


def _root(c: np.ndarray, group: np.ndarray | None = None) -> np.ndarray:
    """The root in (0, 1) of each cubic whose end values differ in sign: Newton from the chord's root, kept inside
    the bracket (a step that would leave it is a bisection), to machine precision.

    The roots of a group (`group`: ascending ids, None: all one group) stop together, at the first iteration where
    every one of them has converged; the others go on."""
    a, b = c[:, 0], c.sum(axis=1)
    lo, hi = np.zeros(c.shape[0]), np.ones(c.shape[0])
    r = a / (a - b)
    out = np.empty(c.shape[0])
    live = np.ones(c.shape[0], dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(_NEWTON_STEPS):
            f = c[:, 0] + r * (c[:, 1] + r * (c[:, 2] + r * c[:, 3]))
            same_as_start = (f > 0.0) == (a > 0.0)
            lo = np.where(same_as_start, r, lo)
            hi = np.where(same_as_start, hi, r)
            step = r - f / (c[:, 1] + r * (2.0 * c[:, 2] + 3.0 * r * c[:, 3]))
            new = np.where((step > lo) & (step < hi), step, 0.5 * (lo + hi))
            new = np.where(f == 0.0, r, new)  # an exact root stays
            close = np.abs(new - r) <= 4.0 * np.finfo(float).eps
            if group is None:
                if np.all(close):
                    return new
            else:
                open_groups = np.unique(group[~close])
                done = live & ~np.isin(group, open_groups)
                out[done] = new[done]
                live &= ~done
                if not live.any():
                    return out
            r = new
    out[live] = r[live]
    return out
