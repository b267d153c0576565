"""Bad inputs: each gets its 4xx as problem+json, and leaves no job and no file behind."""

from __future__ import annotations

import os

import numpy as np
import pytest
import rasterio
from conftest import KEYS
from rasterio.transform import from_origin
from servicekit import files_under, submit, wait_job

from delineate.app.errors import BadRequestError, InputRefusedError
from delineate.app.jobs.inputs import resolve_href
from delineate.core.errors import InvalidInputError
from delineate.core.roads.detector import testing

ALPHA = KEYS[0]


@pytest.fixture(scope="module")
def bad(data_root):
    folder = data_root / "bad"
    folder.mkdir(exist_ok=True)
    (folder / "text.tif").write_text("not a raster\n")
    (folder / "notes.txt").write_text("not a vector\n")
    (folder / "points.geojson").write_text(
        '{"type": "FeatureCollection", "features": [{"type": "Feature", '
        '"properties": {}, "geometry": {"type": "Point", "coordinates": [1, 2]}}]}'
    )
    with rasterio.open(
        folder / "nocrs.tif",
        "w",
        driver="GTiff",
        width=64,
        height=64,
        count=1,
        dtype="uint8",
        transform=from_origin(0, 64, 1, 1),
    ) as ds:
        ds.write(np.zeros((1, 64, 64), np.uint8))
    with rasterio.open(
        folder / "bomb.tif",
        "w",
        driver="GTiff",
        width=200_000,
        height=200_000,
        count=1,
        dtype="uint8",
        crs="EPSG:32618",
        transform=from_origin(500000, 4000000, 1, 1),
        tiled=True,
        compress="deflate",
        SPARSE_OK=True,
    ):
        pass
    (folder / "scene.vrt").write_text(
        '<VRTDataset rasterXSize="64" rasterYSize="64"><SRS>EPSG:32618</SRS>'
        '<VRTRasterBand dataType="Byte" band="1"><SimpleSource><SourceFilename>'
        "/vsicurl/http://example.com/x.tif</SourceFilename></SimpleSource>"
        "</VRTRasterBand></VRTDataset>"
    )
    os.symlink("/etc/hostname", folder / "link-out.tif")
    (folder / "text.onnx").write_text("not a model\n")
    testing.line_model(folder / "four-bands.onnx", in_channels=4)
    testing.line_model(folder / "lines.onnx", resolution_m=2.0)
    return folder


def _image(href):
    return {"image": {"href": href}}


CASES = [
    ("traversal", lambda b, s: _image(str(b / ".." / ".." / "etc" / "passwd")), 403),
    ("relative traversal", lambda b, s: _image("../../../etc/passwd"), 403),
    ("outside the roots", lambda b, s: _image("/etc/hostname"), 403),
    ("link pointing out", lambda b, s: _image(str(b / "link-out.tif")), 403),
    ("remote http", lambda b, s: _image("http://example.com/a.tif"), 400),
    ("ftp", lambda b, s: _image("ftp://example.com/a.tif"), 400),
    ("s3", lambda b, s: _image("s3://bucket/a.tif"), 400),
    ("gdal vsicurl", lambda b, s: _image("/vsicurl/http://example.com/a.tif"), 400),
    ("remote file url", lambda b, s: _image("file://otherhost/data/a.tif"), 400),
    ("missing", lambda b, s: _image(str(b / "missing.tif")), 422),
    ("not a raster", lambda b, s: _image(str(b / "text.tif")), 422),
    ("no crs", lambda b, s: _image(str(b / "nocrs.tif")), 422),
    ("vrt", lambda b, s: _image(str(b / "scene.vrt")), 422),
    ("decompression bomb", lambda b, s: _image(str(b / "bomb.tif")), 413),
    (
        "reference not a vector",
        lambda b, s: {**_image(str(s / "image.tif")), "reference": {"href": str(b / "notes.txt")}},
        422,
    ),
    (
        "reference without lines",
        lambda b, s: {**_image(str(s / "image.tif")), "reference": {"href": str(b / "points.geojson")}},
        422,
    ),
    ("resolution too fine", lambda b, s: {**_image(str(s / "image.tif")), "resolution": 1}, 422),
    ("resolution too coarse", lambda b, s: {**_image(str(s / "image.tif")), "resolution": 9}, 422),
    (
        "unknown operating point",
        lambda b, s: {**_image(str(s / "image.tif")), "operating_point": "fast"},
        422,
    ),
    ("unknown input", lambda b, s: {**_image(str(s / "image.tif")), "colour": "red"}, 422),
    (
        "dsm without dem",
        lambda b, s: {**_image(str(s / "image.tif")), "dsm": {"href": str(s / "dsm.tif")}},
        422,
    ),
    ("no image", lambda b, s: {"resolution": 4}, 422),
    ("unknown detector", lambda b, s: {**_image(str(s / "image.tif")), "detector": "neural"}, 422),
    (
        "detector not a model",
        lambda b, s: {**_image(str(s / "image.tif")), "detector": {"href": str(b / "text.onnx")}},
        422,
    ),
    (
        "detector of the wrong shape",
        lambda b, s: {**_image(str(s / "image.tif")), "detector": {"href": str(b / "four-bands.onnx")}},
        422,
    ),
    (
        "detector missing",
        lambda b, s: {**_image(str(s / "image.tif")), "detector": {"href": str(b / "none.onnx")}},
        422,
    ),
    (
        "detector outside the roots",
        lambda b, s: {**_image(str(s / "image.tif")), "detector": {"href": "/etc/model.onnx"}},
        403,
    ),
    (
        "views not 1, 2, 4 or 8",
        lambda b, s: {**_image(str(s / "image.tif")), "detector": {"href": str(b / "lines.onnx")},
                      "views": 3},
        422,
    ),
    (
        "second resolution with a model",
        lambda b, s: {
            **_image(str(s / "image.tif")),
            "detector": {"href": str(b / "lines.onnx")},
            "second_resolution": 8,
        },
        422,
    ),
]


@pytest.mark.parametrize(("name", "make", "status"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_without_a_trace(server, bad, small, name, make, status):
    store = server.store()
    before_jobs, before_files = store.list_jobs(limit=1)[1], files_under(server.data_dir)
    with server.client(ALPHA) as c:
        r = submit(c, make(bad, small))
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert r.json()["status"] == status and r.json()["detail"]
    assert store.list_jobs(limit=1)[1] == before_jobs
    assert files_under(server.data_dir) == before_files


@pytest.mark.parametrize(
    ("body", "status"),
    [
        ({"outputs": {"nonsense": {}}}, 400),
        ({"outputs": {"roads": {}, "overlay": {}}, "response": "raw"}, 400),
        ({"outputs": {"roads": {"transmissionMode": "carrier-pigeon"}}}, 422),
        ({"subscriber": {"successUri": "ftp://example.com/x"}}, 422),
        ({"response": "nonsense"}, 422),
    ],
)
def test_bad_request_options(server, small, body, status):
    with server.client(ALPHA) as c:
        before = server.store().list_jobs(limit=1)[1]
        r = submit(c, _image(str(small / "image.tif")), **body)
        assert r.status_code == status, r.text
        assert server.store().list_jobs(limit=1)[1] == before


def test_unknown_process_and_job(server):
    with server.client(ALPHA) as c:
        r = c.post("/processes/no-such/execution", json={"inputs": {}})
        assert r.status_code == 404 and r.json()["type"].endswith("no-such-process")
        assert c.get("/processes/no-such").status_code == 404
        for path in ("/jobs/0123", "/jobs/0123/results", "/jobs/0123/results/roads"):
            assert c.get(path).status_code == 404
        assert (
            c.post(
                "/processes/road-extraction/execution",
                content=b"{not json",
                headers={"Content-Type": "application/json"},
            ).status_code
            == 422
        )


def test_resolve_href_unit(tmp_path, data_root):
    roots = [data_root]
    small_image = data_root / "small" / "image.tif"
    assert resolve_href(str(small_image), roots=roots, owner="o", store=None) == small_image.resolve()
    assert resolve_href("small/image.tif", roots=roots, owner="o", store=None) == small_image.resolve()
    assert resolve_href(f"file://{small_image}", roots=roots, owner="o", store=None) == small_image.resolve()
    with pytest.raises(InputRefusedError):
        resolve_href(str(small_image), roots=[], owner="o", store=None)
    with pytest.raises(BadRequestError):
        resolve_href("data:,hello", roots=roots, owner="o", store=None)
    with pytest.raises(InvalidInputError):
        resolve_href(str(data_root / "small"), roots=roots, owner="o", store=None)  # a folder


def test_detector_choices_run(server, bad, small):
    """A model file under a data root is the job's evidence; ``classic`` is the line detector."""
    with server.client(ALPHA) as c:
        ids = {}
        for kind, d, views in (("classic", "classic", 1), ("file", {"href": str(bad / "lines.onnx")}, 8)):
            ids[kind] = submit(c, {**_image(str(small / "image.tif")), "detector": d,
                                   "views": views}).json()["jobID"]
        for kind, job_id in ids.items():
            assert wait_job(c, job_id)["status"] == "successful", kind
            roads = c.get(f"/jobs/{job_id}/results/roads").json()
            meta = roads["delineate"]
            if kind == "classic":
                assert "detector" not in meta
            else:
                assert meta["detector"]["kind"] == "learned"
                assert meta["detector"]["resolution_m"] == 2.0 and meta["detector"]["views"] == 8
            assert roads["features"]
