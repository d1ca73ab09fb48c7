"""The study's worker processes: a local pool (or a Dask cluster's executor), started before the heavy imports.

This module imports nothing of the package, so a command can start its workers first: `start_workers` makes the
pool and has each worker import the study's tasks (`warm_up`) while the command itself still imports and checks
its folder. Every worker ends with the process that started it.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import os
import signal
import sys
import threading
import time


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
        except (ValueError, TypeError) as e:
            raise ValueError(
                f"--scheduler {scheduler!r}: not the address of a Dask scheduler ({e}); give one such as "
                "tcp://127.0.0.1:8786"
            ) from None
        except (OSError, TimeoutError) as e:
            raise ValueError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({e})") from None
        return client.get_executor(pure=False), client
    import multiprocessing as mp

    n = workers or os.cpu_count() or 1
    pool = cf.ProcessPoolExecutor(
        max_workers=n, mp_context=mp.get_context("spawn"), initializer=_end_with_parent, initargs=(os.getpid(),)
    )
    return pool, None


def shutdown_executor(executor: cf.Executor, client) -> None:
    """Stop a pool this study made: wait for running tasks, drop the queued ones (Dask: close its client)."""
    if client is not None:  # dask's executor has no cancel_futures
        executor.shutdown(wait=True)
        client.close()
    else:
        executor.shutdown(wait=True, cancel_futures=True)


def warm_up() -> int:
    """A worker's first task: import the study's tasks (the package, MuJoCo, numba), so the real ones start at once."""
    import tslip_mj.study.tasks  # noqa: F401

    return os.getpid()


def start_workers(workers: int | None = None, scheduler: str | None = None, warm: bool = True):
    """`make_executor`; with `warm`, each local worker started now and importing the tasks (Dask's are running).
    Without, local workers start with the first task, so a command that finds nothing to do starts none."""
    executor, client = make_executor(workers, scheduler)
    if warm and client is None:
        for _ in range(workers or os.cpu_count() or 1):  # a pool starts a process per task while none is idle
            executor.submit(warm_up)
    return executor, client
