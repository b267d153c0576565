"""The one road job (core.roads.run): what the CLI and the service both run, its checks and its report."""

from __future__ import annotations

import itertools
import json

import pytest

from delineate.core.errors import InvalidParameterError
from delineate.core.roads.job import operating_point
from delineate.core.roads.run import Output, RoadFiles, RoadJob, run_road_job
from delineate.core.stages import Stage
from delineate.core.synth import generate_scene


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    out = tmp_path_factory.mktemp("run-scene") / "rural"
    generate_scene(out, seed=2, size=512, resolution=2.0, kind="rural")
    return out


def test_the_graph_its_scores_and_every_file_in_one_report_shape(scene, tmp_path):
    stages = []
    job = RoadJob((str(scene / "image.tif"),), params=operating_point("balanced", resolution_m=4.0),
                  reference=str(scene / "reference.geojson"))
    files = RoadFiles(roads=tmp_path / "roads.geojson", gpkg=tmp_path / "roads.gpkg",
                      overlay=tmp_path / "roads.png", report=tmp_path / "report.json")
    result = run_road_job(job, files, progress=lambda s, d, t: stages.append(s))
    assert result.graph is not None and result.graph.n_edges > 0
    for path in files.paths():
        assert path.stat().st_size > 0, path
    report = json.loads((tmp_path / "report.json").read_text())
    assert report == json.loads(json.dumps(result.report))
    assert report["stage"] == "graph" and report["counts"]["snl_edges"] == result.graph.n_edges
    ev = report["evaluation"]
    assert ev["inputs"]["tolerance_m"] == 8.0 and 0.5 < ev["completeness"] <= 1.0
    assert result.scores()["quality"] == pytest.approx(ev["quality"])
    assert "hra" not in report  # no DEM, no 3-D refinement
    assert list(dict.fromkeys(stages)) == [Stage.LD_TILES, Stage.LINKING, Stage.EVALUATION, Stage.WRITING]


def test_road_segs_only(scene, tmp_path):
    job = RoadJob((str(scene / "image.tif"),), output=Output.SEGMENTS)
    result = run_road_job(job, RoadFiles(roads=tmp_path / "segs.geojson"))
    assert result.roads is None and result.graph is None and result.lines
    doc = json.loads((tmp_path / "segs.geojson").read_text())
    assert len(doc["features"]) == len(result.ld.segments) and result.report["stage"] == "segments"


@pytest.mark.parametrize(("kw", "message"), [
    ({"dsm": "dsm.tif"}, "dsm needs a DEM"),
    ({"dem_units": "ft"}, "dem_units needs a DEM"),
    ({"images": ("a.tif", "b.tif")}, "more than one image"),
    ({"dem": "dem.tif", "output": Output.SEGMENTS}, "needs the graph"),
    ({"tolerance_m": 0.0}, "tolerance"),
    ({"images": ()}, "needs an image"),
])
def test_inconsistent_jobs_are_refused_before_any_work(kw, message):
    kw = {"images": ("a.tif",), **kw}
    with pytest.raises(InvalidParameterError, match=message):
        RoadJob(**kw)


def test_every_process_is_declared_once_with_a_runner_and_its_stages():
    from delineate.app.jobs.worker import runner
    from delineate.schemas.processes import PROCESSES

    assert set(PROCESSES) == {"road-extraction", "stereo-matching", "evaluation"}
    for spec in PROCESSES.values():
        assert callable(runner(spec.id))
        assert all(Stage(s) for s in spec.stages), spec.id  # a name that is no Stage raises
        bars = list(spec.stages.values())
        assert bars[0][0] >= 0 and bars[-1][1] == 100
        assert all(a[1] <= b[0] for a, b in itertools.pairwise(bars)), "stages overlap"
