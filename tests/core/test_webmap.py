from __future__ import annotations

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS, Transformer

from delineate.core.errors import CRSError, InvalidParameterError
from delineate.core.raster import Grid, write_raster
from delineate.core.webmap import WEB_MERCATOR, image_picture, mask_picture, picture_png, web_grid, world_file

UTM = CRS.from_epsg(32618)
X0, Y0 = 420_000.0, 4_510_000.0
TO_WEB = Transformer.from_crs(UTM, WEB_MERCATOR, always_xy=True)
TO_LONLAT = Transformer.from_crs(UTM, "EPSG:4326", always_xy=True)


def _grid(n: int = 200, res: float = 2.0) -> Grid:
    return Grid(UTM, Affine(res, 0, X0, 0, -res, Y0), n, n)


@pytest.mark.parametrize("n, max_side", [(200, 2048), (5000, 512), (300, 64)])
def test_web_grid_covers_the_raster_within_its_sides(n, max_side):
    src = _grid(n)
    grid = web_grid(src, max_side=max_side)
    assert grid.crs == WEB_MERCATOR and grid.transform.b == grid.transform.d == 0
    assert grid.transform.a == -grid.transform.e > 0  # north-up, square pixels
    assert max(grid.width, grid.height) <= max_side
    left, bottom, right, top = grid.bounds
    for col, row in ((0, 0), (n, 0), (0, n), (n, n), (n / 2, 0)):
        x, y = TO_WEB.transform(*(src.transform @ (col, row)))
        assert left - 1e-6 <= x <= right + 1e-6 and bottom - 1e-6 <= y <= top + 1e-6
    # never finer than the raster: a 2 m pixel is ~2.64 Web Mercator metres at 41° N
    assert grid.transform.a >= 2.0 / np.cos(np.radians(40.7)) * 0.99


def test_web_grid_refuses_no_crs_and_tiny_sides():
    with pytest.raises(CRSError):
        web_grid(Grid(None, Affine.identity(), 10, 10))
    with pytest.raises(InvalidParameterError):
        web_grid(_grid(), max_side=8)


def test_image_picture_puts_a_bright_spot_where_it_is_on_the_ground(tmp_path):
    src = _grid(200)
    data = np.full(src.shape, 60, np.uint8)
    data[110:130, 40:60] = 250  # a 40 m square; its centre is at pixel (row 120, col 50)
    write_raster(tmp_path / "ortho.tif", data, src)
    pic = image_picture(tmp_path / "ortho.tif")
    assert pic.pixels.shape == (pic.grid.height, pic.grid.width, 4) and pic.pixels.dtype == np.uint8
    bright = (pic.pixels[:, :, 0] > 200) & (pic.pixels[:, :, 3] == 255)
    rows, cols = np.nonzero(bright)
    x, y = pic.grid.xy(rows.mean(), cols.mean())
    from_web = Transformer.from_crs(WEB_MERCATOR, UTM, always_xy=True)
    east, north = from_web.transform(float(x), float(y))
    want_e, want_n = src.transform @ (50, 120)
    assert abs(east - want_e) < 1.5 and abs(north - want_n) < 1.5  # metres; pixels are ~2 m
    ground_pixel_m = pic.grid.transform.a * np.cos(np.radians(40.7))
    assert bright.sum() * ground_pixel_m**2 == pytest.approx(1600, rel=0.1)  # the square's area
    lon, lat = TO_LONLAT.transform(want_e, want_n)
    west, south, east_, north_ = pic.bounds_lonlat
    assert west < lon < east_ and south < lat < north_
    assert pic.pixels[pic.grid.height // 2, pic.grid.width // 2, 3] == 255


def test_image_picture_is_transparent_outside_the_image(tmp_path):
    # a UTM raster far from its zone's central meridian is rotated on the map: the corners are empty
    src = Grid(UTM, Affine(10.0, 0, 700_000.0, 0, -10.0, Y0), 300, 300)
    write_raster(tmp_path / "ortho.tif", np.full(src.shape, 100, np.uint8), src)
    pic = image_picture(tmp_path / "ortho.tif")
    alpha = pic.pixels[:, :, 3]
    assert alpha[alpha.shape[0] // 2, alpha.shape[1] // 2] == 255
    assert (alpha == 0).any() and 0.9 < (alpha == 255).mean() < 1.0


def test_mask_picture_keeps_a_one_pixel_line_when_downsampled(tmp_path):
    src = _grid(2000, 1.0)
    mask = np.zeros(src.shape, np.uint8)
    idx = np.arange(2000)
    mask[idx, idx] = 1  # the diagonal, one pixel wide
    write_raster(tmp_path / "mask.tif", mask, src)
    pic = mask_picture(tmp_path / "mask.tif", colour=(0, 190, 230), max_side=256)
    assert max(pic.pixels.shape[:2]) <= 256
    on = pic.pixels[:, :, 3] == 255
    assert (pic.pixels[on][:, :3] == (0, 190, 230)).all()
    rows = np.flatnonzero(on.any(axis=1))
    # the line crosses the picture (away from the rotated edges) without a gap
    inner = rows[(rows > 5) & (rows < pic.grid.height - 5)]
    assert len(inner) and np.all(np.diff(inner) == 1)
    assert on.mean() < 0.05


def test_picture_png_keeps_the_alpha_channel(tmp_path):
    import cv2

    src = _grid(64)
    write_raster(tmp_path / "ortho.tif", np.full(src.shape, 100, np.uint8), src)
    pic = image_picture(tmp_path / "ortho.tif")
    back = cv2.imdecode(np.frombuffer(picture_png(pic), np.uint8), cv2.IMREAD_UNCHANGED)
    assert back.shape == pic.pixels.shape and (back == pic.pixels).all()


def test_an_rgb_image_is_shown_in_colour_and_its_panchromatic_band_in_grey(tmp_path):
    src = _grid(100)
    rgb = np.zeros((3, *src.shape), np.uint8)
    rgb[:, :, :50] = np.array([200, 40, 30], np.uint8)[:, None, None]   # red field on the west
    rgb[:, :, 50:] = np.array([30, 90, 200], np.uint8)[:, None, None]   # blue water on the east
    write_raster(tmp_path / "ortho.tif", rgb, src, colorinterp=("red", "green", "blue"))
    pic = image_picture(tmp_path / "ortho.tif")
    row = pic.grid.height // 2
    west_bgr, east_bgr = pic.pixels[row, 5, :3], pic.pixels[row, -5, :3]
    # 8-bit colour as it is (BGR order), not stretched
    assert np.abs(west_bgr.astype(int) - [30, 40, 200]).max() <= 2
    assert np.abs(east_bgr.astype(int) - [200, 90, 30]).max() <= 2
    grey = image_picture(tmp_path / "ortho.tif", colour=False).pixels
    assert (grey[:, :, 0] == grey[:, :, 1]).all() and (grey[:, :, 1] == grey[:, :, 2]).all()


def test_a_16_bit_rgb_image_is_stretched_with_its_hues_kept(tmp_path):
    src = _grid(64)
    rgb = np.zeros((3, *src.shape), np.uint16)
    rgb[:, :, :32] = np.array([1800, 600, 300], np.uint16)[:, None, None]
    rgb[:, :, 32:] = np.array([300, 600, 1800], np.uint16)[:, None, None]
    write_raster(tmp_path / "ortho.tif", rgb, src, colorinterp=("red", "green", "blue"))
    pix = image_picture(tmp_path / "ortho.tif").pixels.astype(int)
    row = pix.shape[0] // 2
    b, g, r = pix[row, 3, :3]
    assert r > 240 and b < 15 and b < g < r  # red stays red: one stretch for the three bands
    b, g, r = pix[row, -3, :3]
    assert b > 240 and r < 15 and r < g < b


def test_the_world_file_places_the_png_as_gdal_reads_it(tmp_path):
    import json
    import subprocess

    src = _grid(80)
    write_raster(tmp_path / "ortho.tif", np.full(src.shape, 100, np.uint8), src)
    pic = image_picture(tmp_path / "ortho.tif")
    (tmp_path / "image.png").write_bytes(picture_png(pic))
    (tmp_path / "image.pgw").write_text(world_file(pic))
    info = json.loads(subprocess.run(["gdalinfo", "-json", str(tmp_path / "image.png")],
                                     capture_output=True, text=True, check=True).stdout)
    np.testing.assert_allclose(info["geoTransform"], pic.grid.transform.to_gdal(), rtol=0, atol=1e-6)
