"""The road probability of a whole image: in memory, or written to a GeoTIFF strip by strip.

Both run :mod:`~delineate.core.roads.detector.tiled` on the model's working
grid. Given another grid (LD's, say 4 m while the model works at 1 m), the
probability is computed at the model's resolution over that grid's extent
into a temporary float32 GeoTIFF, then read onto the grid through the raster
layer (averaged when coarser, bilinear when finer).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rasterio.windows import Window

from delineate.core.errors import InvalidParameterError
from delineate.core.fileio import check_output, owned_temp_dir
from delineate.core.raster import Grid, Raster, RasterWriter, read_raster
from delineate.core.roads.detector.brightness import Brightness
from delineate.core.roads.detector.model import (
    DEFAULT_VIEWS,
    ModelInfo,
    RoadModel,
    default_model_path,
    load_model,
)
from delineate.core.roads.detector.tiled import (
    DEFAULT_BLEND_PX,
    DEFAULT_HALO_PX,
    DEFAULT_TILE_PX,
    Plan,
    plan_tiles,
    probability_strips,
    session_threads,
    working_grid,
)

__all__ = ["DTYPES", "ProbabilityReport", "road_probability", "write_road_probability"]

#: Pixel types :func:`write_road_probability` writes.
DTYPES = ("uint8", "float32")

#: Rows of the target grid resampled at a time when the product is on another grid than the model's.
_RESAMPLE_ROWS = 1024


@dataclass(frozen=True, eq=False)
class ProbabilityReport:
    """What :func:`write_road_probability` wrote.

    Attributes
    ----------
    path : Path
        The GeoTIFF.
    grid : Grid
        The file's grid.
    working_grid : Grid
        The grid the model ran on (the model's resolution over `grid`'s extent).
    dtype : str
        ``"uint8"`` (probability × 255, rounded) or ``"float32"`` (probability).
    model : ModelInfo
    brightness : Brightness
    counts : dict
        ``tiles``, ``pixels`` and ``valid_pixels`` (of the working grid).
    timings : dict
        Seconds: ``brightness``, ``read`` and ``predict`` (summed over
        tiles), ``resample``, ``wall``.
    """

    path: Path
    grid: Grid
    working_grid: Grid
    dtype: str
    model: ModelInfo
    brightness: Brightness
    counts: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON: path, size, dtype, model, brightness, counts, timings."""
        return {"path": str(self.path), "width": self.grid.width, "height": self.grid.height,
                "working_width": self.working_grid.width, "working_height": self.working_grid.height,
                "dtype": self.dtype, "model": self.model.to_dict(), "brightness": self.brightness.to_dict(),
                "counts": dict(self.counts), "timings_s": {k: round(v, 3) for k, v in self.timings.items()}}


def _model(model: RoadModel | str | os.PathLike[str] | None, threads: int) -> RoadModel:
    """The model, loaded here (once per process) so that a bad file is refused before any tile."""
    if isinstance(model, RoadModel):
        return model
    return load_model(Path(model) if model is not None else default_model_path(), threads=threads)


def _plan(image: str | os.PathLike[str], model: RoadModel | str | os.PathLike[str] | None,
          grid: Grid | None, *, tile_px: int, halo_px: int, blend_px: int, assume_crs: Any, workers: int,
          executor: Any, threads: int | None, views: int) -> Plan:
    if workers < 1:
        raise InvalidParameterError(f"workers must be at least 1, got {workers}")
    if threads is not None and threads < 1:
        raise InvalidParameterError(f"threads must be at least 1, got {threads}")
    n_threads = threads or session_threads(workers, executor)
    loaded = _model(model, n_threads)
    work = working_grid(grid, loaded.resolution_m) if grid is not None else None
    return plan_tiles(image, loaded, grid=work, tile_px=tile_px, halo_px=halo_px, blend_px=blend_px,
                      assume_crs=assume_crs, threads=n_threads, views=views)


@contextmanager
def _on_working_grid(plan: Plan, folder: str | os.PathLike[str], **run: Any) -> Iterator[Path]:
    """The probability on the plan's grid as a temporary float32 GeoTIFF (NaN on nodata), removed after."""
    fd, name = tempfile.mkstemp(prefix=".road-probability.", suffix=".tif", dir=folder)
    os.close(fd)
    tmp = Path(name)
    try:
        with RasterWriter(tmp, plan.grid, count=1, dtype="float32", nodata=float("nan"),
                          colorinterp=("gray",), overwrite=True) as w:
            for s in probability_strips(plan, **run):
                w.write(np.where(s.valid, s.prob, np.float32(np.nan)), Window(0, s.row, s.prob.shape[1],
                                                                               s.prob.shape[0]))
        yield tmp
    finally:
        tmp.unlink(missing_ok=True)


def road_probability(
    image: str | os.PathLike[str],
    *,
    model: RoadModel | str | os.PathLike[str] | None = None,
    grid: Grid | None = None,
    tile_px: int = DEFAULT_TILE_PX,
    halo_px: int = DEFAULT_HALO_PX,
    blend_px: int = DEFAULT_BLEND_PX,
    assume_crs: Any = None,
    workers: int = 1,
    executor: Executor | None = None,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    views: int = DEFAULT_VIEWS,
) -> Raster:
    """Road probability of a whole image, in memory.

    Parameters
    ----------
    image : path-like
        Any raster :mod:`delineate.core.raster` reads, with a CRS (or
        `assume_crs`): 1 band (fed as grey RGB), or 3–4 (RGB, RGBA,
        RGB+NIR); any depth.
    model : RoadModel or path-like, optional
        The detector; default the shipped model.
    grid : Grid, optional
        The grid of the result (e.g. LD's, from
        :func:`~delineate.core.roads.pipeline.ld_grid`); the model still
        runs at its own resolution over the grid's extent. Default: the
        model's resolution over the image's extent.
    tile_px, halo_px, blend_px : int
        Tile core, context and blending half-width, pixels of the working
        grid (see :mod:`~delineate.core.roads.detector.tiled`).
    assume_crs : CRS-like, optional
        CRS for an image that declares none.
    workers : int
        Local worker processes (1: in this process).
    executor : concurrent.futures.Executor, optional
        Run the tiles there instead (e.g. a Dask client's executor).
    threads : int, optional
        ONNX Runtime threads per session; default the CPUs divided among
        the workers (1 on an executor).
    progress : callable, optional
        ``progress(done, total)`` after each tile.
    views : int
        Flips and quarter turns of each tile the model is averaged over, one
        of 1, 2, 4, 8 (default 1; 8 is the better evidence, about seven
        times slower,
        :meth:`~delineate.core.roads.detector.model.RoadModel.predict`).

    Returns
    -------
    Raster
        One float32 band, probability in [0, 1] (0 on nodata), `valid` the
        image's valid pixels. 4 bytes a pixel: for very large grids use
        :func:`write_road_probability`.

    Raises
    ------
    InvalidInputError, RasterIOError, CRSError, InvalidParameterError
        A bad model (one line naming it) or image; EmptyInputError for an
        image with no valid pixel.
    """
    plan = _plan(image, model, grid, tile_px=tile_px, halo_px=halo_px, blend_px=blend_px,
                 assume_crs=assume_crs, workers=workers, executor=executor, threads=threads,
                 views=views)
    run: dict[str, Any] = {"workers": workers, "executor": executor, "progress": progress}
    if grid is not None and grid != plan.grid:
        with owned_temp_dir("delineate-prob-") as folder, \
                _on_working_grid(plan, folder, **run) as tmp:
            r = read_raster(tmp, grid=grid)
        return Raster(data=np.nan_to_num(r.data, nan=0.0), grid=grid, valid=r.valid, colorinterp=("gray",),
                      source=os.fspath(image))
    prob = np.zeros(plan.grid.shape, np.float32)
    valid = np.zeros(plan.grid.shape, bool)
    for s in probability_strips(plan, **run):
        prob[s.row:s.row + len(s.prob)] = s.prob
        valid[s.row:s.row + len(s.prob)] = s.valid
    return Raster(data=prob[np.newaxis], grid=plan.grid, valid=valid, colorinterp=("gray",),
                  source=os.fspath(image))


def _encode(prob: np.ndarray, dtype: str) -> np.ndarray:
    return np.rint(prob * np.float32(255.0)).astype(np.uint8) if dtype == "uint8" else prob


def write_road_probability(
    image: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    model: RoadModel | str | os.PathLike[str] | None = None,
    grid: Grid | None = None,
    dtype: str = "uint8",
    overwrite: bool = False,
    tile_px: int = DEFAULT_TILE_PX,
    halo_px: int = DEFAULT_HALO_PX,
    blend_px: int = DEFAULT_BLEND_PX,
    assume_crs: Any = None,
    workers: int = 1,
    executor: Executor | None = None,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    views: int = DEFAULT_VIEWS,
) -> ProbabilityReport:
    """Road probability of a whole image into a GeoTIFF, strip by strip, atomically.

    Memory holds a few rows of tiles, never the whole product. The file
    appears at `output` only when complete; after an error or an interrupt
    nothing is left.

    Parameters
    ----------
    output : path-like
        The GeoTIFF (tiled 256², deflate), one band with an internal mask of
        the image's valid pixels, on `grid`.
    dtype : {"uint8", "float32"}
        ``uint8``: probability × 255, rounded (0–255); ``float32``: the
        probability in [0, 1]. Invalid pixels are 0 either way.
    overwrite : bool
        Replace an existing file (else OutputExistsError before any work).
    image, model, grid, tile_px, halo_px, blend_px, assume_crs, workers, executor, threads, progress, views
        As :func:`road_probability`.

    Returns
    -------
    ProbabilityReport
    """
    if dtype not in DTYPES:
        raise InvalidParameterError(f"dtype must be one of {', '.join(DTYPES)}, got {dtype!r}")
    t_wall = time.perf_counter()
    out = check_output(output, overwrite=overwrite)
    plan = _plan(image, model, grid, tile_px=tile_px, halo_px=halo_px, blend_px=blend_px,
                 assume_crs=assume_crs, workers=workers, executor=executor, threads=threads,
                 views=views)
    target = grid or plan.grid
    stats: dict[str, float] = {}
    run: dict[str, Any] = {"workers": workers, "executor": executor, "progress": progress, "stats": stats}
    valid_pixels = 0
    t_resample = 0.0
    with RasterWriter(out, target, count=1, dtype=dtype, colorinterp=("gray",), overwrite=overwrite,
                      mask=True) as w:
        if target == plan.grid:
            for s in probability_strips(plan, **run):
                w.write(_encode(s.prob, dtype), Window(0, s.row, target.width, len(s.prob)), valid=s.valid)
                valid_pixels += int(s.valid.sum())
        else:
            with _on_working_grid(plan, out.parent, **run) as tmp:
                t = time.perf_counter()
                for row in range(0, target.height, _RESAMPLE_ROWS):
                    win = Window(0, row, target.width, min(_RESAMPLE_ROWS, target.height - row))
                    r = read_raster(tmp, grid=target, window=win)
                    w.write(_encode(np.nan_to_num(r.data[0], nan=0.0), dtype), win, valid=r.valid)
                    valid_pixels += int(r.valid.sum())
                t_resample = time.perf_counter() - t
    counts = {"tiles": len(plan.tasks), "pixels": target.width * target.height, "valid_pixels": valid_pixels}
    timings = {"brightness": plan.timings["brightness"], "read": stats.get("read", 0.0),
               "predict": stats.get("predict", 0.0), "resample": t_resample,
               "wall": time.perf_counter() - t_wall}
    return ProbabilityReport(out, target, plan.grid, dtype, plan.model.info, plan.brightness, counts, timings)
