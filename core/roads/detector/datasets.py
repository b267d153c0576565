"""Labelled road tiles for training the learned detector: find image/mask pairs, split, load.

No training framework here (numpy, OpenCV and rasterio only), so the benchmark and the
inference side can list and read the validation tiles without PyTorch.

Layouts found (see :func:`find_pairs`), at any depth under the folders given:

* ``images/`` + ``masks/`` (also ``labels/``, ``groundtruth/``, ``gt/``) with the same file
  names (any image extension on either side, matched by stem);
* DeepGlobe: ``<id>_sat.jpg`` + ``<id>_mask.png`` in one folder;
* Massachusetts Roads: ``<split>/`` + ``<split>_labels/`` side by side (``tiff/train/*.tiff`` +
  ``tiff/train_labels/*.tif``, and the same for ``val``, ``test`` or ``png/``);
* a folder of such folders: every layout under it is a *source*, named by its path relative
  to the folder given (``cil2022``, ``massachusetts``, ``tiff/train``).

A mask marks road pixels: values ≥ 128 (or > 0 in a 0/1 mask) are road. An image is RGB, RGBA
(alpha 0 is no data), or one band (given to the network as three equal channels). White no-data
(every band ≥ 250 over a large area, as in the Massachusetts tiles) is marked invalid.

The validation split is fixed: each source's tiles are grouped (one group per tile, or, for
Massachusetts tile ids ``XXXXYYYY_15``, per block of 3 × 3 neighbouring tiles, so that
neighbours do not straddle the split), the groups are ordered by a hash of source and group
name, and groups are taken in that order until the source's validation share is reached.
"""

from __future__ import annotations

import fnmatch
import hashlib
import math
import os
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from delineate.core.errors import InvalidInputError, InvalidParameterError, RasterIOError

__all__ = [
    "DEFAULT_VAL_FRACTION",
    "IMAGE_EXTENSIONS",
    "Tile",
    "TilePair",
    "find_pairs",
    "load_tile",
    "parse_source_resolutions",
    "split_pairs",
    "tile_resolution",
    "validation_tiles",
]

#: Share of each source held out for validation.
DEFAULT_VAL_FRACTION = 0.12

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
_TIFF = (".tif", ".tiff")
_MASK_DIRS = ("masks", "mask", "labels", "label", "groundtruth", "gt", "annotations")
_IMAGE_DIRS = ("images", "image", "imgs", "sat", "img")
_MASS_ID = re.compile(r"^(\d{4})(\d{4})_(\d+)$")
#: Massachusetts tile ids are positions in 100 m units, one tile every 15; a block is 3 × 3 tiles.
_MASS_BLOCK = 45


@dataclass(frozen=True)
class TilePair:
    """One labelled tile: an image file and its road mask.

    Attributes
    ----------
    source : str
        The layout it came from, as a path relative to the folder given (or that folder's name).
    name : str
        The image's file stem (``_sat`` removed for DeepGlobe).
    image, mask : Path
    resolution_m : float or None
        Ground resolution declared by the image's georeferencing (GeoTIFF); None without it.
    """

    source: str
    name: str
    image: Path
    mask: Path
    resolution_m: float | None = None

    @property
    def key(self) -> str:
        """``source/name``: unique within one discovery."""
        return f"{self.source}/{self.name}"


@dataclass(frozen=True, eq=False)
class Tile:
    """A tile loaded at the working resolution.

    Attributes
    ----------
    pair : TilePair
    image : ndarray
        ``(H, W, 3)`` uint8 RGB.
    road : ndarray
        ``(H, W)`` bool, road pixels.
    valid : ndarray
        ``(H, W)`` bool, pixels with data (loss and scores ignore the rest).
    resolution_m : float
        The working resolution it was resampled to.
    source_resolution_m : float
        Its own ground resolution.
    """

    pair: TilePair
    image: np.ndarray
    road: np.ndarray
    valid: np.ndarray
    resolution_m: float
    source_resolution_m: float

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.image.shape[0]), int(self.image.shape[1]))


# --------------------------------------------------------------------------- discovery


def _images_in(folder: Path) -> dict[str, Path]:
    """Image files of a folder by stem (hidden files skipped)."""
    out: dict[str, Path] = {}
    try:
        entries = sorted(folder.iterdir())
    except OSError:
        return out
    for p in entries:
        if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in IMAGE_EXTENSIONS:
            out.setdefault(p.stem, p)
    return out


def _source_name(layout_root: Path, top: Path) -> str:
    try:
        rel = layout_root.resolve().relative_to(top.resolve())
    except ValueError:
        rel = Path(layout_root.name)
    name = rel.as_posix()
    return top.resolve().name if name in ("", ".") else name


def _pairs_by_stem(source: str, images: Mapping[str, Path], masks: Mapping[str, Path],
                   what: str) -> list[TilePair]:
    missing = sorted(set(images) - set(masks))
    if missing:
        more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        raise InvalidInputError(f"{images[missing[0]]}: no mask for it in {what}{more}")
    return [TilePair(source, stem, images[stem], masks[stem]) for stem in sorted(images)]


def _layout_at(folder: Path, top: Path) -> tuple[list[TilePair], set[Path]]:
    """The pairs of the layouts that `folder` is the root of, and the subfolders they used."""
    pairs: list[TilePair] = []
    used: set[Path] = set()
    subdirs = {p.name.lower(): p for p in sorted(folder.iterdir()) if p.is_dir()} \
        if folder.is_dir() else {}
    # images/ + masks/
    img_dir = next((subdirs[n] for n in _IMAGE_DIRS if n in subdirs), None)
    mask_dir = next((subdirs[n] for n in _MASK_DIRS if n in subdirs), None)
    if img_dir is not None and mask_dir is not None:
        images, masks = _images_in(img_dir), _images_in(mask_dir)
        if images:
            pairs += _pairs_by_stem(_source_name(folder, top), images, masks, f"{mask_dir}/")
            used |= {img_dir, mask_dir}
    # <split>/ + <split>_labels/ (Massachusetts)
    for name, labels in subdirs.items():
        if not name.endswith("_labels"):
            continue
        split = subdirs.get(name[: -len("_labels")])
        if split is None or split in used:
            continue
        images, masks = _images_in(split), _images_in(labels)
        if images:
            pairs += _pairs_by_stem(_source_name(split, top), images, masks, f"{labels}/")
            used |= {split, labels}
    # DeepGlobe: <id>_sat.jpg + <id>_mask.png
    files = _images_in(folder)
    sats = {s[: -len("_sat")]: p for s, p in files.items() if s.endswith("_sat")}
    if sats:
        masks = {s[: -len("_mask")]: p for s, p in files.items() if s.endswith("_mask")}
        if masks:  # a folder of *_sat images alone (DeepGlobe's valid/, test/) has no labels
            pairs += _pairs_by_stem(_source_name(folder, top), sats, masks, f"{folder}/ (*_mask)")
    return pairs, used


def find_pairs(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]]) -> list[TilePair]:
    """Every image/mask pair in the layouts under `paths` (folders), sorted by source and name.

    Raises
    ------
    InvalidInputError
        A path is not a folder, an image has no mask, two sources share a name, or no pair at
        all was found.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    pairs: list[TilePair] = []
    tops = [Path(p) for p in paths]
    if not tops:
        raise InvalidInputError("no tile folders given")
    for top in tops:
        if not top.is_dir():
            raise InvalidInputError(f"{top}: not a folder of tiles (give folders holding images/ + "
                                    "masks/, *_sat.jpg + *_mask.png, or train/ + train_labels/)")
        found: list[TilePair] = []
        for dirpath, dirnames, _ in os.walk(top, followlinks=True):
            dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
            here, used = _layout_at(Path(dirpath), top)
            found += here
            dirnames[:] = [d for d in dirnames if Path(dirpath, d) not in used]
        if not found:
            raise InvalidInputError(
                f"{top}: no image/mask pairs found (expected images/ + masks/ with the same file "
                "names, *_sat.jpg + *_mask.png, or train/ + train_labels/)")
        pairs += found
    keys: dict[str, TilePair] = {}
    for p in pairs:
        if p.key in keys:
            raise InvalidInputError(f"{p.image} and {keys[p.key].image} are both {p.key}: "
                                    "give folders whose sources have different names")
        keys[p.key] = p
    out = [_with_georef(p) for p in pairs]
    return sorted(out, key=lambda p: (p.source, p.name))


def _with_georef(pair: TilePair) -> TilePair:
    if pair.image.suffix.lower() not in _TIFF:
        return pair
    from delineate.core.raster import inspect_raster

    info = inspect_raster(pair.image)
    if info.ground_resolution_m is None:
        return pair
    return TilePair(pair.source, pair.name, pair.image, pair.mask, float(info.ground_resolution_m))


# --------------------------------------------------------------------------- split


def _group(name: str) -> str:
    m = _MASS_ID.match(name)
    if m is None:
        return name
    x, y = int(m.group(1)), int(m.group(2))
    return f"mass-block-{x // _MASS_BLOCK}-{y // _MASS_BLOCK}"


def _hash01(text: str) -> float:
    return int(hashlib.sha256(text.encode("utf-8")).hexdigest()[:13], 16) / float(16 ** 13)


def _source_key(source: str) -> str:
    """The last path component: the split does not depend on how the folder was given."""
    return source.rstrip("/").rsplit("/", 1)[-1]


def split_pairs(pairs: Sequence[TilePair], val_fraction: float = DEFAULT_VAL_FRACTION,
                ) -> tuple[list[TilePair], list[TilePair]]:
    """``(train, validation)``: the fixed split described in the module docstring.

    Each source with at least two tiles gives at least one validation tile and keeps at least
    one for training; ``val_fraction = 0`` holds nothing out.
    """
    if not 0.0 <= val_fraction < 1.0:
        raise InvalidParameterError(f"validation fraction {val_fraction} is not in [0, 1)")
    by_source: dict[str, list[TilePair]] = {}
    for p in pairs:
        by_source.setdefault(p.source, []).append(p)
    val_keys: set[str] = set()
    for source, items in by_source.items():
        if val_fraction == 0.0 or len(items) < 2:
            continue
        groups: dict[str, list[TilePair]] = {}
        for p in items:
            groups.setdefault(_group(p.name), []).append(p)
        order = sorted(groups, key=lambda g: (_hash01(f"{_source_key(source)}/{g}"), g))
        want = max(1, round(val_fraction * len(items)))
        taken = 0
        for g in order:
            if taken >= want:
                break
            if taken + len(groups[g]) > len(items) - 1:
                continue
            val_keys |= {p.key for p in groups[g]}
            taken += len(groups[g])
    train = [p for p in pairs if p.key not in val_keys]
    val = [p for p in pairs if p.key in val_keys]
    return train, val


def validation_tiles(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
                     val_fraction: float = DEFAULT_VAL_FRACTION) -> list[TilePair]:
    """The validation tiles of the folders: what ``delineate train`` holds out with these settings."""
    return split_pairs(find_pairs(paths), val_fraction)[1]


# --------------------------------------------------------------------------- resolution


def parse_source_resolutions(items: Iterable[str]) -> dict[str, float]:
    """``["cil*=0.45", "massachusetts=1"]`` → ``{"cil*": 0.45, "massachusetts": 1.0}``."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            metres = float(value)
        except ValueError:
            metres = math.nan
        if not sep or not name.strip() or not math.isfinite(metres) or metres <= 0:
            raise InvalidParameterError(f"source resolution {item!r} is not NAME=METRES "
                                        "(e.g. 'cil*=0.45')")
        out[name.strip()] = metres
    return out


def tile_resolution(pair: TilePair, resolutions: Mapping[str, float] | None = None,
                    default_m: float | None = None) -> float:
    """Ground resolution of a tile in metres.

    Its georeferencing first, else the first source pattern that matches, else `default_m`.

    A pattern matches the source name or its last component (``fnmatch``; ``*`` matches all).

    Raises
    ------
    InvalidInputError
        None of them gives one.
    """
    if pair.resolution_m is not None:
        return pair.resolution_m
    for pattern, metres in (resolutions or {}).items():
        if fnmatch.fnmatchcase(pair.source, pattern) or fnmatch.fnmatchcase(_source_key(pair.source),
                                                                            pattern):
            return float(metres)
    if default_m is not None:
        return float(default_m)
    raise InvalidInputError(
        f"{pair.image}: no georeferencing to tell its ground resolution; give it with "
        f"--tile-resolution or --source-resolution '{_source_key(pair.source)}=METRES'")


# --------------------------------------------------------------------------- loading


def _read(path: Path) -> np.ndarray:
    """Pixels as ``(H, W)`` or ``(H, W, bands)`` (bands in file order, RGB for colour files)."""
    if path.suffix.lower() in _TIFF:
        import rasterio
        from rasterio.errors import NotGeoreferencedWarning, RasterioError

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                with rasterio.open(path) as ds:
                    data = ds.read()
        except RasterioError as err:
            raise RasterIOError(f"not a readable raster: {path} ({err})") from err
        return data[0] if data.shape[0] == 1 else np.moveaxis(data, 0, -1)
    arr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if arr is None:
        raise RasterIOError(f"not a readable image: {path}")
    if arr.ndim == 3 and arr.shape[2] == 3:
        arr = arr[:, :, ::-1]
    elif arr.ndim == 3 and arr.shape[2] == 4:
        arr = arr[:, :, [2, 1, 0, 3]]
    return np.ascontiguousarray(arr)


def _to_uint8(band: np.ndarray) -> np.ndarray:
    if band.dtype == np.uint8:
        return band
    data = band.astype(np.float64)
    lo, hi = np.percentile(data, (0.5, 99.5)) if data.size else (0.0, 1.0)
    if hi <= lo:
        hi = lo + 1.0
    return np.clip((data - lo) * (255.0 / (hi - lo)), 0, 255).round().astype(np.uint8)


def _white_nodata(rgb: np.ndarray, min_side_px: int) -> np.ndarray:
    """Large areas where every band is ≥ 250 (blank no-data, not a bright roof)."""
    white = np.all(rgb >= 250, axis=2).astype(np.uint8)
    if not white.any():
        return white.astype(bool)
    k = max(3, min_side_px | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    return cv2.morphologyEx(white, cv2.MORPH_OPEN, kernel).astype(bool)


def load_tile(pair: TilePair, resolution_m: float = 1.0, *,
              resolutions: Mapping[str, float] | None = None,
              default_resolution_m: float | None = None) -> Tile:
    """Read a pair and resample it to `resolution_m` metres per pixel.

    The image is resampled by area (INTER_AREA, or linear when enlarging), the mask's road
    fraction likewise and thresholded again at 0.5, the valid mask by nearest neighbour.

    Raises
    ------
    InvalidInputError
        The mask is not the image's size, or the image has neither 1, 3 nor 4 bands.
    RasterIOError
        A file cannot be read.
    """
    src_m = tile_resolution(pair, resolutions, default_resolution_m)
    img = _read(pair.image)
    mask = _read(pair.mask)
    if img.shape[:2] != mask.shape[:2]:
        raise InvalidInputError(
            f"{pair.mask}: mask is {mask.shape[1]}×{mask.shape[0]}, its image {pair.image.name} "
            f"is {img.shape[1]}×{img.shape[0]}")
    if img.ndim == 2:
        img = img[:, :, None]
    bands = img.shape[2]
    if bands not in (1, 2, 3, 4):
        raise InvalidInputError(f"{pair.image}: {bands} bands (expected grey, RGB or RGBA)")
    valid = np.ones(img.shape[:2], dtype=bool)
    if bands in (2, 4):  # the last band is alpha
        valid &= img[:, :, -1] > 0
        img = img[:, :, :-1]
    rgb = np.repeat(img, 3, axis=2) if img.shape[2] == 1 else img
    rgb = np.stack([_to_uint8(rgb[:, :, i]) for i in range(3)], axis=2)
    if mask.ndim == 3:
        mask = mask.max(axis=2)
    road = mask > 0 if mask.max(initial=0) <= 1 else mask >= 128
    valid &= ~_white_nodata(rgb, min_side_px=max(3, round(16 / src_m)))
    scale = src_m / resolution_m
    if abs(scale - 1.0) > 1e-6:
        h, w = rgb.shape[:2]
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
        rgb = cv2.resize(rgb, size, interpolation=interp)
        road = cv2.resize(road.astype(np.float32), size, interpolation=interp) >= 0.5
        valid = cv2.resize(valid.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0
    return Tile(pair, np.ascontiguousarray(rgb), road & valid, valid, float(resolution_m), src_m)
