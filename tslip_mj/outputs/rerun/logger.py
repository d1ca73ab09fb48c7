"""The logger: TSLIP gaits and steps into one Rerun recording, from saved series or live from a simulation."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np
import rerun as rr

from ...analysis.records import gait_record
from ...controllers.virtual_point import VirtualPoint
from ...core.params import TSLIPParams
from ...core.series import SERIES_FIELDS
from ...study.storage import SavedStep
from .draw import Batch, Rows, log_static, send_rows
from .legs import logged_rows, model_label, send_step, series_styles, turned
from .options import DEFAULT_DECIMATION, DEFAULT_STEPS, FALLBACK_RRD, SinkOptions
from .sinks import Recording
from .summary import log_history, record_markdown

if TYPE_CHECKING:
    from ...analysis.gait import Gait
    from ...core.sim import Simulation

LIVE_BATCH = 50  # logged rows per send in live logging (on_sample): per-call costs dominate single rows

_FIELD = {name: i for i, name in enumerate(SERIES_FIELDS)}


def _count(name: str, value: int) -> int:
    """An integer >= 1 (not a bool); ValueError naming the option otherwise."""
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise ValueError(f"{name} = {value}: must be an integer >= 1")
    return int(value)


@dataclass
class _LiveStep:
    """The step a live simulation is in: its samples so far, the rows logged of them, the rows not sent yet,
    and the last sample (the events are found from it also in a step that is not logged)."""

    index: int = 0
    samples: list[tuple[float, ...]] = field(default_factory=list)
    logged: list[int] = field(default_factory=list)
    pending: list[int] = field(default_factory=list)
    context: tuple[TSLIPParams, VirtualPoint] | None = None  # of the last logged row
    last: tuple[float, ...] | None = None

    def next_step(self) -> None:
        self.index += 1
        self.samples, self.logged = [], []


class RerunLogger:
    """Writes TSLIP steps to one Rerun recording (its own `RecordingStream`; the global one is left alone)."""

    def __init__(
        self,
        sinks: SinkOptions,
        *,
        decimation: int = DEFAULT_DECIMATION,
        steps: int = DEFAULT_STEPS,
        live_step_every: int = 1,
        prefixes: Sequence[str] = ("",),
        recording_id: str | None = None,
        fallback_rrd: str | Path = FALLBACK_RRD,
        stream: TextIO | None = None,
    ) -> None:
        """Open the sinks and send the default blueprint.

        Args:
            sinks: file / viewer / server, any combination (at least one; ValueError otherwise).
            decimation: log every n-th physics sample (event samples always).
            steps: how many copies of the steady step `log_gait` / `log_steady` write.
            live_step_every: of a live run (`on_sample`, e.g. the controller's transient), log the motion of
                every n-th step (1: every step); the per-step summaries (`log_gait`) hold every step.
            prefixes: entity-path prefixes that will be logged (one blueprint tab each).
            recording_id: a fixed id makes the file reproducible (log_time is always off).
            fallback_rrd: the file written instead when a viewer is asked for but there is no display.
            stream: where notices go (stderr by default).
        """
        self.decimation = _count("decimation", decimation)
        self.steps = _count("steps", steps)
        self.live_step_every = _count("live_step_every", live_step_every)
        self.prefixes = tuple(prefixes)
        self.live_prefix = self.prefixes[0]
        self.sinks = sinks
        self.out = stream if stream is not None else sys.stderr
        self._recording = Recording.open(
            sinks, prefixes=self.prefixes, recording_id=recording_id, fallback_rrd=fallback_rrd, out=self.out
        )
        self._static_done: set[str] = set()
        self._live = _LiveStep()
        self._closed = False

    @property
    def rec(self) -> rr.RecordingStream:
        return self._recording.rec

    @property
    def rrd(self) -> Path | None:
        """The file the recording is written to (None: not written to a file)."""
        return self._recording.rrd

    @property
    def urls(self) -> dict[str, str]:
        """Where the recording is served: 'viewer', 'grpc', 'web'."""
        return self._recording.urls

    def __enter__(self) -> RerunLogger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- static content -------------------------------------------------------------------------------------
    def _static(self, prefix: str, params: TSLIPParams, series: Mapping[str, np.ndarray] | None = None) -> None:
        """The static scene, once per prefix (the series' styles of the model of `series`, the monopod's if None)."""
        if prefix not in self._static_done:
            self._static_done.add(prefix)
            log_static(self.rec, prefix, params, series_styles(series))

    def log_info(self, prefix: str, text: str) -> None:
        """The condition's description (markdown) at `info`."""
        self.rec.log(f"{prefix}info", rr.TextDocument(text, media_type="text/markdown"), static=True)

    # --- gaits and steps ------------------------------------------------------------------------------------
    def log_gait(self, gait: Gait, *, prefix: str = "", steps: int | None = None) -> int:
        """A gait: its description, the controller's (or solver's) convergence, `steps` copies of the steady step.

        Returns the number of steady steps logged (0 when the gait has none). The model (monopod or biped) is
        the one of the step's series fields.
        """
        series = gait.step.series if gait.step is not None else None
        self._static(prefix, gait.params, series)
        self.log_info(prefix, record_markdown(gait_record(gait), model_label(series)))
        log_history(self.rec, prefix, gait.history)
        if not gait.ok or gait.step is None or gait.step.series is None:
            return 0
        return self.log_steady(SavedStep.from_result(gait.step), gait.params, prefix=prefix, steps=steps)

    def log_steady(self, record: SavedStep, params: TSLIPParams, *, prefix: str = "", steps: int | None = None) -> int:
        """`steps` copies of a periodic step, each shifted by one stride and one step time (and with the legs
        exchanged, `legs.turned`); returns the count."""
        n = self.steps if steps is None else int(steps)
        s = record.series
        stride = float(s["x"][-1] - s["x"][0])
        period = float(s["t"][-1] - s["t"][0])
        for k in range(n):
            self.log_step(turned(record, k), params, k, t_offset=k * period, x_offset=k * stride, prefix=prefix)
        return n

    def log_step(
        self,
        record: SavedStep,
        params: TSLIPParams,
        step_index: int = 0,
        *,
        t_offset: float = 0.0,
        x_offset: float = 0.0,
        prefix: str = "",
    ) -> int:
        """One recorded step at the logger's decimation; returns the number of samples logged."""
        self._static(prefix, params, record.series)
        rows = logged_rows(record.series, self.decimation)
        batch = Batch(self.rec, prefix, record.series["t"], t_offset, step_index)
        send_step(batch, record.series, rows, rows, params, record.vp, x_offset)
        return int(rows.size)

    # --- live -----------------------------------------------------------------------------------------------
    def on_sample(self, sim: Simulation, row: Sequence[float]) -> None:
        """Live hook: `sim.run_step(..., record=True, on_sample=logger.on_sample)` logs the run as it goes.

        Reads only `row`, `sim.params` and the VP of `sim.law`. Logs every `live_step_every`-th step (the first one
        included): of it every `decimation`-th sample and every event sample, sent in batches of LIVE_BATCH rows
        and at each event; a step ends at its apex. Times are the simulation's own clock (`sim.time`). The monopod
        only: a model with several legs raises ValueError.
        """
        if sim.variant.n_legs != 1:
            raise ValueError(f"live logging draws the monopod; log the {sim.variant.name}'s recorded steps (log_step)")
        live = self._live
        i_st, i_vy = _FIELD["stance"], _FIELD["vy"]
        prev, live.last = live.last, tuple(row)
        apex = prev is not None and row[i_st] <= 0.0 and prev[i_vy] > 0.0 >= row[i_vy]
        if live.index % self.live_step_every == 0:
            event = apex or (prev is not None and (prev[i_st] > 0.0) != (row[i_st] > 0.0))
            live.samples.append(live.last)
            i = len(live.samples) - 1
            if i % self.decimation == 0 or event:
                live.logged.append(i)
                live.pending.append(i)
                live.context = (sim.params, getattr(sim.law, "vp", VirtualPoint(0.0)))
            if event or len(live.pending) >= LIVE_BATCH:
                self._flush_live()
        if apex:
            live.next_step()

    def _flush_live(self) -> None:
        """Send the live rows not sent yet."""
        live = self._live
        if not live.pending or live.context is None:
            return
        params, vp = live.context
        arr = np.array(live.samples)
        s = {name: arr[:, j] for j, name in enumerate(SERIES_FIELDS)}
        self._static(self.live_prefix, params)
        batch = Batch(self.rec, self.live_prefix, s["t"], 0.0, live.index)
        pending, logged = np.array(live.pending, dtype=np.int64), np.array(live.logged, dtype=np.int64)
        send_rows(batch, Rows(s, pending, logged, params, vp, 0.0))
        live.pending = []

    # --- end ------------------------------------------------------------------------------------------------
    def close(self) -> None:
        """Send what is left, keep serving for `serve_seconds` (or until Ctrl-C) when serving, close the sinks."""
        if self._closed:
            return
        self._closed = True
        self._flush_live()
        self._recording.close()
