"""A road job's display products (``/jobs/{id}/products``) on the live server."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import KEYS
from pyproj import Transformer
from servicekit import finished_road_job, submit, wait_job

from delineate.core.raster import inspect_raster

ALPHA, BETA = KEYS


@pytest.fixture(scope="module")
def road_job(server, small) -> str:
    with server.client(ALPHA) as client:
        return finished_road_job(client, small)


def test_a_road_job_lists_its_products_with_the_pictures_bounds(server, small, road_job):
    with server.client(ALPHA) as client:
        r = client.get(f"/jobs/{road_job}/products")
        assert r.status_code == 200, r.text
        products = r.json()["products"]
        assert set(products) == {"image", "image-world", "mask", "mask-world", "mask-raster", "segs", "gpkg",
                             "reference", "evaluation"}  # a grey image has no separate panchromatic band
        assert products["image"]["type"] == "image/png" and products["segs"]["type"] == "application/geo+json"
        west, south, east, north = products["image"]["bbox"]
        info = inspect_raster(small / "image.tif")
        to_lonlat = Transformer.from_crs(info.grid.crs, "EPSG:4326", always_xy=True)
        lon, lat = to_lonlat.transform(*(info.grid.transform @ (info.grid.width / 2, info.grid.height / 2)))
        assert west < lon < east and south < lat < north and east - west < 0.1
        assert "bbox" in products["mask"] and "bbox" not in products["segs"]
        for name, entry in products.items():
            assert entry["href"].endswith(f"/jobs/{road_job}/products/{name}")
            file = client.get(entry["href"])
            assert file.status_code == 200 and file.headers["content-type"].startswith(entry["type"]), name


def test_the_pictures_are_rgba_pngs_and_the_layers_geojson(server, road_job):
    with server.client(ALPHA) as client:
        png = client.get(f"/jobs/{road_job}/products/image").content
        img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
        assert img.ndim == 3 and img.shape[2] == 4 and 256 <= max(img.shape[:2]) <= 2048
        assert (img[:, :, 3] == 255).mean() > 0.9
        mask = cv2.imdecode(np.frombuffer(client.get(f"/jobs/{road_job}/products/mask").content, np.uint8),
                            cv2.IMREAD_UNCHANGED)
        assert 0 < (mask[:, :, 3] > 0).mean() < 0.3  # MASK points coloured, the rest transparent
        report = client.get(f"/jobs/{road_job}/results/report").json()
        segs = client.get(f"/jobs/{road_job}/products/segs").json()
        assert len(segs["features"]) == report["counts"]["road_segs"]
        pieces = client.get(f"/jobs/{road_job}/products/evaluation").json()
        classes = {f["properties"]["class"] for f in pieces["features"]}
        assert classes <= {"tp", "fp", "fn"} and "tp" in classes
        tp = sum(f["properties"]["length_m"] for f in pieces["features"] if f["properties"]["class"] == "tp")
        assert tp == pytest.approx(report["evaluation"]["lengths_m"]["tp_derived"], rel=1e-3)
        reference = client.get(f"/jobs/{road_job}/products/reference").json()
        assert reference["features"]
        gpkg = client.get(f"/jobs/{road_job}/products/gpkg")
        assert gpkg.content.startswith(b"SQLite format 3")


def test_products_of_another_key_unknown_names_and_other_processes(server, small, road_job):
    with server.client(BETA) as other:
        r = other.get(f"/jobs/{road_job}/products")
        assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"
        assert other.get(f"/jobs/{road_job}/products/image").status_code == 404
    with server.client(ALPHA) as client:
        r = client.get(f"/jobs/{road_job}/products/nothing")
        assert r.status_code == 404 and "has no product 'nothing'" in r.json()["detail"]
        ev = submit(client, {"derived": {"href": str(small / "reference.geojson")},
                             "reference": {"href": str(small / "reference.geojson")}}, process="evaluation")
        job_id = ev.json()["jobID"]
        assert wait_job(client, job_id)["status"] == "successful"
        assert client.get(f"/jobs/{job_id}/products").json() == {"products": {}}
    with server.client() as anonymous:
        assert anonymous.get(f"/jobs/{road_job}/products").status_code == 401
