"""Running independent tasks (tiles) on a local process pool, or in this process.

Tile tasks are small picklable descriptions (a file path and windows, never
arrays), so the same task list can run here, on a ``ProcessPoolExecutor``
started with ``forkserver`` (GDAL is loaded in the parent: no ``fork``), or
on any executor with a ``map``-like ``submit`` — a Dask ``Client`` included
(:mod:`delineate.app.jobs.dask` passes one).

A local pool ends with the process that made it (its *owner*), however the
owner ends, SIGKILL included. The forkserver hands every worker the write end
of its own "alive" pipe, so neither waits for the other once the owner is
gone; hence, on Linux, the kernel kills the forkserver when the owner dies
(``PR_SET_PDEATHSIG``, armed when the forkserver starts) and a worker when
the forkserver dies; and on every system each worker has a daemon thread that
ends it within :data:`WATCH_INTERVAL_S` once its owner is gone or its parent
changes (the forkserver then sees its pipe close and ends too).
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from multiprocessing import forkserver
from multiprocessing.context import BaseContext
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["WATCH_INTERVAL_S", "default_workers", "die_with_parent", "limit_threads", "owner_alive",
           "pool_context", "process_pool", "run_tasks"]

T = TypeVar("T")
R = TypeVar("R")

#: Seconds between a pool worker's looks at whether its owner is still there.
WATCH_INTERVAL_S = 0.5

#: prctl(2) option: the signal the kernel sends this process when its parent thread ends (Linux).
_PR_SET_PDEATHSIG = 1
#: Environment variable that tells a starting forkserver which process owns it (see :func:`pool_context`).
OWNER_ENV = "DELINEATE_POOL_OWNER"
#: The module a forkserver imports first: it arms the parent-death signal (see :func:`guard_forkserver`).
_GUARD_MODULE = "delineate.core._forkserver_guard"

try:
    _libc: Any = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None
except OSError:  # pragma: no cover - no C library to load
    _libc = None
_start_lock = threading.Lock()


def default_workers() -> int:
    """Worker processes to use by default: the CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def limit_threads() -> None:
    """One compute thread per worker process (OpenCV, BLAS, OpenMP)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import cv2

    cv2.setNumThreads(1)


def die_with_parent(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send `sig` to this process when its parent ends (Linux; else nothing).

    Returns
    -------
    bool
        Whether the request was made (False off Linux or when prctl fails).
    """
    if _libc is None:
        return False
    return bool(_libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0)


def owner_alive(pid: int) -> bool:
    """Whether process `pid` of this host still runs (a zombie, dead but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):  # no /proc (not Linux), or it has just gone
        return True
    return state not in ("Z", "X")


def guard_forkserver() -> None:
    """In a forkserver that is starting: end when the process that started it ends.

    The owner's pid comes in :data:`OWNER_ENV` (removed here, so that the
    workers do not see it). On Linux the kernel then kills the forkserver with
    its owner; if the owner has already gone, the forkserver ends at once.
    """
    owner = os.environ.pop(OWNER_ENV, "")
    if not owner.isdigit():
        return
    if die_with_parent() and os.getppid() != int(owner):
        os._exit(1)  # the owner died before the request was made


def _watch(owner: int, interval_s: float) -> None:
    parent = os.getppid()
    while owner_alive(owner) and os.getppid() == parent:
        time.sleep(interval_s)
    os._exit(1)


def _init_worker(owner: int, ignore_sigint: bool) -> None:
    """A pool worker: one compute thread, and an end when its owner (or its parent) ends."""
    limit_threads()
    if ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    threading.Thread(target=_watch, args=(owner, WATCH_INTERVAL_S), name="delineate-owner-watch",
                     daemon=True).start()


def pool_context() -> BaseContext:
    """The ``forkserver`` context, with its server started so that it ends with this process.

    The first call starts the forkserver; the parent-death signal it arms
    names the calling thread, so it is armed only when this is the main
    thread (elsewhere the workers' watch ends the pool, and the forkserver
    after them).
    """
    ctx = mp.get_context("forkserver")
    with _start_lock:
        main = threading.current_thread() is threading.main_thread()
        if main:
            os.environ[OWNER_ENV] = str(os.getpid())
        try:
            ctx.set_forkserver_preload(["__main__", _GUARD_MODULE])
            forkserver.ensure_running()
        finally:
            os.environ.pop(OWNER_ENV, None)
    return ctx


def process_pool(workers: int, *, ignore_sigint: bool = False) -> ProcessPoolExecutor:
    """A local pool of `workers` processes that end with this one (see the module text).

    Parameters
    ----------
    workers : int
        Worker processes.
    ignore_sigint : bool
        Workers ignore Ctrl-C (the owner then stops the pool, and running tasks finish).
    """
    return ProcessPoolExecutor(max_workers=workers, mp_context=pool_context(), initializer=_init_worker,
                               initargs=(os.getpid(), ignore_sigint))


def run_tasks(fn: Callable[[T], R], tasks: Iterable[T], *, workers: int = 1,
              executor: Executor | None = None) -> Iterator[tuple[int, R]]:
    """Run ``fn`` on every task and yield ``(index, result)`` as results arrive.

    Parameters
    ----------
    fn : callable
        A module-level function (picklable).
    tasks : iterable
        Picklable task descriptions.
    workers : int
        Processes of a local pool (:func:`process_pool`); 1 runs in this process, in order.
    executor : concurrent.futures.Executor, optional
        Use this executor instead of making a pool (it is not shut down).

    Yields
    ------
    (int, result)
        The task's position and ``fn(task)``; an exception in a task is
        raised here.
    """
    items = list(tasks)
    if executor is None and (workers <= 1 or len(items) <= 1):
        for i, task in enumerate(items):
            yield i, fn(task)
        return
    own = executor is None
    pool: Any = executor or process_pool(min(workers, len(items)))
    try:
        futures = {pool.submit(fn, task): i for i, task in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
