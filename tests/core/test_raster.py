from __future__ import annotations

import os

import numpy as np
import pytest
import rasterio
from affine import Affine
from pyproj import CRS
from rasterio.windows import Window

from delineate.core.errors import (
    CRSError,
    InvalidInputError,
    InvalidParameterError,
    OutputExistsError,
    RasterIOError,
    ResourceLimitError,
)
from delineate.core.raster import (
    Grid,
    RasterWriter,
    ground_resolution,
    inspect_raster,
    local_utm_crs,
    read_raster,
    stretch_to_unit,
    target_grid,
    to_panchromatic,
    write_raster,
)

UTM18 = CRS.from_epsg(32618)


def _grid(width=64, height=48, res=2.0, crs=UTM18):
    return Grid(crs, Affine(res, 0, 420000, 0, -res, 4510000), width, height)


def _ramp(bands, height, width, dtype):
    rng = np.random.default_rng(1)
    data = rng.integers(0, 200, size=(bands, height, width)).astype(dtype)
    return data


@pytest.mark.parametrize("dtype", ["uint8", "uint16", "float32"])
@pytest.mark.parametrize("bands", [1, 2, 3, 4])
def test_roundtrip_native(tmp_path, dtype, bands):
    grid = _grid()
    data = _ramp(bands, grid.height, grid.width, dtype)
    path = write_raster(tmp_path / "r.tif", data, grid)
    r = read_raster(path)
    assert r.data.dtype == np.dtype(dtype)
    np.testing.assert_array_equal(r.data, data)
    assert r.grid == grid
    assert r.crs == UTM18
    assert r.valid.all()


def test_nodata_and_internal_mask_become_valid(tmp_path):
    grid = _grid()
    data = np.full((1, grid.height, grid.width), 50, np.uint8)
    data[0, :5] = 0
    r = read_raster(write_raster(tmp_path / "nd.tif", data, grid, nodata=0))
    assert not r.valid[:5].any() and r.valid[5:].all()
    valid = np.ones(grid.shape, bool)
    valid[:, :7] = False
    r = read_raster(write_raster(tmp_path / "mask.tif", data, grid, valid=valid))
    np.testing.assert_array_equal(r.valid, valid)


def test_float_nan_is_invalid(tmp_path):
    grid = _grid()
    data = np.ones((1, grid.height, grid.width), np.float32)
    data[0, 3, 4] = np.nan
    r = read_raster(write_raster(tmp_path / "f.tif", data, grid))
    assert not r.valid[3, 4] and r.valid.sum() == grid.width * grid.height - 1


def test_alpha_band_is_mask_not_data(tmp_path):
    grid = _grid()
    data = _ramp(4, grid.height, grid.width, "uint8")
    data[3] = 255
    data[3, 10:20] = 0
    path = write_raster(tmp_path / "rgba.tif", data, grid, colorinterp=["red", "green", "blue", "alpha"])
    r = read_raster(path)
    assert r.count == 3 and r.colorinterp == ("red", "green", "blue")
    assert not r.valid[10:20].any() and r.valid[:10].all()
    coarse = read_raster(path, resolution=4.0)
    assert coarse.count == 3
    assert not coarse.valid[6:9].any()


def test_average_resampling_is_exact_block_mean(tmp_path):
    grid = _grid(width=64, height=48, res=1.0)
    data = _ramp(1, 48, 64, "float32")
    r = read_raster(write_raster(tmp_path / "a.tif", data, grid), resolution=4.0)
    expect = data[0].reshape(12, 4, 16, 4).mean(axis=(1, 3))
    assert r.shape == (12, 16) and r.data.dtype == np.float32
    np.testing.assert_allclose(r.data[0], expect, rtol=1e-5)
    assert ground_resolution(r.grid) == pytest.approx(4.0)


def test_average_ignores_nodata_pixels(tmp_path):
    grid = _grid(width=8, height=8, res=1.0)
    data = np.full((1, 8, 8), 100, np.uint8)
    data[0, 0, 0] = 0  # nodata inside the first 4x4 block
    data[0, 4:, 4:] = 0  # a whole 4x4 block of nodata
    r = read_raster(write_raster(tmp_path / "n.tif", data, grid, nodata=0), resolution=4.0)
    assert r.data[0, 0, 0] == pytest.approx(100.0)
    assert not r.valid[1, 1] and r.valid[0, 0]


def test_overview_is_used_for_coarse_reads(tmp_path):
    grid = _grid(width=1024, height=1024, res=0.5)
    data = _ramp(1, 1024, 1024, "uint8")
    path = write_raster(tmp_path / "ov.tif", data, grid, overviews=True)
    info = inspect_raster(path)
    assert info.overviews == (2, 4, 8, 16)
    r = read_raster(path, resolution=4.0)
    assert r.overview_level == 2  # the 8× overview is exactly 4 m
    assert r.shape == (128, 128)
    r = read_raster(path, resolution=3.0)
    assert r.overview_level == 1  # 2 m is the coarsest level still finer than 3 m
    assert read_raster(path, resolution=0.5).overview_level is None


def test_window_of_target_grid_matches_whole_read(tmp_path):
    grid = _grid(width=300, height=200, res=1.0)
    path = write_raster(tmp_path / "w.tif", _ramp(1, 200, 300, "uint8"), grid)
    tgt = target_grid(inspect_raster(path), 3.0)
    whole = read_raster(path, grid=tgt)
    win = Window(10, 7, 40, 30)
    part = read_raster(path, grid=tgt, window=win)
    np.testing.assert_array_equal(part.data, whole.data[:, 7:37, 10:50])
    assert part.grid == tgt.window(win)
    outside = read_raster(path, grid=tgt, window=Window(-5, -5, 20, 20))
    assert not outside.valid[:5].any() and outside.valid[6:, 6:].all()


def test_native_window_boundless(tmp_path):
    grid = _grid()
    path = write_raster(tmp_path / "b.tif", _ramp(1, 48, 64, "uint8"), grid)
    r = read_raster(path, window=Window(-4, 0, 10, 10))
    assert r.shape == (10, 10) and not r.valid[:, :4].any() and r.valid[:, 4:].all()


def test_geographic_source_goes_to_local_utm(tmp_path):
    grid = Grid(CRS.from_epsg(4326), Affine(1e-5, 0, -75.0, 0, -1e-5, 40.7), 400, 400)
    path = write_raster(tmp_path / "geo.tif", _ramp(1, 400, 400, "uint8"), grid)
    assert inspect_raster(path).ground_resolution_m == pytest.approx(0.98, abs=0.03)
    r = read_raster(path, resolution=4.0)
    assert r.crs == CRS.from_epsg(32618)
    assert r.grid.resolution == (4.0, 4.0)
    assert r.shape[0] == pytest.approx(400 * 1.11 / 4, abs=2)


def test_feet_crs_gets_metre_resolution(tmp_path):
    feet = CRS.from_epsg(2992)  # NAD83 / Oregon GIC Lambert (ft)
    grid = Grid(feet, Affine(1.0, 0, 1e6, 0, -1.0, 8e5), 400, 400)
    path = write_raster(tmp_path / "ft.tif", _ramp(1, 400, 400, "uint8"), grid)
    assert inspect_raster(path).ground_resolution_m == pytest.approx(0.3048, rel=1e-6)
    r = read_raster(path, resolution=3.048)
    assert r.grid.resolution[0] == pytest.approx(10.0)
    assert r.shape == (40, 40)


def test_local_utm_zones():
    assert local_utm_crs(-115.17, 36.2) == CRS.from_epsg(32611)
    assert local_utm_crs(151.2, -33.9) == CRS.from_epsg(32756)
    with pytest.raises(CRSError):
        local_utm_crs(500000, 4e6)


def test_missing_and_non_raster_files(tmp_path):
    with pytest.raises(RasterIOError, match="no such raster"):
        read_raster(tmp_path / "nope.tif")
    junk = tmp_path / "junk.tif"
    junk.write_text("not a raster\n")
    with pytest.raises(RasterIOError, match="not a readable raster"):
        inspect_raster(junk)
    assert isinstance(RasterIOError("x"), OSError)


def test_no_crs(tmp_path):
    grid = _grid(crs=None)
    path = write_raster(tmp_path / "nocrs.tif", _ramp(1, 48, 64, "uint8"), grid)
    with pytest.raises(CRSError, match="no coordinate reference system"):
        read_raster(path)
    r = read_raster(path, require_crs=False)
    assert r.crs is None
    with pytest.raises(CRSError):
        read_raster(path, resolution=4.0, require_crs=False)
    r = read_raster(path, assume_crs="EPSG:32618")
    assert r.crs == UTM18


def test_limits_and_bad_parameters(tmp_path):
    grid = _grid()
    path = write_raster(tmp_path / "l.tif", _ramp(1, 48, 64, "uint8"), grid)
    with pytest.raises(ResourceLimitError):
        read_raster(path, max_pixels=1000)
    with pytest.raises(InvalidParameterError):
        read_raster(path, resolution=0.1)  # 20× upsampling
    for bad in (0, -1, float("nan"), float("inf")):
        with pytest.raises(InvalidParameterError):
            read_raster(path, resolution=bad)
    with pytest.raises(InvalidParameterError):
        read_raster(path, bands=[2])
    with pytest.raises(InvalidParameterError):
        read_raster(path, resolution=4.0, grid=grid)


def test_five_bands_refused(tmp_path):
    path = write_raster(tmp_path / "5.tif", _ramp(5, 48, 64, "uint8"), _grid())
    with pytest.raises(InvalidInputError, match="5 data bands"):
        read_raster(path)


def test_panchromatic_and_stretch_do_not_modify_input(tmp_path):
    grid = _grid()
    data = _ramp(3, 48, 64, "uint16")
    r = read_raster(write_raster(tmp_path / "p.tif", data, grid, colorinterp=["red", "green", "blue"]))
    before = r.data.copy()
    pan = to_panchromatic(r)
    np.testing.assert_array_equal(r.data, before)
    expect = 0.299 * data[0] + 0.587 * data[1] + 0.114 * data[2]
    np.testing.assert_allclose(pan.data[0], expect, rtol=1e-5)
    unit = stretch_to_unit(pan)
    np.testing.assert_array_equal(r.data, before)
    assert unit.data.min() == 0.0 and unit.data.max() == 1.0
    assert to_panchromatic(pan).data.shape == (1, 48, 64)


def test_panchromatic_refuses_two_bands_without_alpha():
    grid = _grid()
    from delineate.core.raster import Raster

    r = Raster(np.zeros((2, 48, 64), np.uint8), grid, np.ones((48, 64), bool))
    with pytest.raises(InvalidInputError):
        to_panchromatic(r)


def test_write_refuses_existing_and_leaves_nothing_on_failure(tmp_path):
    grid = _grid()
    path = write_raster(tmp_path / "x.tif", _ramp(1, 48, 64, "uint8"), grid)
    with pytest.raises(OutputExistsError):
        write_raster(path, _ramp(1, 48, 64, "uint8"), grid)
    write_raster(path, _ramp(1, 48, 64, "uint8"), grid, overwrite=True)
    target = tmp_path / "partial.tif"
    with pytest.raises(RuntimeError), RasterWriter(target, grid, count=1, dtype="uint8") as w:
        w.write(np.zeros((1, 10, 64), np.uint8), Window(0, 0, 64, 10))
        raise RuntimeError("worker died")
    assert os.listdir(tmp_path) == ["x.tif"]
    with pytest.raises(InvalidInputError):
        write_raster(tmp_path / "bad.tif", np.zeros((3, 3)), grid)
    assert not (tmp_path / "bad.tif").exists()


def test_strip_writer_and_cog(tmp_path):
    grid = _grid(width=1024, height=1024, res=1.0)
    data = _ramp(1, 1024, 1024, "uint8")
    with RasterWriter(tmp_path / "s.tif", grid, count=1, dtype="uint8", cog=True) as w:
        for row in range(0, 1024, 100):
            h = min(100, 1024 - row)
            w.write(data[:, row:row + h], Window(0, row, 1024, h))
    with rasterio.open(tmp_path / "s.tif") as ds:
        assert ds.overviews(1) == [2, 4, 8, 16]
        assert ds.profile["tiled"]
        np.testing.assert_array_equal(ds.read(), data)


@pytest.mark.realdata
def test_real_cog_reads_from_overview(data_path):
    path = data_path("rasters", "cogeo.tif")
    info = inspect_raster(path)
    assert info.grid.crs == CRS.from_epsg(3857) and info.overviews
    r = read_raster(path, resolution=4.0)
    assert r.overview_level is not None
    assert r.grid.resolution == (4.0, 4.0)
    assert r.valid.all()


@pytest.mark.realdata
def test_real_rgba_worldview_chip(data_path):
    r = read_raster(data_path("roads", "spacenet_vegas0", "image.tif"), resolution=2.0)
    assert r.crs == CRS.from_epsg(32611) and r.count == 3
    assert 0.9 < r.valid.mean() <= 1.0


@pytest.mark.realdata
def test_real_nodata_landsat(data_path):
    r = read_raster(data_path("rasters", "RGB.byte.tif"))
    assert 0.6 < r.valid.mean() < 0.75  # nodata 0 around the scene


@pytest.mark.realdata
def test_real_jpeg_with_world_file_in_feet(data_path):
    folder = data_path("elevation", "autzen")
    wkt = (folder / "autzen-srs.wkt").read_text()
    info = inspect_raster(folder / "autzen.jpg", assume_crs=wkt)
    assert info.ground_resolution_m == pytest.approx(0.3048, rel=1e-3)
    r = read_raster(folder / "autzen.jpg", assume_crs=wkt, resolution=2.0)
    assert r.grid.resolution[0] == pytest.approx(2.0 / 0.3048)
    assert r.shape == (round(4385 * 0.3048 / 2), round(3248 * 0.3048 / 2))
