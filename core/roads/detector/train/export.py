"""ONNX export of a trained :class:`RoadUNet`, with the metadata the inference side reads.

The contract (``core/roads/detector/model.py`` reads it): input ``"image"`` float32
``N×3×H×W`` RGB in [0, 1]; output ``"road"`` float32 ``N×1×H×W`` road probability; opset 17;
N, H and W dynamic (H and W multiples of ``delineate.multiple``); ``metadata_props``:

=========================  ====================================================================
``delineate.kind``         ``road-probability``
``delineate.resolution_m`` working resolution in metres (``1.0``)
``delineate.multiple``     ``16``
``delineate.channels``     ``rgb`` (panchromatic images as three equal channels)
``delineate.threshold``    suggested probability threshold (best pixel F1 on validation)
``delineate.version``      model version string (``roads-1m-2026.12``)
``delineate.training``     one line: sources, tiles, epochs
=========================  ====================================================================
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from delineate.core.roads.detector.train.network import MULTIPLE, RoadUNet

__all__ = ["INPUT", "KIND", "OPSET", "OUTPUT", "contract_metadata", "export_onnx", "onnx_bytes",
           "verify_onnx"]

INPUT = "image"
OUTPUT = "road"
KIND = "road-probability"
OPSET = 17


def contract_metadata(*, resolution_m: float, threshold: float, version: str,
                      training: str) -> dict[str, str]:
    """The ``metadata_props`` of the contract, as strings."""
    return {
        "delineate.kind": KIND,
        "delineate.resolution_m": f"{float(resolution_m):g}" if float(resolution_m) % 1
        else f"{float(resolution_m):.1f}",
        "delineate.multiple": str(MULTIPLE),
        "delineate.channels": "rgb",
        "delineate.threshold": f"{float(threshold):g}",
        "delineate.version": version,
        "delineate.training": " ".join(training.split()),
    }


def onnx_bytes(model: RoadUNet, metadata: Mapping[str, str]) -> bytes:
    """The serialized ONNX model (opset 17, dynamic N/H/W) with `metadata` in ``metadata_props``."""
    import io

    import onnx

    model = model.eval()
    dummy = torch.rand(1, 3, 4 * MULTIPLE, 4 * MULTIPLE)
    buf = io.BytesIO()
    # The TorchScript exporter: dynamic axes without shape guards, no onnxscript needed.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(model, (dummy,), buf,  # type: ignore[arg-type]  # a file object works
                          input_names=[INPUT], output_names=[OUTPUT],
                          opset_version=OPSET, dynamo=False,
                          dynamic_axes={INPUT: {0: "N", 2: "H", 3: "W"},
                                        OUTPUT: {0: "N", 2: "H", 3: "W"}})
    proto = onnx.load_from_string(buf.getvalue())
    del proto.metadata_props[:]
    for k, v in metadata.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = k, str(v)
    proto.producer_name = "delineate"
    onnx.checker.check_model(proto)
    return proto.SerializeToString()


def export_onnx(model: RoadUNet, path: str | os.PathLike[str], metadata: Mapping[str, str], *,
                overwrite: bool = False) -> int:
    """Write the model atomically to `path`; returns its size in bytes."""
    from delineate.core.fileio import atomic_write_bytes

    data = onnx_bytes(model, metadata)
    atomic_write_bytes(path, data, overwrite=overwrite)
    return len(data)


def verify_onnx(path: str | os.PathLike[str], model: RoadUNet, *, size: int = 1024,
                check_size: int = 256, threads: int = 2) -> dict[str, Any]:
    """Run the file in ONNX Runtime and compare it with `model`.

    Returns its largest absolute difference from torch on a random ``check_size²`` input, its
    input and output names and shapes, and (when `size` > 0) the seconds for one ``size²`` tile.
    """
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(os.fspath(path), opts, providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(0)
    x = rng.random((1, 3, check_size, check_size), dtype=np.float32)
    got = sess.run([OUTPUT], {INPUT: x})[0]
    with torch.inference_mode():
        want = model.eval()(torch.from_numpy(x)).numpy()
    out: dict[str, Any] = {"max_abs_diff": float(np.abs(got - want).max()),
                           "inputs": [(i.name, i.shape) for i in sess.get_inputs()],
                           "outputs": [(o.name, o.shape) for o in sess.get_outputs()]}
    if size:
        big = rng.random((1, 3, size, size), dtype=np.float32)
        sess.run([OUTPUT], {INPUT: big[:, :, :MULTIPLE * 4, :MULTIPLE * 4]})
        t0 = time.perf_counter()
        res = sess.run([OUTPUT], {INPUT: big})[0]
        out["seconds_per_tile"] = round(time.perf_counter() - t0, 3)
        out["tile"] = size
        out["output_shape"] = list(res.shape)
    return out
