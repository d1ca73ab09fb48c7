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
import sys
import time
from pathlib import Path

from .. import fileio
from ..core.status import Status
from . import robust_table, schema, storage, tables
from .layout import check_out
from .spec import CODE_KEYS, RobustOptions, StudySpec, provenance
from .tasks import EXTRAS, EXTRAS_SPEED, chain_task, extras_id, extras_task, robust_key, robust_task, tune_task
from .workers import make_executor, shutdown_executor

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
    hashes under which finished results are accepted (this code's, and with `reuse_stale` those of the code that
    computed the folder's results: another version or other sources, `StudySpec.inputs`), and a notice for the
    user ('' if none).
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
        old_inputs = old.get("inputs") if isinstance(old.get("inputs"), dict) else {}
        diff = _diff(_study_inputs(old_inputs), _study_inputs(mine["inputs"]))
        if diff:
            raise ValueError(
                f"{root} holds a study with other inputs ({'; '.join(diff[:6])}); "
                "choose another --out folder or delete this one"
            )
        theirs, ours = _code_name(old_inputs), _code_name(mine["inputs"])
        if reuse_stale:
            accepted = (str(old.get("inputs_hash")),)
            notice = f"{root}: reusing the results of {theirs} (--reuse-stale); this is {ours}"
        else:
            notice = (
                f"{root}: its results were computed by {theirs}, this is {ours}: they are computed again "
                "(--reuse-stale keeps them)"
            )
    if old is not None and old.get("inputs_hash") in (mine["inputs_hash"], *accepted):
        conditions |= {tuple(c) for c in old.get("conditions", [])}
    mine["conditions"] = sorted(conditions)
    if accepted:  # the folder still holds the other code's results: keep saying so
        mine["inputs"], mine["inputs_hash"] = old["inputs"], old["inputs_hash"]
    fileio.write_json(path, mine)
    return sorted(conditions), accepted, notice


def _study_inputs(inputs: dict) -> dict:
    """The inputs without the keys that name the code."""
    return {k: v for k, v in inputs.items() if k not in CODE_KEYS}


def _code_name(inputs: dict) -> str:
    """'tslip-mj 0.2.0 (sources 1a2b3c4d5e6f7a8b)'; a manifest of 0.1 names no version nor digest."""
    digest = inputs.get("code_digest")
    return f"tslip-mj {inputs.get('code_version', '0.1.0')}" + (f" (sources {digest})" if digest else "")


def _diff(a, b, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _diff(x, y, f"{prefix}{k}.")
        elif x != y:
            out.append(f"{prefix}{k}: {x!r} -> {y!r}")
    return out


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


def table_records(
    root: Path, spec: StudySpec, conditions, hashes: tuple[str, ...], known: dict[str, dict] | None = None
) -> list[dict]:
    """The record of every condition, sorted by speed then r_VP (missing ones as errors); `known` holds records
    already read in this run (condition id -> record)."""
    known = known or {}
    out = []
    for v, r in sorted(conditions):
        cid = storage.condition_id(v, r)
        rec = known.get(cid) or storage.read_result(root, cid, hashes)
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
    controller: bool = False,
) -> Path:
    """Run (or resume) a study into `out`; return the path of results.csv. With `robust`, then the robustness
    test of every condition with a gait (robust/<id>.json, robustness.csv), resumable like the rest; with
    `controller`, the controller runs of every condition with a gait (controller/<id>.json, controller.csv)."""
    out = check_out(out)
    own = executor is None
    client = None
    if own:  # a Dask scheduler is reached before anything is written; local workers start with the first task
        executor, client = make_executor(workers, scheduler)
    try:
        try:
            subs = (storage.DAMPING_DIR, storage.CONDITIONS_DIR, storage.EXTRAS_DIR, robust_table.ROBUST_DIR)
            for sub in subs + (("controller",) if controller else ()):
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
            table, hashes = _run_locked(spec, out, executor, progress, extras, reuse_stale)
            if robust is not None:
                _run_robust(spec, out, executor, progress, robust, hashes)
            if controller:
                _run_controller(spec, out, executor, progress, hashes)
            return table
        finally:
            lock.release()
    finally:
        if own:
            shutdown_executor(executor, client)


def _pass(spec, out, executor, progress, desc: str, what: str, read_saved, task, hashes, args=()) -> list[dict]:
    """One pass over every condition that has a gait (a result under one of the accepted input `hashes`):
    `task(spec, v, r, c, out, *args)` in the executor where `read_saved(out, cid, on_problem)` has no result, then
    the saved records in the grid's order. A task that raises is named on stderr; the others go on (that condition
    has no row)."""
    from tqdm import tqdm

    def problem(m: str) -> None:
        print(f"tslip study: {m}", file=sys.stderr)

    todo, done = [], []
    for v, r in spec.conditions:
        cid = storage.condition_id(v, r)
        rec = storage.read_result(out, cid, hashes)
        if rec is None or rec["status"] != Status.OK:
            continue
        if read_saved(out, cid, problem):
            done.append(cid)
        else:
            todo.append((v, r, rec["params"]["c"]))
    errors = []
    bar = tqdm(total=len(todo) + len(done), initial=len(done), desc=desc, unit=" conditions",
               disable=not progress, file=sys.stderr)  # fmt: skip
    try:
        pending = {executor.submit(task, spec, v, r, c, str(out), *args): (v, r) for v, r, c in todo}
        for fut in cf.as_completed(pending):
            v, r = pending[fut]
            try:
                fut.result()
            except Exception as e:
                errors.append(f"{what} at {v:g} m/s, r_VP {r:+g} m raised {type(e).__name__}: {e}")
            bar.update(1)
    finally:
        bar.close()
    for e in errors:
        problem(e)
    saved = (read_saved(out, storage.condition_id(v, r), None) for v, r in sorted(spec.conditions))
    return [rec for rec in saved if rec is not None]


def _run_robust(spec, out, executor, progress, options: RobustOptions, hashes: tuple[str, ...]) -> Path:
    """The robustness test of every condition that has a gait, then robustness.csv from the saved results. A saved
    test is kept if its key is that of one of the accepted input `hashes` (with --reuse-stale, the other code's)."""
    keys = tuple(robust_key(spec, options.trials, options.seed, h) for h in hashes)
    recs = _pass(
        spec, out, executor, progress, "robustness", "robustness",
        lambda root, cid, on_problem: robust_table.read_robust(root, cid, keys, on_problem=on_problem),
        robust_task, hashes, (options.trials, options.seed),
    )  # fmt: skip
    return robust_table.write_robust_table(out / robust_table.ROBUST_TABLE_FILE, recs)


def _run_controller(spec, out, executor, progress, hashes: tuple[str, ...]) -> Path:
    """The controller runs (`controller_table.RUNS`) of every condition that has a gait, then controller.csv; saved
    runs are kept as in `_run_robust`."""
    from . import controller_table as ct

    keys = tuple(ct.controller_key(h) for h in hashes)
    recs = _pass(
        spec, out, executor, progress, "controller", "controller runs",
        lambda root, cid, on_problem: ct.read_controller(root, cid, keys, on_problem=on_problem),
        ct.controller_task, hashes,
    )  # fmt: skip
    return ct.write_controller_table(out / ct.CONTROLLER_TABLE_FILE, recs)


def _run_locked(spec, out, executor, progress, extras, reuse_stale) -> tuple[Path, tuple[str, ...]]:
    """The sweep: results.csv, and the input hashes whose results it accepted (this code's, and with `reuse_stale`
    the folder's)."""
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

    # A finished condition does not change during the run: each is read once, and only the unfinished ones are
    # looked at again. Broken files are named once, before the workers recompute them.
    cids = {(v, r): storage.condition_id(v, r) for v, r in spec.conditions}
    finished: dict[str, dict] = {}

    def scan(on_problem=None) -> None:
        for cid in cids.values():
            if cid not in finished:
                rec = storage.read_result(out, cid, hashes, on_problem=on_problem)
                if rec is not None:
                    finished[cid] = rec

    scan(problem)
    extras_speed = min(spec.speeds, key=lambda v: abs(v - EXTRAS_SPEED)) if extras and spec.model == "monopod" else None
    extras_done = extras_speed is None or all(
        storage.read_result(out, extras_id(name, extras_speed, r), hashes, storage.EXTRAS_DIR, problem) is not None
        for name, r in EXTRAS
    )
    todo = [
        v
        for v in spec.speeds
        if any(cids[(v, r)] not in finished for r in spec.r_vp) or (v == extras_speed and not extras_done)
    ]
    for v in todo:
        damping_problem(out, v, hashes, problem)
    tuned = len(spec.speeds) - len(todo)
    bar.update(tuned, len(finished), sum(r["status"] != Status.OK for r in finished.values()))
    errors: list[str] = []
    if todo:  # a finished study submits nothing, so no worker starts

        def refresh() -> None:
            scan()
            bar.update(tuned, len(finished), sum(r["status"] != Status.OK for r in finished.values()))

        try:
            pending = {executor.submit(tune_task, spec, v, str(out), accepted): ("tune", v) for v in todo}
            while pending:
                done, _ = cf.wait(pending, timeout=PROGRESS_PERIOD, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    kind, v = pending.pop(fut)
                    try:
                        res = fut.result()
                    except Exception as e:  # a task that raised: the study goes on, the rows say 'error'
                        errors.append(f"{kind} task at {v:g} m/s raised {type(e).__name__}: {e}")
                        continue
                    if kind != "tune":
                        continue
                    tuned += 1
                    if v == extras_speed and not extras_done:
                        for name, r in EXTRAS:
                            f3 = executor.submit(extras_task, spec, name, v, r, res["c"], str(out), accepted)
                            pending[f3] = ("extra", v)
                    for sign in (1.0, -1.0):
                        radii = sorted((r for r in spec.r_vp if r * sign > 0), key=abs)
                        if any(cids[(v, r)] not in finished for r in radii):
                            f2 = executor.submit(
                                chain_task, spec, v, res["c"], res.get("orbit0"), radii, str(out), accepted
                            )
                            pending[f2] = ("chain", v)
                refresh()
        except BaseException:
            for fut in pending:  # interrupted: drop the queued tasks (finished work is already on disk)
                fut.cancel()
            raise
        finally:
            bar.close()
    else:
        bar.close()
    for e in errors:
        print(f"tslip study: {e}", file=sys.stderr)
    table = table_records(out, spec, conditions, hashes, finished)
    return tables.write_table(out / storage.TABLE_FILE, table), hashes


def damping_problem(root: Path, speed: float, hashes: tuple[str, ...], on_problem) -> None:
    """Name a damping/<speed>.json that cannot be used (it is tuned again)."""
    path = storage.damping_file(root, speed)
    try:
        rec = storage.read_json(path)
    except storage.UnreadableFile as e:
        on_problem(f"{e}: the damping at {speed:g} m/s is tuned again")
        return
    if rec is not None and rec.get("inputs_hash") in hashes:
        found = schema.problems(rec, schema.DAMPING)
        if found:
            on_problem(f"{path}: {schema.describe(found)}: the damping at {speed:g} m/s is tuned again")
