from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import CRS
from shapely import LineString, Point, Polygon

from delineate.core.errors import CRSError, EmptyInputError, OutputExistsError, VectorIOError
from delineate.core.vector import (
    WGS84,
    Feature,
    local_metric_crs,
    read_features,
    read_lines,
    read_polygons,
    reproject,
    to_local_metric,
    write_geojson,
)

UTM18 = CRS.from_epsg(32618)


def _doc(features, **extra):
    return {"type": "FeatureCollection", "features": features, **extra}


def _line_feature(coords, **props):
    return {"type": "Feature", "properties": props,
            "geometry": {"type": "LineString", "coordinates": coords}}


def test_write_then_read_roundtrip_utm(tmp_path):
    lines = [LineString([(420000, 4510000), (420100, 4510050), (420300, 4510050)]),
             LineString([(420000, 4509000, 12.5), (420000, 4509500, 14.0)])]
    feats = [Feature(g, {"edge_id": i, "width_m": 6.0}) for i, g in enumerate(lines)]
    path = write_geojson(tmp_path / "r.geojson", feats, crs=UTM18, members={"delineate": {"version": "x"}})
    doc = json.loads(path.read_text())
    assert "crs" not in doc and doc["delineate"] == {"version": "x"}
    lon, lat = doc["features"][0]["geometry"]["coordinates"][0]
    assert -76 < lon < -74 and 40 < lat < 41
    back = read_lines(path)
    assert back.crs == WGS84 and back.members["delineate"]["version"] == "x"
    metric = reproject(back.geometries, back.crs, UTM18)
    for a, b in zip(metric, lines, strict=True):
        np.testing.assert_allclose(shapely.get_coordinates(a), shapely.get_coordinates(b), atol=1e-3)
    assert shapely.has_z(metric[1]) and shapely.get_coordinates(metric[1], include_z=True)[1, 2] == 14.0
    assert back.features[0].properties == {"edge_id": 0, "width_m": 6.0}


def test_legacy_crs_member_is_honoured(tmp_path):
    path = tmp_path / "legacy.geojson"
    crs = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32618"}}
    path.write_text(json.dumps(_doc([_line_feature([[420000, 4510000], [420010, 4510000]])], crs=crs)))
    fc = read_lines(path)
    assert fc.crs == UTM18
    assert fc.geometries[0].length == pytest.approx(10.0)


def test_multilinestrings_are_exploded_points_left_out(tmp_path):
    path = tmp_path / "m.geojson"
    feats = [{"type": "Feature", "properties": {"name": "m"},
              "geometry": {"type": "MultiLineString", "coordinates": [[[0, 0], [0.001, 0]],
                                                                      [[0, 1e-3], [0, 2e-3]]]}},
             {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [0, 0]}},
             {"type": "Feature", "properties": {}, "geometry": None}]
    path.write_text(json.dumps(_doc(feats)))
    fc = read_lines(path)
    assert len(fc.features) == 2 and all(f.properties == {"name": "m"} for f in fc.features)
    assert len(read_features(path).features) == 2


@pytest.mark.parametrize(
    ("content", "error", "match"),
    [
        ("not json at all", VectorIOError, "not GeoJSON"),
        ('{"hello": 1}', VectorIOError, "no 'type'"),
        ('{"type": "Topology"}', VectorIOError, "not GeoJSON"),
        ('{"type": "FeatureCollection", "features": 3}', VectorIOError, "not a list"),
        (json.dumps(_doc([{"type": "Feature", "properties": {},
                            "geometry": {"type": "Point", "coordinates": [0, 0]}}])),
         EmptyInputError, "no line features"),
        (json.dumps(_doc([_line_feature([[0, 0], [1, 1]])],
                         crs={"type": "name", "properties": {"name": "EPSG:999999"}})),
         CRSError, "unknown CRS"),
        (json.dumps(_doc([_line_feature([[420000, 4510000], [420010, 4510000]])])),
         CRSError, "not lon/lat"),
    ],
)
def test_bad_files_give_clear_errors(tmp_path, content, error, match):
    path = tmp_path / "bad.geojson"
    path.write_text(content)
    with pytest.raises(error, match=match):
        read_lines(path)


def test_missing_file(tmp_path):
    with pytest.raises(VectorIOError, match="no such vector file"):
        read_lines(tmp_path / "missing.geojson")


def test_binary_non_json_file(tmp_path):
    path = tmp_path / "x.geojson"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    with pytest.raises(VectorIOError):
        read_lines(path)


def test_geopackage_through_ogr(tmp_path):
    import pyogrio

    path = tmp_path / "roads.gpkg"
    geoms = np.array([shapely.to_wkb(LineString([(420000, 4510000), (420050, 4510000)]))], dtype=object)
    pyogrio.raw.write(path, geoms, [np.array([7])], fields=["edge_id"], geometry_type="LineString",
                      crs="EPSG:32618", driver="GPKG")
    fc = read_lines(path)
    assert fc.crs == UTM18 and fc.features[0].properties == {"edge_id": 7}
    junk = tmp_path / "junk.gpkg"
    junk.write_text("nope")
    with pytest.raises(VectorIOError):
        read_lines(junk)


def test_polygons(tmp_path):
    poly = Polygon([(420000, 4510000), (420100, 4510000), (420100, 4510100)])
    path = write_geojson(tmp_path / "p.geojson", [Feature(poly, {"reason": "border"})], crs=UTM18)
    fc = read_polygons(path)
    assert len(fc.features) == 1 and fc.features[0].properties["reason"] == "border"
    empty = write_geojson(tmp_path / "e.geojson", [], crs=UTM18)
    assert read_polygons(empty).features == ()


def test_write_refuses_existing_file(tmp_path):
    path = write_geojson(tmp_path / "a.geojson", [], crs=UTM18)
    with pytest.raises(OutputExistsError):
        write_geojson(path, [], crs=UTM18)
    write_geojson(path, [Feature(Point(420000, 4510000), {"v": np.int64(3), "x": float("nan")})],
                  crs=UTM18, overwrite=True)
    props = json.loads(path.read_text())["features"][0]["properties"]
    assert props == {"v": 3, "x": None}


def test_a_feature_that_cannot_be_written_leaves_the_old_file_and_no_part_file(tmp_path):
    path = write_geojson(tmp_path / "a.geojson", [Feature(Point(420000, 4510000), {"n": 1})], crs=UTM18)
    before = path.read_bytes()
    feats = [Feature(Point(420000 + i, 4510000), {"n": i}) for i in range(50)]
    feats.append(Feature(Point(420100, 4510000), {"n": object()}))  # fails after 50 streamed features
    with pytest.raises(TypeError):
        write_geojson(path, feats, crs=UTM18, overwrite=True)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["a.geojson"]
    with pytest.raises(TypeError):
        write_geojson(tmp_path / "b.geojson", feats, crs=UTM18)
    assert not (tmp_path / "b.geojson").exists()


def test_local_metric_crs():
    assert local_metric_crs([Point(-115.17, 36.2)], WGS84) == CRS.from_epsg(32611)
    assert local_metric_crs([Point(420000, 4510000)], UTM18) == UTM18
    with pytest.raises(EmptyInputError):
        local_metric_crs([], WGS84)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(300000, 700000), y=st.floats(1e6, 8e6),
       dx=st.floats(-500, 500), dy=st.floats(-500, 500))
def test_reprojection_roundtrip_preserves_length(x, y, dx, dy):
    line = LineString([(x, y), (x + dx, y + dy)])
    there = reproject([line], UTM18, WGS84)[0]
    back = reproject([there], WGS84, UTM18)[0]
    np.testing.assert_allclose(shapely.get_coordinates(back), shapely.get_coordinates(line), atol=1e-4)


def test_to_local_metric_does_not_modify_input(tmp_path):
    path = tmp_path / "l.geojson"
    path.write_text(json.dumps(_doc([_line_feature([[-75.0, 40.7], [-74.99, 40.7]])])))
    fc = read_lines(path)
    before = [g.wkb for g in fc.geometries]
    metric = to_local_metric(fc)
    assert [g.wkb for g in fc.geometries] == before
    assert metric.crs == UTM18
    # 0.01° of longitude at 40.7°N is 845.1 m; on the central meridian UTM scales by 0.9996.
    assert metric.geometries[0].length == pytest.approx(845.1 * 0.9996, rel=1e-3)


def test_polygons_are_written_with_rfc7946_ring_orientation(tmp_path):
    # outer ring clockwise and hole counter-clockwise, as a ribbon outline may come out
    outer = [(500000, 4000000), (500000, 4000100), (500100, 4000100), (500100, 4000000)]
    hole = [(500040, 4000040), (500060, 4000040), (500060, 4000060), (500040, 4000060)]
    poly = Polygon(outer, [hole])
    assert not poly.exterior.is_ccw and poly.interiors[0].is_ccw
    multi = shapely.MultiPolygon([poly, shapely.affinity.translate(poly, 300)])
    path = write_geojson(tmp_path / "p.geojson", [Feature(poly, {}), Feature(multi, {})], crs=UTM18)
    single, many = (f["geometry"] for f in json.loads(path.read_text())["features"])
    for rings in [single["coordinates"], *many["coordinates"]]:
        assert shapely.LinearRing(rings[0]).is_ccw  # RFC 7946 §3.1.6: exterior counter-clockwise
        assert all(not shapely.LinearRing(r).is_ccw for r in rings[1:])  # holes clockwise
