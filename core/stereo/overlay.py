"""The scene sketch: a CART classifier on 4 × 4 blocks labelling sky, water, vegetation, rock/soil, man-made.

Appendix 3 §4.4 builds "a rough semantic overlay" with classification and
regression trees (Breiman et al.) on "the mean colors and variances of
4×4 blocks in RGB color space" (mean intensity and variance for grey
images), trained on example images of each class, and drops the matches
that fall in sky and water. We use OpenCV's CART (:class:`cv2.ml.DTrees`)
on exactly those features: 6 per block for RGB, 2 for grey.

Labels (uint8 codes) and the colours of the paper's figures 10–11:
0 unclassified (white), 1 sky (deep blue), 2 water (light blue: "river/lake"),
3 vegetation (green: the paper's grass and tree/forest), 4 rock/soil (yellow:
"stone"), 5 man-made (red; not a class of the paper, which had no buildings
in its training set).

A built-in model ships with the package (``core/stereo/data/``), trained
by ``python -m delineate.core.stereo.build_model`` on labelled synthetic scenes that
:mod:`delineate.core.stereo.scenes` draws; ``delineate stereo train-overlay`` trains
one from the user's labelled images. Unlike the paper ("no post-processing
is performed") the block labels are smoothed by a 3 × 3 majority vote,
which removes the isolated blocks the features cannot decide.

References
----------
.. [1] SRI report, Appendix 3 §4.4 "Semantic overlay filtering", Figures 8–11.
.. [2] L. Breiman, J. Friedman, R. Olshen, C. Stone, "Classification and
       Regression Trees", Wadsworth, 1984.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from delineate.core.errors import InvalidInputError, InvalidParameterError, OutputExistsError, RasterIOError

__all__ = [
    "BLOCK",
    "LABELS",
    "LABEL_COLOURS",
    "OverlayModel",
    "block_features",
    "builtin_model",
    "label_code",
    "labels_from_picture",
    "load_model",
    "scene_sketch",
    "train_overlay",
]

#: Side of the classified blocks, in pixels (§4.4: "4x4 blocks").
BLOCK = 4

#: Label code → name.
LABELS: dict[int, str] = {0: "unclassified", 1: "sky", 2: "water", 3: "vegetation", 4: "rock/soil",
                          5: "man-made"}

#: Label code → RGB colour of the overlay picture (the paper's Figure 10 scheme, man-made added).
LABEL_COLOURS: dict[int, tuple[int, int, int]] = {
    0: (255, 255, 255), 1: (0, 40, 160), 2: (120, 190, 255), 3: (40, 150, 40), 4: (235, 200, 30),
    5: (210, 50, 50),
}

#: Labels whose matches are dropped (§4.4).
UNMATCHABLE = (1, 2)


def label_code(name: str) -> int:
    """The code of a label name (``"sky"`` → 1).

    Raises
    ------
    InvalidParameterError
        Unknown name.
    """
    for code, label in LABELS.items():
        if label == name:
            return code
    raise InvalidParameterError(f"unknown label {name!r}; use one of {', '.join(LABELS.values())}")


def block_features(image: np.ndarray) -> np.ndarray:
    """Per 4 × 4 block, the mean and variance of each channel (§4.4).

    Parameters
    ----------
    image : (H, W) or (H, W, C) ndarray
        Grey or RGB in grey levels (0–255). Partial blocks at the right and
        bottom edges are dropped.

    Returns
    -------
    (H // 4, W // 4, 2·C) ndarray of float32
        Means first, then variances.
    """
    img = np.asarray(image, np.float32)
    if img.ndim == 2:
        img = img[:, :, None]
    h, w, c = img.shape
    hb, wb = h // BLOCK, w // BLOCK
    blocks = img[:hb * BLOCK, :wb * BLOCK].reshape(hb, BLOCK, wb, BLOCK, c)
    mean = blocks.mean(axis=(1, 3))
    var = blocks.var(axis=(1, 3))
    return np.concatenate([mean, var], axis=-1).astype(np.float32)


@dataclass(frozen=True, eq=False)
class OverlayModel:
    """A trained scene-sketch classifier.

    Attributes
    ----------
    tree : cv2.ml.DTrees
        The CART model.
    channels : int
        1 (grey features) or 3 (RGB features).
    source : str
        Where it came from (a path or ``"built-in"``).
    """

    tree: Any
    channels: int
    source: str

    def predict_blocks(self, image: np.ndarray) -> np.ndarray:
        """(H // 4, W // 4) uint8 labels of the blocks of an image (grey or RGB, 0–255)."""
        img = _to_channels(np.asarray(image, np.float32), self.channels)
        feats = block_features(img)
        hb, wb, nf = feats.shape
        if hb == 0 or wb == 0:
            return np.zeros((hb, wb), np.uint8)
        _, out = self.tree.predict(feats.reshape(-1, nf))
        return np.clip(out.reshape(hb, wb), 0, max(LABELS)).astype(np.uint8)

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the model as an OpenCV FileStorage file (``.yml``, ``.yml.gz``, ``.xml``), atomically.

        Raises
        ------
        OutputExistsError, RasterIOError
        """
        out = Path(path)
        if out.exists() and not overwrite:
            raise OutputExistsError(f"{out} exists (use --overwrite to replace it)")
        suffix = "".join(out.suffixes[-2:]) if out.name.endswith(".gz") else out.suffix
        if suffix not in (".yml", ".yaml", ".xml", ".yml.gz", ".yaml.gz", ".xml.gz", ".json"):
            raise InvalidParameterError(f"{out}: a model file ends in .yml, .yml.gz, .xml or .xml.gz")
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".overlay-", suffix=suffix, dir=out.parent)
        os.close(fd)
        try:
            self.tree.save(tmp)
            os.chmod(tmp, 0o644)
            os.replace(tmp, out)
        except cv2.error as err:
            raise RasterIOError(f"cannot write the model {out}: {str(err).strip().splitlines()[-1]}") from err
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        return out


def _to_channels(img: np.ndarray, channels: int) -> np.ndarray:
    """Grey ↔ RGB so that the features match a model's kind."""
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if channels == 1 and img.ndim == 3:
        return np.asarray(img[..., :3] @ np.array([0.299, 0.587, 0.114], np.float32))
    if channels == 3 and img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    return img[..., :3] if img.ndim == 3 else img


def load_model(path: str | os.PathLike[str]) -> OverlayModel:
    """Read a classifier written by :meth:`OverlayModel.save` or ``train-overlay``.

    Raises
    ------
    RasterIOError
        Missing or not a DTrees model of 2 or 6 features.
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise RasterIOError(f"no such overlay model: {p}")
    try:
        tree = cv2.ml.DTrees.load(p)
        nvars = int(tree.getVarCount())
    except cv2.error as err:
        raise RasterIOError(f"{p}: not an OpenCV decision-tree model") from err
    if nvars not in (2, 6):
        raise RasterIOError(f"{p}: the model has {nvars} features; an overlay model has 2 (grey) or 6 (RGB)")
    return OverlayModel(tree, 1 if nvars == 2 else 3, p)


@lru_cache(maxsize=2)
def builtin_model(channels: int) -> OverlayModel:
    """The shipped model for grey (1) or RGB (3) images."""
    name = "overlay_rgb.yml.gz" if channels == 3 else "overlay_grey.yml.gz"
    with resources.as_file(resources.files("delineate.core.stereo") / "data" / name) as path:
        model = load_model(path)
    return OverlayModel(model.tree, model.channels, "built-in")


def _majority(labels: np.ndarray) -> np.ndarray:
    """3 × 3 majority vote over the block labels (ties keep the centre)."""
    if labels.size == 0:
        return labels
    counts = np.stack([cv2.blur((labels == c).astype(np.float32), (3, 3), borderType=cv2.BORDER_REPLICATE)
                       for c in range(max(LABELS) + 1)])
    best = counts.argmax(0).astype(np.uint8)
    own = np.take_along_axis(counts, labels[None].astype(np.int64), 0)[0]
    return np.where(own >= counts.max(0) - 1e-6, labels, best).astype(np.uint8)


def scene_sketch(image: np.ndarray, model: OverlayModel | None = None, *, smooth: bool = True) -> np.ndarray:
    """The semantic overlay of an image at full resolution.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) ndarray
        Grey or RGB, grey levels 0–255.
    model : OverlayModel, optional
        Default: the built-in model for the image's kind.
    smooth : bool
        3 × 3 majority vote over the blocks.

    Returns
    -------
    (H, W) ndarray of uint8
        Label codes (:data:`LABELS`); the partial blocks at the right and
        bottom edges take their neighbour's label.

    References
    ----------
    Appendix 3 §4.4.
    """
    img = np.asarray(image)
    if model is None:
        model = builtin_model(3 if img.ndim == 3 and img.shape[2] >= 3 else 1)
    blocks = model.predict_blocks(img)
    if smooth:
        blocks = _majority(blocks)
    h, w = img.shape[:2]
    if blocks.size == 0:
        return np.zeros((h, w), np.uint8)
    full = np.repeat(np.repeat(blocks, BLOCK, axis=0), BLOCK, axis=1)
    return np.pad(full, ((0, h - full.shape[0]), (0, w - full.shape[1])), mode="edge")


def labels_from_picture(picture: np.ndarray) -> np.ndarray:
    """Label codes from a label image: codes 0–5 in one band, or the overlay colours in RGB.

    Raises
    ------
    InvalidInputError
        Codes above 5, or RGB colours that are none of :data:`LABEL_COLOURS`.
    """
    arr = np.asarray(picture)
    if arr.ndim == 2 or (arr.ndim == 3 and arr.shape[2] == 1):
        codes = arr.reshape(arr.shape[:2])
        if codes.max(initial=0) > max(LABELS):
            raise InvalidInputError(f"label codes must be 0–{max(LABELS)}, found {int(codes.max())}")
        return codes.astype(np.uint8)
    rgb = arr[..., :3].astype(np.int64)
    out = np.full(arr.shape[:2], 255, np.uint8)
    for code, colour in LABEL_COLOURS.items():
        out[np.all(rgb == np.asarray(colour), axis=-1)] = code
    if np.any(out == 255):
        raise InvalidInputError("a colour label image may only use the overlay colours "
                                f"{', '.join(f'{LABELS[c]} {v}' for c, v in LABEL_COLOURS.items())}")
    return out


def _training_set(images: Sequence[np.ndarray], labels: Sequence[np.ndarray],
                  channels: int) -> tuple[np.ndarray, np.ndarray]:
    """Block features and labels of every block whose 16 pixels share one label (0 ignored)."""
    xs, ys = [], []
    for img, lab in zip(images, labels, strict=True):
        if img.shape[:2] != lab.shape[:2]:
            raise InvalidInputError(f"an image of {img.shape[1]}×{img.shape[0]} has labels of "
                                    f"{lab.shape[1]}×{lab.shape[0]}")
        feats = block_features(_to_channels(np.asarray(img, np.float32), channels))
        hb, wb = feats.shape[:2]
        lb = lab[:hb * BLOCK, :wb * BLOCK].reshape(hb, BLOCK, wb, BLOCK)
        pure = (lb.min(axis=(1, 3)) == lb.max(axis=(1, 3))) & (lb[:, 0, :, 0] > 0)
        xs.append(feats[pure])
        ys.append(lb[:, 0, :, 0][pure].astype(np.int32))
    return _balanced(np.concatenate(xs), np.concatenate(ys))


def _balanced(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Resample every class to the size of the largest (deterministically).

    So that CART's misclassification cost does not favour the common classes.
    """
    classes, counts = np.unique(y, return_counts=True)
    rng = np.random.default_rng(0)
    picks = [rng.choice(np.flatnonzero(y == c), counts.max(), replace=counts.max() > n)
             for c, n in zip(classes, counts, strict=True)]
    idx = np.concatenate(picks)
    return X[idx], y[idx]


def train_overlay(images: Sequence[np.ndarray], labels: Sequence[np.ndarray], *, channels: int | None = None,
                  max_depth: int = 12, min_samples: int = 10, source: str = "trained") -> OverlayModel:
    """Train a scene-sketch classifier from labelled images (§4.4, Figure 8).

    Parameters
    ----------
    images : sequence of ndarray
        Grey (H, W) or RGB (H, W, 3) images, grey levels 0–255.
    labels : sequence of (H, W) ndarray of uint8
        Label codes per pixel (0: not used for training).
    channels : {1, 3}, optional
        Model kind; default RGB when every image is RGB.
    max_depth, min_samples : int
        CART's depth limit and smallest node.
    source : str
        Recorded as the model's origin.

    Returns
    -------
    OverlayModel

    Raises
    ------
    InvalidInputError
        No labelled block, or fewer than two classes.
    """
    if len(images) == 0 or len(images) != len(labels):
        raise InvalidInputError(f"give as many label images as images ({len(images)} and {len(labels)})")
    if channels is None:
        channels = 3 if all(np.ndim(i) == 3 and np.shape(i)[2] >= 3 for i in images) else 1
    X, y = _training_set(images, labels, channels)
    if len(np.unique(y)) < 2:
        raise InvalidInputError(f"the labels hold {len(np.unique(y))} class(es) in whole 4×4 blocks; "
                                "a classifier needs at least two")
    tree = cv2.ml.DTrees.create()
    tree.setMaxDepth(max_depth)
    tree.setMinSampleCount(min_samples)
    tree.setCVFolds(0)            # OpenCV's CART has no cross-validated pruning
    tree.setUseSurrogates(False)
    tree.setMaxCategories(len(LABELS))
    tree.train(X, cv2.ml.ROW_SAMPLE, y)
    return OverlayModel(tree, channels, source)
