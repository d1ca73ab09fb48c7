"""The hybrid machine's loops: an apex-to-apex step (`run_loop`), a control period (`advance_for`), and batches of
simulations in numba's threads (each simulation its own model: event location writes its timestep). They call
`kernels.advance` (one physics step with its events) and are, like it, plain functions compiled by numba.
"""

from __future__ import annotations

import numba
import numpy as np

from .. import capi
from ..capi import O_MOCAP
from ..jit import jit
from .events import pl, sl
from .kernels import advance, healthy, sample
from .layout import (
    EV_FAIL,
    EV_NO_APEX,
    EV_NONE,
    EV_SECTION,
    EV_TD,
    EV_TO,
    P_DT,
    P_HEALTH_EVERY,
    P_MAX_STEP_TIME,
    P_NMOCAP,
    P_STEP_EPS,
    PL_MOCAP,
    S_NEV,
    S_NROWS,
    S_RECORD,
    S_STATUS,
    S_T0,
    S_T_END,
    S_TIME,
    SL_T_TD,
    SL_T_TO,
    SL_TD_FOOTX,
    ST_FAIL,
    ST_NO_APEX,
    ST_OK,
    ST_ROWS_FULL,
    ST_TIMEOUT,
    ST_UNHEALTHY,
)


@jit
def run_loop(m, d, OFF, P, S, saved, rows, ev, edges, heights):
    """One step from after its first sample to the next section or a failure; returns the status.

    `ev` collects the step's events: (time from the start, code, row of the sample after it, leg)."""
    t0 = S[S_T0]
    n_steps = 0
    mocap = capi.f64_array(d, OFF[O_MOCAP], 3 * int(P[P_NMOCAP]))
    record = S[S_RECORD] != 0.0
    while True:
        if S[S_TIME] - t0 > P[P_MAX_STEP_TIME]:
            S[S_STATUS] = ST_TIMEOUT
            break
        _, event, leg = advance(m, d, OFF, P, S, saved, rows, edges, heights, np.inf)
        t = S[S_TIME] - t0
        if event == EV_FAIL:
            S[S_STATUS] = ST_FAIL
            break
        if event != EV_NONE:
            k = int(S[S_NEV])
            if k < ev.shape[0]:
                ev[k, 0] = t
                ev[k, 1] = EV_TO if event == EV_NO_APEX else event
                ev[k, 2] = S[S_NROWS]
                ev[k, 3] = leg
            S[S_NEV] = k + 1
        if event == EV_TD:
            S[sl(leg) + SL_T_TD] = t
            S[sl(leg) + SL_TD_FOOTX] = mocap[3 * int(P[pl(leg) + PL_MOCAP])]
        elif event == EV_TO or event == EV_NO_APEX:
            S[sl(leg) + SL_T_TO] = t
            if event == EV_NO_APEX:
                S[S_STATUS] = ST_NO_APEX
                if record:
                    sample(m, d, OFF, P, S, rows)
                break
        elif event == EV_SECTION:
            S[S_T_END] = t
            S[S_STATUS] = ST_OK
            if record:
                sample(m, d, OFF, P, S, rows)
            break
        if record:
            sample(m, d, OFF, P, S, rows)
            if S[S_STATUS] == ST_ROWS_FULL:
                break
        n_steps += 1
        if event != EV_NONE or n_steps % int(P[P_HEALTH_EVERY]) == 0:
            if not healthy(d, OFF, P, edges, heights):
                S[S_STATUS] = ST_UNHEALTHY
                break
    return int(S[S_STATUS])


@jit
def advance_for(m, d, OFF, P, S, saved, rows, edges, heights, duration):
    """Steps for `duration`, stopping after an event; returns (time advanced, event, leg)."""
    elapsed = 0.0
    while duration - elapsed > P[P_STEP_EPS] * P[P_DT]:
        h, event, leg = advance(m, d, OFF, P, S, saved, rows, edges, heights, duration - elapsed)
        elapsed += h
        if event != EV_NONE:
            return elapsed, event, leg
    return elapsed, EV_NONE, -1


# --- many simulations at once -------------------------------------------------------------------------------------
@jit(parallel=True)
def run_loops(ms, ds, OFF, Ps, Ss, saveds, evs, edges, heights, n_edges):
    """run_loop of every simulation (no recording), spread over numba's threads."""
    n = ms.shape[0]
    out = np.zeros(n, dtype=np.int64)
    rows = np.empty((0, 1))
    for i in numba.prange(n):
        k = n_edges[i]
        out[i] = run_loop(ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, evs[i], edges[i, :k], heights[i, :k])
    return out


@jit(parallel=True)
def run_loops_recorded(ms, ds, OFF, Ps, Ss, saveds, rows, evs, edges, heights, n_edges):
    """run_loop of every simulation, each recording into its own rows[i] (begun with its first sample), spread
    over numba's threads."""
    n = ms.shape[0]
    out = np.zeros(n, dtype=np.int64)
    for i in numba.prange(n):
        k = n_edges[i]
        out[i] = run_loop(ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows[i], evs[i], edges[i, :k], heights[i, :k])
    return out


@jit
def advance_for_many_serial(ms, ds, OFF, Ps, Ss, saveds, edges, heights, n_edges, left, pieces, events, legs):
    """advance_for_many one simulation after the other (a small batch: waking threads costs more than it gives)."""
    rows = np.empty((0, 1))
    for i in range(ms.shape[0]):
        k = n_edges[i]
        h, ev, leg = advance_for(
            ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, edges[i, :k], heights[i, :k], left[i]
        )
        pieces[i] = h
        events[i] = ev
        legs[i] = leg


@jit(parallel=True)
def advance_for_many(ms, ds, OFF, Ps, Ss, saveds, edges, heights, n_edges, left, pieces, events, legs):
    """advance_for(left[i]) of every simulation, spread over numba's threads: piece lengths, events, legs out."""
    n = ms.shape[0]
    rows = np.empty((0, 1))
    for i in numba.prange(n):
        k = n_edges[i]
        h, ev, leg = advance_for(
            ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, edges[i, :k], heights[i, :k], left[i]
        )
        pieces[i] = h
        events[i] = ev
        legs[i] = leg
