"""A road job's files as a GIS reads them: GDAL 3.6 (Debian 12's, QGIS 3.22's) on the live server's output.

ogrinfo, ogr2ogr and gdalinfo are the Debian ``gdal-bin`` tools and ``validate_gpkg.py`` is GDAL's
GeoPackage validator from ``python3-gdal`` (scripts/system-packages.sh installs both).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import KEYS
from pyproj import Transformer
from servicekit import submit, wait_job

from delineate.core.raster import read_raster, write_raster

ALPHA = KEYS[0]
VALIDATE_GPKG = Path("/usr/lib/python3/dist-packages/osgeo_utils/samples/validate_gpkg.py")


def gdal(*args: str | Path, allow: str | None = None) -> subprocess.CompletedProcess[str]:
    """A GDAL command that must succeed without a word on stderr but lines holding `allow`."""
    done = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=120)
    said = [line for line in done.stderr.splitlines() if line.strip() and not (allow and allow in line)]
    assert done.returncode == 0 and not said, (args, done.stdout[-2000:], done.stderr[-2000:])
    return done


@pytest.fixture(scope="module")
def rgb_scene(data_root) -> Path:
    """The small scene's orthophoto as an RGB image (a warm tint: red > green > blue)."""
    folder = data_root / "rgb"
    if not folder.exists():
        folder.mkdir()
        grey = read_raster(data_root / "small" / "image.tif")
        band = grey.data[0].astype(np.float32)
        rgb = np.stack([band, band * 0.8, band * 0.5]).astype(np.uint8)
        write_raster(folder / "image.tif", rgb, grey.grid, colorinterp=("red", "green", "blue"))
        shutil.copy(data_root / "small" / "reference.geojson", folder / "reference.geojson")
    return folder


@pytest.fixture(scope="module")
def road_job(server, rgb_scene) -> str:
    inputs = {"image": {"href": str(rgb_scene / "image.tif")},
              "reference": {"href": str(rgb_scene / "reference.geojson")}}
    with server.client(ALPHA) as client:
        job_id = str(submit(client, inputs).json()["jobID"])
        assert wait_job(client, job_id)["status"] == "successful"
    return job_id


def _download(server, url: str, path: Path) -> Path:
    with server.client(ALPHA) as client:
        r = client.get(url)
        assert r.status_code == 200, r.text
    path.write_bytes(r.content)
    return path


def test_the_roads_and_vertices_outputs_are_layers_a_shapefile_and_a_csv_take(server, road_job, tmp_path):
    roads = _download(server, f"/jobs/{road_job}/results/roads", tmp_path / "roads.geojson")
    vertices = _download(server, f"/jobs/{road_job}/results/vertices", tmp_path / "vertices.geojson")
    assert "Geometry: Line String" in gdal("ogrinfo", "-so", "-al", roads).stdout
    assert "Geometry: Point" in gdal("ogrinfo", "-so", "-al", vertices).stdout
    n_edges = len(json.loads(roads.read_text())["features"])
    assert n_edges > 0
    # a Shapefile's field names have 10 characters: GDAL shortens mask_support and the like, and says so
    gdal("ogr2ogr", "-f", "ESRI Shapefile", tmp_path / "roads.shp", roads, allow="laundered field name")
    shp = gdal("ogrinfo", "-so", "-al", tmp_path / "roads.shp").stdout
    assert f"Feature Count: {n_edges}" in shp and "flags: String" in shp and "segs: String" in shp
    gdal("ogr2ogr", "-f", "ESRI Shapefile", tmp_path / "vertices.shp", vertices)
    gdal("ogr2ogr", "-f", "CSV", tmp_path / "roads.csv", roads, "-lco", "GEOMETRY=AS_WKT")
    lines = (tmp_path / "roads.csv").read_text().splitlines()
    assert lines[0].startswith("WKT,") and len(lines) == n_edges + 1


def test_the_geopackages_pass_gdals_validator_without_a_warning(server, road_job, tmp_path):
    product = _download(server, f"/jobs/{road_job}/products/gpkg", tmp_path / "product.gpkg")
    graph = _download(server, f"/jobs/{road_job}/graph?f=gpkg", tmp_path / "graph.gpkg")
    for path in (product, graph):
        gdal("/usr/bin/python3", VALIDATE_GPKG, path)
        layers = gdal("ogrinfo", "-ro", path).stdout
        assert "edges (Line String)" in layers and "vertices (Point)" in layers


def test_the_pictures_come_with_world_files_and_the_orthophoto_in_colour(server, road_job, tmp_path):
    with server.client(ALPHA) as client:
        products = client.get(f"/jobs/{road_job}/products").json()["products"]
    assert {"image-world", "panchromatic", "panchromatic-world", "mask-world"} <= set(products)
    to_web = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)
    for name in ("image", "panchromatic", "mask"):
        png = _download(server, products[name]["href"], tmp_path / f"{name}.png")
        _download(server, products[f"{name}-world"]["href"], tmp_path / f"{name}.pgw")
        info = json.loads(gdal("gdalinfo", "-json", png).stdout)
        west, south, east, north = products[name]["bbox"]
        (left, right), (bottom, top) = to_web.transform([west, east], [south, north])
        x0, dx, _, y0, _, dy = info["geoTransform"]
        width, height = info["size"]
        assert dx > 0 > dy  # north-up
        np.testing.assert_allclose([x0, y0, x0 + width * dx, y0 + height * dy], [left, top, right, bottom],
                                   rtol=0, atol=0.01)  # Web Mercator metres
    image = cv2.imread(str(tmp_path / "image.png"), cv2.IMREAD_UNCHANGED).astype(int)
    seen = image[:, :, 3] == 255
    b, g, r = (image[:, :, i][seen].mean() for i in range(3))
    assert r > g > b + 20  # the warm tint of the image, not grey
    pan = cv2.imread(str(tmp_path / "panchromatic.png"), cv2.IMREAD_UNCHANGED)
    assert (pan[:, :, 0] == pan[:, :, 2]).all()
