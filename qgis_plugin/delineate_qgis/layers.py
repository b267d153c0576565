"""GeoJSON features (the service's own files) ↔ QGIS fields and features, every property kept.

Property types map to field types (bool, 64-bit integer, double, text); lists and
objects become JSON text, as in the service's GeoPackage. Geometry is read
coordinate by coordinate, so the layer holds exactly the GeoJSON's numbers. The other
way, a QGIS feature becomes a GeoJSON feature with 17 significant digits and its
attributes as JSON values (list fields as lists, dates as ISO 8601 text).
"""

from __future__ import annotations

import json
import math
from typing import Any

from qgis.core import (
    QgsFeature,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsLineString,
    QgsMultiLineString,
    QgsMultiPoint,
    QgsPoint,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import Qt, QVariant

from .client import DelineateError

_RANK = {QVariant.Bool: 0, QVariant.LongLong: 1, QVariant.Double: 2, QVariant.String: 3}


def _kind(value: Any) -> int:
    if isinstance(value, bool):
        return QVariant.Bool
    if isinstance(value, int):
        return QVariant.LongLong
    if isinstance(value, float):
        return QVariant.Double
    return QVariant.String


def _merge(a: int | None, b: int) -> int:
    if a is None or a == b:
        return b
    if {a, b} == {QVariant.LongLong, QVariant.Double}:
        return QVariant.Double
    return QVariant.String


def fields_of(features: list[dict[str, Any]], first: tuple[str, ...] = ()) -> QgsFields:
    """One field per property name (in order of first appearance), typed from the values."""
    names: dict[str, int | None] = dict.fromkeys(first)
    for feature in features:
        for name, value in (feature.get("properties") or {}).items():
            names.setdefault(name, None)
            if value is not None:
                names[name] = _merge(names[name], _kind(value))
    fields = QgsFields()
    for name, kind in names.items():
        fields.append(QgsField(name, QVariant.String if kind is None else kind))
    return fields


def value_for(field: QgsField, value: Any) -> Any:
    """A property value as the field holds it."""
    if value is None:
        return None
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    if field.type() == QVariant.String and not isinstance(value, str):
        return json.dumps(value)
    if field.type() == QVariant.Double:
        return float(value)
    return value


def _point(c: list[float]) -> QgsPoint:
    return QgsPoint(c[0], c[1], c[2]) if len(c) > 2 else QgsPoint(c[0], c[1])


def geometry_of(geometry: dict[str, Any] | None) -> QgsGeometry:
    """A GeoJSON geometry (Point, LineString and their Multi-) as a QgsGeometry, numbers unchanged."""
    if not geometry:
        return QgsGeometry()
    kind, coords = geometry.get("type"), geometry.get("coordinates")
    if kind == "Point":
        return QgsGeometry(_point(coords))
    if kind == "LineString":
        return QgsGeometry(QgsLineString([_point(c) for c in coords]))
    if kind == "MultiLineString":
        multi = QgsMultiLineString()
        for part in coords:
            multi.addGeometry(QgsLineString([_point(c) for c in part]))
        return QgsGeometry(multi)
    if kind == "MultiPoint":
        multi_p = QgsMultiPoint()
        for c in coords:
            multi_p.addGeometry(_point(c))
        return QgsGeometry(multi_p)
    raise DelineateError(f"unexpected geometry type {kind!r} in the server's GeoJSON")


def wkb_type_of(features: list[dict[str, Any]], default: int) -> int:
    """The layer's geometry type: the features' own (multi if any is), with z if any has it."""
    kinds = {(f.get("geometry") or {}).get("type") for f in features} - {None}
    base = default
    if kinds:
        base = QgsWkbTypes.parseType(sorted(kinds, key=lambda k: k.startswith("Multi"))[-1])
    has_z = any(_has_z((f.get("geometry") or {}).get("coordinates")) for f in features)
    return QgsWkbTypes.addZ(base) if has_z else base


def _has_z(coords: Any) -> bool:
    while isinstance(coords, list) and coords and isinstance(coords[0], list):
        coords = coords[0]
    return isinstance(coords, list) and len(coords) > 2


def features_of(features: list[dict[str, Any]], fields: QgsFields) -> list[QgsFeature]:
    """QgsFeatures of GeoJSON features with `fields`."""
    out = []
    for item in features:
        feature = QgsFeature(fields)
        props = item.get("properties") or {}
        feature.setAttributes(
            [value_for(fields.at(i), props.get(fields.at(i).name())) for i in range(fields.count())]
        )
        feature.setGeometry(geometry_of(item.get("geometry")))
        out.append(feature)
    return out


def json_value(value: Any) -> Any:
    """A QGIS attribute value as a JSON value (NULL and NaN as null)."""
    if value is None or (not isinstance(value, (str, bytes)) and hasattr(value, "isNull") and value.isNull()):
        return None
    if isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (list, tuple)):
        return [json_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): json_value(v) for k, v in value.items()}
    if hasattr(value, "toString"):  # QDate, QTime, QDateTime
        return str(value.toString(Qt.ISODate))
    return str(value)


def geojson_of(geometry: QgsGeometry, attributes: dict[str, Any]) -> dict[str, Any]:
    """A GeoJSON Feature of a geometry (already in lon/lat) and its attributes by field name."""
    shape = None if geometry.isNull() or geometry.isEmpty() else json.loads(geometry.asJson(17))
    properties = {name: json_value(value) for name, value in attributes.items()}
    return {"type": "Feature", "properties": properties, "geometry": shape}
