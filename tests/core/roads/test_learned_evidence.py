"""The road job on learned evidence: a road model's probability through MASK, SF and SNL, and --detector."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from affine import Affine
from pyproj import CRS
from shapely import LineString

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.evaluation import evaluate
from delineate.core.raster import Grid, write_raster
from delineate.core.roads.detector import testing
from delineate.core.roads.job import (
    GradeParams,
    extract_roads,
    operating_point,
    resolve_detector,
    road_params,
)
from delineate.core.roads.paths import RPath
from delineate.core.roads.probability_filter import ProbabilityParams, centre_lines, probability_filter
from delineate.core.roads.semantic_filter import Rejection

UTM = CRS.from_epsg(32618)
#: a cross and a bend, in pixel (row, col) of a 512² image at 1 m
ROADS = [np.array([[256, 0], [256, 511]]), np.array([[0, 100], [511, 140]]),
         np.array([[60, 300], [200, 420], [400, 480]])]


def _scene(path: Path, resolution: float = 1.0,
           roads: list[np.ndarray] = ROADS) -> tuple[Path, list[LineString]]:
    """Dark 3-px roads on a bright noisy field (what the test line model detects), as RGB."""
    img = np.full((512, 512), 200, np.uint8)
    for rc in roads:
        cv2.polylines(img, [rc[:, ::-1].astype(np.int32)], False, 40, 3)
    img = np.clip(img + np.random.default_rng(0).normal(0, 5, img.shape), 0, 255).astype(np.uint8)
    grid = Grid(UTM, Affine(resolution, 0, 420000, 0, -resolution, 4510000), 512, 512)
    write_raster(path, np.stack([img] * 3), grid, overwrite=True)
    lines = []
    for rc in roads:
        x, y = grid.xy(rc[:, 0].astype(float), rc[:, 1].astype(float))
        lines.append(LineString(np.column_stack([x, y])))
    return path, lines


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("learned")
    image, roads = _scene(folder / "roads.tif")
    model = testing.line_model(folder / "line.onnx")
    return image, roads, model


def test_the_centre_lines_of_a_probability_run_along_the_road_and_its_region_is_the_evidence():
    prob = np.zeros((64, 64), np.float32)
    prob[30:35, 5:60] = 0.9  # a 5-px road
    prob[10, 10] = 0.95  # a speck
    prob[45:48, 5:60] = 0.35  # under the low threshold: nothing
    mask, region = centre_lines(prob, None, threshold=0.5, params=ProbabilityParams())
    rows, cols = np.nonzero(mask)
    assert set(rows) <= {31, 32, 33} and (rows == 32).mean() > 0.9 and cols.min() <= 8 and cols.max() >= 56
    assert region[30:35, 5:60].all() and not region[10, 10] and not region[45:48].any()


def test_a_seg_is_scored_by_its_mean_probability_and_judged_by_it_and_its_length():
    prob = np.zeros((64, 200), np.float32)
    prob[20:24, :] = 0.9
    prob[40:44, :] = 0.45
    region = prob > 0.3
    paths = [RPath(np.arange(150), np.column_stack([np.full(150, 21.5), np.arange(20, 170)]).astype(float)),
             RPath(np.arange(150), np.column_stack([np.full(150, 41.5), np.arange(20, 170)]).astype(float)),
             RPath(np.arange(4), np.column_stack([np.full(4, 21.5), np.arange(180, 184)]).astype(float))]
    segs = probability_filter(paths, prob, region, threshold=0.5, resolution_m=2.0,
                              params=ProbabilityParams(), image_box=(0, 0, 64, 200))
    assert segs[0].accepted and segs[0].scores.probability == pytest.approx(0.9, abs=0.01)
    assert segs[0].scores.width_m == pytest.approx(8.0, abs=2.1)  # 4 px at 2 m
    assert segs[1].reasons == (Rejection.LOW_PROBABILITY,)
    assert Rejection.SHORT in segs[2].reasons and not segs[2].accepted


def test_the_graph_on_learned_evidence_finds_the_roads_with_their_junction(files):
    image, roads, model = files
    params = road_params(image, detector=str(model))
    assert params.detector == str(model) and params.ld.resolution_m == 1.0  # the model's own grid
    assert params.ld.probability.low_factor == 0.45  # the learned table's hysteresis
    result = extract_roads(image, params=params)
    rep = evaluate(result.graph.lines(), roads, tolerance_m=4.0)
    assert rep.completeness > 0.95 and rep.correctness > 0.95
    degrees = [result.graph.graph.degree(v) for v in result.graph.graph.nodes]
    assert 4 in degrees  # the cross is one junction
    meta = result.graph.metadata
    assert meta["detector"]["kind"] == "learned" and meta["detector"]["path"] == model.name  # no server path
    for *_, d in result.graph.edges():
        assert 0.5 < d["probability"] <= 1 and 0.5 < d["probability_low"] <= 1
        # the weakest stretch's probability, times the MASK support (and a link's factor)
        expected = d["mask_support"] * d["probability_low"]
        assert d["confidence"] == pytest.approx(expected, abs=2e-3) or d["link"]
    assert all(s.scores.probability > 0.5 for s in result.ld.segments)


def test_a_short_spur_is_not_flagged_for_its_length_on_learned_evidence(files, tmp_path):
    # a main road and a 45 m stub off it: the stub is kept (strong); on learned evidence its length
    # is no flag (on the validation tiles that flag fell almost only on true roads), with the line
    # detector's grading it is a short dead end
    roads = [np.array([[256, 0], [256, 511]]), np.array([[256, 200], [211, 200]])]
    image, _ = _scene(tmp_path / "stub.tif", roads=roads)
    params = road_params(image, detector=str(files[2]))
    assert "short dead end" not in params.grading.flags and "unusual width" not in params.grading.flags
    for grading, flagged in ((params.grading, False), (GradeParams(), True)):
        graph = extract_roads(image, params=replace(params, grading=grading)).graph
        stubs = [d for u, v, _, d in graph.edges()
                 if min(graph.graph.degree(u), graph.graph.degree(v)) == 1 and d["geometry"].length < 60]
        assert len(stubs) == 1
        assert ("short dead end" in stubs[0]["flags"]) is flagged
    with pytest.raises(InvalidParameterError, match="grading flags"):
        GradeParams(flags=("looks odd",))


def test_the_classic_detector_ignores_any_model(files):
    image, _, _ = files
    params = road_params(image, detector="classic")
    assert params.detector == "classic" and params.ld.resolution_m == 4.0
    assert params.ld.probability.low_factor == 0.6  # the learned table stays off
    assert "detector" not in extract_roads(image, params=params).graph.metadata
    for kw in ({"resolution_m": 1.0}, {"resolution_m": 4.0, "second_resolution_m": 1.0}):
        with pytest.raises(InvalidParameterError, match="line detector works at 2–8 m"):
            road_params(image, detector="classic", **kw)
    assert road_params(image, detector=str(files[2]), resolution_m=1.0).ld.resolution_m == 1.0


def test_auto_takes_the_learned_detector_for_fine_images_only(files, tmp_path):
    image, _, _ = files
    coarse, _ = _scene(tmp_path / "coarse.tif", resolution=4.0)
    assert resolve_detector(coarse, "auto") == "classic"
    shipped = (Path(testing.__file__).parent / "models" / "roads_1m.onnx").is_file()
    assert resolve_detector(image, "auto") == ("learned" if shipped else "classic")
    # a second resolution is the line detector's multi-resolution integration
    assert road_params(image, detector="auto", second_resolution_m=8.0).detector == "classic"


def test_bad_detector_choices_are_refused(files, tmp_path):
    image, _, _ = files
    broken = tmp_path / "broken.onnx"
    broken.write_bytes(b"not a model")
    with pytest.raises(InvalidInputError, match=r"broken\.onnx"):
        resolve_detector(image, str(broken))
    with pytest.raises(InvalidParameterError, match="detector must be one of"):
        resolve_detector(image, "sharpest")
    with pytest.raises(InvalidParameterError, match="second resolution"):
        replace(operating_point("balanced", second_resolution_m=8.0), detector="learned")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "delineate.app.cli", "roads", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_detector_option(files, tmp_path):
    image, _, model = files
    out = tmp_path / "roads.geojson"
    r = _cli(str(image), "-o", str(out), "--detector", str(model), "-q")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc["delineate"]["detector"]["kind"] == "learned"
    assert sum(f["geometry"]["type"] == "LineString" for f in doc["features"]) >= 4
    wrong_shape = testing.line_model(tmp_path / "two_outputs.onnx", in_channels=4)
    for bad, says in ((str(wrong_shape), "two_outputs.onnx"), ("sharpest", "--detector")):
        r = _cli(str(image), "-o", str(tmp_path / "x.geojson"), "--detector", bad, "-q")
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("delineate: error:") and says in r.stderr
        assert not (tmp_path / "x.geojson").exists()
