from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import CRS

from delineate.core.errors import CRSError, EmptyInputError, InvalidInputError, InvalidParameterError
from delineate.core.raster import Grid, write_raster
from delineate.core.roads.refine3d.elevation import ElevationGrid, parse_units, read_elevation, vertical_unit

UTM = CRS.from_epsg(32618)
GRID = Grid(UTM, Affine(2.0, 0, 420000, 0, -2.0, 4510000), 64, 64)


def _plane(grid: Grid, a=0.05, b=-0.02, c=100.0) -> np.ndarray:
    rows, cols = np.mgrid[0:grid.height, 0:grid.width]
    x, y = grid.xy(rows, cols)
    return (a * (x - 420000) + b * (y - 4510000) + c).astype(np.float32)


@pytest.mark.parametrize("name, factor", [("m", 1.0), ("metre", 1.0), ("ft", 0.3048), ("Foot", 0.3048),
                                          ("us-ft", 1200 / 3937), ("US survey foot", 1200 / 3937)])
def test_parse_units(name, factor):
    assert parse_units(name) == pytest.approx(factor)


def test_unknown_unit():
    with pytest.raises(InvalidParameterError, match="furlong"):
        parse_units("furlong")


def test_vertical_unit_rules(tmp_path):
    assert vertical_unit(UTM, units="ft") == (0.3048, "given")
    compound = CRS.from_user_input("EPSG:32618+6360")  # NAVD88 height (ftUS)
    assert vertical_unit(compound)[1] == "vertical CRS"
    assert vertical_unit(compound)[0] == pytest.approx(1200 / 3937)
    assert vertical_unit(CRS.from_epsg(2263)) == (pytest.approx(1200 / 3937), "horizontal CRS unit")
    assert vertical_unit(UTM) == (1.0, "horizontal CRS unit")
    assert vertical_unit(CRS.from_epsg(4326)) == (1.0, "default")
    path = write_raster(tmp_path / "tagged.tif", _plane(GRID), GRID)
    with rasterio.open(path, "r+") as ds:
        ds.units = ("ft",)
    assert vertical_unit(UTM, path=path) == (0.3048, "band unit")


def test_bilinear_is_exact_on_a_plane_and_gaps_are_flagged(tmp_path):
    data = _plane(GRID)
    data[30:34, 30:34] = -9999
    path = write_raster(tmp_path / "dem.tif", data, GRID, nodata=-9999.0)
    dem = read_elevation(path, bounds=GRID.bounds, bounds_crs=UTM)
    x = np.array([420010.3, 420040.0, 420100.0])
    y = np.array([4509990.1, 4509940.0, 4509900.0])
    z, gap = dem.sample(x, y, UTM)
    np.testing.assert_allclose(z[:2], 0.05 * (x[:2] - 420000) - 0.02 * (y[:2] - 4510000) + 100, atol=1e-3)
    assert gap.tolist() == [False, False, False]
    hole_x, hole_y = GRID.xy(np.array([31.5]), np.array([31.5]))
    assert dem.sample(hole_x, hole_y, UTM)[1].all()
    off = dem.sample(np.array([419000.0]), np.array([4509990.0]), UTM)[1]
    assert off.all()


@settings(max_examples=30, deadline=None)
@given(st.floats(2, 126), st.floats(2, 126))
def test_sampling_a_plane_in_another_crs(u, v):
    dem = ElevationGrid.from_array(_plane(GRID).astype(float), np.ones(GRID.shape, bool), GRID, unit_m=1.0,
                                   unit_source="given", source="plane")
    from pyproj import Transformer

    x, y = 420000 + u, 4510000 - v
    lon, lat = Transformer.from_crs(UTM, 4326, always_xy=True).transform(x, y)
    z, gap = dem.sample(np.array([lon]), np.array([lat]), CRS.from_epsg(4326))
    assert not gap[0]
    assert z[0] == pytest.approx(0.05 * u + 0.02 * v + 100, abs=1e-3)


def test_unit_conversion_and_errors(tmp_path):
    path = write_raster(tmp_path / "ft.tif", _plane(GRID) / 0.3048, GRID)
    dem = read_elevation(path, bounds=GRID.bounds, bounds_crs=UTM, units="ft")
    assert dem.unit_m == 0.3048 and dem.values.max() == pytest.approx(_plane(GRID).max(), rel=1e-5)
    far = (500000.0, 4400000.0, 500100.0, 4400100.0)
    with pytest.raises(InvalidInputError, match="does not cover"):
        read_elevation(path, bounds=far, bounds_crs=UTM)
    nocrs = write_raster(tmp_path / "nocrs.tif", _plane(GRID), Grid(None, GRID.transform, 64, 64))
    with pytest.raises(CRSError):
        read_elevation(nocrs, bounds=GRID.bounds, bounds_crs=UTM)
    two = write_raster(tmp_path / "two.tif", np.stack([_plane(GRID)] * 2), GRID)
    with pytest.raises(InvalidInputError, match="one band"):
        read_elevation(two, bounds=GRID.bounds, bounds_crs=UTM)
    empty = write_raster(tmp_path / "empty.tif", np.full(GRID.shape, -9999, np.float32), GRID, nodata=-9999.0)
    with pytest.raises(EmptyInputError):
        read_elevation(empty, bounds=GRID.bounds, bounds_crs=UTM)
