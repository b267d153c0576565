"""Real elevation data (../shared/data/elevation): Autzen (PDAL test data, BSD), opengeos lidar 2 m (MIT)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from scipy import ndimage
from shapely import LineString

from delineate.core.graph import RoadGraph
from delineate.core.raster import read_raster
from delineate.core.roads.refine3d import Refine3DParams, refine_3d
from delineate.core.roads.refine3d.elevation import read_elevation
from delineate.core.roads.refine3d.monoplot import monoplot
from delineate.core.roads.refine3d.visibility import occlusion
from delineate.core.vector import read_polygons, reproject

pytestmark = pytest.mark.realdata
FT = 0.3048


@pytest.fixture
def autzen(data_path):
    folder = data_path("elevation", "autzen")
    pytest.importorskip("laspy")
    return folder, (folder / "autzen-srs.wkt").read_text()


def test_autzen_las_gridded_to_dem_and_dsm_in_metres(autzen):
    import laspy

    from delineate.core.roads.refine3d.las import grid_point_cloud, read_las

    folder, wkt = autzen
    cloud = read_las(folder / "autzen-thin.las", assume_crs=wkt)
    raw = laspy.read(folder / "autzen-thin.las")
    assert cloud.unit_source == "horizontal CRS unit"  # international feet, like x and y
    np.testing.assert_allclose(cloud.z, np.asarray(raw.z) * FT)
    dem, dsm = grid_point_cloud(cloud, cell_m=4.0)
    ground = np.asarray(raw.z)[np.asarray(raw.classification) == 2] * FT
    ok = ~dem.gap
    assert ground.min() - 0.01 <= dem.values[ok].min() and dem.values[ok].max() <= ground.max() + 0.01
    assert np.all(dsm.values >= dem.values - 1e-9) and (dsm.values - dem.values).max() > 5.0


def test_autzen_end_to_end_in_feet_gives_z_in_metres(autzen):
    from delineate.core.roads.job import extract_roads

    folder, wkt = autzen
    image = folder / "autzen.jpg"
    graph = extract_roads(image, assume_crs=wkt).graph
    assert graph.n_edges > 0 and graph.crs.axis_info[0].unit_name in ("foot", "international foot")
    result = refine_3d(graph, [image], las=folder / "autzen-thin.las", assume_crs=wkt)
    import laspy

    z_las = np.asarray(laspy.read(folder / "autzen-thin.las").z) * FT
    xyz = np.vstack([np.asarray(d["geometry"].coords) for *_, d in result.graph.edges()])
    assert xyz.shape[1] == 3
    assert z_las.min() - 0.5 <= xyz[:, 2].min() and xyz[:, 2].max() <= z_las.max() + 0.5
    assert xyz[:, 2].max() < 200  # metres, not feet (the ground is at 124–181 m)
    for *_, d in result.graph.edges():
        plan_m = LineString(np.asarray(d["geometry"].coords)[:, :2]).length * FT
        assert plan_m - 1e-3 <= d["length_3d_m"] <= 1.1 * plan_m + 0.5
        assert d["width_m"] is None or 3.0 <= d["width_m"] <= 24.0
    assert result.report["dem"]["source"].startswith("las:")
    assert result.report["counts"]["edges_fitted"] >= 1


@pytest.fixture
def lidar(data_path):
    return data_path("elevation", "opengeos_lidar_2m")


def test_opengeos_dsm_dtm_and_hag_agree_in_metres(lidar):
    hag = read_raster(lidar / "hag.tif")
    crs = hag.grid.crs
    dtm = read_elevation(lidar / "dtm.tif", bounds=hag.grid.bounds, bounds_crs=crs)
    dsm = read_elevation(lidar / "dsm.tif", bounds=hag.grid.bounds, bounds_crs=crs)
    assert dtm.unit_source == "horizontal CRS unit" and dtm.unit_m == 1.0 and dtm.resolution_m == 2.0
    raw = {n: read_raster(lidar / f"{n}.tif") for n in ("dsm", "dtm")}
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(2, hag.grid.height - 2, 500), rng.integers(2, hag.grid.width - 2, 500)
    x, y = hag.grid.xy(rows, cols)
    top, g1 = dsm.sample(x, y, crs)
    ground, g2 = dtm.sample(x, y, crs)
    ok = ~g1 & ~g2 & hag.valid[rows, cols]
    assert ok.mean() > 0.8
    # at the posts the bilinear lookup is the file's value
    np.testing.assert_allclose(top[ok], raw["dsm"].data[0][rows, cols][ok], atol=1e-4)
    np.testing.assert_allclose(ground[ok], raw["dtm"].data[0][rows, cols][ok], atol=1e-4)
    # hag.tif is the highest return above ground per cell: never below DSM − DTM, same unit
    h = hag.data[0][rows, cols][ok]
    assert np.mean(h >= (top - ground)[ok] - 0.05) > 0.99
    # so DSM − DTM above the occlusion threshold is canopy or roof for hag.tif too
    t = Refine3DParams().occlusion_height_m
    above = (top - ground)[ok] > t
    assert above.sum() > 50 and np.mean(h[above] > t) > 0.99
    feet = read_elevation(lidar / "dtm.tif", bounds=hag.grid.bounds, bounds_crs=crs, units="ft")
    np.testing.assert_allclose(feet.sample(x, y, crs)[0][ok], ground[ok] * FT)


def test_opengeos_buildings_hide_roads_and_open_ground_does_not(lidar):
    hag = read_raster(lidar / "hag.tif")
    crs = hag.grid.crs
    polys = read_polygons(lidar / "buildings.geojson")
    buildings = sorted(reproject(polys.geometries, polys.crs, crs), key=lambda b: -b.area)[:5]
    g = RoadGraph(crs=crs)
    for b in buildings:  # a 'road' straight through each building's middle
        c = b.representative_point()
        a, z = g.add_vertex((c.x - 8, c.y)), g.add_vertex((c.x + 8, c.y))
        g.add_edge(a, z, LineString([(c.x - 8, c.y), (c.x + 8, c.y)]))
    low = ndimage.binary_erosion(hag.valid & (hag.data[0] < 1.0), iterations=2)  # open ground, sides too
    runs = [max((len(list(grp)) for val, grp in itertools.groupby(row) if val), default=0)
            for row in low]
    r = int(np.argmax(runs))
    assert runs[r] >= 10
    c0 = int(np.flatnonzero(np.convolve(low[r], np.ones(runs[r]), "valid") >= runs[r])[0])
    (x0, x1), (y0, _) = hag.grid.xy(np.array([r, r]), np.array([c0 + 1, c0 + runs[r] - 2]))
    a, z = g.add_vertex((x0, y0)), g.add_vertex((x1, y0))
    g.add_edge(a, z, LineString([(x0, y0), (x1, y0)]))
    dtm = read_elevation(lidar / "dtm.tif", bounds=hag.grid.bounds, bounds_crs=crs)
    dsm = read_elevation(lidar / "dsm.tif", bounds=hag.grid.bounds, bounds_crs=crs)
    cl = monoplot(g, dtm, spacing_m=2.0, smoothing_m=0.0)
    hidden, _, height = occlusion(cl, dtm, dsm, g, width_m=np.full(len(cl.z), 4.0), params=Refine3DParams())
    for e, line in enumerate(cl.keys):
        part = cl.part(e)
        inside = shapely.contains_xy(buildings[e], *cl.xy[part].T) if e < len(buildings) else None
        if inside is not None:
            assert inside.sum() >= 2
            assert hidden[part][inside].mean() > 0.7, line  # roofs have courtyards and low wings
            assert np.median(height[part][inside]) > Refine3DParams().occlusion_height_m
        else:
            assert not hidden[part].any()
