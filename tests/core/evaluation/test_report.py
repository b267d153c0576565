from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from networks import networks
from pyproj import CRS, Transformer
from shapely import LineString, Polygon

from delineate.core.errors import CRSError, EmptyInputError, InvalidParameterError, VectorIOError
from delineate.core.evaluation import buffer_metrics, evaluate, evaluate_files
from delineate.core.vector import Feature, read_lines, to_local_metric, write_geojson

UTM11 = CRS.from_epsg(32611)
ROADS = [LineString([(0, 0), (200, 0)]), LineString([(100, -100), (100, 100)]),
         LineString([(200, 0), (260, 80), (320, 0)])]


def _write_crs_geojson(path: Path, lines, crs: CRS) -> Path:
    """GeoJSON with a legacy crs member, coordinates as given."""
    doc = {"type": "FeatureCollection",
           "crs": {"type": "name", "properties": {"name": crs.to_string()}},
           "features": [{"type": "Feature", "properties": {},
                         "geometry": shapely.geometry.mapping(g)} for g in lines]}
    path.write_text(json.dumps(doc))
    return path


def _offset(lines, x0=660_000.0, y0=4_011_000.0):
    return [shapely.affinity.translate(g, x0, y0) for g in lines]


def test_identical_networks_report_all_ones():
    before = [g.wkb for g in ROADS]
    r = evaluate(ROADS, ROADS)
    assert [g.wkb for g in ROADS] == before  # inputs not modified
    assert r.completeness == r.correctness == r.quality == 1.0
    assert r.apls is not None and r.apls.apls == pytest.approx(1.0)
    assert r.junctions.recall == r.junctions.precision == 1.0
    assert r.centerline_offset.rms == pytest.approx(0.0, abs=1e-9)
    assert r.topology_reference == r.topology_derived
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert set(d) == {"delineate", "inputs", "lengths_m", "completeness", "correctness",
                      "quality", "apls", "junctions", "centerline_offset_m", "topology",
                      "timings_s", "notes"}
    assert {"buffer", "apls", "junctions", "topology", "total"} <= set(d["timings_s"])


def test_offsets_of_a_shifted_copy():
    r = evaluate([shapely.affinity.translate(g, 0, 3.0) for g in ROADS[:1]], ROADS[:1])
    off = r.centerline_offset
    assert off.rms == pytest.approx(3.0, abs=1e-9) and off.p95 == pytest.approx(3.0, abs=1e-9)
    assert off.samples == 200 and off.spacing_m == 1.0


def test_dont_evaluate_removes_length_from_both_sides():
    der = [shapely.affinity.translate(ROADS[0], 0, 20)]  # 200 m of FP, 200 m of FN
    region = Polygon([(-10, -10), (100, -10), (100, 30), (-10, 30)])
    r = evaluate(der, ROADS[:1], dont_evaluate=[region])
    assert r.buffer.reference_m == pytest.approx(100.0) and r.buffer.derived_m == pytest.approx(100.0)
    assert r.removed_reference_m == pytest.approx(100.0) and r.removed_derived_m == pytest.approx(100.0)
    assert r.inputs.dont_evaluate_area_m2 == pytest.approx(110 * 40)
    assert r.completeness == 0.0 and any("don't-evaluate" in n for n in r.notes)
    everything = Polygon([(-50, -150), (400, -150), (400, 150), (-50, 150)])
    r = evaluate(ROADS, ROADS, dont_evaluate=everything)
    assert r.completeness is None and r.correctness is None and r.quality is None
    assert r.apls is not None and r.apls.apls is None
    d = r.to_dict()
    assert d["completeness"] is None and any("undefined" in n for n in d["notes"])
    json.dumps(d, allow_nan=False)


def test_parameters_are_checked():
    with pytest.raises(InvalidParameterError):
        evaluate(ROADS, ROADS, tolerance_m=-1)
    with pytest.raises(InvalidParameterError):
        evaluate(ROADS, ROADS, apls_snap_m=0)
    assert evaluate(ROADS, ROADS, with_apls=False).apls is None


def test_evaluate_files_reads_reprojects_and_records(tmp_path):
    ref = _write_crs_geojson(tmp_path / "ref.geojson", _offset(ROADS), UTM11)
    der_lonlat = tmp_path / "der.geojson"
    write_geojson(der_lonlat, [Feature(g) for g in _offset(ROADS)], crs=UTM11)
    r = evaluate_files(der_lonlat, ref)
    assert r.completeness == pytest.approx(1.0, abs=1e-9)
    assert r.inputs.metric_crs == UTM11 and r.inputs.reference_crs == "EPSG:32611"
    assert r.inputs.derived_crs == "EPSG:4326" and r.inputs.reference == str(ref)
    assert "read" in r.timings_s
    poly = tmp_path / "region.geojson"
    write_geojson(poly, [Feature(shapely.box(660_000 - 10, 4_011_000 - 10, 660_050, 4_011_010))],
                  crs=UTM11)
    r2 = evaluate_files(der_lonlat, ref, dont_evaluate=poly)
    assert r2.removed_reference_m == pytest.approx(50.0, abs=1e-3)  # x in [0, 50] of road 0
    assert r2.inputs.dont_evaluate == str(poly)


def test_evaluate_files_errors(tmp_path):
    ref = _write_crs_geojson(tmp_path / "ref.geojson", _offset(ROADS), UTM11)
    with pytest.raises(VectorIOError):
        evaluate_files(tmp_path / "missing.geojson", ref)
    bad = tmp_path / "bad.geojson"
    bad.write_text("{not json")
    with pytest.raises(VectorIOError):
        evaluate_files(bad, ref)
    utm_no_crs = tmp_path / "nocrs.geojson"
    write_geojson(utm_no_crs, [Feature(g) for g in ROADS], crs=UTM11)
    text = json.loads(utm_no_crs.read_text())
    for f, g in zip(text["features"], _offset(ROADS), strict=True):
        f["geometry"] = shapely.geometry.mapping(g)
    utm_no_crs.write_text(json.dumps(text))
    with pytest.raises(CRSError):
        evaluate_files(utm_no_crs, ref)
    points = tmp_path / "points.geojson"
    write_geojson(points, [Feature(shapely.Point(660_000, 4_011_000))], crs=UTM11)
    with pytest.raises(EmptyInputError):
        evaluate_files(points, ref)
    with pytest.raises(EmptyInputError):
        evaluate_files(ref, ref, dont_evaluate=points)


# -- CRS invariance ------------------------------------------------------------------------

network = networks


def _to(crs: CRS, lines):
    t = Transformer.from_crs(UTM11, crs, always_xy=True)
    return [shapely.transform(g, lambda c: np.column_stack(t.transform(c[:, 0], c[:, 1])))
            for g in lines]


def _numbers(r):
    return [r.completeness, r.correctness, r.quality, r.apls.apls if r.apls else None,
            r.junctions.recall, r.buffer.reference_m / 1000]


@settings(max_examples=12, deadline=None)
@given(network, network)
def test_metrics_do_not_depend_on_the_files_crs(der, ref):
    der, ref = _offset(der), _offset(ref)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        results = []
        for k, crs in enumerate([UTM11, CRS.from_epsg(32612), CRS.from_epsg(3857)]):
            d = _write_crs_geojson(folder / f"d{k}.geojson", _to(crs, der), crs)
            r = _write_crs_geojson(folder / f"r{k}.geojson", _to(crs, ref), crs)
            results.append(_numbers(evaluate_files(d, r)))
        dl, rl = folder / "d.geojson", folder / "r.geojson"  # RFC 7946 lon/lat
        write_geojson(dl, [Feature(g) for g in der], crs=UTM11)
        write_geojson(rl, [Feature(g) for g in ref], crs=UTM11)
        results.append(_numbers(evaluate_files(dl, rl)))
    for other in results[1:]:
        for a, b in zip(results[0], other, strict=True):
            assert (a is None) == (b is None)
            if a is not None:
                assert b == pytest.approx(a, abs=1e-3)


def test_geopackage_input(tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    path = tmp_path / "roads.gpkg"
    wkb = np.asarray(shapely.to_wkb(np.asarray(_offset(ROADS), dtype=object)))
    pyogrio.raw.write(str(path), wkb, [], [], geometry_type="LineString", crs="EPSG:32611",
                      driver="GPKG")
    ref = _write_crs_geojson(tmp_path / "ref.geojson", _offset(ROADS), UTM11)
    assert evaluate_files(path, ref).completeness == pytest.approx(1.0, abs=1e-9)


# -- real data: SpaceNet 3, Las Vegas (CC BY-SA 4.0, via CosmiQ apls) ------------------------

@pytest.mark.realdata
def test_spacenet_reference_against_itself(data_path):
    path = data_path("roads", "spacenet_vegas0", "reference.geojson")
    r = evaluate_files(path, path)
    assert r.completeness == r.correctness == r.quality == 1.0
    assert r.apls is not None and r.apls.apls == pytest.approx(1.0, abs=1e-9)
    assert r.junctions.recall == 1.0 and r.inputs.metric_crs == UTM11
    assert r.topology_reference.junctions > 40


@pytest.mark.realdata
def test_spacenet_with_one_road_removed(data_path):
    path = data_path("roads", "spacenet_vegas0", "reference.geojson")
    roads = to_local_metric(read_lines(path)).geometries
    total = sum(g.length for g in roads)
    drops, exact, shares = [], [], []
    buffers = shapely.buffer(np.asarray(roads, dtype=object), 8.0, quad_segs=32)
    for k in range(len(roads)):
        rest = roads[:k] + roads[k + 1:]
        m = buffer_metrics(rest, roads)
        drops.append(1.0 - m.completeness)
        # independently: the removed road's length outside 8 m of the remaining roads
        outside = roads[k].difference(shapely.union_all(np.delete(buffers, k))).length
        exact.append(outside / total)
        shares.append(roads[k].length / total)
        assert m.correctness == 1.0
    np.testing.assert_allclose(drops, exact, atol=1e-5)  # polygons: ~4 mm chords
    isolated = int(np.argmax(np.array(exact) / np.array(shares)))
    assert drops[isolated] == pytest.approx(shares[isolated], rel=0.1)
    assert math.isclose(sum(shares), 1.0)
