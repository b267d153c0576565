"""The written scene: files, grids, determinism, and the reference lying exactly on the drawn roads."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import rasterio
import shapely
from pyproj import CRS
from rasterio.features import rasterize

from delineate.core.errors import InvalidInputError, InvalidParameterError, OutputExistsError
from delineate.core.linework import build_line_graph
from delineate.core.synth import SCENE_FILES, generate_scene
from delineate.core.synth.reference import BORDER_M
from delineate.core.vector import read_features, read_lines, read_polygons, reproject

from .helpers import RES, SIZE, Scene, profiles, stations

UTM = CRS.from_epsg(32618)
KINDS = ["rural", "rural_rgb", "grid", "grid_erased", "mountain"]


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", KINDS)
def test_files_and_grids(scenes: dict[str, Scene], name: str) -> None:
    sc = scenes[name]
    for n in SCENE_FILES:
        assert (sc.files.outdir / n).is_file()
    assert not [p for p in sc.files.outdir.iterdir() if p.name not in SCENE_FILES]
    with rasterio.open(sc.files.image) as ds:
        assert ds.crs.to_epsg() == 32618
        assert (ds.width, ds.height) == (SIZE, SIZE)
        assert ds.dtypes[0] == "uint8"
        assert ds.res == (RES, RES)
        assert ds.count == (3 if name == "rural_rgb" else 1)
        names = [c.name for c in ds.colorinterp]
        assert names == (["red", "green", "blue"] if name == "rural_rgb" else ["gray"])
        assert ds.profile["tiled"] and ds.profile["compress"] == "deflate"
        assert ds.overviews(1)
        bounds = ds.bounds
    for path in (sc.files.dem, sc.files.dsm):
        with rasterio.open(path) as ds:
            assert ds.crs.to_epsg() == 32618
            assert ds.dtypes[0] == "float32" and ds.nodata == -9999.0
            assert ds.res == (2 * RES, 2 * RES)
            assert (ds.width, ds.height) == (SIZE // 2, SIZE // 2)
            assert tuple(ds.bounds) == tuple(bounds)


@pytest.mark.parametrize("name", KINDS)
def test_dsm_above_dem(scenes: dict[str, Scene], name: str) -> None:
    sc = scenes[name]
    assert np.all(np.isfinite(sc.dem)) and np.all(sc.dsm >= sc.dem)


@pytest.mark.parametrize("name", ["rural", "mountain"])
def test_canopy_in_dsm(scenes: dict[str, Scene], name: str) -> None:
    sc = scenes[name]
    assert sc.layout.canopy
    union = shapely.union_all([p.geometry for p in sc.layout.canopy]).buffer(-2 * RES)
    inside = rasterize([(union, 1)], out_shape=sc.dem.shape, transform=sc.dem_transform).astype(bool)
    assert inside.sum() > 10
    height = (sc.dsm - sc.dem)[inside]
    assert height.min() > 5.0 and height.max() <= 25.0 + 1e-3


def test_buildings_in_dsm(rural: Scene) -> None:
    union = shapely.union_all([b.footprint.buffer(-2 * RES) for b in rural.layout.buildings])
    inside = rasterize([(union, 1)], out_shape=rural.dem.shape,
                       transform=rural.dem_transform).astype(bool)
    height = (rural.dsm - rural.dem)[inside]
    assert height.size and height.min() >= 4.0 - 1e-3 and height.max() <= 12.0 + 1e-3


def test_same_seed_same_bytes(tmp_path, rural: Scene) -> None:
    again = generate_scene(tmp_path / "again", kind="rural", seed=0, size=SIZE, resolution=RES)
    for n in SCENE_FILES:
        assert _digest(again.outdir / n) == _digest(rural.files.outdir / n), n


@pytest.mark.parametrize("kw", [{"kind": "grid", "erase": 0.3, "rgb": True},
                                {"kind": "mountain", "rgb": True}])
def test_deterministic_kinds(tmp_path, kw) -> None:
    a = generate_scene(tmp_path / "a", seed=7, size=256, resolution=4.0, **kw)
    b = generate_scene(tmp_path / "b", seed=7, size=256, resolution=4.0, **kw)
    for n in SCENE_FILES:
        assert _digest(a.outdir / n) == _digest(b.outdir / n), n


def test_other_seed_other_scene(tmp_path, rural: Scene) -> None:
    other = generate_scene(tmp_path / "other", kind="rural", seed=1, size=256, resolution=4.0)
    with rasterio.open(other.image) as a, rasterio.open(rural.files.image) as b:
        assert not np.array_equal(a.read(), b.read())
    assert _digest(other.reference) != _digest(rural.files.reference)


def test_reference_format(rural: Scene) -> None:
    fc = read_features(rural.files.reference)
    meta = fc.members["delineate"]
    assert meta["kind"] == "reference" and meta["crs"] == "EPSG:32618"
    assert meta["resolution_m"] == RES
    assert meta["generator"] == {"seed": 0, "kind": "rural", "size": SIZE, "resolution": RES,
                                 "rgb": False, "erase": 0.0}
    edges = [f for f in fc.features if f.properties["kind"] == "road"]
    verts = [f for f in fc.features if f.properties["kind"] == "vertex"]
    assert edges and verts
    for f in edges:
        p = f.properties
        assert f.geometry.geom_type == "LineString"
        assert {"edge_id", "from", "to", "length_m", "width_m", "surface", "road_class",
                "occluded_fraction", "low_contrast"} <= set(p)
        assert p["surface"] in ("light", "dark") and 0.0 <= p["occluded_fraction"] <= 1.0
        assert p["road_class"] in ("main", "secondary", "driveway", "frontage")
    ids = {f.properties["vertex_id"] for f in verts}
    assert all(f.properties["from"] in ids and f.properties["to"] in ids for f in edges)
    lon, lat = edges[0].geometry.coords[0]
    assert -76 < lon < -75 and 40 < lat < 41


def test_reference_degrees_match_geometry(rural: Scene) -> None:
    fc = read_features(rural.files.reference)
    verts = {f.properties["vertex_id"]: f.properties["degree"] for f in fc.features
             if f.properties["kind"] == "vertex"}
    count: dict[int, int] = dict.fromkeys(verts, 0)
    for f in fc.features:
        if f.properties["kind"] == "road":
            count[f.properties["from"]] += 1
            count[f.properties["to"]] += 1
    assert count == verts


def test_edge_widths_are_drawn_widths(rural: Scene) -> None:
    widths = {r.road_id: r.width_m for r in rural.layout.roads}
    for f in read_lines(rural.files.reference).features:
        assert f.properties["width_m"] == pytest.approx(widths[f.properties["road_id"]], abs=1e-3)


def test_occluded_fraction(rural: Scene) -> None:
    fc = read_lines(rural.files.reference)
    lines = reproject(fc.geometries, fc.crs, UTM)
    canopy = shapely.union_all([p.geometry for p in rural.layout.canopy])
    total = sum(g.length * f.properties["occluded_fraction"] for g, f in zip(lines, fc.features,
                                                                              strict=True))
    assert total > 20.0
    assert total == pytest.approx(sum(g.intersection(canopy).length for g in lines), rel=0.01)
    assert any(f.properties["low_contrast"] for f in fc.features)


def test_dont_evaluate(rural: Scene) -> None:
    fc = read_polygons(rural.files.dont_evaluate)
    geoms = reproject(fc.geometries, fc.crs, UTM)
    reasons = [f.properties["reason"] for f in fc.features]
    assert "image border" in reasons and "parking lot" in reasons and "road fades out" in reasons
    border = geoms[reasons.index("image border")]
    extent = rural.layout.extent
    inner = extent.buffer(-BORDER_M, join_style="mitre")
    assert border.area == pytest.approx(extent.area - inner.area, rel=1e-3)


def _keep_out(sc: Scene, graph) -> shapely.Geometry:
    lay = sc.layout
    parts = [lay.extent.difference(lay.extent.buffer(-40.0))]
    parts += [p.geometry.buffer(20.0) for p in lay.canopy]
    parts += [r.geometry.buffer(r.width_m / 2 + 40.0) for r in lay.rivers]
    parts += [s.geometry.buffer(45.0) for s in lay.low_contrast]
    parts += [b.footprint.buffer(20.0) for b in lay.buildings]
    parts += [lt.geometry.buffer(20.0) for lt in lay.lots]
    parts += [f.geometry.buffer(25.0) for f in lay.forests]
    parts += [a.geometry for a in lay.ambiguities]
    parts += [shapely.Point(x, y).buffer(r + 12.0) for x, y, r, _ in lay.trees]
    parts += [shapely.Point(p).buffer(30.0) for p, d in zip(graph.nodes, graph.degree, strict=True)
              if d >= 2]
    parts += [g.buffer(25.0) for g in lay.erased]
    return shapely.union_all(parts)


@pytest.mark.parametrize("name", ["rural", "rural_rgb", "grid", "grid_erased"])
def test_reference_lies_on_drawn_roads(scenes: dict[str, Scene], name: str) -> None:
    """Road pixels differ from the background in the road's polarity, centred on the reference."""
    sc = scenes[name]
    sigma = sc.doc["imaging"]["noise_sigma_dn"]
    fc = read_lines(sc.files.reference)
    lines = reproject(fc.geometries, fc.crs, UTM)
    keep_out = _keep_out(sc, build_line_graph(lines))
    checked = 0
    for line, feat in zip(lines, fc.features, strict=True):
        w, sign = feat.properties["width_m"], 1.0 if feat.properties["surface"] == "light" else -1.0
        pts, nrm = stations(line, RES, keep_out)
        if len(pts) < 10:
            continue
        half = max(w / 2 - RES, w / 4)
        ring = np.concatenate([-(w / 2 + 2 + RES * np.arange(1, 4)), w / 2 + 2 + RES * np.arange(1, 4)])
        core_v = np.median(profiles(sc.pan, sc.transform, pts, nrm, np.linspace(-half, half, 5)), 1)
        ring_v = np.median(profiles(sc.pan, sc.transform, pts, nrm, ring), 1)
        assert sign * np.median(core_v - ring_v) > 4 * sigma, feat.properties
        offs = np.arange(-(w / 2 + 3 * RES), w / 2 + 3 * RES + 1e-9, RES / 4)
        contrast = sign * (profiles(sc.pan, sc.transform, pts, nrm, offs).mean(0) - ring_v.mean())
        sel = (np.abs(offs) <= w / 2 + RES) & (contrast > 0)
        centroid = float((offs[sel] * contrast[sel]).sum() / contrast[sel].sum())
        assert abs(centroid) < 0.5 * RES, feat.properties
        assert abs(offs[int(np.argmax(contrast))]) <= 0.5 * RES, feat.properties
        checked += 1
    assert checked >= 3


def test_low_contrast_stretches_are_faint(rural: Scene) -> None:
    sigma = rural.doc["imaging"]["noise_sigma_dn"]
    lay = rural.layout
    keep_out = shapely.union_all([p.geometry.buffer(20.0) for p in lay.canopy]
                                 + [r.geometry.buffer(60.0) for r in lay.rivers]
                                 + [lay.extent.difference(lay.extent.buffer(-40.0))])
    diffs = []
    for st in lay.low_contrast:
        w = lay.road(st.road_id).width_m
        pts, nrm = stations(st.geometry, RES, keep_out)
        if len(pts) < 10:
            continue
        core = np.median(profiles(rural.pan, rural.transform, pts, nrm, np.array([0.0])), 1)
        ring = np.array([-(w / 2 + 6.0), w / 2 + 6.0])
        diffs.append(abs(np.median(core - profiles(rural.pan, rural.transform, pts, nrm,
                                                   ring).mean(1))))
    assert diffs and min(diffs) < 3 * sigma


def test_erased_pieces_are_missing(grid_erased: Scene, grid: Scene) -> None:
    sc = grid_erased
    assert sc.layout.erased
    visible = shapely.union_all([shapely.ops.substring(r.geometry, a, b) for r in sc.layout.roads
                                 for a, b in _complement(r.hidden, r.length_m)])
    w = sc.layout.roads[0].width_m
    keep_out = shapely.union_all([visible.buffer(w + 3 * RES),
                                  sc.layout.extent.difference(sc.layout.extent.buffer(-30.0))])
    sigma = sc.doc["imaging"]["noise_sigma_dn"]
    n = 0
    for piece in sc.layout.erased:
        pts, nrm = stations(piece, RES, keep_out)
        if len(pts) < 5:
            continue
        ring = profiles(sc.pan, sc.transform, pts, nrm, np.array([-(w + 4), w + 4])).mean(1)
        core = profiles(sc.pan, sc.transform, pts, nrm, np.array([0.0]))[:, 0]
        assert abs(np.median(core - ring)) < 2 * sigma
        drawn = profiles(grid.pan, grid.transform, pts, nrm, np.array([0.0]))[:, 0]
        assert abs(np.median(drawn - ring)) > 5 * sigma  # the same place without erasing
        n += 1
    assert n >= 3


def test_erased_reference_is_complete(grid_erased: Scene, grid: Scene) -> None:
    a = read_lines(grid_erased.files.reference)
    b = read_lines(grid.files.reference)
    assert [g.wkt for g in a.geometries] == [g.wkt for g in b.geometries]
    assert a.members["delineate"]["generator"]["erase"] == 0.3


def _complement(gaps, length):
    cuts = [0.0] + [v for g in gaps for v in g] + [length]
    return [(cuts[k], cuts[k + 1]) for k in range(0, len(cuts), 2) if cuts[k + 1] > cuts[k]]


def test_scene_json(rural: Scene, grid_erased: Scene, mountain: Scene) -> None:
    d = rural.doc
    for key in ("kind", "seed", "size", "resolution_m", "crs", "extent", "roads", "canopy",
                "low_contrast", "rivers", "buildings", "fields", "parallel_pairs", "switchbacks",
                "imaging", "erased", "summary"):
        assert key in d, key
    assert d["crs"] == "EPSG:32618" and d["size"] == SIZE
    assert 2.0 <= d["imaging"]["noise_sigma_dn"] <= 5.0
    assert 0.5 <= d["imaging"]["blur_sigma_px"] <= 1.0
    assert d["canopy"]["occluded_road_m"] > 0 and d["fields"]["furrowed"] > 0
    assert 4.0 <= d["fields"]["furrow_period_m"][0] <= d["fields"]["furrow_period_m"][1] <= 12.0
    assert 20.0 <= d["rivers"][0]["width_m"] <= 40.0
    assert d["parallel_pairs"] and d["parallel_pairs"][0]["separation_m"] < 50.0
    s = d["summary"]
    assert s["junctions_by_degree"].get("4", 0) >= 1 and s["junctions_by_degree"].get("3", 0) >= 1
    assert s["road_length_m"] > 0 and s["dead_ends"] >= 1
    assert grid_erased.doc["erased"]["pieces"] and grid_erased.doc["erased"]["length_m"] > 0
    assert mountain.doc["switchbacks"]["count"] >= 3


def test_mountain_relief_and_shade(mountain: Scene, rural: Scene) -> None:
    assert mountain.dem.max() - mountain.dem.min() > 150.0
    assert 5.0 < rural.dem.max() - rural.dem.min() < 100.0
    # hillshade modulates the mountain image much more than the rural one
    def shade_corr(sc: Scene) -> float:
        gy, gx = np.gradient(sc.dem.astype(float))
        return float(np.std(np.hypot(gx, gy)))
    assert shade_corr(mountain) > shade_corr(rural)


def test_overwrite_rules(tmp_path) -> None:
    out = tmp_path / "s"
    generate_scene(out, kind="grid", size=128, resolution=4.0)
    before = _digest(out / "scene.json")
    with pytest.raises(OutputExistsError):
        generate_scene(out, kind="grid", size=128, resolution=4.0, seed=2)
    assert _digest(out / "scene.json") == before
    generate_scene(out, kind="grid", size=128, resolution=4.0, seed=2, overwrite=True)
    assert _digest(out / "scene.json") != before
    assert sorted(p.name for p in out.iterdir()) == sorted(SCENE_FILES)


def test_bad_arguments(tmp_path) -> None:
    for kw in ({"size": 127}, {"size": 20001}, {"resolution": 0.1}, {"resolution": 9.0},
               {"kind": "urban"}, {"erase": 0.7}, {"erase": 0.2, "kind": "rural"}, {"seed": -1}):
        with pytest.raises(InvalidParameterError):
            generate_scene(tmp_path / "x", **kw)
    assert not (tmp_path / "x").exists()
    (tmp_path / "f").write_text("not a folder")
    with pytest.raises(InvalidInputError):
        generate_scene(tmp_path / "f", size=128)


def test_failure_leaves_nothing(tmp_path, monkeypatch) -> None:
    import delineate.core.synth.scene as scene_mod

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(scene_mod, "_write_elevation", boom)
    with pytest.raises(RuntimeError):
        generate_scene(tmp_path / "y", kind="grid", size=128)
    assert not (tmp_path / "y").exists()
