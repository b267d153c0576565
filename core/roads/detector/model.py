"""A learned road detector: an ONNX model of road probability, run with ONNX Runtime on the CPU.

The model contract (what ``delineate train`` exports and the shipped model
follows):

* one input ``image``: float32 N×3×H×W, RGB in [0, 1] (any normalisation
  is inside the model); a panchromatic image is fed as three equal channels;
* one output ``road``: float32 N×1×H×W, the road probability in [0, 1];
* H and W must be multiples of ``delineate.multiple``;
* metadata_props: ``delineate.kind`` = ``road-probability``,
  ``delineate.resolution_m`` (the working ground resolution, metres per
  pixel), ``delineate.multiple``, ``delineate.channels`` = ``rgb``,
  ``delineate.threshold`` (suggested probability threshold),
  ``delineate.version``, ``delineate.training`` (one-line summary).

A model that breaks the contract is refused when it is loaded, with one line
naming the file (:class:`~delineate.core.errors.InvalidInputError`). No
training framework is needed at run time.

:meth:`RoadModel.predict` can average the model over ``views`` of the image,
up to all eight of its flips and quarter turns, each mapped back before the
mean: a network trained on flipped and rotated crops answers slightly
differently to each, and the mean is the better evidence (the road graph on
the validation split of the training tiles: F1 0.808 → 0.818 at eight views,
APLS 0.434 → 0.433; ``CHANGES.md``, 2026-12-25) at about seven times the
time. One view, the image as it is, is the default, which keeps the
detector's throughput.
"""

from __future__ import annotations

import functools
import importlib.resources
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from delineate.core.errors import InvalidInputError, InvalidParameterError

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_THREADS",
    "DEFAULT_VIEWS",
    "KIND",
    "VIEWS",
    "ModelInfo",
    "RoadModel",
    "default_model_path",
    "load_model",
]

#: File name of the shipped model, in the ``models`` folder of this package.
DEFAULT_MODEL = "roads_1m.onnx"

#: ``delineate.kind`` of a road-probability model.
KIND = "road-probability"

#: Intra-op threads of a session when none are asked for (the machines are 2-core).
DEFAULT_THREADS = 2

#: The numbers of views :meth:`RoadModel.predict` can average: the first 1, 2, 4 or 8 of
#: identity, left-right flip, up-down flip, half turn, transpose, and the transpose flipped likewise.
VIEWS = (1, 2, 4, 8)

#: Views averaged when none are asked for: the image as it is.
DEFAULT_VIEWS = 1

_INPUT, _OUTPUT = "image", "road"
_PREFIX = "delineate."


@dataclass(frozen=True)
class ModelInfo:
    """What a road model declares.

    Attributes
    ----------
    path : Path
        The ONNX file.
    resolution_m : float
        Working ground resolution, metres per pixel.
    multiple : int
        Heights and widths fed to the model are multiples of this (pixels).
    threshold : float
        Suggested probability threshold (0.5 when the model does not say).
    version, training : str
        The model's version and one-line training summary ("" when absent).
    metadata : dict
        Every metadata_props entry, as stored.
    """

    path: Path
    resolution_m: float
    multiple: int
    threshold: float
    version: str
    training: str
    metadata: dict[str, str]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON: path, resolution_m, multiple, threshold, version, training."""
        return {"path": str(self.path), "resolution_m": self.resolution_m, "multiple": self.multiple,
                "threshold": self.threshold, "version": self.version, "training": self.training}


def default_model_path() -> Path:
    """The shipped model's file.

    Raises
    ------
    InvalidInputError
        The package holds no shipped model (a checkout before one was
        trained, or an install without its data).
    """
    ref = importlib.resources.files("delineate.core.roads.detector").joinpath("models", DEFAULT_MODEL)
    path = Path(str(ref))
    if not path.is_file():
        raise InvalidInputError(
            f"no shipped road model: {path} is not installed; give a model file (--detector PATH.onnx)")
    return path


def _meta(path: Path, meta: dict[str, str], key: str) -> str:
    value = meta.get(_PREFIX + key)
    if value is None or not value.strip():
        raise InvalidInputError(f"{path}: not a Delineate road model: metadata {_PREFIX}{key} is missing")
    return value.strip()


def _read_info(path: Path, meta: dict[str, str]) -> ModelInfo:
    kind = _meta(path, meta, "kind")
    if kind != KIND:
        raise InvalidInputError(f"{path}: {_PREFIX}kind is {kind!r}, not {KIND!r}")
    text = _meta(path, meta, "resolution_m")
    try:
        resolution = float(text)
    except ValueError:
        resolution = math.nan
    if not (math.isfinite(resolution) and resolution > 0):
        raise InvalidInputError(f"{path}: {_PREFIX}resolution_m must be a positive number of metres, "
                                f"got {text!r}")
    text = _meta(path, meta, "multiple")
    if not (text.isdigit() and 1 <= int(text) <= 1024):
        raise InvalidInputError(f"{path}: {_PREFIX}multiple must be a whole number of pixels "
                                f"from 1 to 1024, got {text!r}")
    multiple = int(text)
    channels = _meta(path, meta, "channels").lower()
    if channels != "rgb":
        raise InvalidInputError(f"{path}: {_PREFIX}channels is {channels!r}; only 'rgb' is supported")
    text = meta.get(_PREFIX + "threshold", "0.5").strip() or "0.5"
    try:
        threshold = float(text)
    except ValueError:
        threshold = math.nan
    if not 0 < threshold < 1:
        raise InvalidInputError(f"{path}: {_PREFIX}threshold must lie in (0, 1), got {text!r}")
    return ModelInfo(path, resolution, multiple, threshold, meta.get(_PREFIX + "version", "").strip(),
                     " ".join(meta.get(_PREFIX + "training", "").split()), dict(meta))


def _check_arg(path: Path, what: str, arg: Any, name: str, channels: int) -> None:
    """One input or output: its name, float32, rank 4 and a channel count that can be `channels`."""
    if arg.type != "tensor(float)":
        raise InvalidInputError(f"{path}: the {what} {name!r} is {arg.type}, not float32")
    shape = list(arg.shape or [])
    if len(shape) != 4:
        raise InvalidInputError(f"{path}: the {what} {name!r} has shape {shape}, not N×C×H×W")
    if isinstance(shape[1], int) and shape[1] != channels:
        raise InvalidInputError(f"{path}: the {what} {name!r} has {shape[1]} channels, not {channels}")


def _first_line(err: BaseException, limit: int = 200) -> str:
    """The gist of an error: its first line without ONNX Runtime's code prefix, at most `limit` chars."""
    lines = str(err).strip().splitlines()
    text = re.sub(r"^\[ONNXRuntimeError\] : \d+ : ", "", lines[0]) if lines else type(err).__name__
    return text if len(text) <= limit else text[:limit - 1] + "…"


class RoadModel:
    """A loaded road model: an ONNX Runtime session and its declared metadata.

    Parameters
    ----------
    path : path-like, optional
        The ONNX file; default the shipped model (:func:`default_model_path`).
    threads : int, optional
        Intra-op threads of the session (default :data:`DEFAULT_THREADS`);
        give a pool worker its share of the CPUs.

    Raises
    ------
    InvalidInputError
        The file is missing, not ONNX, corrupt, or breaks the contract
        (input/output names, channels, fixed sizes, metadata, or an output
        of another shape than the input on a small probe image): one line
        naming the file.
    InvalidParameterError
        `threads` is below 1.

    Attributes
    ----------
    info : ModelInfo
    threads : int
    """

    def __init__(self, path: str | os.PathLike[str] | None = None, *, threads: int | None = None) -> None:
        import onnxruntime as ort

        self.path = Path(path) if path is not None else default_model_path()
        self.threads = DEFAULT_THREADS if threads is None else int(threads)
        if self.threads < 1:
            raise InvalidParameterError(f"threads must be at least 1, got {threads}")
        if not self.path.is_file():
            raise InvalidInputError(f"no such road model file: {self.path}")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = self.threads
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        opts.log_severity_level = 4  # fatal only: its log lines would break one-line errors
        self._run_options = ort.RunOptions()
        self._run_options.log_severity_level = 4
        try:
            self.session = ort.InferenceSession(os.fspath(self.path), sess_options=opts,
                                                providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime's errors derive from Exception only
            raise InvalidInputError(f"{self.path}: not a readable ONNX model ({_first_line(err)})") from err
        inputs = {a.name: a for a in self.session.get_inputs()}
        outputs = {a.name: a for a in self.session.get_outputs()}
        if list(inputs) != [_INPUT]:
            raise InvalidInputError(f"{self.path}: the model's inputs are {sorted(inputs)}, "
                                    f"expected one named {_INPUT!r}")
        if _OUTPUT not in outputs:
            raise InvalidInputError(f"{self.path}: the model has no output named {_OUTPUT!r} "
                                    f"(it has {sorted(outputs)})")
        _check_arg(self.path, "input", inputs[_INPUT], _INPUT, 3)
        _check_arg(self.path, "output", outputs[_OUTPUT], _OUTPUT, 1)
        meta = dict(self.session.get_modelmeta().custom_metadata_map or {})
        self.info = _read_info(self.path, meta)
        self._probe(inputs[_INPUT].shape)

    def _probe(self, shape: list[Any]) -> None:
        """Refuse fixed image sizes, and run a tiny image to check the output's shape and values."""
        if any(isinstance(d, int) for d in shape[2:]):
            raise InvalidInputError(f"{self.path}: the input {_INPUT!r} has a fixed size {shape[2:]}; "
                                    "a road model takes any height and width (symbolic H and W)")
        n = 2 * self.multiple
        self.predict(np.full((3, n, n), 0.5, np.float32), views=1)

    @property
    def resolution_m(self) -> float:
        """Working ground resolution, metres per pixel."""
        return self.info.resolution_m

    @property
    def multiple(self) -> int:
        """Heights and widths fed to the model are multiples of this (pixels)."""
        return self.info.multiple

    @property
    def threshold(self) -> float:
        """The model's suggested probability threshold."""
        return self.info.threshold

    def __repr__(self) -> str:
        return (f"RoadModel({str(self.path)!r}, resolution_m={self.resolution_m:g}, "
                f"multiple={self.multiple}, threads={self.threads})")

    def predict(self, image: np.ndarray, views: int = DEFAULT_VIEWS) -> np.ndarray:
        """Road probability of one image at the model's working resolution.

        Parameters
        ----------
        image : (3, H, W) or (H, W) ndarray
            RGB (or one panchromatic band, fed as three equal channels),
            brightness in [0, 1]; any float or integer dtype is cast to
            float32 (values are not rescaled).
        views : int
            One of :data:`VIEWS`: the model runs on that many flips and
            quarter turns of the image and the mean of their probabilities,
            each turned back, is the result (1: the image as it is).

        Returns
        -------
        (H, W) ndarray of float32
            Probability in [0, 1] (NaN from the model becomes 0). The image
            is padded by reflection at the bottom and right to a multiple of
            :attr:`multiple` and the result cropped back.

        Raises
        ------
        InvalidInputError
            Not one or three bands, an empty image, a model that fails on the
            image, or one whose output does not have the input's height and
            width.
        InvalidParameterError
            `views` not one of :data:`VIEWS`.
        """
        if views not in VIEWS:
            raise InvalidParameterError(f"views must be one of {', '.join(map(str, VIEWS))}, got {views!r}")
        arr = np.asarray(image, dtype=np.float32)
        if arr.ndim == 2:
            arr = arr[np.newaxis]
        if arr.ndim != 3 or arr.shape[0] not in (1, 3) or arr.shape[1] == 0 or arr.shape[2] == 0:
            raise InvalidInputError(f"a road model takes (3, H, W) RGB or (H, W) grey, got {np.shape(image)}")
        if arr.shape[0] == 1:
            arr = np.repeat(arr, 3, axis=0)
        h, w = arr.shape[1:]
        m = self.multiple
        ph, pw = -h % m, -w % m
        if ph or pw:
            arr = np.pad(arr, ((0, 0), (0, ph), (0, pw)), mode="reflect" if min(h, w) > 1 else "edge")
        total = np.zeros((h + ph, w + pw), np.float32)
        for k in range(views):
            view = _view(arr, k)
            out = np.nan_to_num(self._run(view), nan=0.0)
            total += _view(out, k, inverse=True)
        prob = np.ascontiguousarray(total[:h, :w]) / np.float32(views)
        return np.clip(prob, 0.0, 1.0, out=prob)

    def _run(self, arr: np.ndarray) -> np.ndarray:
        """The model's (H, W) output on one (3, H, W) image of multiples of :attr:`multiple`."""
        batch = np.ascontiguousarray(arr[np.newaxis])
        hh, ww = arr.shape[1:]
        try:
            out = self.session.run([_OUTPUT], {_INPUT: batch}, self._run_options)[0]
        except Exception as err:  # onnxruntime's errors derive from Exception only
            raise InvalidInputError(f"{self.path}: the model fails on a {hh}×{ww} image "
                                    f"({_first_line(err)})") from err
        if out.shape != (1, 1, hh, ww):
            raise InvalidInputError(f"{self.path}: the model returned shape {list(out.shape)} for an input "
                                    f"of {list(batch.shape)}; expected [1, 1, {hh}, {ww}]")
        return np.asarray(out[0, 0], dtype=np.float32)


def _view(arr: np.ndarray, k: int, *, inverse: bool = False) -> np.ndarray:
    """View `k` (0–7) of an array over its last two axes, or (`inverse`) that view undone.

    Views 0–3 flip nothing, the columns, the rows, both; 4–7 transpose first.
    """
    flips = (..., slice(None, None, -1 if k & 2 else 1), slice(None, None, -1 if k & 1 else 1))
    if inverse:
        out = arr.swapaxes(-1, -2) if k >= 4 else arr
        return out[flips] if k < 4 else out[(..., flips[2], flips[1])]
    out = arr[flips] if k < 4 else arr.swapaxes(-1, -2)[flips]
    return out


@functools.lru_cache(maxsize=4)
def _cached(path: str, mtime_ns: int, size: int, threads: int) -> RoadModel:
    return RoadModel(path, threads=threads)


def load_model(path: str | os.PathLike[str] | None = None, *, threads: int | None = None) -> RoadModel:
    """A road model, loaded once per process and file version.

    The cache key is the resolved path, its modification time and size, and
    `threads`, so a pool worker that runs many tiles loads its model once,
    and a file rewritten in place is loaded again.

    Parameters
    ----------
    path : path-like, optional
        The ONNX file; default the shipped model.
    threads : int, optional
        Intra-op threads (default :data:`DEFAULT_THREADS`).

    Raises
    ------
    InvalidInputError
        As :class:`RoadModel`.
    """
    p = Path(path) if path is not None else default_model_path()
    try:
        resolved = p.resolve(strict=True)
        st = resolved.stat()
    except OSError as err:
        raise InvalidInputError(f"no such road model file: {p}") from err
    return _cached(str(resolved), st.st_mtime_ns, st.st_size, DEFAULT_THREADS if threads is None else threads)
