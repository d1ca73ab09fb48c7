"""The study's driver: damping tuned per speed, then the periodic gait of every (speed, r_VP) condition.

Execution: one task per speed tunes c; then, per speed and per sign of r_VP, one task walks the radii
outwards from the r_VP = 0 orbit and writes every condition as soon as it is solved (`tslip_mj.study.tasks`).
Tasks run on a `concurrent.futures` executor: a local process pool by default, or a Dask cluster's executor,
through the same code. Tasks write their results into the study folder themselves, so Dask workers must see that
folder (one machine, or a shared file system).

Resuming and sharing a folder: a rerun reuses every finished condition and recomputes none; a broken file (a
truncated result.json, a missing steady_step.npz) is named and its condition computed again; results of another
version of this package are computed again unless `reuse_stale`; a folder holding a study with other inputs is
refused; a second grid run into the same folder (same inputs) adds its conditions, and the table lists all of
them. One study writes to a folder at a time (a lock); the worker processes end with the study.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from .. import fileio
from ..core.status import Status
from . import robust_table, storage
from .spec import StudySpec, provenance
from .tasks import EXTRAS, EXTRAS_SPEED, chain_task, extras_task, robust_key, robust_task, tune_task

PROGRESS_PERIOD = 1.0  # s between progress refreshes


class Progress:
    """A progress bar on stderr (tqdm): conditions done and without a gait, elapsed time and time left.

    The time left is computed from the finished work (the damping tunings and the conditions: a tuning costs
    about what one condition costs) over the elapsed time, so it does not swing with single results.
    """

    def __init__(self, n_tunes: int, n_conditions: int, stream=sys.stderr, enabled: bool = True) -> None:
        from tqdm import tqdm

        self.n_tunes, self.n_conditions = n_tunes, n_conditions
        self.t0 = time.monotonic()
        fmt = "{desc} {bar} {n_fmt}/{total_fmt} conditions [{elapsed}{postfix}]"
        self.bar = tqdm(total=n_conditions, file=stream, bar_format=fmt, disable=not enabled, desc="tslip study")
        self.update(0, 0, 0)

    def update(self, tuned: int, done: int, failed: int) -> None:
        work_total = self.n_tunes + self.n_conditions
        work_done = tuned + done
        elapsed = time.monotonic() - self.t0
        if 0 < work_done < work_total:
            left = f", ~{elapsed / work_done * (work_total - work_done):.0f} s left"
        else:
            left = ""
        self.bar.n = done
        stage = f"tuning damping {tuned}/{self.n_tunes}" if tuned < self.n_tunes else "tuned"
        self.bar.set_postfix_str(f"{stage}, {failed} without gait{left}", refresh=False)
        self.bar.refresh()

    def write(self, text: str) -> None:
        self.bar.write(text, file=sys.stderr)

    def close(self) -> None:
        self.bar.close()


def check_manifest(root: Path, spec: StudySpec, reuse_stale: bool = False) -> tuple[list, tuple[str, ...], str]:
    """Refuse a folder that holds a study with other inputs; merge this grid into the folder's manifest.

    Returns the conditions of the folder (this grid's and those of earlier runs with the same inputs), the
    hashes under which finished results are accepted (this version's, and with `reuse_stale` the older
    version's), and a notice for the user ('' if none).
    """
    path = root / storage.MANIFEST_FILE
    try:
        old = storage.read_json(path)
    except storage.UnreadableFile as e:
        raise ValueError(
            f"{e}; it records which inputs the folder's results belong to: delete it to reuse the folder (each "
            "condition is checked against its own inputs again) or choose another --out folder"
        ) from None
    mine = {"inputs": spec.inputs(), "inputs_hash": spec.inputs_hash()}
    conditions = {tuple(c) for c in spec.conditions}
    accepted: tuple[str, ...] = ()
    notice = ""
    if old is not None and old.get("inputs_hash") != mine["inputs_hash"]:
        old_inputs = old.get("inputs", {})
        old_version = old_inputs.get("code_version", "0.1.0")
        if _diff(old_inputs, spec.inputs(old_version)):
            diff = _diff(old_inputs, mine["inputs"])
            raise ValueError(
                f"{root} holds a study with other inputs ({'; '.join(diff[:6])}); "
                "choose another --out folder or delete this one"
            )
        if reuse_stale:
            accepted = (spec.inputs_hash(old_version),)
            notice = f"{root}: reusing the results of tslip-mj {old_version} (--reuse-stale)"
        else:
            notice = (
                f"{root}: its results were computed by tslip-mj {old_version}, this is "
                f"{mine['inputs']['code_version']}: they are computed again (--reuse-stale keeps them)"
            )
    if old is not None and old.get("inputs_hash") in (mine["inputs_hash"], *accepted):
        conditions |= {tuple(c) for c in old.get("conditions", [])}
    mine["conditions"] = sorted(conditions)
    if accepted:  # the folder still holds the older version's results: keep saying so
        mine["inputs"], mine["inputs_hash"] = old["inputs"], old["inputs_hash"]
    fileio.write_json(path, mine)
    return sorted(conditions), accepted, notice


def _diff(a, b, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _diff(x, y, f"{prefix}{k}.")
        elif x != y:
            out.append(f"{prefix}{k}: {x!r} -> {y!r}")
    return out


def _end_with_parent(parent: int) -> None:
    """Worker initializer: the worker ends when the study's process ends (also when it is killed)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: the kernel kills us when the parent dies
        except (OSError, AttributeError):
            pass

    def watch() -> None:  # elsewhere (and as a second line): poll the parent
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(1.0)

    threading.Thread(target=watch, daemon=True, name="end-with-parent").start()
    if os.getppid() != parent:  # the parent died before the line above ran
        os._exit(1)


def make_executor(workers: int | None = None, scheduler: str | None = None):
    """A concurrent.futures executor: local processes, or a Dask cluster's executor; and the Dask client."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--scheduler needs dask.distributed: pip install 'tslip-mj[dask]'") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise ValueError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({e})") from None
        return client.get_executor(pure=False), client
    import multiprocessing as mp

    n = workers or os.cpu_count() or 1
    pool = cf.ProcessPoolExecutor(
        max_workers=n, mp_context=mp.get_context("spawn"), initializer=_end_with_parent, initargs=(os.getpid(),)
    )
    return pool, None


def _shutdown(executor: cf.Executor, client) -> None:
    """Stop a pool this study made: wait for running tasks, drop the queued ones (Dask: close its client)."""
    if client is not None:  # dask's executor has no cancel_futures
        executor.shutdown(wait=True)
        client.close()
    else:
        executor.shutdown(wait=True, cancel_futures=True)


def missing_record(spec: StudySpec, v: float, r: float) -> dict:
    """The record of a condition that has no result (its task failed): status 'error', never a silent gap."""
    return {
        "condition_id": storage.condition_id(v, r),
        "status": Status.ERROR,
        "reason": "no result was written for this condition (its task raised; see the study log)",
        "params": {**{k: getattr(spec.params, k) for k in ("m", "J", "k", "l0", "r_hc")}, "c": None}
        | {"damping": spec.damping, "r_vp": r, "speed": v, "lean_deg": spec.lean_deg},
        "theta_td_deg": None,
        "theta_vp_deg": None,
        "apex": {"y": None, "x_dot": None, "theta_deg": None, "theta_dot_deg_s": None},
        "floquet_abs_max": None,
        "metrics": {},
        "provenance": provenance(spec.config),
    }


def table_records(root: Path, spec: StudySpec, conditions, hashes: tuple[str, ...]) -> list[dict]:
    """The record of every condition, sorted by speed then r_VP (missing ones as errors)."""
    out = []
    for v, r in sorted(conditions):
        rec = storage.read_result(root, storage.condition_id(v, r), hashes)
        out.append(rec if rec is not None else missing_record(spec, v, r))
    return out


def run_study(
    spec: StudySpec,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
    extras: bool = True,
    reuse_stale: bool = False,
    robust: RobustOptions | None = None,
) -> Path:
    """Run (or resume) a study into `out`; return the path of results.csv. With `robust`, then the robustness
    test of every condition with a gait (robust/<id>.json, robustness.csv), resumable like the rest."""
    out = Path(out)
    if str(out) in ("", "."):
        raise ValueError(f"--out {str(out)!r}: give the study's own folder (e.g. results/study)")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file, not a folder")
    if out.is_dir() and (out / storage.RESULT_FILE).exists():
        raise ValueError(f"--out {out}: a `tslip run --out` folder (one condition), not a study folder")
    try:
        for sub in (storage.DAMPING_DIR, storage.CONDITIONS_DIR, storage.EXTRAS_DIR, robust_table.ROBUST_DIR):
            (out / sub).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--out {out}: cannot create the folder ({e.strerror})") from None
    lock = fileio.FolderLock(out)
    try:
        lock.acquire()
    except BlockingIOError:
        raise ValueError(
            f"--out {out}: another `tslip study` is writing to this folder ({lock.holder()}); "
            "wait for it to finish or choose another --out folder"
        ) from None
    try:
        table = _run_locked(spec, out, workers, scheduler, executor, progress, extras, reuse_stale)
        if robust is not None:
            _run_robust(spec, out, workers, scheduler, executor, progress, robust)
        return table
    finally:
        lock.release()


@dataclass(frozen=True)
class RobustOptions:
    """Settings of `tslip study --robust`: kicked apexes per condition and the Sobol seed."""

    trials: int = 32
    seed: int = 0


def _run_robust(spec, out, workers, scheduler, executor, progress, options: RobustOptions) -> Path:
    """The robustness test of every condition that has a gait, then robustness.csv from the saved results."""
    from tqdm import tqdm

    hashes = (spec.inputs_hash(),)
    key = robust_key(spec, options.trials, options.seed)
    todo, done = [], []
    for v, r in spec.conditions:
        cid = storage.condition_id(v, r)
        rec = storage.read_result(out, cid, hashes)
        if rec is None or rec["status"] != Status.OK:
            continue
        if robust_table.read_robust(out, cid, key, on_problem=lambda m: print(f"tslip study: {m}", file=sys.stderr)):
            done.append(cid)
        else:
            todo.append((v, r, rec["params"]["c"]))
    own = executor is None
    client = None
    if own and todo:
        executor, client = make_executor(workers, scheduler)
    errors = []
    bar = tqdm(total=len(todo) + len(done), initial=len(done), desc="robustness", unit=" conditions",
               disable=not progress, file=sys.stderr)  # fmt: skip
    try:
        pending = {
            executor.submit(robust_task, spec, v, r, c, str(out), options.trials, options.seed): (v, r)
            for v, r, c in todo
        }
        for fut in cf.as_completed(pending):
            v, r = pending[fut]
            try:
                fut.result()
            except Exception as e:  # the others go on; this condition has no robustness row
                errors.append(f"robustness at {v:g} m/s, r_VP {r:+g} m raised {type(e).__name__}: {e}")
            bar.update(1)
    finally:
        bar.close()
        if own and todo:
            _shutdown(executor, client)
    for e in errors:
        print(f"tslip study: {e}", file=sys.stderr)
    recs = []
    for v, r in sorted(spec.conditions):
        rec = robust_table.read_robust(out, storage.condition_id(v, r), key)
        if rec is not None:
            recs.append(rec)
    return robust_table.write_robust_table(out / robust_table.ROBUST_TABLE_FILE, recs)


def _run_locked(spec, out, workers, scheduler, executor, progress, extras, reuse_stale) -> Path:
    conditions, accepted, notice = check_manifest(out, spec, reuse_stale)
    hashes = (spec.inputs_hash(), *accepted)
    bar = Progress(len(spec.speeds), len(spec.conditions), enabled=progress)
    if notice:
        bar.write(f"tslip study: {notice}")
    problems: set[str] = set()

    def problem(message: str) -> None:
        if message not in problems:
            problems.add(message)
            bar.write(f"tslip study: {message}")

    # broken files are named once, before the workers recompute them
    cids = [storage.condition_id(v, r) for v, r in spec.conditions]
    for cid in cids:
        storage.read_result(out, cid, hashes, on_problem=problem)
    own = executor is None
    client = None
    if own:
        executor, client = make_executor(workers, scheduler)
    tuned = 0

    def refresh() -> None:
        recs = [storage.read_result(out, cid, hashes) for cid in cids]
        done = [r for r in recs if r is not None]
        bar.update(tuned, len(done), sum(r["status"] != Status.OK for r in done))

    errors: list[str] = []
    extras_speed = min(spec.speeds, key=lambda v: abs(v - EXTRAS_SPEED)) if extras else None
    try:
        pending = {executor.submit(tune_task, spec, v, str(out), accepted): ("tune", v) for v in spec.speeds}
        while pending:
            finished, _ = cf.wait(pending, timeout=PROGRESS_PERIOD, return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                kind, v = pending.pop(fut)
                try:
                    res = fut.result()
                except Exception as e:  # a task that raised: the study goes on, the rows say 'error'
                    errors.append(f"{kind} task at {v:g} m/s raised {type(e).__name__}: {e}")
                    continue
                if kind != "tune":
                    continue
                tuned += 1
                if v == extras_speed:
                    for name, r in EXTRAS:
                        f3 = executor.submit(extras_task, spec, name, v, r, res["c"], str(out), accepted)
                        pending[f3] = ("extra", v)
                for sign in (1.0, -1.0):
                    radii = sorted((r for r in spec.r_vp if r * sign > 0), key=abs)
                    if radii:
                        f2 = executor.submit(
                            chain_task, spec, v, res["c"], res.get("orbit0"), radii, str(out), accepted
                        )
                        pending[f2] = ("chain", v)
            refresh()
    finally:
        bar.close()
        if own:
            _shutdown(executor, client)
    for e in errors:
        print(f"tslip study: {e}", file=sys.stderr)
    return storage.write_table(out / storage.TABLE_FILE, table_records(out, spec, conditions, hashes))
