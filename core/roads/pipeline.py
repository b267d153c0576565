"""LD → SF on an orthophoto of any size: tiled, parallel, seamless.

The chain of the low-resolution linear delineation (report §4.1.3 steps 1–3;
Appendix 1 §4.1–4.3):

1. read the orthophoto at the LD resolution (default 4 m; the line detector
   works at 2–8 m, the report's imagery, learned evidence at 1–8 m) on a
   metric grid, RGB → panchromatic, robust stretch to [0, 1];
2. MASK (:func:`delineate.core.roads.line_mask.line_mask`);
3. bounded spanning forest (:func:`delineate.core.roads.mst.spanning_forest`);
4. RPATHS (:func:`delineate.core.roads.paths.parse_paths`);
5. SF (:func:`delineate.core.roads.semantic_filter.semantic_filter`) → road-segs.

Large images run as tiles of ``tile_px`` pixels with a halo of ``halo_px`` on
every side, each tile a task for a process pool. The brightness stretch and
the detector's noise are measured once for the whole image first, so every
tile thresholds alike; a tile keeps the parts of its road-segs that fall in
its own core, and pieces that meet on a core boundary are joined again.
The halo (384 m at 4 m) is wider than every interaction of the raster
stages (filter reach 11 px, MST bound 3 px, salient-point window 4 px,
profiles 8 px) and than the seg length (60 px) beyond which the filter no
longer needs the whole seg to accept it, so a tiled run gives the segments of
an untiled run.
"""

from __future__ import annotations

import math
import resource
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from affine import Affine
from rasterio.windows import Window
from scipy.spatial import cKDTree
from shapely import LineString

from delineate.core.errors import EmptyInputError, InvalidParameterError
from delineate.core.parallel import run_tasks
from delineate.core.raster import (
    Grid,
    ground_resolution,
    inspect_raster,
    read_raster,
    target_grid,
    to_panchromatic,
)
from delineate.core.roads.line_mask import LineMaskParams, estimate_noise, line_mask
from delineate.core.roads.mst import MSTParams, spanning_forest
from delineate.core.roads.paths import PathParams, parse_paths
from delineate.core.roads.probability_filter import ProbabilityParams, centre_lines, probability_filter
from delineate.core.roads.semantic_filter import (
    GAP_FILLING,
    RESCUABLE,
    Rejection,
    SegScores,
    SemanticFilterParams,
    fills_gaps,
    semantic_filter,
)

__all__ = [
    "GAP_FILLING", "LINE_DETECTOR_RANGE_M", "RESCUABLE", "LDParams", "LDResult", "PackedMask", "RoadSeg",
    "check_line_detector_resolution", "delineate_segments", "ld_grid", "measure_normalization",
    "min_side_px",
]

#: Allowed LD resolutions (metres per pixel): down to the learned detector's own 1 m grid.
RESOLUTION_RANGE_M = (1.0, 8.0)
#: LD resolutions of the line detector (metres per pixel): the report's 2–8 m imagery.
LINE_DETECTOR_RANGE_M = (2.0, 8.0)


def check_line_detector_resolution(resolution_m: float) -> None:
    """Refuse an LD resolution the line detector does not work at (:data:`LINE_DETECTOR_RANGE_M`)."""
    lo, hi = LINE_DETECTOR_RANGE_M
    if not lo <= resolution_m <= hi:
        raise InvalidParameterError(
            f"the classic line detector works at {lo:g}–{hi:g} m per pixel, got {resolution_m:g} m "
            f"(finer resolutions are for the learned detector's evidence)")


@dataclass(frozen=True)
class LDParams:
    """Every parameter of LD → SF, each stage's in its own frozen dataclass.

    Attributes
    ----------
    resolution_m : float
        Ground resolution of the LD grid, metres per pixel: 2–8 for the line
        detector (roads should come out 2–5 px wide), 1–8 on learned evidence.
    tile_px, halo_px : int
        Tile core size and the context read around it.
    mask, mst, paths, sf
        Stage parameters.
    probability : ProbabilityParams
        MASK and SF on learned evidence (a road-probability raster) instead of
        the line detector's ``mask`` and the classic ``sf``.
    filler_touch_m, filler_end_px : float
        Which segs rejected for :data:`GAP_FILLING` reasons LD hands on: one
        end within `filler_touch_m` of a road-seg and the other within
        `filler_end_px` of a road-seg's end. No other can close a gap (the
        linker takes such a seg from a dead end within its
        ``continuation.search_px`` to a seg within its ``touch.distance_m``),
        and a large image has hundreds of thousands of the others.
        :func:`delineate.core.roads.job.extract_roads` sets both from its
        ``LinkerParams``; the defaults are the linker's at ``complete``.
    """

    resolution_m: float = 4.0
    tile_px: int = 1024
    halo_px: int = 96
    mask: LineMaskParams = field(default_factory=LineMaskParams)
    mst: MSTParams = field(default_factory=MSTParams)
    paths: PathParams = field(default_factory=PathParams)
    sf: SemanticFilterParams = field(default_factory=SemanticFilterParams)
    probability: ProbabilityParams = field(default_factory=ProbabilityParams)
    filler_touch_m: float = 8.0
    filler_end_px: float = 14.0

    def __post_init__(self) -> None:
        lo, hi = RESOLUTION_RANGE_M
        if not lo <= self.resolution_m <= hi:
            raise InvalidParameterError(
                f"LD resolution must be between {lo:g} and {hi:g} m, got {self.resolution_m:g}")
        if self.tile_px < 128 or self.tile_px % 8:
            raise InvalidParameterError(f"tile_px must be a multiple of 8, >= 128, got {self.tile_px}")
        if self.halo_px < self.mask.halo_px:
            raise InvalidParameterError(f"halo_px must be >= {self.mask.halo_px} (the filters' reach)")
        if not (self.filler_touch_m >= 0 and self.filler_end_px >= 0):
            raise InvalidParameterError(f"filler_touch_m and filler_end_px must be >= 0, got "
                                        f"{self.filler_touch_m}, {self.filler_end_px}")


def min_side_px(p: LDParams, *, learned: bool = False) -> int:
    """The fewest LD pixels an image needs on each side for line detection on it.

    On the line detector's evidence a line is found and judged across its
    width with its surround on both sides: the detector reaches 4σ of its
    largest scale to each side (``mask.sigmas_px``) and the filter's cross
    profiles ``sf.profile_half_px``; the wider of the two, both ways, plus the
    centre pixel (19 px by default). On learned evidence a centre line needs
    a pixel on each side of it: 3 px.
    """
    if learned:
        return 3
    reach = max(math.ceil(4 * max(p.mask.sigmas_px)), math.ceil(p.sf.profile_half_px))
    return 2 * reach + 1


@dataclass(frozen=True)
class Normalization:
    """Whole-image statistics every tile uses: brightness stretch and detector noise."""

    low: float
    high: float
    noise: tuple[float, ...]


@dataclass(frozen=True)
class RoadSeg:
    """One road-seg: geometry on the LD grid's CRS, pixel path, and the filter's scores."""

    geometry: LineString
    rc: np.ndarray
    scores: SegScores
    accepted: bool = True
    reasons: tuple[Rejection, ...] = ()


@dataclass(frozen=True, eq=False)
class PackedMask:
    """The MASK of a whole image, eight pixels a byte (a 16,000² MASK takes 32 MB).

    Attributes
    ----------
    bits : (H, ceil(W / 8)) ndarray of uint8
        Rows packed with :func:`numpy.packbits` (big-endian bit order).
    shape : (int, int)
        (H, W) in pixels of the LD grid.
    """

    bits: np.ndarray
    shape: tuple[int, int]

    @classmethod
    def empty(cls, shape: tuple[int, int]) -> PackedMask:
        """An all-False mask."""
        return cls(np.zeros((shape[0], (shape[1] + 7) // 8), np.uint8), shape)

    def put(self, r0: int, c0: int, block: np.ndarray) -> None:
        """Write a bool block at (r0, c0); `c0` must be a multiple of 8."""
        if c0 % 8:
            raise InvalidParameterError(f"column offset {c0} is not a multiple of 8")
        packed = np.packbits(block, axis=1)
        self.bits[r0:r0 + block.shape[0], c0 // 8:c0 // 8 + packed.shape[1]] = packed

    def window(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """The bool window [r0, r1) × [c0, c1); pixels outside the image are False."""
        h, w = self.shape
        out = np.zeros((max(r1 - r0, 0), max(c1 - c0, 0)), bool)
        rr0, rr1, cc0, cc1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
        if rr1 <= rr0 or cc1 <= cc0:
            return out
        b0, b1 = cc0 // 8, (cc1 + 7) // 8
        rows = np.unpackbits(self.bits[rr0:rr1, b0:b1], axis=1)
        out[rr0 - r0:rr1 - r0, cc0 - c0:cc1 - c0] = rows[:, cc0 - 8 * b0:cc1 - 8 * b0].astype(bool)
        return out

    def full(self) -> np.ndarray:
        """The whole mask as bool (H, W)."""
        return self.window(0, self.shape[0], 0, self.shape[1])

    def count(self) -> int:
        """Number of mask points."""
        return int(np.unpackbits(self.bits, axis=1)[:, :self.shape[1]].sum())


@dataclass(frozen=True, eq=False)
class LDResult:
    """The outcome of LD → SF.

    Attributes
    ----------
    grid : Grid
        The LD grid.
    segments : tuple of RoadSeg
        The road-segs (accepted by SF), joined across tile borders.
    rejected : tuple of RoadSeg
        What SF turned down, with reasons: all of it with ``keep_debug``,
        else the segs rejected only for reasons in :data:`RESCUABLE`, and
        those rejected for :data:`GAP_FILLING` ones that could close a gap
        (``LDParams.filler_touch_m``, ``filler_end_px``).
    rpaths : tuple of ndarray
        RPATHS in global pixel (row, col) (kept when asked for).
    mask : PackedMask
        The MASK on the LD grid (the linker looks for evidence in it).
    counts : dict
        Points and segments per stage, as the paper reports them.
    timings : dict
        Seconds per stage (summed over tiles) and wall time.
    params : LDParams
    source : str or None
        The image path.
    source_crs : CRS or str or None
        The CRS assumed for an image that has none (``assume_crs``), so that
        pictures of it can be drawn; None when the image has its own.
    """

    grid: Grid
    segments: tuple[RoadSeg, ...]
    rejected: tuple[RoadSeg, ...]
    rpaths: tuple[np.ndarray, ...]
    mask: PackedMask
    counts: dict[str, int]
    timings: dict[str, float]
    params: LDParams
    source: str | None = None
    source_crs: Any = None


@dataclass(frozen=True)
class _TileTask:
    path: str
    grid: Grid
    core: tuple[int, int, int, int]  # row0, col0, height, width in the LD grid
    halo: int
    params: LDParams
    norm: Normalization
    assume_crs: str | None
    keep_debug: bool
    fine: bool = False  # also read the tile at twice the LD resolution (SF's texture test)
    evidence: str | None = None  # a road-probability raster: the learned chain instead of the line detector
    threshold: float = 0.5  # the probability threshold in use with `evidence`
    evidence_scale: float = 1.0  # `evidence` values × this = probability (1/255 for 8-bit)


@dataclass(frozen=True)
class _TileResult:
    core: tuple[int, int, int, int]
    accepted: list[tuple[np.ndarray, SegScores]]
    rejected: list[tuple[np.ndarray, SegScores, tuple[Rejection, ...]]]
    rpaths: list[np.ndarray]
    mask_core: np.ndarray
    counts: dict[str, int]
    timings: dict[str, float]


def ld_grid(path: str | Path, *, resolution_m: float, assume_crs: Any = None) -> Grid:
    """The LD grid of an image: its extent on a metric grid at `resolution_m`."""
    return target_grid(inspect_raster(path, assume_crs=assume_crs), resolution_m)


def _read_pan(path: str, grid: Grid, window: Window, assume_crs: Any) -> tuple[np.ndarray, np.ndarray]:
    raster = to_panchromatic(read_raster(path, grid=grid, window=window, assume_crs=assume_crs))
    return raster.data[0], raster.valid


def measure_normalization(path: str | Path, grid: Grid, *, params: LDParams, assume_crs: Any = None,
                          max_pixels: int = 4_000_000) -> Normalization:
    """Brightness percentiles and detector noise of the whole image, from spread-out windows.

    Raises
    ------
    EmptyInputError
        The image has no valid pixel.
    """
    size = 512
    if grid.width * grid.height <= max_pixels:
        windows = [Window(0, 0, grid.width, grid.height)]
    else:
        n = max(2, int(np.sqrt(max_pixels / size**2)))
        rows = np.linspace(0, grid.height - size, n).astype(int)
        cols = np.linspace(0, grid.width - size, n).astype(int)
        windows = [Window(int(c), int(r), size, size) for r in rows for c in cols]
    pans = [_read_pan(str(path), grid, w, assume_crs) for w in windows]
    values = np.concatenate([pan[ok] for pan, ok in pans])
    if values.size == 0:
        raise EmptyInputError(f"{path}: no valid pixels (everything is nodata)")
    low, high = (float(v) for v in np.percentile(values, [0.5, 99.5]))
    noises = []
    for pan, ok in pans:
        if ok.any():
            noises.append(estimate_noise(_stretch(pan, low, high), ok, params=params.mask))
    noise = tuple(float(np.median(col)) for col in zip(*noises, strict=True))
    return Normalization(low, high, noise)


def _stretch(pan: np.ndarray, low: float, high: float, valid: np.ndarray | None = None) -> np.ndarray:
    """`pan` stretched from [low, high] to [0, 1] as a new float32 array (invalid pixels at 0).

    Stretched in place on one copy: a tile read at twice the LD resolution is
    four times the tile.
    """
    out = np.asarray(pan, dtype=np.float32).copy()
    if valid is not None:
        out[~valid] = low
    np.subtract(out, low, out=out)
    np.multiply(out, 1.0 / (high - low) if high > low else 0.0, out=out)
    return np.clip(out, 0.0, 1.0, out=out)


def _process_tile(task: _TileTask) -> _TileResult:
    """LD → SF on one tile (core + halo); a module-level function for process pools."""
    if task.evidence is not None:
        return _process_probability_tile(task)
    p = task.params
    rr0, cc0, win = _halo_window(task)
    timings: dict[str, float] = {}
    t = time.perf_counter()
    pan, valid = _read_pan(task.path, task.grid, win, task.assume_crs)
    img = _stretch(pan, task.norm.low, task.norm.high, valid)
    inside = _inside_image(task.grid, rr0, cc0, img.shape)
    img, valid = _mirror_outside(img, valid, inside)
    fine, fine_noise = _read_fine(task, win) if task.fine else (None, 0.0)
    timings["read"] = time.perf_counter() - t
    t = time.perf_counter()
    lm = line_mask(img, valid, params=p.mask, noise=task.norm.noise)
    if not inside.all():
        lm = replace(lm, mask=lm.mask & inside)  # nothing is detected beyond the image
    timings["mask"] = time.perf_counter() - t
    t = time.perf_counter()
    forest = spanning_forest(lm.mask, tangent=lm.tangent, polarity=lm.polarity, params=p.mst)
    timings["mst"] = time.perf_counter() - t
    t = time.perf_counter()
    pts = forest.points
    rc = pts + lm.offset[:, pts[:, 0], pts[:, 1]].T
    paths = parse_paths(forest, rc=rc, intensity=img[pts[:, 0], pts[:, 1]], params=p.paths)
    timings["paths"] = time.perf_counter() - t
    t = time.perf_counter()
    box = (-rr0, -cc0, task.grid.height - rr0, task.grid.width - cc0)  # the image in tile pixels
    segs = semantic_filter(paths, img, lm, resolution_m=p.resolution_m, params=p.sf, image_box=box,
                           fine=fine, fine_noise=fine_noise)
    timings["sf"] = time.perf_counter() - t
    return _tile_result(task, forest, paths, segs, valid, lm.mask, timings)


def _halo_window(task: _TileTask) -> tuple[int, int, Window]:
    """The tile's top-left corner with its halo (LD pixels) and the window it reads."""
    r0, c0, h, w = task.core
    rr0, cc0 = r0 - task.halo, c0 - task.halo
    return rr0, cc0, Window(cc0, rr0, w + 2 * task.halo, h + 2 * task.halo)


def _process_probability_tile(task: _TileTask) -> _TileResult:
    """MASK → MST → RPATHS → SF on a tile of a road-probability raster (learned evidence)."""
    p = task.params
    rr0, cc0, win = _halo_window(task)
    timings: dict[str, float] = {}
    t = time.perf_counter()
    assert task.evidence is not None
    raster = read_raster(task.evidence, grid=task.grid, window=win)
    prob = raster.data[0].astype(np.float32) * np.float32(task.evidence_scale)
    inside = _inside_image(task.grid, rr0, cc0, prob.shape)
    valid = raster.valid & inside
    prob[~valid] = 0.0
    timings["read"] = time.perf_counter() - t
    t = time.perf_counter()
    mask, region = centre_lines(prob, valid, threshold=task.threshold, params=p.probability)
    timings["mask"] = time.perf_counter() - t
    t = time.perf_counter()
    forest = spanning_forest(mask, params=p.mst)
    timings["mst"] = time.perf_counter() - t
    t = time.perf_counter()
    pts = forest.points
    paths = parse_paths(forest, rc=pts.astype(float), intensity=prob[pts[:, 0], pts[:, 1]], params=p.paths)
    timings["paths"] = time.perf_counter() - t
    t = time.perf_counter()
    box = (-rr0, -cc0, task.grid.height - rr0, task.grid.width - cc0)
    segs = probability_filter(paths, prob, region, threshold=task.threshold, resolution_m=p.resolution_m,
                              params=p.probability, image_box=box)
    timings["sf"] = time.perf_counter() - t
    return _tile_result(task, forest, paths, segs, valid, region, timings)


def _tile_result(task: _TileTask, forest: Any, paths: Sequence[Any], segs: Sequence[Any],
                 valid: np.ndarray, evidence: np.ndarray, timings: dict[str, float]) -> _TileResult:
    """A tile's road-segs, usable rejected segs, counts and evidence, in global LD pixels.

    `evidence` is what the linker searches for gap-closing paths in: the MASK of
    the line detector, or the road region of a probability.
    """
    p = task.params
    r0, c0, h, w = task.core
    rr0, cc0 = r0 - task.halo, c0 - task.halo
    pts = forest.points
    offset = np.array([rr0, cc0], float)
    inner = (slice(task.halo, task.halo + h), slice(task.halo, task.halo + w))
    in_core = _in_core(pts, task.halo, h, w)
    path_pts = np.concatenate([q.rc for q in paths]) if paths else np.zeros((0, 2))
    path_mids = np.array([q.rc[len(q.rc) // 2] for q in paths]).reshape(-1, 2)
    seg_mids = np.array([s.rc[len(s.rc) // 2] for s in segs]).reshape(-1, 2)
    counts = {
        "pixels": h * w,
        "valid_pixels": int(valid[inner].sum()),
        "mask_points": int(in_core.sum()),
        "trees": len(np.unique(forest.labels[in_core])) if in_core.any() else 0,
        "rpaths": int(_in_core(path_mids, task.halo, h, w).sum()),
        "rpath_points": int(_in_core(path_pts, task.halo, h, w).sum()),
        "segs": int(_in_core(seg_mids, task.halo, h, w).sum()),
        # the process's own peak (a pool worker's, or the caller's when run in-process)
        "worker_peak_rss_mb": int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024),
    }
    accepted = [(s.rc + offset, s.scores) for s in segs if s.accepted]
    # rejected segs go back too: all of them for inspection, else those the linker may still
    # use to extend a road (Appendix 2: the extended linker "also looks at *rpaths*")
    fillers = [k for k, s in enumerate(segs) if not s.accepted and fills_gaps(s.reasons)]
    bridging = _bridging([s.rc for s in segs if s.accepted], [segs[k].rc for k in fillers],
                         touch_px=p.filler_touch_m / p.resolution_m, end_px=p.filler_end_px)
    keep = {k for k, ok in zip(fillers, bridging, strict=True) if ok}
    rejected = [(s.rc + offset, s.scores, s.reasons) for k, s in enumerate(segs)
                if not s.accepted and (task.keep_debug or set(s.reasons) <= RESCUABLE or k in keep)]
    rpaths = [q.rc + offset for q in paths] if task.keep_debug else []
    mask_core = np.packbits(evidence[inner], axis=1)
    return _TileResult(task.core, accepted, rejected, rpaths, mask_core, counts, timings)


def _bridging(accepted: list[np.ndarray], pieces: list[np.ndarray], *, touch_px: float,
              end_px: float) -> list[bool]:
    """Per piece: whether one end touches a road-seg and the other lies near a road-seg's end.

    Only such a piece can close a gap for the linker (see :data:`GAP_FILLING`):
    its far end must touch another seg, its near end lie within the area
    search of a dead end. Judged on the tile's own road-segs, halo included.
    """
    if not pieces:
        return []
    if not accepted:
        return [False] * len(pieces)
    lines = shapely.STRtree([shapely.LineString(rc) for rc in accepted if len(rc) >= 2])
    ends = cKDTree(np.array([rc[k] for rc in accepted for k in (0, -1)], float))
    a = np.array([rc[0] for rc in pieces], float)
    b = np.array([rc[-1] for rc in pieces], float)
    touch_a = lines.query(shapely.points(a), predicate="dwithin", distance=touch_px)[0]
    touch_b = lines.query(shapely.points(b), predicate="dwithin", distance=touch_px)[0]
    near_a = np.isfinite(ends.query(a, distance_upper_bound=end_px)[0])
    near_b = np.isfinite(ends.query(b, distance_upper_bound=end_px)[0])
    ta, tb = np.zeros(len(pieces), bool), np.zeros(len(pieces), bool)
    ta[touch_a], tb[touch_b] = True, True
    return ((ta & near_b) | (tb & near_a)).tolist()


def _finer(grid: Grid) -> Grid:
    """The grid at twice the resolution over the same extent."""
    return Grid(grid.crs, grid.transform * Affine.scale(0.5), 2 * grid.width, 2 * grid.height)


def _read_fine(task: _TileTask, win: Window) -> tuple[np.ndarray, float]:
    """The tile window at twice the LD resolution, on the LD stretch, and its pixel noise.

    Outside the image the window holds the low end of the stretch. The noise
    is the robust spread of neighbour differences over √2 on valid pixels
    (fields and roads are most of a scene, so edges and crowns hardly move
    the median).
    """
    fwin = Window(2 * win.col_off, 2 * win.row_off, 2 * win.width, 2 * win.height)
    pan, valid = _read_pan(task.path, _finer(task.grid), fwin, task.assume_crs)
    fine = _stretch(pan, task.norm.low, task.norm.high, valid)
    rows = slice(None, None, 4)  # every 4th row is plenty for a median
    both = valid[rows, 1:] & valid[rows, :-1]
    diff = (fine[rows, 1:] - fine[rows, :-1])[both]
    noise = float(1.4826 * np.median(np.abs(diff - np.median(diff))) / np.sqrt(2)) if diff.size else 0.0
    return fine, noise


def fine_texture_applies(path: str | Path, params: LDParams, *, assume_crs: Any = None) -> bool:
    """Whether the SF texture test runs: it is on and the image is at least twice as fine as LD."""
    if not np.isfinite(params.sf.texture.max):
        return False
    native = ground_resolution(inspect_raster(path, assume_crs=assume_crs).grid)
    return native is not None and native <= 0.5 * params.resolution_m * 1.01


def _inside_image(grid: Grid, r0: int, c0: int, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: which pixels of a tile window lie on the image grid."""
    rows = np.arange(r0, r0 + shape[0])
    cols = np.arange(c0, c0 + shape[1])
    return ((rows >= 0) & (rows < grid.height))[:, None] & ((cols >= 0) & (cols < grid.width))[None, :]


def _mirror_outside(img: np.ndarray, valid: np.ndarray, inside: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Fill the part of a tile beyond the image by mirroring the image at its border.

    A road running off the image then stays a line up to the border, where
    a blank fill would end it a filter's reach early (and the detector keeps
    away from invalid pixels); nodata inside the image stays invalid.
    """
    if inside.all():
        return img, valid
    rows, cols = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
    if not len(rows) or not len(cols):
        return img, valid
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    pad = ((r0, img.shape[0] - r1), (c0, img.shape[1] - c1))
    return (np.pad(img[r0:r1, c0:c1], pad, mode="reflect"),
            np.pad(valid[r0:r1, c0:c1], pad, mode="reflect"))


def _in_core(rc: np.ndarray, halo: int, h: int, w: int) -> np.ndarray:
    r, c = rc[:, 0] - halo, rc[:, 1] - halo
    return (r >= -0.5) & (r < h - 0.5) & (c >= -0.5) & (c < w - 0.5)


def _tiles(grid: Grid, tile_px: int) -> list[tuple[int, int, int, int]]:
    return [(r, c, min(tile_px, grid.height - r), min(tile_px, grid.width - c))
            for r in range(0, grid.height, tile_px) for c in range(0, grid.width, tile_px)]


def _clip_to_core(rc: np.ndarray, core: tuple[int, int, int, int]) -> list[np.ndarray]:
    """Pieces of a pixel path inside a tile core box (half-open at ±0.5 px)."""
    r0, c0, h, w = core
    box = shapely.box(c0 - 0.5, r0 - 0.5, c0 + w - 0.5, r0 + h - 0.5)
    line = LineString(rc[:, ::-1])
    if box.contains(line):
        return [rc]
    parts = shapely.get_parts(line.intersection(box))
    return [np.asarray(g.coords)[:, ::-1] for g in parts if g.geom_type == "LineString" and g.length > 0]


def _join_across_borders(pieces: list[tuple[np.ndarray, SegScores, int]],
                         tol_px: float = 1.5) -> list[tuple[np.ndarray, SegScores]]:
    """Join pieces from different tiles whose ends meet (within `tol_px`) on a core border."""
    if len(pieces) < 2:
        return [(rc, s) for rc, s, _ in pieces]
    ends = np.array([rc[k] for rc, _, _ in pieces for k in (0, -1)])
    owner = np.repeat(np.arange(len(pieces)), 2)
    tile = np.array([pieces[i][2] for i in owner])
    parent = list(range(len(pieces)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    joined_ends: dict[int, int] = {}
    for a, b in sorted(cKDTree(ends).query_pairs(tol_px)):
        if tile[a] == tile[b] or a in joined_ends or b in joined_ends:
            continue
        joined_ends[a], joined_ends[b] = b, a
        parent[find(owner[a])] = find(owner[b])
    groups: dict[int, list[int]] = {}
    for i in range(len(pieces)):
        groups.setdefault(find(i), []).append(i)
    out = []
    for members in groups.values():
        if len(members) == 1:
            rc, scores, _ = pieces[members[0]]
            out.append((rc, scores))
            continue
        merged = shapely.line_merge(shapely.MultiLineString(
            [LineString(_snap_ends(pieces[i][0], i, ends, joined_ends)[:, ::-1]) for i in members]))
        best = max(members, key=lambda i: _length(pieces[i][0]))
        for g in shapely.get_parts(merged):
            rc = np.asarray(g.coords)[:, ::-1]
            out.append((rc, replace(pieces[best][1], length_px=_length(rc))))
    return out


def _snap_ends(rc: np.ndarray, i: int, ends: np.ndarray, joined: dict[int, int]) -> np.ndarray:
    """Move each joined end to the midpoint with its partner so line_merge sees one point."""
    out = rc.copy()
    for k, e in ((0, 2 * i), (-1, 2 * i + 1)):
        if e in joined:
            out[k] = 0.5 * (ends[e] + ends[joined[e]])
    return out


def _length(rc: np.ndarray) -> float:
    return float(np.hypot(*np.diff(rc, axis=0).T).sum())


def _to_map(paths: Sequence[np.ndarray], grid: Grid) -> list[LineString]:
    """Pixel paths as map LineStrings, in one vectorised transform (tens of thousands at a time)."""
    if not paths:
        return []
    rc = np.concatenate(paths)
    x, y = grid.xy(rc[:, 0], rc[:, 1])
    index = np.repeat(np.arange(len(paths)), [len(p) for p in paths])
    return list(shapely.linestrings(np.column_stack([x, y]), indices=index))


def delineate_segments(
    path: str | Path,
    *,
    params: LDParams | None = None,
    assume_crs: Any = None,
    workers: int = 1,
    executor: Any = None,
    keep_debug: bool = False,
    progress: Callable[[int, int], None] | None = None,
    evidence: str | Path | None = None,
    threshold: float = 0.5,
) -> LDResult:
    """Road-segs from an orthophoto: LD → SF, tiled and parallel.

    Parameters
    ----------
    path : path-like
        The orthophoto (any GDAL raster with a CRS, 1–4 bands, any depth).
    params : LDParams, optional
    assume_crs : CRS-like, optional
        CRS for an image that has none (refused otherwise).
    workers : int
        Local worker processes for the tiles (1: in this process).
    executor : concurrent.futures.Executor, optional
        Run the tiles there instead (e.g. a Dask client's executor).
    keep_debug : bool
        Also return the MASK, the RPATHS and the rejected segs.
    progress : callable, optional
        Called as ``progress(done, total)`` after each tile.
    evidence : path-like, optional
        A road-probability raster of the image (float in [0, 1], or 8-bit
        0–255; any grid covering it, resampled on read): MASK and SF then
        work on it (:mod:`delineate.core.roads.probability_filter`) instead
        of the line detector.
    threshold : float
        With `evidence`: the probability threshold (``params.probability``'s
        own, when it sets one, wins).

    Returns
    -------
    LDResult

    Raises
    ------
    RasterIOError, CRSError, InvalidInputError, InvalidParameterError
        As the raster module raises them; EmptyInputError for an image with
        no valid pixel; InvalidParameterError for the line detector under 2 m.
    """
    p = params or LDParams()
    if evidence is None:
        check_line_detector_resolution(p.resolution_m)
    t_wall = time.perf_counter()
    crs_text = None if assume_crs is None else str(assume_crs)
    grid = ld_grid(path, resolution_m=p.resolution_m, assume_crs=crs_text)
    t = time.perf_counter()
    if evidence is None:
        norm = measure_normalization(path, grid, params=p, assume_crs=crs_text)
        fine = fine_texture_applies(path, p, assume_crs=crs_text)
        learned: dict[str, Any] = {}
    else:
        norm, fine = Normalization(0.0, 1.0, ()), False
        scale = 1.0 / 255.0 if inspect_raster(evidence).dtype == "uint8" else 1.0
        learned = {"evidence": str(evidence), "threshold": p.probability.high(threshold),
                   "evidence_scale": scale}
    t_norm = time.perf_counter() - t
    cores = _tiles(grid, p.tile_px)
    tasks = [_TileTask(str(path), grid, core, p.halo_px, p, norm, crs_text, keep_debug, fine, **learned)
             for core in cores]
    results: list[_TileResult | None] = [None] * len(tasks)
    for done, (i, res) in enumerate(run_tasks(_process_tile, tasks, workers=workers,
                                              executor=executor), start=1):
        results[i] = res
        if progress is not None:
            progress(done, len(tasks))
    tile_results = [r for r in results if r is not None]
    result = _assemble(grid, tile_results, p, keep_debug, t_norm, time.perf_counter() - t_wall)
    return replace(result, source=str(path), source_crs=assume_crs)


def _assemble(grid: Grid, results: list[_TileResult], p: LDParams, keep_debug: bool,
              t_norm: float, t_wall: float) -> LDResult:
    pieces: list[tuple[np.ndarray, SegScores, int]] = []
    for k, res in enumerate(results):
        for rc, scores in res.accepted:
            pieces.extend((part, scores, k) for part in _clip_to_core(rc, res.core)
                          if _length(part) > 0)
    joined = _join_across_borders(pieces)
    joined = [(rc, scores) for rc, scores in joined if _length(rc) >= 1.0]
    segments = tuple(RoadSeg(line, rc, scores) for line, (rc, scores)
                     in zip(_to_map([rc for rc, _ in joined], grid), joined, strict=True))
    counts: dict[str, int] = {}
    timings: dict[str, float] = {"normalization": t_norm}
    for res in results:
        for key, val in res.counts.items():
            if key.endswith("_peak_rss_mb"):
                counts[key] = max(counts.get(key, 0), val)
            else:
                counts[key] = counts.get(key, 0) + val
        for key, sec in res.timings.items():
            timings[key] = timings.get(key, 0.0) + sec
    counts["road_segs"] = len(segments)
    counts["road_seg_points"] = int(sum(len(s.rc) for s in segments))
    counts["tiles"] = len(results)
    timings["wall"] = t_wall
    kept = [(rc, s, why) for res in results for rc, s, why in res.rejected if _mid_in(rc, res.core)]
    rejected = tuple(RoadSeg(line, rc, s, False, why) for line, (rc, s, why)
                     in zip(_to_map([rc for rc, _, _ in kept], grid), kept, strict=True))
    rpaths: tuple[np.ndarray, ...] = ()
    if keep_debug:
        rpaths = tuple(rc for res in results for rc in res.rpaths if _mid_in(rc, res.core))
    mask = PackedMask.empty(grid.shape)
    for res in results:
        r0, c0, h, _ = res.core
        mask.bits[r0:r0 + h, c0 // 8:c0 // 8 + res.mask_core.shape[1]] = res.mask_core
    return LDResult(grid, segments, rejected, rpaths, mask, counts, timings, p)


def _mid_in(rc: np.ndarray, core: tuple[int, int, int, int]) -> bool:
    r0, c0, h, w = core
    r, c = rc[len(rc) // 2]
    return bool(r0 - 0.5 <= r < r0 + h - 0.5 and c0 - 0.5 <= c < c0 + w - 0.5)
