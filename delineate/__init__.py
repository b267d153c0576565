"""Delineate: road networks from orthophotos and elevation models, certified stereo correspondences.

The import package has three parts: :mod:`delineate.core` (the algorithms, free
of web and CLI code), :mod:`delineate.app` (the ``delineate`` command and the
HTTP service) and :mod:`delineate.schemas` (the API's pydantic models). The
names below are the entry points most scripts need; each is loaded on first use.

>>> from delineate import extract_roads, road_params       # doctest: +SKIP
>>> result = extract_roads("ortho.tif", params=road_params("ortho.tif", detector="auto"))
>>> result.graph.write_geojson("roads.geojson")
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("delineate")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0.0.0+unknown"

#: public name → the module that defines it
_ENTRY_POINTS = {
    "extract_roads": "delineate.core.roads.job",
    "operating_point": "delineate.core.roads.job",
    "road_params": "delineate.core.roads.job",
    "RoadParams": "delineate.core.roads.job",
    "RoadGraph": "delineate.core.graph",
    "evaluate": "delineate.core.evaluation",
    "run_stereo": "delineate.core.stereo",
}

__all__ = ["__version__", *_ENTRY_POINTS]


def __getattr__(name: str) -> Any:
    if name in _ENTRY_POINTS:
        return getattr(import_module(_ENTRY_POINTS[name]), name)
    raise AttributeError(f"module 'delineate' has no attribute {name!r}")
