"""The QGIS plugin, headless: installed from its zip into a throwaway profile, run by ``qgis_process``.

Each algorithm runs against one live server on loopback (a small scene under its data roots;
files elsewhere, as the stereo pair's right image and the vector inputs, are uploaded); the
layers it writes must hold the service's own GeoJSON: the same features in the same order,
geometry within 1e-9° of its numbers, every property. The API key comes from the profile's
authentication database (an authcfg id on the command line, never the key). Skipped only when
QGIS is not installed (scripts/system-packages.sh installs it; CI sets DELINEATE_REQUIRE_QGIS=1).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rasterio
import shapely
from conftest import KEYS
from qgiskit import (
    REPO,
    Profile,
    finished,
    qgis_absent,
    qgis_process_binary,
    qgis_python_ok,
    read_layer,
    results_of,
)
from servicekit import Server, free_port

from delineate.app.api.deps import key_owner
from delineate.core.synth import generate_scene

if qgis_absent():
    if os.environ.get("DELINEATE_REQUIRE_QGIS"):
        pytest.fail("QGIS is not installed, and DELINEATE_REQUIRE_QGIS is set "
                    "(scripts/system-packages.sh installs qgis and python3-qgis)", pytrace=False)
    pytest.skip("QGIS is not installed (scripts/system-packages.sh installs qgis, python3-qgis)",
                allow_module_level=True)
BINARY = qgis_process_binary()

ALGORITHMS = ("delineate:extractroads", "delineate:evaluateroads", "delineate:traceroad",
              "delineate:stereomatches")
TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """A 256² scene at 2 m (roads, reference, don't-evaluate) under the server's data root."""
    root = tmp_path_factory.mktemp("qgis-root")
    generate_scene(root / "scene", seed=3, size=256, resolution=2.0)
    return root / "scene"


@pytest.fixture(scope="module")
def large_scene(scene) -> Path:
    """A 768² scene at 2 m beside `scene`: the classic detector at 2 m on the server's 256 px tiles makes
    a road job of nine LD tiles that outlasts the worker's heartbeats, so its statuses show progress
    between 0 and 100."""
    generate_scene(scene.parent / "large", seed=5, size=768, resolution=2.0)
    return scene.parent / "large"


@pytest.fixture(scope="module")
def right_image(tmp_path_factory, scene) -> Path:
    """The scene's image shifted 4 px left, outside the server's data roots (so it is uploaded)."""
    with rasterio.open(scene / "image.tif") as src:
        profile, data = src.profile, src.read()
    path = tmp_path_factory.mktemp("qgis-elsewhere") / "right.tif"
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(np.roll(data, -4, axis=2))
    return path


@pytest.fixture(scope="module")
def server(tmp_path_factory, scene) -> Any:
    """The module's one server: both API keys, one worker, LD tiles of 256 px."""
    srv = Server(tmp_path_factory.mktemp("qgis-served") / "data", roots=[scene.parent], keys=KEYS, workers=1,
                 env={"DELINEATE_TILE_PX": "256"})
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def qgis(tmp_path_factory) -> Profile:
    """A throwaway profile with the plugin installed from `make qgis-plugin`'s zip, and two authcfgs."""
    import importlib.util

    assert BINARY is not None, "python3-qgis is installed but qgis_process is not (install the qgis package)"
    assert qgis_python_ok(), "qgis_process is there but QGIS's Python bindings do not import (python3-qgis)"
    spec = importlib.util.spec_from_file_location("qgis_package", REPO / "qgis_plugin" / "package.py")
    assert spec is not None and spec.loader is not None
    package = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(package)
    built = package.build(tmp_path_factory.mktemp("qgis-dist"))
    profile = Profile(tmp_path_factory.mktemp("qgis-profile"), BINARY)
    profile.install(built)
    ids = profile.authcfg(KEYS[0], "not-a-key-of-this-server")
    profile.good, profile.wrong = ids[KEYS[0]], ids["not-a-key-of-this-server"]
    return profile


def latest_job(server: Server, process: str) -> dict[str, Any]:
    with server.client(KEYS[0]) as c:
        jobs = c.get("/jobs", params={"processID": process, "limit": 1}).json()["jobs"]
    assert jobs, f"no {process} job on the server"
    return dict(jobs[0])


def served(server: Server, job_id: str, name: str) -> dict[str, Any]:
    with server.client(KEYS[0]) as c:
        r = c.get(f"/jobs/{job_id}/results/{name}")
        assert r.status_code == 200, r.text
        return dict(r.json())


def same_value(got: Any, want: Any) -> bool:
    if want is None:
        return got is None or (isinstance(got, float) and math.isnan(got))
    if isinstance(want, (list, dict)):
        return isinstance(got, str) and json.loads(got) == want
    if isinstance(want, bool):
        return bool(got) == want and got in (0, 1, True, False)
    if isinstance(want, float):
        return isinstance(got, (int, float)) and got == pytest.approx(want, rel=1e-12, abs=1e-12)
    return bool(got == want)


def assert_layer_is(path: Path, features: list[dict[str, Any]]) -> None:
    """The layer at `path` holds `features` (GeoJSON): count, order, geometry within 1e-9, properties."""
    names, geoms, rows = read_layer(path)
    assert len(geoms) == len(features)
    wanted = {name for f in features for name in (f.get("properties") or {})}
    assert set(names) == wanted, (set(names) ^ wanted)
    for feature, geom, row in zip(features, geoms, rows, strict=True):
        want = shapely.get_coordinates(shapely.geometry.shape(feature["geometry"]), include_z=True)
        got = shapely.get_coordinates(geom, include_z=True)
        assert want.shape == got.shape
        np.testing.assert_allclose(np.nan_to_num(got), np.nan_to_num(want), rtol=0, atol=TOLERANCE)
        props = feature.get("properties") or {}
        for name, value in zip(names, row, strict=True):
            assert same_value(value, props.get(name)), (name, value, props.get(name))


def test_qgis_process_lists_the_providers_algorithms(qgis):
    listing = qgis.qgis_process("list")
    assert listing.returncode == 0, listing.stderr
    for algorithm in ALGORITHMS:
        assert algorithm in listing.stdout
    assert "Delineate" in listing.stdout


def test_extract_roads_layers_are_the_services_geojson(qgis, server, scene, tmp_path):
    run = qgis.run("delineate:extractroads", INPUT=scene / "image.tif", DEM=scene / "dem.tif",
                   DSM=scene / "dsm.tif", SERVER=server.base, AUTHCFG=qgis.good, RESOLUTION=4,
                   OPERATING_POINT=2, EDGES=tmp_path / "edges.gpkg", VERTICES=tmp_path / "vertices.gpkg",
                   REPORT=tmp_path / "report.json")
    done = finished(run)
    results = done["results"]
    # the detector left at auto sends no detector input: the server's default is used
    sent = [m for m in done["log"]["info"] if m.startswith("road-extraction on ")]
    assert sent == [f"road-extraction on {server.base}: operating_point=complete, resolution=4.0; "
                    "files dem, dsm, image"]
    job = latest_job(server, "road-extraction")
    assert job["status"] == "successful"
    stored = server.store().get(job["jobID"])
    assert stored is not None
    assert (stored.inputs["operating_point"], stored.inputs["dem"], stored.inputs["dsm"]) == (
        "complete", str(scene / "dem.tif"), str(scene / "dsm.tif"))
    edges = served(server, job["jobID"], "roads")["features"]
    vertices = served(server, job["jobID"], "vertices")["features"]
    assert edges and vertices
    assert {f["geometry"]["type"] for f in edges} == {"LineString"}
    assert {f["geometry"]["type"] for f in vertices} == {"Point"}
    assert all(len(xyz) == 3 for f in edges for xyz in f["geometry"]["coordinates"])  # refined in 3-D: z kept
    assert (results["EDGE_COUNT"], results["VERTEX_COUNT"]) == (len(edges), len(vertices))
    assert_layer_is(tmp_path / "edges.gpkg", edges)
    assert_layer_is(tmp_path / "vertices.gpkg", vertices)
    assert json.loads((tmp_path / "report.json").read_text()) == served(server, job["jobID"], "report")
    assert qgis.good not in (tmp_path / "report.json").read_text() and KEYS[0] not in run.stdout + run.stderr


def test_extract_roads_sends_a_chosen_detector(qgis, server, scene, tmp_path):
    run = qgis.run("delineate:extractroads", INPUT=scene / "image.tif", DETECTOR=2, SERVER=server.base,
                   AUTHCFG=qgis.good, EDGES=tmp_path / "edges.gpkg", VERTICES=tmp_path / "vertices.gpkg")
    done = finished(run)
    sent = [m for m in done["log"]["info"] if m.startswith("road-extraction on ")]
    assert sent == [f"road-extraction on {server.base}: detector=classic, operating_point=balanced; "
                    "files image"]  # no resolution given: the server's default for the detector
    job = latest_job(server, "road-extraction")
    stored = server.store().get(job["jobID"])
    assert stored is not None and job["status"] == "successful"
    assert stored.inputs["detector"] == "classic" and stored.inputs.get("resolution") is None
    assert_layer_is(tmp_path / "edges.gpkg", served(server, job["jobID"], "roads")["features"])


def test_extract_roads_sends_views(qgis, server, scene, tmp_path):
    run = qgis.run("delineate:extractroads", INPUT=scene / "image.tif", DETECTOR=1, VIEWS=3,  # 8 views
                   SERVER=server.base, AUTHCFG=qgis.good, EDGES=tmp_path / "edges.gpkg",
                   VERTICES=tmp_path / "vertices.gpkg")
    done = finished(run)
    sent = [m for m in done["log"]["info"] if m.startswith("road-extraction on ")]
    assert sent == [f"road-extraction on {server.base}: detector=learned, operating_point=balanced, views=8; "
                    "files image"]
    job = latest_job(server, "road-extraction")
    stored = server.store().get(job["jobID"])
    assert stored is not None and job["status"] == "successful" and stored.inputs["views"] == 8
    roads = served(server, job["jobID"], "roads")
    assert roads["delineate"]["detector"]["views"] == 8
    assert_layer_is(tmp_path / "edges.gpkg", roads["features"])


def test_evaluate_roads_pieces_and_figures(qgis, server, scene, tmp_path):
    reference = json.loads((scene / "reference.geojson").read_text())
    lines = [f for f in reference["features"] if f["geometry"]["type"] == "LineString"]
    moved = json.loads(json.dumps(lines[0]))  # 0.0005° (about 55 m) north: a false and a missed road
    moved["geometry"]["coordinates"] = [[x, y + 0.0005] for x, y, *_ in moved["geometry"]["coordinates"]]
    derived = tmp_path / "derived.geojson"
    derived.write_text(json.dumps({"type": "FeatureCollection", "features": [*lines[1:], moved]}))
    run = qgis.run("delineate:evaluateroads", DERIVED=derived, REFERENCE=scene / "reference.geojson",
                   DONT_EVALUATE=scene / "dont_evaluate.geojson", TOLERANCE=5, SERVER=server.base,
                   AUTHCFG=qgis.good, PIECES=tmp_path / "pieces.gpkg", REPORT=tmp_path / "report.json")
    results = results_of(run)
    job = latest_job(server, "evaluation")
    assert job["status"] == "successful"
    report = served(server, job["jobID"], "report")
    pieces = served(server, job["jobID"], "pieces")["features"]
    assert {p["properties"]["class"] for p in pieces} == {"tp", "fp", "fn"}
    assert_layer_is(tmp_path / "pieces.gpkg", pieces)
    assert json.loads((tmp_path / "report.json").read_text()) == report
    figures = {"COMPLETENESS": report["completeness"], "CORRECTNESS": report["correctness"],
               "QUALITY": report["quality"], "APLS": report["apls"]["apls"],
               "JUNCTION_RECALL": report["junctions"]["recall"],
               "JUNCTION_PRECISION": report["junctions"]["precision"],
               "OFFSET_RMS_M": report["centerline_offset_m"]["rms"]}
    assert 0 < figures["COMPLETENESS"] < 1 and 0 < figures["CORRECTNESS"] < 1
    for name, value in figures.items():
        assert results[name] == pytest.approx(value, abs=1e-12), name


def test_trace_road_is_the_services_trace(qgis, server, scene, tmp_path):
    reference = json.loads((scene / "reference.geojson").read_text())
    line = max((f["geometry"]["coordinates"] for f in reference["features"]
                if f["geometry"]["type"] == "LineString"), key=len)
    clicks = [line[len(line) * k // 8][:2] for k in (2, 4, 6)]  # inside the image, along a road
    points = tmp_path / "clicks.geojson"
    points.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"n": i}, "geometry": {"type": "Point", "coordinates": p}}
        for i, p in enumerate(clicks)]}))
    run = qgis.run("delineate:traceroad", INPUT=scene / "image.tif", POINTS=points, SERVER=server.base,
                   AUTHCFG=qgis.good, OUTPUT=tmp_path / "traced.gpkg")
    results_of(run)
    with server.client(KEYS[0]) as c:
        r = c.post("/v1/trace", json={"image": {"href": str(scene / "image.tif")}, "points": clicks})
        assert r.status_code == 200, r.text
    assert_layer_is(tmp_path / "traced.gpkg", [r.json()])


def test_stereo_matches_are_the_services_matches(qgis, server, scene, right_image, tmp_path):
    run = qgis.run("delineate:stereomatches", LEFT=scene / "image.tif", RIGHT=right_image,
                   SERVER=server.base, AUTHCFG=qgis.good, OUTPUT=tmp_path / "matches.gpkg")
    results_of(run)
    job = latest_job(server, "stereo-matching")
    stored = server.store().get(job["jobID"])
    assert stored is not None and stored.inputs["right"] != str(right_image)  # refused by path, uploaded
    assert Path(stored.inputs["right"]).read_bytes() == right_image.read_bytes()
    matches = served(server, job["jobID"], "matches")["matches"]
    assert matches
    with rasterio.open(scene / "image.tif") as src:
        transform = src.transform
    names, geoms, rows = read_layer(tmp_path / "matches.gpkg")
    assert names == ["left_x", "left_y", "right_x", "right_y", "certainty", "label"]
    assert len(rows) == len(matches)
    for match, geom, row in zip(matches, geoms, rows, strict=True):
        assert row == [*match["left"], *match["right"], match["certainty"], match["label"]]
        x, y = transform * (match["left"][0] + 0.5, match["left"][1] + 0.5)
        assert (geom.x, geom.y) == (pytest.approx(x, abs=1e-6), pytest.approx(y, abs=1e-6))


NOISE = ("QStandardPaths:", "<string>:1: DeprecationWarning: setapi()")


def one_line_error(run: Any) -> str:
    """The one message of a failed run (qgis_process shows it as the log line and the error)."""
    assert run.returncode != 0
    text = run.stdout + run.stderr
    assert "Traceback" not in text and 'File "' not in text, text
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith(NOISE)]
    message = lines[-1]
    assert all(line.endswith(message) for line in lines), text  # "Extract roads: MESSAGE", MESSAGE, ...
    return message


def test_wrong_key_unreachable_server_and_no_server_fail_with_one_line(qgis, server, scene, tmp_path):
    common = {"INPUT": scene / "image.tif", "EDGES": tmp_path / "e.gpkg", "VERTICES": tmp_path / "v.gpkg"}
    with server.client(KEYS[0]) as c:
        before = c.get("/jobs").json()["numberMatched"]
    wrong = one_line_error(qgis.run("delineate:extractroads", SERVER=server.base, AUTHCFG=qgis.wrong,
                                    **common))
    assert wrong == "Delineate server: 401 Unauthorized unknown API key", wrong
    nokey = one_line_error(qgis.run("delineate:extractroads", SERVER=server.base, **common))
    assert nokey == "Delineate server: 401 Unauthorized an API key is needed (header X-API-Key)", nokey
    nowhere = f"http://127.0.0.1:{free_port()}"
    down = one_line_error(qgis.run("delineate:extractroads", SERVER=nowhere, AUTHCFG=qgis.good, **common))
    assert down.startswith(f"cannot reach the Delineate server {nowhere}: Connection refused"), down
    here = one_line_error(qgis.run("delineate:extractroads", SERVER="", **common))  # QGIS's own Python
    assert here == ("no Delineate server URL given, and /usr/bin/python3 cannot import delineate (set "
                    "DELINEATE_PYTHON or the delineate/python setting to a Python that has it)"), here
    with server.client(KEYS[0]) as c:
        assert c.get("/jobs").json()["numberMatched"] == before  # nothing was submitted
    assert not (tmp_path / "e.gpkg").exists()


#: runs the algorithms as the toolbox does (processing.runAndLoadResults: the layers load into the
#: project and the algorithm's post-processors run), then reports each loaded layer's renderer
STYLED = r"""
import json, os, sys
from qgis.core import (QgsApplication, QgsExpressionContext, QgsExpressionContextUtils, QgsProject,
                       QgsRenderContext, QgsSymbolLayer)
app = QgsApplication([], False)
app.initQgis()
from processing.core.Processing import Processing
Processing.initialize()
from delineate_qgis.provider import DelineateProvider
provider = DelineateProvider()
assert QgsApplication.processingRegistry().addProvider(provider)
import processing
for algorithm, parameters in json.loads(sys.argv[1]):
    assert processing.runAndLoadResults(algorithm, parameters) is not None, algorithm
out = {}
for layer in QgsProject.instance().mapLayers().values():
    renderer = layer.renderer()
    info = {"renderer": renderer.type(), "features": layer.featureCount()}
    if renderer.type() == "categorizedSymbol":
        info["attribute"] = renderer.classAttribute()
        info["categories"] = {str(c.value()): c.symbol().color().name() for c in renderer.categories()}
        render = QgsRenderContext()
        renderer.startRender(render, layer.fields())
        info["drawn"] = [[f[renderer.classAttribute()], renderer.symbolForFeature(f, render).color().name()]
                         for f in layer.getFeatures()]
        renderer.stopRender(render)
    else:
        symbol_layer = renderer.symbol().symbolLayer(0)
        props = symbol_layer.dataDefinedProperties()
        context = QgsExpressionContext(QgsExpressionContextUtils.globalProjectLayerScopes(layer))
        info["drawn"] = []
        for feature in layer.getFeatures():
            context.setFeature(feature)
            colour, _ = props.property(QgsSymbolLayer.PropertyStrokeColor).valueAsColor(context)
            style, _ = props.property(QgsSymbolLayer.PropertyStrokeStyle).valueAsString(context)
            info["drawn"].append([feature["confidence"], bool(feature["dubious"]), colour.name(), style])
    out[os.path.basename(layer.source().split("|")[0])] = info  # by file: QGIS may name it after it
print(json.dumps(out))
app.exitQgis()
"""


def test_layers_load_styled(qgis, server, scene, tmp_path):
    server_params = {"SERVER": server.base, "AUTHCFG": qgis.good}
    runs = [
        ["delineate:extractroads", {"INPUT": str(scene / "image.tif"), "EDGES": str(tmp_path / "edges.gpkg"),
                                    "VERTICES": str(tmp_path / "vertices.gpkg"), **server_params}],
        ["delineate:evaluateroads", {"DERIVED": str(tmp_path / "edges.gpkg"), "TOLERANCE": 5,
                                     "REFERENCE": str(scene / "reference.geojson"),
                                     "PIECES": str(tmp_path / "pieces.gpkg"), **server_params}],
    ]
    run = qgis.python(STYLED, json.dumps(runs))
    assert run.returncode == 0, run.stdout + run.stderr
    layers = json.loads(run.stdout.strip().splitlines()[-1])
    assert set(layers) == {"edges.gpkg", "vertices.gpkg", "pieces.gpkg"}, layers  # loaded, and only those
    edges, vertices, pieces = layers["edges.gpkg"], layers["vertices.gpkg"], layers["pieces.gpkg"]
    assert edges["renderer"] == "singleSymbol" and edges["features"] == len(edges["drawn"]) > 0
    for confidence, dubious, colour, style in edges["drawn"]:  # the viewer's confidenceColour
        v = min(1.0, max(0.0, confidence))
        rgb = (220, round(400 * v), 0) if v < 0.5 else (round(220 * (1 - 2 * (v - 0.5))), 200, 0)
        assert colour == "#{:02x}{:02x}{:02x}".format(*rgb), (confidence, colour)
        assert style == ("dash" if dubious else "solid")
    assert vertices["renderer"] == "categorizedSymbol" and vertices["attribute"] == "degree"
    degree_colours = {1: "#ff8c00", 2: "#a0a0a0", 3: "#0050c8"}  # else a crossing, "" is "all other values"
    assert vertices["categories"] == {**{str(k): v for k, v in degree_colours.items()}, "": "#a000a0"}
    assert vertices["features"] == len(vertices["drawn"]) > 0
    for degree, colour in vertices["drawn"]:
        assert colour == degree_colours.get(degree, "#a000a0"), (degree, colour)
    assert pieces["renderer"] == "categorizedSymbol" and pieces["attribute"] == "class"
    class_colours = {"tp": "#00aa00", "fp": "#e10000", "fn": "#0046e1"}  # the pictures' and viewer's
    assert pieces["categories"] == class_colours
    assert "tp" in {cls for cls, _ in pieces["drawn"]} <= set(class_colours)  # the edges just extracted
    assert all(colour == class_colours[cls] for cls, colour in pieces["drawn"])


#: Extract roads twice in QGIS's Python: once to the end, recording the progress it reports, once
#: cancelled at its first message after the submission (the run's job id); prints what it saw
PROGRESS_AND_CANCEL = r"""
import json, sys
from qgis.core import QgsApplication, QgsProcessingException, QgsProcessingFeedback
app = QgsApplication([], False)
app.initQgis()
from processing.core.Processing import Processing
Processing.initialize()
from delineate_qgis.provider import DelineateProvider
provider = DelineateProvider()  # kept: the registry does not own a Python provider
assert QgsApplication.processingRegistry().addProvider(provider)
import processing

class Feedback(QgsProcessingFeedback):
    def __init__(self, cancel):
        super().__init__()
        self.cancel_on_job, self.infos, self.errors, self.progress = cancel, [], [], []
        self.progressChanged.connect(self.progress.append)
    def pushInfo(self, info):
        self.infos.append(info)
        if self.cancel_on_job and " job " in info:
            self.cancel()
    def reportError(self, error, fatalError=False):
        self.errors.append(error)

out = {}
for name, cancel, parameters in json.loads(sys.argv[1]):
    feedback = Feedback(cancel)
    try:
        processing.run("delineate:extractroads", parameters, feedback=feedback)
        failed = None
    except QgsProcessingException as err:
        failed = str(err)
    out[name] = {"infos": feedback.infos, "errors": feedback.errors, "progress": feedback.progress,
                 "failed": failed}
print(json.dumps(out))
app.exitQgis()
"""


def test_progress_follows_the_job_and_cancel_dismisses_it(qgis, server, large_scene, tmp_path):
    common = {"INPUT": str(large_scene / "image.tif"), "RESOLUTION": 2, "DETECTOR": 2,  # classic, LD tiles
              "SERVER": server.base, "AUTHCFG": qgis.good}
    runs = [[name, cancel, {**common, "EDGES": str(tmp_path / f"e{n}.gpkg"),
                            "VERTICES": str(tmp_path / f"v{n}.gpkg")}]
            for n, (name, cancel) in enumerate((("whole", False), ("cancelled", True)), start=1)]
    run = qgis.python(PROGRESS_AND_CANCEL, json.dumps(runs))
    assert run.returncode == 0, run.stdout + run.stderr
    seen = json.loads(run.stdout.strip().splitlines()[-1])
    whole, cancelled = seen["whole"], seen["cancelled"]
    assert whole["failed"] is None and whole["errors"] == [], whole
    assert whole["progress"] == sorted(whole["progress"]) and whole["progress"][-1] == 100, whole["progress"]
    assert len(set(whole["progress"])) >= 2, whole["progress"]  # from the job's statuses, not only the end
    job_ids = [info.split()[2] for info in cancelled["infos"] if info.startswith("road-extraction job ")]
    assert len(job_ids) == 1, cancelled["infos"]
    assert cancelled["failed"] == f"cancelled: job {job_ids[0]} dismissed on the server", cancelled
    stored = server.store().get(job_ids[0])
    assert stored is not None and stored.status == "dismissed"
    assert not (tmp_path / "e2.gpkg").exists() and (tmp_path / "e1.gpkg").exists()


@pytest.fixture(scope="module")
def here(tmp_path_factory) -> dict[str, str]:
    """For local runs: the plugin's child is the test's Python, with this checkout's delineate first."""
    python = tmp_path_factory.mktemp("here") / "python"
    python.write_text(f"#!/bin/sh\nPYTHONPATH={REPO} exec {sys.executable} \"$@\"\n")
    python.chmod(0o755)
    return {"DELINEATE_PYTHON": str(python)}


def test_extract_roads_here_gives_the_services_graph(qgis, server, scene, here, tmp_path):
    common = {"INPUT": scene / "image.tif", "DEM": scene / "dem.tif", "DSM": scene / "dsm.tif",
              "RESOLUTION": 4, "OPERATING_POINT": 0}
    served_run = results_of(qgis.run("delineate:extractroads", SERVER=server.base, AUTHCFG=qgis.good,
                                     EDGES=tmp_path / "served-e.gpkg", VERTICES=tmp_path / "served-v.gpkg",
                                     **common))
    job = latest_job(server, "road-extraction")
    assert job["status"] == "successful"
    done = finished(qgis.run("delineate:extractroads", SERVER="", EDGES=tmp_path / "e.gpkg",
                             VERTICES=tmp_path / "v.gpkg", REPORT=tmp_path / "report.json", env=here,
                             **common))
    sent = [m for m in done["log"]["info"] if m.startswith("road-extraction on ")]
    assert sent == [f"road-extraction on this machine ({here['DELINEATE_PYTHON']}): "
                    "operating_point=conservative, resolution=4.0; files dem, dsm, image"]
    stages = {"LD tiles", "linking", "3-D refinement", "writing outputs"}
    assert stages <= set(done["log"]["info"])  # the child's stages, as they came
    edges = served(server, job["jobID"], "roads")["features"]
    assert edges and all(len(xyz) == 3 for f in edges for xyz in f["geometry"]["coordinates"])
    assert_layer_is(tmp_path / "e.gpkg", edges)
    assert_layer_is(tmp_path / "v.gpkg", served(server, job["jobID"], "vertices")["features"])
    assert (done["results"]["EDGE_COUNT"], done["results"]["VERTEX_COUNT"]) == (
        served_run["EDGE_COUNT"], served_run["VERTEX_COUNT"])
    report = json.loads((tmp_path / "report.json").read_text())
    theirs = served(server, job["jobID"], "report")
    assert report.keys() == theirs.keys()
    measured = ("worker_peak_rss_mb",)  # the memory a run took, not its result
    assert ({k: v for k, v in report["counts"].items() if k not in measured}
            == {k: v for k, v in theirs["counts"].items() if k not in measured})


def test_evaluate_trace_and_stereo_here_as_on_the_server(qgis, server, scene, right_image, here, tmp_path):
    reference = json.loads((scene / "reference.geojson").read_text())
    lines = [f for f in reference["features"] if f["geometry"]["type"] == "LineString"]
    moved = json.loads(json.dumps(lines[0]))  # 0.0005° north: a false and a missed road
    moved["geometry"]["coordinates"] = [[x, y + 0.0005] for x, y, *_ in moved["geometry"]["coordinates"]]
    derived = tmp_path / "derived.geojson"
    derived.write_text(json.dumps({"type": "FeatureCollection", "features": [*lines[1:], moved]}))
    evaluate = {"DERIVED": derived, "REFERENCE": scene / "reference.geojson", "TOLERANCE": 5}
    figures = {}
    for where, extra in (("served", {"SERVER": server.base, "AUTHCFG": qgis.good}), ("here", {"SERVER": ""})):
        figures[where] = results_of(qgis.run("delineate:evaluateroads", env=here,
                                             PIECES=tmp_path / f"{where}-pieces.gpkg", **evaluate, **extra))
        figures[where].pop("PIECES")
    assert 0 < figures["here"]["COMPLETENESS"] < 1 and figures["here"] == figures["served"]
    assert read_layer(tmp_path / "here-pieces.gpkg") == read_layer(tmp_path / "served-pieces.gpkg")

    line = max((f["geometry"]["coordinates"] for f in lines), key=len)
    clicks = [line[len(line) * k // 8][:2] for k in (2, 4, 6)]
    points = tmp_path / "clicks.geojson"
    points.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"n": i}, "geometry": {"type": "Point", "coordinates": p}}
        for i, p in enumerate(clicks)]}))
    results_of(qgis.run("delineate:traceroad", INPUT=scene / "image.tif", POINTS=points, SERVER="",
                        OUTPUT=tmp_path / "traced.gpkg", env=here))
    with server.client(KEYS[0]) as c:
        r = c.post("/v1/trace", json={"image": {"href": str(scene / "image.tif")}, "points": clicks})
        assert r.status_code == 200, r.text
    assert_layer_is(tmp_path / "traced.gpkg", [r.json()])

    for where, extra in (("served", {"SERVER": server.base, "AUTHCFG": qgis.good}), ("here", {"SERVER": ""})):
        results_of(qgis.run("delineate:stereomatches", LEFT=scene / "image.tif", RIGHT=right_image,
                            OUTPUT=tmp_path / f"{where}-matches.gpkg", env=here, **extra))
    names, geoms, rows = read_layer(tmp_path / "here-matches.gpkg")
    assert rows and read_layer(tmp_path / "served-matches.gpkg") == (names, geoms, rows)


def test_here_a_bad_input_ends_in_one_line_and_leaves_no_layer(qgis, scene, here, tmp_path):
    with rasterio.open(scene / "dem.tif") as src:  # the scene's DEM moved 50 km east
        profile, data = src.profile, src.read()
    profile["transform"] = rasterio.Affine.translation(50_000, 0) * profile["transform"]
    with rasterio.open(tmp_path / "far.tif", "w", **profile) as dst:
        dst.write(data)
    message = one_line_error(qgis.run("delineate:extractroads", INPUT=scene / "image.tif",
                                      DEM=tmp_path / "far.tif", SERVER="", EDGES=tmp_path / "e.gpkg",
                                      VERTICES=tmp_path / "v.gpkg", env=here))
    assert message.startswith(f"{tmp_path / 'far.tif'} does not cover the roads (its extent "), message
    assert not (tmp_path / "e.gpkg").exists() and not (tmp_path / "v.gpkg").exists()


#: a local run cancelled once its child has reported progress: the child is stopped, nothing is left
CANCEL_HERE = r"""
import json, subprocess, sys, time
from qgis.core import QgsApplication, QgsProcessingFeedback
app = QgsApplication([], False)
app.initQgis()
from delineate_qgis import local
from delineate_qgis.client import DelineateError
feedback = QgsProcessingFeedback()
feedback.progressChanged.connect(lambda value: feedback.cancel() if value > 0 else None)
started = time.monotonic()
try:
    local.run("road-extraction", {"resolution": 2, "detector": "classic"}, {"image": sys.argv[1]}, ("roads",),
              feedback)
    failed = None
except DelineateError as err:
    failed = str(err)
found = subprocess.run(["pgrep", "-f", "--", "-m [d]elineate.app.jobs.standalone"], capture_output=True,
                       text=True)
assert found.returncode in (0, 1), found.stderr  # 1: none
left = found.stdout
print(json.dumps({"failed": failed, "seconds": time.monotonic() - started, "left": left.split()}))
app.exitQgis()
"""


def test_cancel_here_stops_the_child(qgis, large_scene, here, tmp_path):
    run = qgis.python(CANCEL_HERE, str(large_scene / "image.tif"), env=here)
    assert run.returncode == 0, run.stdout + run.stderr
    seen = json.loads(run.stdout.strip().splitlines()[-1])
    assert seen["failed"] == "cancelled" and seen["left"] == [], seen


def test_an_esri_token_configuration_holds_the_key_too(qgis, server, scene, tmp_path):
    token = qgis.authcfg(f"EsriToken:{KEYS[1]}")[f"EsriToken:{KEYS[1]}"]
    reference = scene / "reference.geojson"
    results = results_of(qgis.run("delineate:evaluateroads", DERIVED=reference, REFERENCE=reference,
                                  SERVER=server.base, AUTHCFG=token, PIECES=tmp_path / "pieces.gpkg"))
    assert results["COMPLETENESS"] == 1.0
    with server.client(KEYS[1]) as c:  # the job is the token's key's, listed under it
        jobs = c.get("/jobs", params={"processID": "evaluation", "limit": 1}).json()["jobs"]
    assert jobs and jobs[0]["status"] == "successful"
    stored = server.store().get(jobs[0]["jobID"])
    assert stored is not None and stored.owner == key_owner(KEYS[1])


def test_stereo_matches_sends_a_chosen_count(qgis, server, scene, right_image, tmp_path):
    run = qgis.run("delineate:stereomatches", LEFT=scene / "image.tif", RIGHT=right_image, MATCHES=40,
                   SERVER=server.base, AUTHCFG=qgis.good, OUTPUT=tmp_path / "matches.gpkg")
    results_of(run)
    job = latest_job(server, "stereo-matching")
    stored = server.store().get(job["jobID"])
    assert stored is not None and stored.inputs["matches"] == 40
    served_doc = served(server, job["jobID"], "matches")
    assert served_doc["counts"]["sought"] == 40
    rows = read_layer(tmp_path / "matches.gpkg")[2]
    assert len(rows) == len(served_doc["matches"]) > 0
