"""Running independent tasks (tiles) on a local process pool, or in this process.

Tile tasks are small picklable descriptions (a file path and windows, never
arrays), so the same task list can run here, on a ``ProcessPoolExecutor``
started with ``forkserver`` (GDAL is loaded in the parent: no ``fork``), or
on any executor with a ``map``-like ``submit`` — a Dask ``Client`` included
(:mod:`delineate.app.jobs.dask` passes one).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

__all__ = ["default_workers", "limit_threads", "run_tasks"]

T = TypeVar("T")
R = TypeVar("R")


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
        Processes of a local pool; 1 runs in this process, in order.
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
    pool: Any = executor or ProcessPoolExecutor(
        max_workers=min(workers, len(items)), mp_context=mp.get_context("forkserver"),
        initializer=limit_threads)
    try:
        futures = {pool.submit(fn, task): i for i, task in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
