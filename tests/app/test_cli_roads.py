from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid, write_raster

UTM = CRS.from_epsg(32618)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "delineate.app.cli", "roads", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    from delineate.core.synth import generate_scene

    return generate_scene(tmp_path_factory.mktemp("scene"), seed=3, size=512, resolution=2.0).outdir


def _one_line_exit_2(r: subprocess.CompletedProcess[str], mentions: str) -> None:
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error:"), r.stderr
    assert mentions in r.stderr and "Traceback" not in r.stderr


def test_graph_job_writes_geojson_gpkg_report_and_picture(tmp_path, scene):
    out = tmp_path / "roads.geojson"
    r = run(str(scene / "image.tif"), "-o", str(out), "--gpkg", str(tmp_path / "roads.gpkg"),
            "--report", str(tmp_path / "report.json"), "--overlay", str(tmp_path / "roads.png"),
            "--reference", str(scene / "reference.geojson"), "-q")
    assert r.returncode == 0, r.stderr
    g = RoadGraph.read_geojson(out)
    assert g.n_edges > 0 and g.metadata["stage"] == "graph"
    assert all(0 <= d["confidence"] <= 1 for *_, d in g.edges())
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["evaluation"]["completeness"] > 0.3 and "counts" in report
    assert (tmp_path / "roads.gpkg").stat().st_size > 0
    assert r.stderr == ""  # -q: no progress, no summary
    _check_picture(tmp_path / "roads.png", scene / "image.tif", g)


def _check_picture(png: Path, image: Path, g: RoadGraph) -> None:
    """A readable size, and coloured (not grey) pixels along most of the graph's edges."""
    import cv2

    from delineate.core.render import READABLE_SIDE, image_grid
    from delineate.core.vector import reproject

    img = cv2.imread(str(png))
    grid = image_grid(image, min_side=READABLE_SIDE)
    assert img.shape[:2] == grid.shape and max(img.shape[:2]) >= READABLE_SIDE
    lines = reproject([d["geometry"] for *_, d in g.edges()], g.crs, grid.crs)
    hits = total = 0
    for line in lines:
        for f in np.linspace(0.05, 0.95, 10):
            p = line.interpolate(f, normalized=True)
            row, col = (int(v) for v in grid.rowcol(p.x, p.y))
            if not (0 <= row < img.shape[0] and 0 <= col < img.shape[1]):
                continue
            patch = img[max(0, row - 1):row + 2, max(0, col - 1):col + 2].astype(int)
            total += 1
            hits += bool(((patch.max(axis=2) - patch.min(axis=2)) > 60).any())  # coloured, not grey
    assert total > 20 and hits >= 0.7 * total, (hits, total)  # dubious edges are dashed
    grey = img.astype(int)
    assert ((grey.max(axis=2) - grey.min(axis=2)) > 60).mean() < 0.2  # the image stays visible


def test_segments_stage_and_debug_dir(tmp_path, scene):
    r = run(str(scene / "image.tif"), "-o", str(tmp_path / "segs.geojson"), "--stage", "segments",
            "--debug-dir", str(tmp_path / "debug"))
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "segs.geojson").read_text())
    assert doc["delineate"]["stage"] == "segments" and doc["features"]
    assert {p.name for p in (tmp_path / "debug").iterdir()} >= {
        "mask.tif", "rpaths.geojson", "road_segs.geojson", "rejected_segs.geojson"}


def _grid(n: int = 128) -> Grid:
    return Grid(UTM, Affine(4, 0, 420000, 0, -4, 4510000), n, n)


def test_not_a_raster(tmp_path):
    bad = tmp_path / "x.tif"
    bad.write_text("hello")
    _one_line_exit_2(run(str(bad), "-o", str(tmp_path / "o.geojson")), "not a readable raster")
    assert not (tmp_path / "o.geojson").exists()


def test_no_crs_refused_unless_pixel_crs(tmp_path):
    img = (np.random.default_rng(0).random((128, 128)) * 255).astype(np.uint8)
    path = write_raster(tmp_path / "nocrs.tif", img, Grid(None, Affine(4, 0, 0, 0, -4, 0), 128, 128))
    _one_line_exit_2(run(str(path), "-o", str(tmp_path / "o.geojson")), "no CRS")
    r = run(str(path), "-o", str(tmp_path / "o.geojson"), "--pixel-crs", "EPSG:32618", "-q")
    assert r.returncode == 0, r.stderr


def test_pictures_of_an_image_without_crs_use_the_assumed_one(tmp_path, scene):
    """--pixel-crs reaches the overlay and the debug pictures too (they were refused after the job)."""
    import rasterio

    with rasterio.open(scene / "image.tif") as ds:
        img, transform = ds.read(1), ds.transform
    path = write_raster(tmp_path / "nocrs.tif", img, Grid(None, transform, img.shape[1], img.shape[0]))
    r = run(str(path), "-o", str(tmp_path / "o.geojson"), "--pixel-crs", "EPSG:32618",
            "--overlay", str(tmp_path / "o.png"), "--debug-dir", str(tmp_path / "dbg"),
            "--report", str(tmp_path / "r.json"), "-q")
    assert r.returncode == 0, r.stderr
    g = RoadGraph.read_geojson(tmp_path / "o.geojson")
    assert g.n_edges > 0 and (tmp_path / "r.json").exists()
    _check_picture(tmp_path / "o.png", scene / "image.tif", g)  # the same place as on the georeferenced image
    assert {"mask.png", "rpaths.png", "road_segs.png"} <= {f.name for f in (tmp_path / "dbg").iterdir()}


def test_all_nodata(tmp_path):
    path = write_raster(tmp_path / "nd.tif", np.zeros((128, 128), np.uint8), _grid(), nodata=0)
    _one_line_exit_2(run(str(path), "-o", str(tmp_path / "o.geojson")), "no valid pixels")


@pytest.mark.parametrize(("shape", "what"), [((1, 5000), "too thin"), ((5000, 1), "too thin"),
                                             ((1, 1), "too small")])
@pytest.mark.parametrize(("detector", "need"), [("auto", "16 m (16 px of this image)"),  # learned at 1 m
                                                ("classic", "76 m (76 px of this image)")])
def test_an_image_too_small_for_line_detection_says_so_with_the_minimum(tmp_path, shape, what, detector,
                                                                          need):
    h, w = shape
    path = write_raster(tmp_path / "odd.tif", np.full((h, w), 120, np.uint8),
                        Grid(UTM, Affine(1, 0, 500_000, 0, -1, 4_500_000), w, h))
    r = run(str(path), "-o", str(tmp_path / "o.geojson"), "--detector", detector)
    _one_line_exit_2(r, what)
    assert f"{h} × {w} px" in r.stderr and f"at least {need}" in r.stderr and "nodata" not in r.stderr
    assert not (tmp_path / "o.geojson").exists()


@pytest.mark.parametrize(("detector", "side"), [("classic", 76), ("learned", 16)])
def test_an_image_at_the_minimum_runs_and_one_pixel_less_is_refused(tmp_path, detector, side):
    grid = Grid(UTM, Affine(1, 0, 500_000, 0, -1, 4_500_000), 300, side)
    rng = np.random.default_rng(1)
    img = rng.integers(80, 100, (3, side, 300), dtype=np.uint8)
    img[:, side // 2 - 3:side // 2 + 3] = 200  # a 6 m road along the strip
    write_raster(tmp_path / "strip.tif", img, grid, colorinterp=["red", "green", "blue"])
    r = run(str(tmp_path / "strip.tif"), "-o", str(tmp_path / "o.geojson"), "--detector", detector, "-q")
    assert r.returncode == 0, r.stderr
    assert RoadGraph.read_geojson(tmp_path / "o.geojson").metadata["stage"] == "graph"
    thinner = Grid(UTM, grid.transform, 300, side - 1)
    write_raster(tmp_path / "thinner.tif", img[:, :side - 1], thinner, colorinterp=["red", "green", "blue"])
    _one_line_exit_2(run(str(tmp_path / "thinner.tif"), "-o", str(tmp_path / "t.geojson"), "--detector",
                         detector), "too thin")


def test_views_average_the_learned_detector_over_flips_and_turns(tmp_path):
    grid = Grid(UTM, Affine(1, 0, 500_000, 0, -1, 4_500_000), 240, 96)
    rng = np.random.default_rng(2)
    img = rng.integers(80, 100, (3, 96, 240), dtype=np.uint8)
    img[:, 45:51] = 200  # a 6 m road along the strip
    write_raster(tmp_path / "strip.tif", img, grid, colorinterp=["red", "green", "blue"])
    for views in ("1", "8"):
        out = tmp_path / f"v{views}.geojson"
        r = run(str(tmp_path / "strip.tif"), "-o", str(out), "--detector", "learned", "--views", views, "-q")
        assert r.returncode == 0, r.stderr
        g = RoadGraph.read_geojson(out)
        assert g.metadata["detector"]["views"] == int(views) and g.total_length() > 150
    default = tmp_path / "default.geojson"
    assert run(str(tmp_path / "strip.tif"), "-o", str(default), "-q").returncode == 0
    assert RoadGraph.read_geojson(default).metadata["detector"]["views"] == 1
    _one_line_exit_2(run(str(tmp_path / "strip.tif"), "-o", str(tmp_path / "v3.geojson"), "--views", "3"),
                     "--views")


def test_blank_image_gives_empty_collection_and_a_warning(tmp_path):
    path = write_raster(tmp_path / "blank.tif", np.full((128, 128), 77, np.uint8), _grid())
    out = tmp_path / "o.geojson"
    r = run(str(path), "-o", str(out), "-q")
    assert r.returncode == 0 and "warning" in r.stderr
    assert [f for f in json.loads(out.read_text())["features"] if f["properties"]["kind"] == "road"] == []


def test_five_bands(tmp_path):
    path = write_raster(tmp_path / "five.tif", np.zeros((5, 128, 128), np.uint8), _grid())
    _one_line_exit_2(run(str(path), "-o", str(tmp_path / "o.geojson")), "5 data bands")


@pytest.mark.parametrize("res", ["0.5", "9"])
def test_resolution_outside_1_to_8(tmp_path, res, scene):
    _one_line_exit_2(run(str(scene / "image.tif"), "-o", str(tmp_path / "o.geojson"), "--resolution", res),
                     "--resolution")


def test_the_classic_detector_under_2_m_is_refused(tmp_path, scene):
    out = tmp_path / "o.geojson"
    for extra in (["--detector", "classic"], ["--second-resolution", "4"]):
        _one_line_exit_2(run(str(scene / "image.tif"), "-o", str(out), "--resolution", "1", *extra),
                         "line detector works at 2–8 m")
        assert not out.exists()
    _one_line_exit_2(run(str(scene / "image.tif"), "-o", str(out), "--second-resolution", "1"),
                     "--second-resolution")


def test_sixteen_bit_and_float(tmp_path, scene):
    import rasterio

    with rasterio.open(scene / "image.tif") as ds:
        data, grid = ds.read(1), Grid(UTM, ds.transform, ds.width, ds.height)
    for dtype, scale in (("uint16", 257), ("float32", 1 / 255)):
        path = write_raster(tmp_path / f"{dtype}.tif", (data.astype(np.float64) * scale).astype(dtype), grid)
        r = run(str(path), "-o", str(tmp_path / f"{dtype}.geojson"), "-q")
        assert r.returncode == 0, r.stderr
        assert RoadGraph.read_geojson(tmp_path / f"{dtype}.geojson").n_edges > 0


def test_existing_output_needs_overwrite(tmp_path, scene):
    out = tmp_path / "o.geojson"
    out.write_text("{}")
    _one_line_exit_2(run(str(scene / "image.tif"), "-o", str(out)), "exists")
    assert out.read_text() == "{}"


@pytest.mark.parametrize("where", ["under a file", "unwritable folder", "unwritable debug dir"])
def test_an_output_that_cannot_be_written_is_refused_before_the_work(tmp_path, scene, where):
    """One line and exit 2 at once, not an internal error after the job with some outputs written."""
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    out = tmp_path / "roads.geojson"
    args = [str(scene / "image.tif"), "-o", str(out)]
    if where == "under a file":
        args += ["--report", str(blocker / "report.json")]
    elif where == "unwritable folder":  # /proc takes no new files, not even from root
        args += ["--report", "/proc/delineate-report.json"]
    else:
        args += ["--debug-dir", "/proc/delineate-debug"]
    _one_line_exit_2(run(*args), "cannot write")
    assert not out.exists() and sorted(tmp_path.iterdir()) == [blocker]


def test_a_tiny_image_gets_a_readable_picture(tmp_path):
    """A 20 × 20 image (just above the 38 m line detection needs at 2 m): the picture is enlarged past
    the reader's 8× by repeating pixels, not refused."""
    import cv2

    from delineate.core.render import READABLE_SIDE

    grid = Grid(UTM, Affine(2.0, 0, 500_000, 0, -2.0, 4_500_000), 20, 20)
    img = np.full((20, 20), 90, np.uint8)
    img[:, 10] = 200  # a light line down the middle
    write_raster(tmp_path / "tiny.tif", img, grid)
    r = run(str(tmp_path / "tiny.tif"), "-o", str(tmp_path / "t.geojson"), "--resolution", "2",
            "--overlay", str(tmp_path / "t.png"), "--report", str(tmp_path / "t.json"), "-q")
    assert r.returncode == 0, r.stderr
    pic = cv2.imread(str(tmp_path / "t.png"))
    assert pic.shape[:2] == (READABLE_SIDE, READABLE_SIDE)
    row = pic[READABLE_SIDE - 20, :, 0].astype(int)  # below the legend: the light line, in the middle
    assert abs(int(np.argmax(row)) - READABLE_SIDE // 2) < READABLE_SIDE // 10 and row.max() - row.min() > 20
    assert json.loads((tmp_path / "t.json").read_text())["counts"] is not None


def _run_on_a_terminal(*args: str) -> tuple[int, str]:
    """Run ``delineate roads`` with stderr on a pseudo-terminal; its exit code and what it drew there."""
    import os
    import pty

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "delineate.app.cli", "roads", *args],
                            stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=300), b"".join(chunks).decode(errors="replace")


def test_progress_bars_on_a_terminal_per_stage_and_tile_silenced_by_q(tmp_path, scene):
    image = str(scene / "image.tif")
    code, shown = _run_on_a_terminal(image, "-o", str(tmp_path / "a.geojson"), "--tile-px", "128",
                                     "--workers", "1")
    assert code == 0, shown
    assert "LD tiles" in shown and "100%" in shown and "linking ..." in shown  # a bar per tile, then lines
    code, shown = _run_on_a_terminal(image, "-o", str(tmp_path / "b.geojson"), "--tile-px", "128",
                                     "--workers", "1", "-q")
    assert code == 0 and shown == "", shown


@pytest.mark.parametrize("stage", ["graph", "segments"])
def test_report_at_an_operating_point_with_unbounded_parameters(tmp_path, scene, stage):
    """`complete` leaves some bounds off (infinite): the report writes them as null, as the GeoJSON does."""
    out, rep = tmp_path / "roads.geojson", tmp_path / "report.json"
    r = run(str(scene / "image.tif"), "-o", str(out), "--report", str(rep), "--stage", stage,
            "--operating-point", "complete", "-q")
    assert r.returncode == 0, r.stderr
    report = json.loads(rep.read_text())  # strict JSON: no Infinity / NaN tokens
    member = json.loads(out.read_text())["delineate"]
    sf = report["parameters"]["ld"]["sf"] if stage == "graph" else report["parameters"]["sf"]
    assert sf["track"]["min_snr"] is None  # infinite: off at `complete`
    assert report["parameters"] == member["parameters"]
    assert "Infinity" not in rep.read_text() and "NaN" not in rep.read_text()
