"""What a synthetic scene holds, as geometry in metres: the :class:`Layout` and its parts.

A layout is pure data — shapely geometries in a metric, north-up frame (the
scene CRS, or a local frame with the origin at the lower-left corner) — made
by :func:`make_layout` from a seed alone. The renderer draws it, the
reference graph is built from it, and tests of later stages (the road
linker, the 3-D refinement) can use it directly without reading any file.

Every road's ``geometry`` is the drawn centreline, vertex for vertex; it may
run past the scene extent (roads leave the image) and
:meth:`Layout.reference_lines` clips it to the extent.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely
import shapely.ops
from scipy.spatial import cKDTree
from shapely import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from delineate.core.errors import InvalidParameterError

__all__ = [
    "KINDS",
    "ROAD_CLASSES",
    "Ambiguity",
    "Building",
    "CanopyPatch",
    "Field",
    "Forest",
    "Layout",
    "Lot",
    "ParallelPair",
    "River",
    "Road",
    "Stretch",
    "clip_lines",
    "make_layout",
    "translate_layout",
]

#: Scene kinds.
KINDS = ("rural", "grid", "mountain")

#: Road classes of the reference (``road_class`` property).
ROAD_CLASSES = ("main", "secondary", "driveway", "frontage", "switchback", "grid")


@dataclass(frozen=True)
class Road:
    """One drawn road.

    Attributes
    ----------
    road_id : int
    geometry : shapely.LineString
        Drawn centreline in metres; may extend past the scene extent.
    road_class : str
        One of :data:`ROAD_CLASSES`.
    width_m : float
        Drawn width (edge to edge).
    surface : str
        ``"light"`` (concrete, gravel: brighter than its surroundings) or
        ``"dark"`` (asphalt: darker).
    material : str
        ``"asphalt"``, ``"concrete"`` or ``"gravel"``.
    fade_m : float
        The last `fade_m` metres of the road fade out and narrow to nothing
        (an ambiguous end, excluded from evaluation); 0 for none.
    hidden : tuple of (float, float)
        Arc-length intervals that are not drawn (erased grid pieces).
    """

    road_id: int
    geometry: LineString
    road_class: str
    width_m: float
    surface: str
    material: str
    fade_m: float = 0.0
    hidden: tuple[tuple[float, float], ...] = ()

    @property
    def length_m(self) -> float:
        """Length of the drawn centreline."""
        return float(self.geometry.length)


@dataclass(frozen=True)
class Stretch:
    """A stretch of a road, by arc length along its centreline.

    Attributes
    ----------
    road_id : int
    start_m, end_m : float
        ``0 <= start_m < end_m <= road length``.
    geometry : shapely.LineString
        The centreline between them.
    """

    road_id: int
    start_m: float
    end_m: float
    geometry: LineString


@dataclass(frozen=True, eq=False)
class CanopyPatch:
    """Tree crowns over a road: the road is hidden under them, visible in the gaps.

    Attributes
    ----------
    crowns : (K, 4) ndarray of float
        ``x, y, radius, height`` of each crown, metres.
    geometry : shapely geometry
        Union of the crown discs (what hides the road; DSM − DEM ≥ 8 m there).
    road_ids : tuple of int
        Roads it covers.
    occluded_m : float
        Length of road centreline under the crowns.
    """

    crowns: np.ndarray
    geometry: BaseGeometry
    road_ids: tuple[int, ...]
    occluded_m: float


@dataclass(frozen=True)
class River:
    """A river: a wide, dark, textured line that is not a road.

    Attributes
    ----------
    geometry : shapely.LineString
        Centreline; runs past the extent.
    width_m : float
    """

    geometry: LineString
    width_m: float


@dataclass(frozen=True)
class Building:
    """A building with a gable roof.

    Attributes
    ----------
    footprint : shapely.Polygon
        Rectangle; its first edge runs along the ridge.
    height_m : float
        Ridge height above ground (4–12 m).
    roof : str
        ``"light"``, ``"dark"``, ``"red"`` or ``"grey"``.
    """

    footprint: Polygon
    height_m: float
    roof: str


@dataclass(frozen=True)
class Field:
    """An agricultural parcel (or meadow) of the background.

    Attributes
    ----------
    geometry : shapely.Polygon
    cover : str
        ``"crop"``, ``"ripe"``, ``"soil"``, ``"stubble"``, ``"meadow"`` or ``"plain"``.
    brightness : float
        Multiplicative tone factor around 1.
    furrow_period_m : float
        Period of the furrow stripes (0: none).
    furrow_angle : float
        Direction of the furrows, radians from east.
    furrow_amp : float
        Stripe amplitude as a fraction of the field tone.
    """

    geometry: Polygon
    cover: str
    brightness: float
    furrow_period_m: float
    furrow_angle: float
    furrow_amp: float


@dataclass(frozen=True)
class Forest:
    """A forest stand (road corridors cut out).

    Attributes
    ----------
    geometry : shapely.Polygon or MultiPolygon
    height_m : float
        Mean canopy height.
    """

    geometry: BaseGeometry
    height_m: float


@dataclass(frozen=True)
class Lot:
    """A paved area that is not a road (parking lot, yard).

    Attributes
    ----------
    geometry : shapely.Polygon
    material : str
        ``"asphalt"`` or ``"concrete"``.
    """

    geometry: Polygon
    material: str


@dataclass(frozen=True)
class Ambiguity:
    """A region excluded from evaluation, with the reason.

    Attributes
    ----------
    geometry : shapely.Polygon
    reason : str
    """

    geometry: Polygon
    reason: str


@dataclass(frozen=True)
class ParallelPair:
    """Two roads closer than 50 m over a stretch (the report's ambiguous case, §6).

    Attributes
    ----------
    road_a, road_b : int
    separation_m : float
        Centre-to-centre distance along the parallel stretch.
    length_m : float
        Length of the parallel stretch.
    """

    road_a: int
    road_b: int
    separation_m: float
    length_m: float


@dataclass(frozen=True, eq=False)
class Layout:
    """The geometry of a synthetic scene, in metres.

    Attributes
    ----------
    kind : str
        ``"rural"``, ``"grid"`` or ``"mountain"``.
    seed : int
    bounds : (float, float, float, float)
        Scene extent ``(left, bottom, right, top)``.
    roads : tuple of Road
    rivers : tuple of River
    canopy : tuple of CanopyPatch
    low_contrast : tuple of Stretch
        Stretches whose brightness is close to the background's.
    buildings : tuple of Building
    fields : tuple of Field
    forests : tuple of Forest
    trees : (T, 4) ndarray of float
        Scattered trees ``x, y, crown radius, height``.
    lots : tuple of Lot
    ambiguities : tuple of Ambiguity
        Places made ambiguous on purpose (dont_evaluate).
    parallel_pairs : tuple of ParallelPair
    switchbacks : tuple of shapely.Point
        Centres of the hairpin bends.
    erased : tuple of shapely.LineString
        Grid pieces left out of the image (grid with erase > 0).
    relief_m : float
        Nominal terrain relief the terrain model should produce.
    """

    kind: str
    seed: int
    bounds: tuple[float, float, float, float]
    roads: tuple[Road, ...]
    rivers: tuple[River, ...] = ()
    canopy: tuple[CanopyPatch, ...] = ()
    low_contrast: tuple[Stretch, ...] = ()
    buildings: tuple[Building, ...] = ()
    fields: tuple[Field, ...] = ()
    forests: tuple[Forest, ...] = ()
    trees: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    lots: tuple[Lot, ...] = ()
    ambiguities: tuple[Ambiguity, ...] = ()
    parallel_pairs: tuple[ParallelPair, ...] = ()
    switchbacks: tuple[Point, ...] = ()
    erased: tuple[LineString, ...] = ()
    relief_m: float = 30.0

    @property
    def extent(self) -> Polygon:
        """The scene footprint as a polygon."""
        return shapely.box(*self.bounds)

    @cached_property
    def _roads_by_id(self) -> dict[int, Road]:
        return {r.road_id: r for r in self.roads}

    def road(self, road_id: int) -> Road:
        """The road with this id.

        Raises
        ------
        KeyError
            No such road.
        """
        return self._roads_by_id[road_id]

    def reference_lines(self) -> list[tuple[int, LineString]]:
        """Road centrelines clipped to the extent, with their road ids (see :func:`clip_lines`).

        Returns
        -------
        list of (int, shapely.LineString)
            A road that leaves and re-enters the extent gives several pieces.
        """
        pieces = clip_lines([r.geometry for r in self.roads], self.extent)
        return [(self.roads[i].road_id, g) for i, g in pieces]


def clip_lines(lines: list[LineString], box: Polygon, *,
               keep_apart: float = 1.0) -> list[tuple[int, LineString]]:
    """Lines clipped to a box; ends of different pieces meeting on its border are kept apart.

    Two roads that cross just outside the image end on the border a few
    decimetres apart; noded as lines, those ends would merge into one vertex
    and the roads would look connected. Such ends are pulled back along
    their line by `keep_apart` (the border strip is not evaluated anyway).

    Parameters
    ----------
    lines : list of shapely.LineString
    box : shapely.Polygon
    keep_apart : float
        Least distance between border ends of different pieces, metres.

    Returns
    -------
    list of (int, shapely.LineString)
        Index of the source line and the piece, in order.
    """
    pieces: list[tuple[int, LineString]] = []
    for i, line in enumerate(lines):
        clipped = line.intersection(box)
        for part in getattr(clipped, "geoms", [clipped]):
            if part.geom_type == "LineString" and part.length > 0:
                pieces.append((i, part))
    if len(pieces) < 2:
        return pieces
    ends = np.array([[g.coords[0][:2], g.coords[-1][:2]] for _, g in pieces]).reshape(-1, 2)
    inner = box.buffer(-1e-6)
    close: set[int] = set()
    for a, b in cKDTree(ends).query_pairs(keep_apart):
        if a // 2 != b // 2 and not inner.contains(Point(ends[a])):
            close.update((a, b))
    out = []
    for k, (i, g) in enumerate(pieces):
        s0 = keep_apart if 2 * k in close else 0.0
        s1 = g.length - (keep_apart if 2 * k + 1 in close else 0.0)
        if s1 - s0 > keep_apart:
            out.append((i, shapely.ops.substring(g, s0, s1) if s0 > 0 or s1 < g.length else g))
    return out


def make_layout(kind: str, *, seed: int = 0, extent_m: float,
                origin: tuple[float, float] = (0.0, 0.0), erase: float = 0.0) -> Layout:
    """The geometry of a synthetic scene, without drawing it.

    Parameters
    ----------
    kind : {"rural", "grid", "mountain"}
    seed : int
        Same seed and arguments, same layout.
    extent_m : float
        Side of the square scene, metres (image size × resolution).
    origin : (float, float)
        Coordinates of the scene's lower-left corner.
    erase : float
        Grid only: fraction of the grid length left out of the image.

    Returns
    -------
    Layout

    Raises
    ------
    InvalidParameterError
        Unknown kind, non-positive extent, negative seed, or `erase` out of
        0..0.6 or given for a kind other than grid.
    """
    if kind not in KINDS:
        raise InvalidParameterError(f"unknown scene kind {kind!r} (use one of {', '.join(KINDS)})")
    if not extent_m > 0:
        raise InvalidParameterError(f"extent_m must be positive, got {extent_m}")
    if seed < 0:
        raise InvalidParameterError(f"seed must be >= 0, got {seed}")
    if not 0.0 <= erase <= 0.6:
        raise InvalidParameterError(f"erase must be in 0..0.6, got {erase}")
    if erase > 0 and kind != "grid":
        raise InvalidParameterError(f"erase applies to the grid kind only, not {kind!r}")
    if kind == "grid":
        from delineate.core.synth.grid import grid_layout
        layout = grid_layout(seed=seed, extent_m=extent_m, erase=erase)
    elif kind == "rural":
        from delineate.core.synth.rural import rural_layout
        layout = rural_layout(seed=seed, extent_m=extent_m)
    else:
        from delineate.core.synth.mountain import mountain_layout
        layout = mountain_layout(seed=seed, extent_m=extent_m)
    if origin != (0.0, 0.0):
        layout = translate_layout(layout, *origin)
    return layout


def _shift(geom: BaseGeometry, dx: float, dy: float) -> BaseGeometry:
    return shapely.transform(geom, lambda c: c + np.array([dx, dy]))


def translate_layout(layout: Layout, dx: float, dy: float) -> Layout:
    """A copy of a layout moved by ``(dx, dy)`` metres.

    Parameters
    ----------
    layout : Layout
    dx, dy : float

    Returns
    -------
    Layout
    """
    def mv(g: BaseGeometry) -> BaseGeometry:
        return _shift(g, dx, dy)

    x0, y0, x1, y1 = layout.bounds
    crowns_shift = np.array([dx, dy, 0.0, 0.0])
    return Layout(
        kind=layout.kind, seed=layout.seed, bounds=(x0 + dx, y0 + dy, x1 + dx, y1 + dy),
        roads=tuple(Road(x.road_id, mv(x.geometry), x.road_class, x.width_m, x.surface,
                         x.material, x.fade_m, x.hidden) for x in layout.roads),
        rivers=tuple(River(mv(x.geometry), x.width_m) for x in layout.rivers),
        canopy=tuple(CanopyPatch(x.crowns + crowns_shift, mv(x.geometry), x.road_ids, x.occluded_m)
                     for x in layout.canopy),
        low_contrast=tuple(Stretch(x.road_id, x.start_m, x.end_m, mv(x.geometry))
                           for x in layout.low_contrast),
        buildings=tuple(Building(mv(x.footprint), x.height_m, x.roof)
                        for x in layout.buildings),
        fields=tuple(Field(mv(x.geometry), x.cover, x.brightness, x.furrow_period_m,
                           x.furrow_angle, x.furrow_amp) for x in layout.fields),
        forests=tuple(Forest(mv(x.geometry), x.height_m) for x in layout.forests),
        trees=layout.trees + crowns_shift if len(layout.trees) else layout.trees.copy(),
        lots=tuple(Lot(mv(x.geometry), x.material) for x in layout.lots),
        ambiguities=tuple(Ambiguity(mv(x.geometry), x.reason)
                          for x in layout.ambiguities),
        parallel_pairs=layout.parallel_pairs,
        switchbacks=tuple(mv(p) for p in layout.switchbacks),
        erased=tuple(mv(x) for x in layout.erased),
        relief_m=layout.relief_m,
    )
