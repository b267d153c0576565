"""``delineate roads IMAGE [MORE_IMAGES...] --dem DEM [--dsm DSM] [--las F] [--dem-units] [--ribbons]``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid, read_raster, write_raster


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "delineate.app.cli", "roads", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    from delineate.core.synth import generate_scene

    return generate_scene(tmp_path_factory.mktemp("scene3d"), seed=3, size=512, resolution=1.0).outdir


def run_here(*args: str) -> subprocess.CompletedProcess[str]:
    """The command in this process (click's runner): the same exit codes and stderr, without the start-up."""
    from click.testing import CliRunner

    from delineate.app.cli.main import cli

    res = CliRunner().invoke(cli, ["roads", *args])
    return subprocess.CompletedProcess(args, res.exit_code, res.stdout, res.stderr)


def _one_line_exit_2(r: subprocess.CompletedProcess[str], mentions: str) -> None:
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error:"), r.stderr
    assert mentions in r.stderr and "Traceback" not in r.stderr


def test_two_images_dem_dsm_ribbons_and_report(tmp_path, scene):
    second = read_raster(scene / "image.tif", resolution=1.5)
    write_raster(tmp_path / "second.tif", np.nan_to_num(second.data).astype(np.uint8), second.grid)
    out, ribbons, report = tmp_path / "roads.geojson", tmp_path / "ribbons.geojson", tmp_path / "report.json"
    r = run(str(scene / "image.tif"), str(tmp_path / "second.tif"), "-o", str(out),
            "--dem", str(scene / "dem.tif"), "--dsm", str(scene / "dsm.tif"), "--ribbons", str(ribbons),
            "--report", str(report), "--gpkg", str(tmp_path / "roads.gpkg"))
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stderr.strip().splitlines()[-1])
    assert summary["hra"]["counts"]["images"] == 2
    doc = json.loads(out.read_text())
    roads = [f for f in doc["features"] if f["properties"]["kind"] == "road"]
    assert roads and all(len(c) == 3 for f in roads for c in f["geometry"]["coordinates"])
    assert {"width_m", "length_3d_m", "grade_mean_pct", "visible_fraction", "occluded_fraction",
            "surface"} <= set(roads[0]["properties"])
    g = RoadGraph.read_geojson(out)
    assert g.metadata["z_units"] == "m" and g.metadata["hra"]["counts"]["edges"] == g.n_edges
    rib = json.loads(ribbons.read_text())
    assert len(rib["features"]) == g.n_edges and rib["features"][0]["geometry"]["type"] in ("Polygon",
                                                                                           "MultiPolygon")
    rep = json.loads(report.read_text())
    assert rep["hra"]["counts"]["edges"] == g.n_edges and "timings_s" in rep["hra"]


def test_without_dem_nothing_changes(tmp_path, scene):
    out = tmp_path / "o.geojson"
    r = run(str(scene / "image.tif"), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    roads = [f for f in doc["features"] if f["properties"]["kind"] == "road"]
    assert roads and all(len(c) == 2 for f in roads for c in f["geometry"]["coordinates"])
    assert "hra" not in doc["delineate"]


def _dem_far(tmp_path, scene) -> Path:
    dem = read_raster(scene / "dem.tif")
    t = dem.grid.transform
    far = Grid(dem.grid.crs, t.translation(30_000, 0) * t, dem.grid.width, dem.grid.height)
    return write_raster(tmp_path / "far.tif", dem.data, far, nodata=-9999.0)


def _dem_nocrs(tmp_path, scene) -> Path:
    dem = read_raster(scene / "dem.tif")
    return write_raster(tmp_path / "nocrs.tif", dem.data, Grid(None, dem.grid.transform, dem.grid.width,
                                                               dem.grid.height))


@pytest.mark.parametrize("case, mentions", [
    ("far", "does not cover"),
    ("nocrs", "no coordinate reference system"),
    ("units", "--dem-units"),
    ("missing", "does not exist"),
    ("dsm-alone", "--dsm needs --dem or --las"),
    ("ribbons-alone", "--ribbons needs --dem or --las"),
    ("two-images-alone", "more than one image needs --dem"),
    ("segments", "--dem/--las need --stage graph"),
])
def test_bad_inputs_one_line_exit_2_and_no_outputs(tmp_path, scene, case, mentions):
    out, ribbons = tmp_path / "o.geojson", tmp_path / "r.geojson"
    image = str(scene / "image.tif")
    args = {
        "far": ["--dem", str(_dem_far(tmp_path, scene)), "--ribbons", str(ribbons)],
        "nocrs": ["--dem", str(_dem_nocrs(tmp_path, scene))],
        "units": ["--dem", str(scene / "dem.tif"), "--dem-units", "furlong"],
        "missing": ["--dem", str(tmp_path / "missing.tif")],
        "dsm-alone": ["--dsm", str(scene / "dsm.tif")],
        "ribbons-alone": ["--ribbons", str(ribbons)],
        "two-images-alone": [image],
        "segments": ["--dem", str(scene / "dem.tif"), "--stage", "segments"],
    }[case]
    _one_line_exit_2(run_here(image, "-o", str(out), *args), mentions)
    assert not out.exists() and not ribbons.exists()


def test_existing_ribbons_output_needs_overwrite(tmp_path, scene):
    ribbons = tmp_path / "r.geojson"
    ribbons.write_text("{}")
    out = tmp_path / "o.geojson"
    _one_line_exit_2(run_here(str(scene / "image.tif"), "-o", str(out), "--dem", str(scene / "dem.tif"),
                              "--ribbons", str(ribbons)), "exists")
    assert ribbons.read_text() == "{}" and not out.exists()


@pytest.mark.realdata
def test_autzen_in_feet_with_a_las_file(tmp_path, data_path):
    pytest.importorskip("laspy")
    folder = data_path("elevation", "autzen")
    out = tmp_path / "autzen.geojson"
    r = run(str(folder / "autzen.jpg"), "-o", str(out), "--pixel-crs", str(folder / "autzen-srs.wkt"),
            "--las", str(folder / "autzen-thin.las"), "--ribbons", str(tmp_path / "ribbons.geojson"), "-q",
            "--workers", "1")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    z = [c[2] for f in doc["features"] if f["properties"]["kind"] == "road"
         for c in f["geometry"]["coordinates"]]
    assert z and min(z) >= 123.4 and max(z) <= 181.5  # the LAS's 406.6–593.7 ft, in metres
