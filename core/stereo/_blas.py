"""Keep OpenBLAS to one thread while the matcher runs.

The matcher issues thousands of small matrix products (a few dozen
descriptors against one epipolar band). OpenBLAS spreads each over all
cores, and on a busy machine the threads' hand-offs cost several times
the product itself. The service's workers already run
single-threaded (:func:`delineate.core.parallel.limit_threads`); this does the same
for a direct call, by the library's own ``openblas_set_num_threads`` found
among the loaded shared objects (what threadpoolctl does), and is a no-op
where no OpenBLAS is found.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import Any

__all__ = ["single_blas_thread"]

_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
            "openblas_set_num_threads64_", "openblas_set_num_threads")
_GETTERS = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
            "openblas_get_num_threads64_", "openblas_get_num_threads")


@lru_cache(maxsize=1)
def _openblas() -> tuple[Any, Any] | None:
    """(setter, getter) of the OpenBLAS that numpy loaded, or None."""
    import numpy  # noqa: F401  (makes sure its BLAS is loaded)

    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and "/" in line}
    except OSError:
        return None
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        setter = next((getattr(lib, n) for n in _SETTERS if hasattr(lib, n)), None)
        getter = next((getattr(lib, n) for n in _GETTERS if hasattr(lib, n)), None)
        if setter is not None and getter is not None:
            getter.restype = ctypes.c_int
            return setter, getter
    return None


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread, then restore the previous count."""
    funcs = _openblas()
    if funcs is None:
        yield
        return
    setter, getter = funcs
    before = int(getter())
    setter(1)
    try:
        yield
    finally:
        setter(before)
