"""Road probability of an image of any size, tile by tile, at the model's working resolution.

The image is read through :mod:`delineate.core.raster` on the *working
grid* (the model's ``resolution_m`` over the image's extent, or over a grid
the caller gives; the raster layer resamples on read, from overviews when it
can), one window per tile. The grid is cut into cores of ``tile_px`` pixels;
the model sees a core with ``halo_px`` of context on every side (cut at the
image border, where the model pads as it would for the whole image), and the
tile's probability is kept over its core widened by ``blend_px`` towards each
neighbour. Across a seam two tiles' probabilities are blended with
raised-cosine weights that sum to one, over a band ``2 × blend_px`` wide, so
no seam shows even for a model whose reach exceeds the context left. With
``halo_px − blend_px`` at least the model's reach, the tiled result equals a
single pass over the whole image (up to float rounding). Tile corners lie on
multiples of the model's ``multiple``, so pooling blocks line up across
tiles.

Tiles are small picklable tasks (a path, a grid and windows, never arrays)
run in this process, on a local ``forkserver`` process pool that ends with its
owner (:func:`~delineate.core.parallel.process_pool`) or on any
``concurrent.futures`` executor (a Dask client's); a worker loads the model
once (:func:`~delineate.core.roads.detector.model.load_model`). At most a few
tiles per worker are in flight, and finished rows of tiles are handed on as
strips of the final probability (written to a GeoTIFF by
:func:`write_road_probability`), so memory holds a few rows of tiles,
whatever the image size.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from contextlib import ExitStack
from dataclasses import dataclass
from typing import Any

import numpy as np
from affine import Affine
from rasterio.windows import Window

from delineate.core.errors import InvalidParameterError
from delineate.core.parallel import default_workers, process_pool
from delineate.core.raster import Grid, inspect_raster, linear_unit_m, read_raster, target_grid
from delineate.core.roads.detector.brightness import Brightness, measure_brightness, rgb_bands
from delineate.core.roads.detector.model import DEFAULT_VIEWS, VIEWS, RoadModel, load_model

__all__ = [
    "DEFAULT_BLEND_PX",
    "DEFAULT_HALO_PX",
    "DEFAULT_TILE_PX",
    "POOL_MIN_PIXELS",
    "Plan",
    "Strip",
    "plan_tiles",
    "pool_workers",
    "probability_strips",
    "session_threads",
    "working_grid",
]

#: Tile core, pixels of the working grid.
DEFAULT_TILE_PX = 1024
#: Context read around each core, pixels of the working grid.
DEFAULT_HALO_PX = 64
#: Half-width of the band over which neighbouring tiles are blended, pixels of the working grid.
DEFAULT_BLEND_PX = 16
#: Working-grid pixels from which a local pool of workers is worth starting. Below it one
#: session on all CPUs is faster (on 2 cores, median of 2 runs: 1.9 against 1.2 Mpx/s at
#: 2.25 Mpx, 2.0 against 1.6 at 9 Mpx, about even at 20 Mpx; the pool 2.2 against 1.6 at 36 Mpx).
POOL_MIN_PIXELS = 16_000_000


def working_grid(grid: Grid, resolution_m: float) -> Grid:
    """The model's grid over `grid`'s extent: same CRS and upper-left corner, `resolution_m` metres a pixel.

    `grid` itself when its pixels already are `resolution_m` (within 0.1 %).

    Raises
    ------
    InvalidParameterError
        `grid` has no CRS or is not north-up with square pixels.
    """
    t = grid.transform
    if grid.crs is None or t.b != 0 or t.d != 0 or t.a <= 0 or t.e >= 0 or not math.isclose(t.a, -t.e):
        raise InvalidParameterError("the probability grid must have a CRS and square north-up pixels")
    step = resolution_m / linear_unit_m(grid.crs)
    if math.isclose(t.a, step, rel_tol=1e-3):
        return grid
    return Grid(grid.crs, Affine(step, 0.0, t.c, 0.0, -step, t.f),
                max(1, round(grid.width * t.a / step)), max(1, round(grid.height * t.a / step)))


@dataclass(frozen=True)
class _Task:
    path: str
    grid: Grid
    core: tuple[int, int, int, int]  # row0, col0, height, width on the working grid
    rows: tuple[int, int, bool, bool]  # kept rows [start, stop), blended at the top, at the bottom
    cols: tuple[int, int, bool, bool]  # kept columns, likewise at the left and right
    halo: int
    blend: int
    bands: tuple[int, ...]
    brightness: Brightness
    model: str
    threads: int
    assume_crs: str | None
    views: int


@dataclass(frozen=True)
class _Tile:
    index: int
    rows: tuple[int, int]
    cols: tuple[int, int]
    prob: np.ndarray  # (rows, cols) float32: probability × blending weight
    valid: np.ndarray  # (rows, cols) bool
    read_s: float
    predict_s: float


@dataclass(frozen=True)
class Strip:
    """Finished rows of the probability, top to bottom.

    Attributes
    ----------
    row : int
        First row on the working grid.
    prob : (H, W) ndarray of float32
        Probability in [0, 1], 0 on invalid pixels; W is the grid's width.
    valid : (H, W) ndarray of bool
        The image's valid pixels.
    """

    row: int
    prob: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True, eq=False)
class Plan:
    """The tiles of one image on one working grid, ready to run.

    Attributes
    ----------
    grid : Grid
        The working grid.
    model : RoadModel
        The model, loaded in this process.
    brightness : Brightness
    tasks : tuple
        One task per tile, row-major.
    rows_of_tiles : tuple of (int, int)
        Per row of tiles: its index range in `tasks`.
    timings : dict
        Seconds: ``brightness``.
    """

    grid: Grid
    model: RoadModel
    brightness: Brightness
    tasks: tuple[_Task, ...]
    rows_of_tiles: tuple[tuple[int, int], ...]
    timings: dict[str, float]


def _ramp(start: int, stop: int, core0: int, core1: int, head: bool, tail: bool, blend: int) -> np.ndarray:
    """1-D weights over positions [start, stop): raised-cosine bands across the core's blended edges.

    A head band spans [core0 − blend, core0 + blend) and rises from 0 to 1; a
    tail band spans [core1 − blend, core1 + blend) and falls; a neighbour's
    falling and rising bands at the same seam sum to one.
    """
    pos = np.arange(start, stop, dtype=np.float64) + 0.5
    w = np.ones(stop - start, np.float64)
    if blend > 0:
        if head:
            x = np.clip((pos - (core0 - blend)) / (2 * blend), 0.0, 1.0)
            w *= 0.5 - 0.5 * np.cos(np.pi * x)
        if tail:
            x = np.clip((pos - (core1 - blend)) / (2 * blend), 0.0, 1.0)
            w *= 0.5 + 0.5 * np.cos(np.pi * x)
    return w.astype(np.float32)


def _predict_tile(task: _Task, model: RoadModel | None = None, index: int = 0) -> _Tile:
    """Read one tile with its context, run the model, weight the kept part; module-level for process pools.

    `model` (in this process only) replaces loading the task's model file.
    """
    t = time.perf_counter()
    r0, c0, h, w = task.core
    grid = task.grid
    # the context window, cut at the grid's edges
    wr0, wc0 = max(r0 - task.halo, 0), max(c0 - task.halo, 0)
    wr1, wc1 = min(r0 + h + task.halo, grid.height), min(c0 + w + task.halo, grid.width)
    raster = read_raster(task.path, grid=grid, window=Window(wc0, wr0, wc1 - wc0, wr1 - wr0),
                         bands=task.bands, assume_crs=task.assume_crs)
    img = task.brightness.apply(raster.data)
    valid = raster.valid
    img[:, ~valid] = np.asarray(task.brightness.fill, np.float32)[:, None]
    read_s = time.perf_counter() - t
    t = time.perf_counter()
    if model is None:
        model = load_model(task.model, threads=task.threads)
    prob = model.predict(img, views=task.views)
    predict_s = time.perf_counter() - t
    (a0, a1, top, bottom), (b0, b1, left, right) = task.rows, task.cols
    keep = (slice(a0 - wr0, a1 - wr0), slice(b0 - wc0, b1 - wc0))
    weight = np.outer(_ramp(a0, a1, r0, r0 + h, top, bottom, task.blend),
                      _ramp(b0, b1, c0, c0 + w, left, right, task.blend))
    kept = prob[keep] * weight
    return _Tile(index, (a0, a1), (b0, b1), kept, np.ascontiguousarray(valid[keep]), read_s, predict_s)


def _predict_indexed(item: tuple[int, _Task]) -> _Tile:
    return _predict_tile(item[1], index=item[0])


def _spans(n: int, tile: int, blend: int) -> list[tuple[int, int, int, int, bool, bool]]:
    """Cores along one axis: (core0, core1, kept0, kept1, blended head, blended tail)."""
    starts = list(range(0, n, tile))
    out = []
    for i, s in enumerate(starts):
        e = min(s + tile, n)
        head, tail = i > 0, i < len(starts) - 1
        out.append((s, e, max(s - blend, 0) if head else s, min(e + blend, n) if tail else e, head, tail))
    return out


def _check_tiling(tile_px: int, halo_px: int, blend_px: int) -> None:
    if not 64 <= tile_px <= 16384:
        raise InvalidParameterError(f"tile_px must be 64–16384 pixels, got {tile_px}")
    if not 0 <= halo_px <= 1024:
        raise InvalidParameterError(f"halo_px must be 0–1024 pixels, got {halo_px}")
    if not 0 <= blend_px <= min(halo_px, tile_px // 2):
        raise InvalidParameterError(f"blend_px must be 0 to halo_px ({halo_px}) and at most half "
                                    f"of tile_px, got {blend_px}")


def _round_up(n: int, m: int) -> int:
    return -(-n // m) * m


def plan_tiles(image: str | os.PathLike[str], model: RoadModel, *, grid: Grid | None = None,
               tile_px: int = DEFAULT_TILE_PX, halo_px: int = DEFAULT_HALO_PX,
               blend_px: int = DEFAULT_BLEND_PX, assume_crs: Any = None, threads: int = 1,
               views: int = DEFAULT_VIEWS) -> Plan:
    """Cut an image's working grid into tile tasks and measure its brightness once.

    Parameters
    ----------
    image : path-like
        The image (1 band, or 3–4: RGB, RGBA, RGB+NIR; any depth), with a
        CRS or `assume_crs`.
    model : RoadModel
        The model (its file is what workers load).
    grid : Grid, optional
        The working grid; default the model's resolution over the image's
        extent (:func:`~delineate.core.raster.target_grid`).
    tile_px, halo_px : int
        Tile core and context, pixels (rounded up to the model's multiple).
    blend_px : int
        Half-width of the blending band across seams, pixels (at most
        `halo_px`; 0: cut at the seams).
    assume_crs : CRS-like, optional
        CRS for an image that declares none.
    threads : int
        ONNX Runtime threads of each worker's session.
    views : int
        Flips and quarter turns the model is averaged over
        (:meth:`~delineate.core.roads.detector.model.RoadModel.predict`).

    Raises
    ------
    InvalidParameterError
        Tiling sizes or `views` out of range.
    InvalidInputError, RasterIOError, CRSError, EmptyInputError
        The image is unusable.
    """
    _check_tiling(tile_px, halo_px, blend_px)
    if views not in VIEWS:
        raise InvalidParameterError(f"views must be one of {', '.join(map(str, VIEWS))}, got {views!r}")
    crs_text = None if assume_crs is None else str(assume_crs)
    info = inspect_raster(image, assume_crs=crs_text)
    bands = rgb_bands(info)
    if grid is None:
        grid = target_grid(info, model.resolution_m)
    t = time.perf_counter()
    brightness = measure_brightness(image, grid, bands=bands, assume_crs=crs_text)
    t_brightness = time.perf_counter() - t
    m = model.multiple
    tile, halo = _round_up(tile_px, m), _round_up(halo_px, m)
    tasks: list[_Task] = []
    rows_of_tiles: list[tuple[int, int]] = []
    for r0, r1, a0, a1, top, bottom in _spans(grid.height, tile, blend_px):
        first = len(tasks)
        for c0, c1, b0, b1, left, right in _spans(grid.width, tile, blend_px):
            tasks.append(_Task(os.fspath(image), grid, (r0, c0, r1 - r0, c1 - c0), (a0, a1, top, bottom),
                               (b0, b1, left, right), halo, blend_px, bands, brightness, str(model.path),
                               threads, crs_text, views))
        rows_of_tiles.append((first, len(tasks)))
    return Plan(grid, model, brightness, tuple(tasks), tuple(rows_of_tiles), {"brightness": t_brightness})


def _results(plan: Plan, *, workers: int, executor: Executor | None) -> Iterator[_Tile]:
    """Every tile as it finishes, with at most two tiles per worker in flight (row-major submission)."""
    tasks = plan.tasks
    if executor is None and (workers <= 1 or len(tasks) <= 1):
        for i, task in enumerate(tasks):
            yield _predict_tile(task, plan.model, i)
        return
    with ExitStack() as stack:
        pool: Any = executor
        if pool is None:
            # workers ignore Ctrl-C: this process stops the pool, and the running tiles end
            pool = stack.enter_context(process_pool(min(workers, len(tasks)), ignore_sigint=True))
        in_flight = max(2 * workers, 2)
        pending: set[Future[_Tile]] = set()
        try:
            for i, task in enumerate(tasks):
                if len(pending) >= in_flight:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        yield fut.result()
                pending.add(pool.submit(_predict_indexed, (i, task)))
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
        finally:
            for fut in pending:
                fut.cancel()
            if pool is not executor:
                pool.shutdown(wait=True, cancel_futures=True)  # the running tiles end; none start


class _Assembler:
    """Sums weighted tiles row of tiles by row of tiles and releases finished strips in order."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.width = plan.grid.width
        self.row_of = {i: k for k, (a, b) in enumerate(plan.rows_of_tiles) for i in range(a, b)}
        self.left = [b - a for a, b in plan.rows_of_tiles]
        self.acc: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        self.carry: tuple[int, np.ndarray] | None = None
        self.next = 0

    def _row_buffer(self, k: int) -> tuple[int, np.ndarray, np.ndarray]:
        if k not in self.acc:
            a, _ = self.plan.rows_of_tiles[k]
            start, stop = self.plan.tasks[a].rows[:2]
            self.acc[k] = (start, np.zeros((stop - start, self.width), np.float32),
                           np.zeros((stop - start, self.width), bool))
        return self.acc[k]

    def add(self, tile: _Tile) -> Iterator[Strip]:
        k = self.row_of[tile.index]
        start, acc, valid = self._row_buffer(k)
        rows = slice(tile.rows[0] - start, tile.rows[1] - start)
        cols = slice(*tile.cols)
        acc[rows, cols] += tile.prob
        valid[rows, cols] = tile.valid
        self.left[k] -= 1
        while self.next < len(self.left) and self.left[self.next] == 0:
            yield self._release(self.next)
            self.next += 1

    def _release(self, k: int) -> Strip:
        start, acc, valid = self.acc.pop(k)
        if self.carry is not None:
            c_start, c_acc = self.carry
            acc[c_start - start:c_start - start + len(c_acc)] += c_acc
        self.carry = None
        if k + 1 < len(self.left):
            nxt = self.plan.tasks[self.plan.rows_of_tiles[k + 1][0]].rows[0]  # where row k+1 starts keeping
            cut = nxt - start
            self.carry = (nxt, acc[cut:].copy())
            acc, valid = acc[:cut], valid[:cut]
        np.clip(acc, 0.0, 1.0, out=acc)
        acc[~valid] = 0.0
        return Strip(start, acc, valid)


def probability_strips(plan: Plan, *, workers: int = 1, executor: Executor | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       stats: dict[str, float] | None = None) -> Iterator[Strip]:
    """Run a plan's tiles and yield the probability as finished strips, top to bottom.

    Parameters
    ----------
    plan : Plan
    workers : int
        Local worker processes (1: in this process, on ``plan.model``).
    executor : concurrent.futures.Executor, optional
        Run the tiles there instead (a Dask client's executor, say); it is
        not shut down.
    progress : callable, optional
        ``progress(done, total)`` after each tile.
    stats : dict, optional
        Receives ``read`` and ``predict``: seconds summed over tiles.

    Yields
    ------
    Strip
        Consecutive strips that cover the grid once.
    """
    if workers < 1:
        raise InvalidParameterError(f"workers must be at least 1, got {workers}")
    assembler = _Assembler(plan)
    total = len(plan.tasks)
    for done, tile in enumerate(_results(plan, workers=workers, executor=executor), start=1):
        if stats is not None:
            stats["read"] = stats.get("read", 0.0) + tile.read_s
            stats["predict"] = stats.get("predict", 0.0) + tile.predict_s
        yield from assembler.add(tile)
        if progress is not None:
            progress(done, total)


def pool_workers(grid: Grid, workers: int, executor: Any) -> int:
    """Local workers worth starting for `grid`: `workers`, or 1 (this process) below :data:`POOL_MIN_PIXELS`.

    An executor's tiles go to it whatever the size (`workers` is returned).
    """
    if executor is not None or grid.width * grid.height >= POOL_MIN_PIXELS:
        return workers
    return 1


def session_threads(workers: int, executor: Any) -> int:
    """ONNX Runtime threads per session: the CPUs shared among local workers, 1 on an executor."""
    if executor is not None:
        return 1
    return max(1, default_workers() // max(workers, 1))
