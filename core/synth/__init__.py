"""Deterministic synthetic scenes for testing road extraction: orthophoto, DEM, DSM and reference.

Three kinds (see :func:`make_layout`): ``rural`` (the setting the SRI road
linker assumes: sparse roads over fields, forests, a river, farms), ``grid``
(the report's grid test pattern, optionally with pieces erased) and
``mountain`` (a valley, switchbacks, forest). :func:`generate_scene` writes
the files; :func:`make_layout` and :func:`grid_pattern` give the geometry
without writing anything.
"""

from delineate.core.synth.grid import GridPattern, grid_pattern
from delineate.core.synth.layout import (
    KINDS,
    ROAD_CLASSES,
    Ambiguity,
    Building,
    CanopyPatch,
    Field,
    Forest,
    Layout,
    Lot,
    ParallelPair,
    River,
    Road,
    Stretch,
    make_layout,
    translate_layout,
)
from delineate.core.synth.scene import SCENE_FILES, SceneFiles, SceneParams, generate_scene, scene_grids

__all__ = [
    "KINDS",
    "ROAD_CLASSES",
    "SCENE_FILES",
    "Ambiguity",
    "Building",
    "CanopyPatch",
    "Field",
    "Forest",
    "GridPattern",
    "Layout",
    "Lot",
    "ParallelPair",
    "River",
    "Road",
    "SceneFiles",
    "SceneParams",
    "Stretch",
    "generate_scene",
    "grid_pattern",
    "make_layout",
    "scene_grids",
    "translate_layout",
]
