"""Hand-built ONNX road models that follow the model contract, for tests and benchmarks.

They need the ``onnx`` package (a test dependency), never a training
framework. :func:`line_model` is a fixed filter whose "probability" is high
on thin dark lines, so a road drawn into a tile is found; :func:`unet_model`
has the layers and cost of a small U-Net with random weights, for measuring
throughput. Both write the metadata of :mod:`delineate.core.roads.detector.model`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

__all__ = ["contract_metadata", "line_model", "unet_model", "write_model"]

#: Opset and IR version the hand-built graphs use (onnxruntime ≥ 1.17 runs both).
OPSET = 17
IR_VERSION = 8


def contract_metadata(*, resolution_m: float = 1.0, multiple: int = 8, threshold: float = 0.5,
                      training: str = "hand-built test model, no training") -> dict[str, str]:
    """The metadata_props a contract model carries, as strings."""
    return {
        "delineate.kind": "road-probability",
        "delineate.resolution_m": f"{resolution_m:g}",
        "delineate.multiple": str(multiple),
        "delineate.channels": "rgb",
        "delineate.threshold": f"{threshold:g}",
        "delineate.version": "test-0",
        "delineate.training": training,
    }


def write_model(path: str | os.PathLike[str], nodes: list[Any], initializers: list[Any], *,
                metadata: dict[str, str] | None, input_name: str = "image", output_name: str = "road",
                in_channels: Any = 3, out_channels: Any = 1) -> Path:
    """Check and save a graph with one N×C×H×W float input and output (symbolic N, H, W)."""
    inp = helper.make_tensor_value_info(input_name, TensorProto.FLOAT, ["N", in_channels, "H", "W"])
    out = helper.make_tensor_value_info(output_name, TensorProto.FLOAT, ["N", out_channels, "H", "W"])
    graph = helper.make_graph(nodes, "road", [inp], [out], initializer=initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="delineate-tests")
    model.ir_version = IR_VERSION
    if metadata:
        helper.set_model_props(model, metadata)
    onnx.checker.check_model(model)
    out_path = Path(path)
    onnx.save(model, os.fspath(out_path))
    return out_path


def _const(name: str, value: np.ndarray) -> Any:
    return numpy_helper.from_array(np.asarray(value, dtype=np.float32), name)


def line_model(path: str | os.PathLike[str], *, multiple: int = 8, resolution_m: float = 1.0,
               metadata: dict[str, str] | None = None, input_name: str = "image",
               output_name: str = "road", in_channels: int = 3, gain: float = 12.0,
               offset: float = 0.25) -> Path:
    """A fixed dark-line filter as a road model.

    darkness = 1 − mean(RGB); line = darkness − its 9 × 9 box mean (positive
    on dark lines up to a few pixels wide); plus a tenth of `line` averaged
    over `multiple` × `multiple` blocks and spread back, so the graph runs
    only on heights and widths that are multiples of `multiple`;
    probability = sigmoid(gain × (that − offset)). A 3-px dark road on a flat
    bright field gets about 0.99, the field about 0.05. Reach: 4 px plus one
    block.

    Parameters
    ----------
    path : path-like
        Where to write the ``.onnx`` file.
    multiple : int
        Block size (and the ``delineate.multiple`` written).
    resolution_m : float
        Written as ``delineate.resolution_m``.
    metadata : dict, optional
        Replaces the contract metadata (to write broken models).
    input_name, output_name, in_channels
        Change these to write models that break the contract.
    gain, offset : float
        The sigmoid's slope and centre on the line response.
    """
    k = np.full((1, 1, 9, 9), -1.0 / 81.0, np.float32)
    k[0, 0, 4, 4] += 1.0
    inits = [
        _const("w_dark", np.full((1, in_channels, 1, 1), -1.0 / in_channels)),
        _const("b_dark", np.ones(1)),
        _const("w_line", k),
        _const("scales", np.array([1.0, 1.0, multiple, multiple])),
        _const("tenth", np.array(0.1)),
        _const("gain", np.array(gain)),
        _const("offset", np.array(offset)),
    ]
    nodes = [
        helper.make_node("Conv", [input_name, "w_dark", "b_dark"], ["dark"]),
        helper.make_node("Conv", ["dark", "w_line"], ["line"], pads=[4, 4, 4, 4]),
        helper.make_node("AveragePool", ["line"], ["pooled"], kernel_shape=[multiple, multiple],
                         strides=[multiple, multiple]),
        helper.make_node("Resize", ["pooled", "", "scales"], ["coarse"], mode="nearest"),
        helper.make_node("Mul", ["coarse", "tenth"], ["coarse_w"]),
        helper.make_node("Add", ["line", "coarse_w"], ["z"]),
        helper.make_node("Sub", ["z", "offset"], ["z0"]),
        helper.make_node("Mul", ["z0", "gain"], ["logit"]),
        helper.make_node("Sigmoid", ["logit"], [output_name]),
    ]
    meta = contract_metadata(resolution_m=resolution_m, multiple=multiple) if metadata is None else metadata
    return write_model(path, nodes, inits, metadata=meta, input_name=input_name,
                       output_name=output_name, in_channels=in_channels)


def unet_model(path: str | os.PathLike[str], *, base: int = 16, depth: int = 3, resolution_m: float = 1.0,
               seed: int = 0) -> Path:
    """A U-Net of random weights (3 × 3 conv pairs, max-pool down, nearest up, skip concat).

    It computes nothing useful; it has the layers, multiple (2^depth) and
    cost per pixel of a small road U-Net, for throughput measurements.

    Parameters
    ----------
    base : int
        Channels at full resolution (doubled at each level).
    depth : int
        Poolings by 2.
    """
    rng = np.random.default_rng(seed)
    inits: list[Any] = []
    nodes: list[Any] = []
    count = 0

    def conv(x: str, cin: int, cout: int, k: int = 3, act: str | None = "Relu") -> str:
        nonlocal count
        count += 1
        w = rng.normal(0.0, np.sqrt(2.0 / (cin * k * k)), (cout, cin, k, k))
        inits.extend([_const(f"w{count}", w), _const(f"b{count}", np.zeros(cout))])
        y = f"c{count}"
        nodes.append(helper.make_node("Conv", [x, f"w{count}", f"b{count}"], [y],
                                      pads=[k // 2] * 4))
        if act is None:
            return y
        nodes.append(helper.make_node(act, [y], [f"{y}a"]))
        return f"{y}a"

    inits.append(_const("up2", np.array([1.0, 1.0, 2.0, 2.0])))
    x, cin, skips = "image", 3, []
    for level in range(depth + 1):
        c = base * 2**level
        x = conv(conv(x, cin, c), c, c)
        cin = c
        if level < depth:
            skips.append((x, c))
            nodes.append(helper.make_node("MaxPool", [x], [f"p{level}"], kernel_shape=[2, 2],
                                          strides=[2, 2]))
            x = f"p{level}"
    for level in reversed(range(depth)):
        skip, c = skips[level]
        nodes.append(helper.make_node("Resize", [x, "", "up2"], [f"u{level}"], mode="nearest"))
        nodes.append(helper.make_node("Concat", [f"u{level}", skip], [f"k{level}"], axis=1))
        x = conv(conv(f"k{level}", cin + c, c), c, c)
        cin = c
    logit = conv(x, cin, 1, k=1, act=None)
    nodes.append(helper.make_node("Sigmoid", [logit], ["road"]))
    meta = contract_metadata(resolution_m=resolution_m, multiple=2**depth,
                             training=f"random-weight U-Net (base {base}, depth {depth}) for benchmarks")
    return write_model(path, nodes, inits, metadata=meta)
