"""Vector input and output: GeoJSON (RFC 7946 and legacy ``crs``), GeoPackage, Shapefile.

Features are read into shapely geometries in the file's own CRS, carried
with it in a :class:`FeatureCollection`, and reprojected explicitly
(:func:`reproject`, :func:`to_local_metric`). GeoJSON is written as RFC 7946
requires — WGS 84 lon/lat, no ``crs`` member — with foreign members (such as
Delineate's ``delineate`` block) kept at the top level.

Reading GeoJSON is done here with :mod:`json` so that errors name the
problem precisely and foreign members survive; other formats go through
pyogrio (GDAL/OGR).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError as PyprojCRSError
from shapely.geometry import mapping, shape
from shapely.geometry.base import BaseGeometry

from delineate.core.errors import CRSError, EmptyInputError, InvalidInputError, VectorIOError
from delineate.core.fileio import atomic_write_chunks
from delineate.core.raster import local_utm_crs

__all__ = [
    "WGS84",
    "Feature",
    "FeatureCollection",
    "explode_lines",
    "explode_polygons",
    "jsonable",
    "local_metric_crs",
    "read_features",
    "read_lines",
    "read_polygons",
    "reproject",
    "to_local_metric",
    "write_geojson",
]

#: RFC 7946 coordinates: WGS 84 longitude, latitude (x, y order).
WGS84 = CRS.from_epsg(4326)

_JSON_SUFFIXES = {".geojson", ".json"}


@dataclass(frozen=True)
class Feature:
    """A geometry with its properties.

    Attributes
    ----------
    geometry : shapely geometry
    properties : mapping
    """

    geometry: BaseGeometry
    properties: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class FeatureCollection:
    """Features in one CRS, with the file's foreign members.

    Attributes
    ----------
    features : tuple of Feature
    crs : pyproj.CRS
        The CRS of every geometry's coordinates.
    members : mapping
        Top-level members other than ``type``, ``features`` and ``crs``.
    source : str or None
        The path it was read from.
    """

    features: tuple[Feature, ...]
    crs: CRS
    members: Mapping[str, Any] = field(default_factory=dict)
    source: str | None = None

    @property
    def geometries(self) -> list[BaseGeometry]:
        """The geometries, in order."""
        return [f.geometry for f in self.features]

    def with_features(self, features: Iterable[Feature], crs: CRS | None = None) -> FeatureCollection:
        """A copy holding other features (and optionally another CRS)."""
        return FeatureCollection(tuple(features), crs or self.crs, self.members, self.source)


def _parse_crs_member(member: Any, path: str) -> CRS:
    if not isinstance(member, Mapping):
        raise CRSError(f"{path}: the 'crs' member is not an object")
    props = member.get("properties") or {}
    kind = member.get("type")
    try:
        if kind == "name" and "name" in props:
            return CRS.from_user_input(props["name"])
        if kind in ("EPSG", "epsg") and "code" in props:
            return CRS.from_epsg(int(props["code"]))
    except (PyprojCRSError, ValueError, TypeError) as err:
        raise CRSError(f"{path}: unknown CRS {props.get('name', props.get('code'))!r}") from err
    raise CRSError(f"{path}: unsupported 'crs' member {json.dumps(member)[:120]}")


def _check_lonlat(geoms: Sequence[BaseGeometry], path: str) -> None:
    coords = shapely.get_coordinates(np.asarray(geoms, dtype=object))
    if coords.size and (np.abs(coords[:, 0]).max() > 180.0 + 1e-9
                        or np.abs(coords[:, 1]).max() > 90.0 + 1e-9):
        raise CRSError(f"{path}: coordinates are not lon/lat (e.g. {coords[0].tolist()}) and the file "
                       "declares no CRS; GeoJSON must be WGS 84 lon/lat (RFC 7946)")


def _read_geojson(path: str) -> FeatureCollection:
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except UnicodeDecodeError as err:
        raise VectorIOError(f"{path}: not GeoJSON (not UTF-8 text)") from err
    except json.JSONDecodeError as err:
        raise VectorIOError(f"{path}: not GeoJSON ({err.msg} at line {err.lineno})") from err
    if not isinstance(doc, Mapping) or "type" not in doc:
        raise VectorIOError(f"{path}: not GeoJSON (no 'type' member)")
    kind = doc["type"]
    if kind == "FeatureCollection":
        raw = doc.get("features")
        if not isinstance(raw, list):
            raise VectorIOError(f"{path}: 'features' is not a list")
    elif kind == "Feature":
        raw = [doc]
    elif isinstance(kind, str) and kind in _GEOMETRY_TYPES:
        raw = [{"type": "Feature", "geometry": doc, "properties": {}}]
    else:
        raise VectorIOError(f"{path}: not GeoJSON (type {kind!r})")
    crs = _parse_crs_member(doc["crs"], path) if "crs" in doc else WGS84
    features = []
    for i, item in enumerate(raw):
        if not isinstance(item, Mapping) or item.get("type") != "Feature":
            raise VectorIOError(f"{path}: feature {i} is not a GeoJSON Feature")
        geom = item.get("geometry")
        if geom is None:
            continue
        try:
            g = shape(geom)
        except Exception as err:  # shapely raises several kinds on malformed geometry
            raise VectorIOError(f"{path}: feature {i} has an invalid geometry ({err})") from err
        props = item.get("properties") or {}
        if not isinstance(props, Mapping):
            raise VectorIOError(f"{path}: feature {i} has properties that are not an object")
        features.append(Feature(g, dict(props)))
    if crs.is_geographic:
        _check_lonlat([f.geometry for f in features], path)
    members = {k: v for k, v in doc.items() if k not in ("type", "features", "crs")}
    return FeatureCollection(tuple(features), crs, members, path)


_GEOMETRY_TYPES = {"Point", "MultiPoint", "LineString", "MultiLineString", "Polygon",
                   "MultiPolygon", "GeometryCollection"}


def _read_ogr(path: str, layer: str | int | None) -> FeatureCollection:
    import pyogrio  # deferred: GDAL/OGR load only when a non-JSON file is read
    import pyogrio.errors

    try:
        meta, _fids, wkb, fields = pyogrio.raw.read(path, layer=layer)
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError) as err:
        raise VectorIOError(f"{path}: not a readable vector file ({str(err).splitlines()[0]})") from err
    if not meta.get("crs"):
        raise CRSError(f"{path}: the layer declares no CRS")
    try:
        crs = CRS.from_user_input(meta["crs"])
    except PyprojCRSError as err:
        raise CRSError(f"{path}: unknown CRS {meta['crs']!r}") from err
    names = list(meta.get("fields", []))
    geoms = shapely.from_wkb(wkb) if wkb is not None else []
    features = []
    for i, g in enumerate(geoms):
        if g is None:
            continue
        props = {n: _plain(col[i]) for n, col in zip(names, fields, strict=True)}
        features.append(Feature(g, props))
    return FeatureCollection(tuple(features), crs, {}, path)


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_features(path: str | os.PathLike[str], *, layer: str | int | None = None) -> FeatureCollection:
    """Read every feature of a vector file.

    Parameters
    ----------
    path : path-like
        GeoJSON (RFC 7946, or with a legacy ``crs`` member), or any OGR
        format (GeoPackage, Shapefile, FlatGeobuf).
    layer : str or int, optional
        Layer of a multi-layer file (OGR formats only).

    Returns
    -------
    FeatureCollection
        Geometries in the file's CRS.

    Raises
    ------
    VectorIOError
        Missing, unreadable or malformed file.
    CRSError
        Unknown CRS, or GeoJSON coordinates that are not lon/lat without a
        ``crs`` member.
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise VectorIOError(f"no such vector file: {p}")
    if Path(p).suffix.lower() in _JSON_SUFFIXES:
        return _read_geojson(p)
    return _read_ogr(p, layer)


def explode_lines(geom: BaseGeometry) -> list[shapely.LineString]:
    """The non-empty LineStrings of a geometry (MultiLineStrings and collections split)."""
    if geom.is_empty:
        return []
    if geom.geom_type == "LineString":
        return [geom] if geom.length > 0 else []
    if geom.geom_type in ("MultiLineString", "GeometryCollection"):
        return [part for g in geom.geoms for part in explode_lines(g)]
    return []


def explode_polygons(geom: BaseGeometry) -> list[shapely.Polygon]:
    """The non-empty Polygons of a geometry (MultiPolygons and collections split)."""
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    if geom.geom_type in ("MultiPolygon", "GeometryCollection"):
        return [part for g in geom.geoms for part in explode_polygons(g)]
    return []


def read_lines(path: str | os.PathLike[str], *, layer: str | int | None = None) -> FeatureCollection:
    """Read the line features of a vector file, one Feature per LineString.

    MultiLineStrings are split into their parts (each keeping the feature's
    properties); points and polygons are left out.

    Raises
    ------
    EmptyInputError
        The file holds no line features.
    """
    fc = read_features(path, layer=layer)
    parts = [Feature(line, f.properties) for f in fc.features for line in explode_lines(f.geometry)]
    if not parts:
        raise EmptyInputError(f"{os.fspath(path)}: no line features")
    return fc.with_features(parts)


def read_polygons(path: str | os.PathLike[str], *, layer: str | int | None = None) -> FeatureCollection:
    """Read the polygon features of a vector file (MultiPolygons split); may be empty."""
    fc = read_features(path, layer=layer)
    return fc.with_features(
        Feature(poly, f.properties) for f in fc.features for poly in explode_polygons(f.geometry))


def reproject(geoms: Sequence[BaseGeometry], src: CRS, dst: CRS) -> list[BaseGeometry]:
    """Geometries with their x, y transformed from `src` to `dst` (z kept as is).

    Parameters
    ----------
    geoms : sequence of shapely geometry
    src, dst : pyproj.CRS

    Returns
    -------
    list of shapely geometry
        New geometries; the inputs are not modified.
    """
    if src == dst:
        return list(geoms)
    transformer = Transformer.from_crs(src, dst, always_xy=True)

    def _xy(coords: np.ndarray) -> np.ndarray:
        x, y = transformer.transform(coords[:, 0], coords[:, 1])
        out = coords.copy()
        out[:, 0], out[:, 1] = x, y
        if not np.all(np.isfinite(out[:, :2])):
            raise CRSError(f"coordinates cannot be transformed from {src.name} to {dst.name}")
        return out

    arr = np.asarray(list(geoms), dtype=object)
    has_z = shapely.has_z(arr) if arr.size else np.zeros(0, bool)
    out = np.empty(len(arr), dtype=object)
    for flag in (False, True):
        sel = has_z == flag
        if sel.any():
            out[sel] = shapely.transform(arr[sel], _xy, include_z=flag)
    return list(out)


def local_metric_crs(geoms: Sequence[BaseGeometry], crs: CRS) -> CRS:
    """The UTM zone CRS at the centre of the geometries' extent.

    Raises
    ------
    EmptyInputError
        No geometry to take the centre of.
    """
    arr = np.asarray(list(geoms), dtype=object)
    if not arr.size:
        raise EmptyInputError("no geometries to choose a local metric CRS for")
    xmin, ymin, xmax, ymax = shapely.total_bounds(arr)
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    if crs.is_geographic and crs.to_epsg() == 4326:
        lon, lat = cx, cy
    else:
        lon, lat = Transformer.from_crs(crs, WGS84, always_xy=True).transform(cx, cy)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise CRSError(f"the extent cannot be placed on the globe in {crs.name}")
    return local_utm_crs(lon, lat)


def to_local_metric(fc: FeatureCollection, metric_crs: CRS | None = None) -> FeatureCollection:
    """A copy of `fc` in a metric CRS (its local UTM zone unless one is given)."""
    dst = metric_crs or local_metric_crs(fc.geometries, fc.crs)
    geoms = reproject(fc.geometries, fc.crs, dst)
    return fc.with_features((Feature(g, f.properties) for g, f in zip(geoms, fc.features, strict=True)),
                            crs=dst)


def write_geojson(
    path: str | os.PathLike[str],
    features: Iterable[Feature],
    *,
    crs: CRS,
    members: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    digits: int = 9,
) -> Path:
    """Write features as RFC 7946 GeoJSON (WGS 84 lon/lat), atomically.

    Parameters
    ----------
    path : path-like
        Output file.
    features : iterable of Feature
        Geometries in `crs`.
    crs : pyproj.CRS
        CRS of the given geometries; they are reprojected to lon/lat.
    members : mapping, optional
        Foreign members written at the top level (e.g. ``{"delineate": {...}}``).
    overwrite : bool
        Replace an existing file.
    digits : int
        Decimal places of lon/lat (9 ≈ 0.1 mm); z is kept to 3 (mm).

    Returns
    -------
    pathlib.Path
    """
    feats = list(features)
    geoms = reproject([f.geometry for f in feats], crs, WGS84)
    doc: dict[str, Any] = {"type": "FeatureCollection"}
    for key, value in (members or {}).items():
        if key in ("type", "features", "crs"):
            raise InvalidInputError(f"{key!r} cannot be a foreign member")
        doc[key] = jsonable(value)

    def dumps(obj: Any) -> bytes:
        return json.dumps(obj, ensure_ascii=False, allow_nan=False, separators=(",", ":")).encode()

    def chunks() -> Iterator[bytes]:
        # the same bytes as dumping the whole document at once, one feature in memory at a
        # time (one document of a large graph would take several times its size in memory)
        yield dumps(doc)[:-1] + b',"features":['  # doc holds "type", so a comma follows
        for i, (g, f) in enumerate(zip(geoms, feats, strict=True)):
            feature = {"type": "Feature", "properties": jsonable(dict(f.properties)),
                       "geometry": _geometry_json(g, digits)}
            yield (b"," if i else b"") + dumps(feature)
        yield b"]}\n"

    return atomic_write_chunks(path, chunks(), overwrite=overwrite)


def _geometry_json(geom: BaseGeometry, digits: int) -> dict[str, Any]:
    if geom.geom_type in ("Polygon", "MultiPolygon"):
        import shapely

        # RFC 7946 §3.1.6: exterior rings counter-clockwise, holes clockwise
        geom = shapely.orient_polygons(geom, exterior_cw=False)
    gj = dict(mapping(geom))
    if "geometries" in gj:
        gj["geometries"] = [_geometry_json(g, digits) for g in geom.geoms]
        return gj

    def _round(obj: Any) -> Any:
        if isinstance(obj, list | tuple):
            if obj and isinstance(obj[0], float | int):
                return [round(float(v), digits if i < 2 else 3) for i, v in enumerate(obj)]
            return [_round(o) for o in obj]
        return obj

    gj["coordinates"] = _round(gj["coordinates"])
    return gj


def jsonable(value: Any) -> Any:
    """Plain JSON types from numpy scalars, tuples and the like; NaN and ±inf become None (null)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
