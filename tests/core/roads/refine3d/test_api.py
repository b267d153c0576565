"""refine_3d on synthetic scenes with known widths, DEM and canopy (the issue's targets)."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
import shapely

from delineate.core.errors import (
    CRSError,
    InvalidInputError,
    InvalidParameterError,
    OutputExistsError,
    RasterIOError,
)
from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid, read_raster, write_raster
from delineate.core.roads.refine3d import Refine3DParams, refine_3d, write_ribbons

from .hra_scenes import dem_copy, offsets, perturbed, reference, resampled_copy, visible_edges


def _bilinear_dem(scene, xy):
    """Independent bilinear DEM lookup (rasterio read, pixel centres), NaN on nodata."""
    r = read_raster(scene / "dem.tif")
    z = np.where(r.valid, r.data[0].astype(float), np.nan)
    rows, cols = r.grid.rowcol(xy[:, 0], xy[:, 1])
    r0, c0 = np.floor(rows - 0.5).astype(int), np.floor(cols - 0.5).astype(int)
    fr, fc = rows - 0.5 - r0, cols - 0.5 - c0
    r0, c0 = np.clip(r0, 0, z.shape[0] - 2), np.clip(c0, 0, z.shape[1] - 2)
    return ((1 - fr) * (1 - fc) * z[r0, c0] + (1 - fr) * fc * z[r0, c0 + 1]
            + fr * (1 - fc) * z[r0 + 1, c0] + fr * fc * z[r0 + 1, c0 + 1])


def _run(scene, graph=None, images=None, **kw):
    g = graph if graph is not None else perturbed(reference(scene))
    return refine_3d(g, images or [scene / "image.tif"], dem=kw.pop("dem", scene / "dem.tif"),
                     dsm=kw.pop("dsm", scene / "dsm.tif"), **kw)


@pytest.mark.parametrize("name", ["scene1", "scene2", "grid1"])
def test_width_mae_on_visible_roads(name, request):
    scene = request.getfixturevalue(name)
    result = _run(scene)
    pairs = visible_edges(result.graph, reference(scene), scene)
    errors = [abs(d["width_m"] - r["width_m"]) for d, r in pairs]
    assert len(errors) >= 2
    assert np.mean(errors) <= 1.5, errors


def test_z_within_half_a_metre_of_the_dem(scene1):
    result = _run(scene1)
    xyz = np.vstack([np.asarray(d["geometry"].coords) for *_, d in result.graph.edges()])
    assert xyz.shape[1] == 3
    truth = _bilinear_dem(scene1, xyz)
    ok = np.isfinite(truth)
    assert ok.mean() > 0.95
    assert np.abs(xyz[ok, 2] - truth[ok]).max() <= 0.5
    vz = np.array([result.graph.xy(v) for v in result.graph.graph.nodes])
    assert vz.shape[1] == 3 and result.graph.metadata["z_units"] == "m"


@pytest.mark.parametrize("name", ["scene1", "scene2"])
def test_ribbon_fit_lowers_the_rms_centreline_offset(name, request):
    scene = request.getfixturevalue(name)
    truth = reference(scene)
    start = perturbed(truth, amplitude_m=2.0)
    result = _run(scene, graph=start)
    before = np.sqrt(np.mean(offsets(start, truth) ** 2))
    after = np.sqrt(np.mean(offsets(result.graph, truth) ** 2))
    assert before > 0.9
    assert after < 0.8 * before, (before, after)
    assert result.report["ribbon"]["iterations_max"] <= 5


def test_end_to_end_from_extract_roads(scene1):
    from delineate.core.roads.job import extract_roads, operating_point

    # the line detector, as on the synthetic scenes this test's widths were measured on
    graph = extract_roads(scene1 / "image.tif", params=operating_point()).graph
    result = _run(scene1, graph=graph)
    truth = shapely.union_all(reference(scene1).lines())

    def near(g):
        out = []
        for *_, d in g.edges():
            line = shapely.LineString(np.asarray(d["geometry"].coords)[:, :2])
            pts = shapely.line_interpolate_point(line, np.arange(1.0, line.length, 2.0))
            dist = shapely.distance(pts, truth)
            out.append(dist[dist < 6.0])
        return np.concatenate(out)

    assert np.median(near(result.graph)) <= np.median(near(graph)) + 0.05
    xyz = np.vstack([np.asarray(d["geometry"].coords) for *_, d in result.graph.edges()])
    ok = np.isfinite(_bilinear_dem(scene1, xyz))
    assert np.abs(xyz[ok, 2] - _bilinear_dem(scene1, xyz)[ok]).max() <= 0.5
    ref = reference(scene1)
    errors = []
    for *_, d in result.graph.edges():
        line = shapely.LineString(np.asarray(d["geometry"].coords)[:, :2])
        if line.length < 50:
            continue
        mid = line.interpolate(0.5, normalized=True)
        r = min((rd for *_, rd in ref.edges()), key=lambda rd: rd["geometry"].distance(mid))
        if r["geometry"].distance(mid) < 3 and r["occluded_fraction"] == 0 and not r["low_contrast"]:
            errors.append(abs(d["width_m"] - r["width_m"]))
    assert errors and np.mean(errors) <= 1.5, errors
    assert {"width_m", "length_3d_m", "grade_mean_pct", "grade_max_pct", "cross_slope_pct", "surface",
            "surface_brightness", "visible_fraction", "occluded_fraction", "confidence", "dubious",
            "flags"} <= set(next(iter(result.graph.edges()))[3])


def _tampered_under_canopy(scene, path):
    """The image with the road corridor under the canopy (DSM − DEM > 2.5 m) painted with stripes."""
    img = read_raster(scene / "image.tif")
    hag = read_raster(scene / "dsm.tif", grid=img.grid).data[0] - read_raster(scene / "dem.tif",
                                                                            grid=img.grid).data[0]
    ref = reference(scene)
    covered = [d["geometry"].buffer(d["width_m"] / 2 + 1) for *_, d in ref.edges()
               if d["occluded_fraction"] > 0]
    rows, cols = np.mgrid[0:img.grid.height, 0:img.grid.width]
    x, y = img.grid.xy(rows, cols)
    corridor = shapely.contains_xy(shapely.union_all(covered), x, y)
    mask = corridor & (np.nan_to_num(hag) > 2.5)
    data = img.data.copy()
    data[0][mask] = np.where((cols[mask] // 2) % 2 == 0, 250, 5)
    write_raster(path, data, img.grid, overwrite=True)
    return int(mask.sum())


def test_canopy_occluded_stretches_are_flagged_and_kept_out_of_the_fit(scene1, tmp_path):
    truth = reference(scene1)
    base = _run(scene1)
    pairs = zip((d for *_, d in sorted(base.graph.edges(), key=lambda e: e[:3])),
                (d for *_, d in sorted(truth.edges(), key=lambda e: e[:3])), strict=True)
    occluded = [(d, r) for d, r in pairs if r["occluded_fraction"] > 0]
    assert occluded
    for d, r in occluded:
        assert "occluded" in d["flags"] and d["dubious"]
        assert abs(d["occluded_fraction"] - r["occluded_fraction"]) < 0.15
        assert d["visible_fraction"] <= 1 - d["occluded_fraction"] + 1e-9
    for *_, d in base.graph.edges():
        assert d["occluded_fraction"] == 0 or "occluded" in d["flags"] or d["occluded_fraction"] <= 0.1
    assert _tampered_under_canopy(scene1, tmp_path / "tampered.tif") > 50
    tampered = _run(scene1, images=[tmp_path / "tampered.tif"])
    for (u, v, k, a), (_, _, _, b) in zip(sorted(base.graph.edges(), key=lambda e: e[:3]),
                                          sorted(tampered.graph.edges(), key=lambda e: e[:3]), strict=True):
        assert a["geometry"].hausdorff_distance(b["geometry"]) < 0.3, (u, v, k)
        assert abs(a["width_m"] - b["width_m"]) < 0.3


def test_an_image_covering_half_the_scene_is_used_only_where_it_covers(scene1, tmp_path):
    west = resampled_copy(scene1 / "image.tif", tmp_path / "west.tif", keep="west", seed=1)
    info_grid = read_raster(scene1 / "image.tif").grid
    x_mid = info_grid.transform.c + info_grid.width // 2 * info_grid.transform.a
    result = _run(scene1, images=[scene1 / "image.tif", west])
    rows = [row for row in result.visibility if row["image"] == 1]
    assert len(rows) == result.graph.n_edges
    lines = {(row["u"], row["v"], row["key"]): row for row in rows}
    for u, v, k, d in result.graph.edges():
        row = lines.get((u, v, k)) or lines[(v, u, k)]
        line = shapely.LineString(np.asarray(d["geometry"].coords)[:, :2])
        pts = shapely.get_coordinates(shapely.line_interpolate_point(line, np.linspace(0, line.length, 200)))
        share_west = float(np.mean(pts[:, 0] < x_mid - 20))
        share_any = float(np.mean(pts[:, 0] < x_mid))
        assert share_west - 0.05 <= row["in_footprint"] <= share_any + 0.05
        assert row["visible_fraction"] <= row["in_footprint"] + 1e-9
        if share_any == 0:
            assert not row["chosen"] and 1 not in d["images"]
    assert any(row["chosen"] for row in rows)
    # nodata pixels are never read: garbage under the mask changes nothing
    img = read_raster(west)
    garbage = np.where(img.valid, img.data, (np.indices(img.shape).sum(axis=0) % 7 * 36).astype(np.uint8))
    write_raster(tmp_path / "west_garbage.tif", garbage, img.grid, valid=img.valid, overwrite=True)
    again = _run(scene1, images=[scene1 / "image.tif", tmp_path / "west_garbage.tif"])
    for (*_, a), (*_, b) in zip(sorted(result.graph.edges(), key=lambda e: e[:3]),
                                sorted(again.graph.edges(), key=lambda e: e[:3]), strict=True):
        assert a["geometry"].equals_exact(b["geometry"], 1e-6) and a["width_m"] == b["width_m"]


def _z(result):
    return np.concatenate([np.asarray(d["geometry"].coords)[:, 2]
                           for *_, d in sorted(result.graph.edges(), key=lambda e: e[:3])])


def test_dem_in_feet_gives_the_same_z_in_metres(scene1, tmp_path):
    graph = reference(scene1)
    metres = _run(scene1, graph=graph, dsm=None)
    ft = dem_copy(scene1 / "dem.tif", tmp_path / "dem_ft.tif", scale=1 / 0.3048)
    flagged = _run(scene1, graph=graph, dem=ft, dsm=None, dem_units="ft")
    tagged = _run(scene1, graph=graph, dem=dem_copy(scene1 / "dem.tif", tmp_path / "dem_tag.tif",
                                                     scale=1 / 0.3048, units_tag="ft"), dsm=None)
    assert tagged.report["dem"]["unit_source"] == "band unit"
    np.testing.assert_allclose(_z(flagged), _z(metres), atol=1e-3)
    np.testing.assert_allclose(_z(tagged), _z(metres), atol=1e-3)
    unflagged = _run(scene1, graph=graph, dem=ft, dsm=None)  # metres assumed: 3.28× too high
    vz = [np.array([g.graph.xy(v)[2] for v in sorted(g.graph.graph.nodes)]) for g in (unflagged, metres)]
    assert np.median(vz[0] / vz[1]) == pytest.approx(1 / 0.3048, rel=1e-3)


def test_dem_in_another_crs_resolution_and_unit_is_reprojected_on_the_fly(scene1, tmp_path):
    graph = reference(scene1)
    metres = _run(scene1, graph=graph, dsm=None)
    # NAD83 / New York Long Island (ftUS), 3.3 ft posts, heights in US survey feet (from the CRS)
    other = dem_copy(scene1 / "dem.tif", tmp_path / "dem_2263.tif", scale=3937 / 1200, crs="EPSG:2263",
                     resolution_m=1.0)
    result = _run(scene1, graph=graph, dem=other, dsm=None)
    assert result.report["dem"]["unit_source"] == "horizontal CRS unit"
    assert result.report["dem"]["crs"] == "EPSG:2263"
    assert np.abs(_z(result) - _z(metres)).max() < 0.5


def test_dem_nodata_gaps_are_flagged(scene1, tmp_path):
    graph = reference(scene1)
    u, v, k, d = max(graph.edges(), key=lambda e: e[3]["geometry"].length)
    centre = d["geometry"].interpolate(0.5, normalized=True)
    holed = dem_copy(scene1 / "dem.tif", tmp_path / "holed.tif", hole=(centre.x, centre.y, 15.0))
    result = _run(scene1, graph=graph, dem=holed, dsm=None)
    edge = result.graph.graph.edges[u, v, k]
    assert "DEM gap" in edge["flags"] and edge["dubious"] and 0 < edge["dem_gap_fraction"] < 0.3
    assert np.all(np.isfinite(np.asarray(edge["geometry"].coords)))
    far = [dd for uu, vv, kk, dd in result.graph.edges()
           if dd["geometry"].distance(centre) > 40]
    assert far and all("DEM gap" not in dd["flags"] for dd in far)
    assert result.report["counts"]["dem_gap_edges"] >= 1


def test_at_most_five_images_per_edge(scene1, tmp_path):
    src = scene1 / "image.tif"
    images = [src] + [resampled_copy(src, tmp_path / f"copy{i}.tif", resolution_m=1.0 + 0.1 * i,
                                     shift_px=0.2 * i, seed=i) for i in range(1, 8)]
    result = _run(scene1, images=images)
    assert result.report["counts"]["images"] == 8
    assert 1 <= result.report["counts"]["images_per_edge_max"] <= 5
    for *_, d in result.graph.edges():
        assert len(d["images"]) <= 5
    chosen = [row for row in result.visibility if row["chosen"]]
    assert all(row["passed"] for row in chosen)
    assert len(result.visibility) == 8 * result.graph.n_edges
    few = _run(scene1, images=images, params=Refine3DParams(max_images=2))
    assert few.report["counts"]["images_per_edge_max"] == 2


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_inputs_are_not_modified(scene1):
    graph = perturbed(reference(scene1))
    before = json.dumps([(u, v, k, {a: (b.wkt if a == "geometry" else b) for a, b in d.items()})
                         for u, v, k, d in sorted(graph.edges(), key=lambda e: e[:3])], default=str)
    nodes = dict(graph.graph.nodes(data=True))
    files = {p: _digest(p) for p in (scene1 / "image.tif", scene1 / "dem.tif", scene1 / "dsm.tif")}
    result = _run(scene1, graph=graph)
    after = json.dumps([(u, v, k, {a: (b.wkt if a == "geometry" else b) for a, b in d.items()})
                        for u, v, k, d in sorted(graph.edges(), key=lambda e: e[:3])], default=str)
    assert before == after and dict(graph.graph.nodes(data=True)) == nodes
    assert "hra" not in graph.metadata and result.graph is not graph
    assert {p: _digest(p) for p in files} == files


def test_geojson_with_z_and_the_ribbon_layer(scene1, tmp_path):
    result = _run(scene1)
    out = result.graph.write_geojson(tmp_path / "roads.geojson")
    doc = json.loads(out.read_text())
    roads = [f for f in doc["features"] if f["properties"]["kind"] == "road"]
    assert all(len(c) == 3 for f in roads for c in f["geometry"]["coordinates"])
    back = RoadGraph.read_geojson(out)
    assert back.n_edges == result.graph.n_edges and back.metadata["hra"]["counts"]["edges"] == back.n_edges
    path = write_ribbons(tmp_path / "ribbons.geojson", result)
    ribbons = json.loads(path.read_text())["features"]
    assert len(ribbons) == result.graph.n_edges
    assert {f["geometry"]["type"] for f in ribbons} <= {"Polygon", "MultiPolygon"}
    areas = {(f.properties["from"], f.properties["to"], f.properties["key"]): f.geometry.area
             for f in result.ribbons}
    for u, v, k, d in result.graph.edges():
        area = areas.get((u, v, k)) or areas[(v, u, k)]
        assert area == pytest.approx(d["width_m"] * d["geometry"].length, rel=0.15)
    with pytest.raises(OutputExistsError):
        write_ribbons(tmp_path / "ribbons.geojson", result)
    ids = {d["edge_id"] for *_, d in result.graph.edges()}
    assert ids == {d["edge_id"] for *_, d in reference(scene1).edges()}  # stable ids kept
    assert {f.properties["edge_id"] for f in result.ribbons} == ids
    assert {r["edge_id"] for r in result.visibility} == ids


def test_attributes_are_plausible(scene1):
    result = _run(scene1)
    truth = {(u, v, k): d for u, v, k, d in reference(scene1).edges()}
    for u, v, k, d in result.graph.edges():
        assert d["length_3d_m"] >= d["geometry"].length - 1e-6
        assert 0 <= d["grade_mean_pct"] <= d["grade_max_pct"] < 30
        assert 0 <= d["visible_fraction"] <= 1 and 0 <= d["confidence"] <= 1
        r = truth.get((u, v, k)) or truth[(v, u, k)]
        assert np.sign(d["surface_contrast"]) == (1 if r["surface"] == "light" else -1)
        if r["surface"] == "dark":
            assert d["surface"] == "paved"  # asphalt


def test_an_image_of_noise_is_not_used(scene1, tmp_path):
    img = read_raster(scene1 / "image.tif")
    noise = np.random.default_rng(0).normal(120, 6, img.data.shape).clip(0, 255).astype(np.uint8)
    write_raster(tmp_path / "noise.tif", noise, img.grid)
    result = _run(scene1, images=[tmp_path / "noise.tif"])
    assert all(row["reason"] == "low contrast" and not row["chosen"] for row in result.visibility)
    for *_, d in result.graph.edges():
        assert "low contrast" in d["flags"] and d["images"] == [] and d["width_m"] is None


def test_empty_graph_and_bad_arguments(scene1, tmp_path):
    empty = RoadGraph(crs=reference(scene1).crs)
    assert refine_3d(empty, [scene1 / "image.tif"], dem=scene1 / "dem.tif").graph.n_edges == 0
    graph = reference(scene1)
    with pytest.raises(InvalidParameterError, match="DEM or a LAS"):
        refine_3d(graph, [scene1 / "image.tif"])
    with pytest.raises(InvalidParameterError, match="unit"):
        refine_3d(graph, [scene1 / "image.tif"], dem=scene1 / "dem.tif", dem_units="furlong")
    with pytest.raises(InvalidParameterError):
        refine_3d(graph, [], dem=scene1 / "dem.tif")
    with pytest.raises(RasterIOError):
        refine_3d(graph, [scene1 / "image.tif"], dem=tmp_path / "missing.tif")
    r = read_raster(scene1 / "dem.tif")
    far = Grid(r.grid.crs, r.grid.transform.translation(50_000, 0) * r.grid.transform, r.grid.width,
               r.grid.height)
    write_raster(tmp_path / "far.tif", r.data, far, nodata=-9999.0)
    with pytest.raises(InvalidInputError, match="does not cover"):
        refine_3d(graph, [scene1 / "image.tif"], dem=tmp_path / "far.tif")
    write_raster(tmp_path / "nocrs.tif", r.data, Grid(None, r.grid.transform, r.grid.width, r.grid.height))
    with pytest.raises(CRSError):
        refine_3d(graph, [scene1 / "image.tif"], dem=tmp_path / "nocrs.tif")
