"""The learned road detector: road probability per pixel from an ONNX model, run with ONNX Runtime.

>>> from delineate.core.roads.detector import load_model, road_probability  # doctest: +SKIP
>>> prob = road_probability("ortho.tif")              # on the model's 1 m grid  # doctest: +SKIP
>>> prob = road_probability("ortho.tif", grid=ld_grid)  # on LD's grid  # doctest: +SKIP

:func:`load_model` loads and checks a model once per process (the shipped
one by default, :func:`default_model_path`); :func:`road_probability` and
:func:`write_road_probability` run it over an image of any size, tiled with
blended seams, in this process, on a local process pool or on a Dask
cluster. No training framework is needed.
"""

from delineate.core.roads.detector.brightness import Brightness
from delineate.core.roads.detector.model import ModelInfo, RoadModel, default_model_path, load_model
from delineate.core.roads.detector.probability import (
    DTYPES,
    ProbabilityReport,
    road_probability,
    write_road_probability,
)
from delineate.core.roads.detector.tiled import (
    DEFAULT_BLEND_PX,
    DEFAULT_HALO_PX,
    DEFAULT_TILE_PX,
    pool_workers,
    working_grid,
)

__all__ = [
    "DEFAULT_BLEND_PX",
    "DEFAULT_HALO_PX",
    "DEFAULT_TILE_PX",
    "DTYPES",
    "Brightness",
    "ModelInfo",
    "ProbabilityReport",
    "RoadModel",
    "default_model_path",
    "load_model",
    "pool_workers",
    "road_probability",
    "working_grid",
    "write_road_probability",
]
