from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
import shapely
from affine import Affine
from cliassert import assert_user_error
from click.testing import CliRunner
from pyproj import CRS
from shapely import LineString

from delineate.app.cli.main import cli
from delineate.core.raster import Grid, write_raster
from delineate.core.vector import Feature, write_geojson

UTM11 = CRS.from_epsg(32611)
X0, Y0 = 660_000.0, 4_011_000.0
REF = [LineString([(X0, Y0), (X0 + 300, Y0)]), LineString([(X0 + 150, Y0 - 100), (X0 + 150, Y0 + 100)]),
       LineString([(X0, Y0 + 200), (X0 + 300, Y0 + 200)])]
DER = [shapely.affinity.translate(REF[0], 0, 2), shapely.affinity.translate(REF[1], 2, 0),
       LineString([(X0, Y0 - 150), (X0 + 200, Y0 - 150)])]


@pytest.fixture
def files(tmp_path):
    ref, der = tmp_path / "ref.geojson", tmp_path / "der.geojson"
    write_geojson(ref, [Feature(g) for g in REF], crs=UTM11)
    write_geojson(der, [Feature(g) for g in DER], crs=UTM11)
    return tmp_path, der, ref


def _run(*args):
    return CliRunner().invoke(cli, ["evaluate", *map(str, args)])




def test_report_goes_to_stdout_without_output(files):
    _, der, ref = files
    result = _run(der, ref)
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["inputs"]["metric_crs"] == "EPSG:32611" and doc["inputs"]["tolerance_m"] == 8.0
    assert doc["completeness"] == pytest.approx(500 / 800, abs=1e-3)
    assert doc["correctness"] == pytest.approx(500 / 700, abs=1e-3)
    assert 0 < doc["apls"]["apls"] < 1


def test_outputs_summary_and_quiet(files):
    tmp, der, ref = files
    out, pieces, overlay = tmp / "report.json", tmp / "pieces.geojson", tmp / "overlay.png"
    result = _run(der, ref, "-o", out, "--pieces", pieces, "--overlay", overlay,
                  "--tolerance-m", 5, "--apls-snap-m", 3)
    assert result.exit_code == 0, result.stderr
    assert len(result.stdout.strip().splitlines()) == 1 and "completeness" in result.stdout
    doc = json.loads(out.read_text())
    assert doc["inputs"]["tolerance_m"] == 5.0
    assert doc["apls"]["parameters"]["max_snap_dist_m"] == 3.0
    gj = json.loads(pieces.read_text())
    classes = {f["properties"]["class"] for f in gj["features"]}
    assert classes == {"tp", "fp", "fn"}
    fn = sum(f["properties"]["length_m"] for f in gj["features"] if f["properties"]["class"] == "fn")
    assert fn == pytest.approx(doc["lengths_m"]["fn"], abs=0.01)
    assert gj["delineate"]["evaluation"]["tolerance_m"] == 5.0
    img = cv2.imread(str(overlay))
    assert img is not None and max(img.shape[:2]) == 1600
    quiet = _run(der, ref, "-o", out, "--overwrite", "-q")
    assert quiet.exit_code == 0 and quiet.stdout == "" and quiet.stderr == ""


def test_overlay_over_an_image(files):
    tmp, der, ref = files
    grid = Grid(UTM11, Affine(0.5, 0, X0 - 50, 0, -0.5, Y0 + 250), 800, 900)
    tif = tmp / "ortho.tif"
    write_raster(tif, np.full(grid.shape, 100, np.uint8), grid)
    png = tmp / "o.png"
    result = _run(der, ref, "-o", tmp / "r.json", "--overlay", png, "--image", tif)
    assert result.exit_code == 0, result.stderr
    assert cv2.imread(str(png)).shape[:2] == (900, 800)


def test_dont_evaluate_option(files):
    tmp, der, ref = files
    region = tmp / "region.geojson"
    write_geojson(region, [Feature(shapely.box(X0 - 10, Y0 + 150, X0 + 400, Y0 + 250))], crs=UTM11)
    doc = json.loads(_run(der, ref, "--dont-evaluate", region).stdout)
    assert doc["lengths_m"]["removed_by_dont_evaluate"]["reference"] == pytest.approx(300, abs=0.01)
    assert doc["completeness"] == pytest.approx(1.0, abs=1e-6)


def _garbage(tmp: Path) -> dict[str, Path]:
    out = {}
    out["not_json"] = tmp / "not.geojson"
    out["not_json"].write_text("this is not json")
    out["not_vector"] = tmp / "not.gpkg"
    out["not_vector"].write_bytes(b"\x00\x01 not a geopackage")
    out["points"] = tmp / "points.geojson"
    write_geojson(out["points"], [Feature(shapely.Point(X0, Y0))], crs=UTM11)
    out["unknown_crs"] = tmp / "unknown.geojson"
    out["unknown_crs"].write_text(json.dumps({
        "type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "EPSG:999999"}},
        "features": [{"type": "Feature", "properties": {},
                      "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}]}))
    out["not_lonlat"] = tmp / "utm_without_crs.geojson"
    out["not_lonlat"].write_text(json.dumps({
        "type": "FeatureCollection",
        "features": [{"type": "Feature", "properties": {},
                      "geometry": {"type": "LineString", "coordinates": [[X0, Y0], [X0 + 9, Y0]]}}]}))
    return out


@pytest.mark.parametrize(("case", "mentions"), [
    ("missing", "does not exist"), ("not_json", "not GeoJSON"), ("not_vector", "not a readable"),
    ("points", "no line features"), ("unknown_crs", "unknown CRS"), ("not_lonlat", "not lon/lat")])
@pytest.mark.parametrize("side", ["derived", "reference"])
def test_bad_inputs_give_one_line_and_exit_2(files, case, mentions, side):
    tmp, der, ref = files
    bad = _garbage(tmp).get(case, tmp / "missing.geojson")
    out = tmp / "report.json"
    args = (bad, ref) if side == "derived" else (der, bad)
    result = _run(*args, "-o", out, "--pieces", tmp / "p.geojson", "--overlay", tmp / "o.png")
    assert_user_error(result, mentions=mentions)
    assert not out.exists() and not (tmp / "p.geojson").exists() and not (tmp / "o.png").exists()
    # the progress lines (stderr is no terminal here) stopped with the failed work
    assert [t for t in threading.enumerate() if t.name == "delineate-progress"] == []


@pytest.mark.parametrize(("extra", "mentions"), [
    (["--tolerance-m", "-1"], "--tolerance-m"), (["--tolerance-m", "0"], "--tolerance-m"),
    (["--tolerance-m", "nan"], "--tolerance-m"), (["--apls-snap-m", "-4"], "--apls-snap-m"),
    (["--tolerance-m", "abc"], "--tolerance-m"), (["--image", "IMG"], "--overlay")])
def test_bad_options_give_one_line_and_exit_2(files, extra, mentions):
    tmp, der, ref = files
    extra = [str(ref) if e == "IMG" else e for e in extra]
    result = _run(der, ref, "-o", tmp / "r.json", *extra)
    assert_user_error(result, mentions=mentions)
    assert not (tmp / "r.json").exists()


def test_existing_outputs_need_overwrite(files):
    tmp, der, ref = files
    for flag, name in (("-o", "r.json"), ("--pieces", "p.geojson"), ("--overlay", "o.png")):
        target = tmp / name
        target.write_text("keep me")
        result = _run(der, ref, flag, target)
        assert_user_error(result, mentions="--overwrite")
        assert target.read_text() == "keep me"
    assert _run(der, ref, "-o", tmp / "r.json", "--overwrite").exit_code == 0
    assert json.loads((tmp / "r.json").read_text())["completeness"] > 0


def test_bad_dont_evaluate_and_image_files(files):
    tmp, der, ref = files
    bad = _garbage(tmp)
    assert_user_error(_run(der, ref, "--dont-evaluate", ref), mentions="no polygon")
    assert_user_error(_run(der, ref, "--dont-evaluate", bad["not_json"]), mentions="not GeoJSON")
    png = tmp / "o.png"
    assert_user_error(_run(der, ref, "-o", tmp / "r.json", "--overlay", png, "--image",
                            bad["not_json"]), mentions="raster")
    assert not png.exists() and not (tmp / "r.json").exists()
    assert_user_error(_run(der, ref, "-o", ref, "--overwrite"), mentions="input")


def test_the_installed_command_end_to_end(files):
    tmp, der, ref = files
    exe = shutil.which("delineate") or str(Path(sys.executable).with_name("delineate"))
    ok = subprocess.run([exe, "evaluate", str(der), str(ref)], capture_output=True, text=True,
                        timeout=120)
    assert ok.returncode == 0 and json.loads(ok.stdout)["completeness"] > 0
    bad = subprocess.run([exe, "evaluate", str(tmp / "nope.geojson"), str(ref), "-o",
                          str(tmp / "r.json")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "Traceback" not in bad.stderr and not (tmp / "r.json").exists()
