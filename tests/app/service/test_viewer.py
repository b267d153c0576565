"""The viewer page in a real headless Chromium against a real ``delineate serve`` (one of each per module)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from browserkit import KEY_STORE, console_errors, open_job, open_viewer, start_chromium, until
from conftest import KEYS
from servicekit import submit, wait_job

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

LAYERS = ["Orthophoto", "MASK", "Road-segs", "Road graph", "Reference", "TP", "FP", "FN"]


@pytest.fixture(scope="module")
def downloads(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("downloads")


@pytest.fixture(scope="module")
def chrome(downloads):
    browser = start_chromium(downloads)
    yield browser
    browser.quit()


@pytest.fixture(scope="module")
def submitted(chrome, viewer_server, viewer_scene) -> str:
    """A road job submitted through the page's form (upload, then execution) with key A."""
    open_viewer(chrome, viewer_server.base, KEYS[0])
    chrome.find_element("id", "submit-image").send_keys(str(viewer_scene / "image.tif"))
    chrome.find_element("id", "submit-reference").send_keys(str(viewer_scene / "reference.geojson"))
    chrome.find_element("id", "submit-button").click()
    return until(lambda: chrome.find_element("id", "submit-state").get_attribute("data-job-id"),
                 what="the job submitted")


def test_the_page_loads_offline_without_console_errors(chrome, viewer_server):
    open_viewer(chrome, viewer_server.base, KEYS[0])
    assert chrome.title == "Delineate viewer"
    assert chrome.execute_script("return L.version") == "1.9.4"
    escaped = chrome.execute_script("return delineate.esc(arguments[0])", '<b a="1">&</b>')
    assert escaped == "&lt;b a=&quot;1&quot;&gt;&amp;&lt;/b&gt;"  # what goes into tooltips and tables
    resources = chrome.execute_script("return performance.getEntriesByType('resource').map(r => r.name)")
    assert resources and all(r.startswith(viewer_server.base) for r in resources), resources  # no CDN
    assert console_errors(chrome) == []


def test_a_submitted_job_appears_and_reaches_100_percent(chrome, viewer_server, submitted):
    item = f"li[data-job-id='{submitted}']"
    until(lambda: chrome.find_elements("css selector", item), what="the job in the list")
    seen = set()

    def finished() -> bool:
        status, progress = chrome.execute_script(
            f"const li = document.querySelector(\"{item}\");"
            "return [li.dataset.status, li.querySelector('progress').value];")
        seen.add(progress)
        return status == "successful" and progress == 100

    until(finished, timeout=120, what="the job at 100 %")
    assert "100 %" in chrome.find_element("css selector", f"{item} .job-status").text
    with viewer_server.client(KEYS[0]) as client:
        doc = client.get(f"/jobs/{submitted}").json()
        assert doc["status"] == "successful" and doc["progress"] == 100
        inputs = viewer_server.store().get(submitted).inputs
        assert "/uploads/" in inputs["image"] and "/uploads/" in inputs["reference"]  # the form uploaded them
    assert console_errors(chrome) == []


def test_the_road_layer_holds_every_feature_of_the_job(chrome, viewer_server, submitted):
    wait_job(viewer_server.client(KEYS[0]), submitted)
    open_job(chrome, submitted)
    with viewer_server.client(KEYS[0]) as client:
        roads = client.get(f"/jobs/{submitted}/graph").json()
        products = client.get(f"/jobs/{submitted}/products").json()["products"]
        report = client.get(f"/jobs/{submitted}/results/report").json()
    drawn = chrome.execute_script("""
        const g = delineate.view.layers['Road graph'].getLayers();
        return {n: g.length,
                dashed: g.filter(l => l.feature.properties.kind === 'road' && l.options.dashArray).length,
                deadEnds: g.filter(l => l.feature.properties.degree === 1).map(l => l.options.fillColor),
                bounds: delineate.view.layers['Orthophoto'].getBounds().toBBoxString()};""")
    assert drawn["n"] == len(roads["features"]) > 10
    props = [f["properties"] for f in roads["features"]]
    assert drawn["dashed"] == sum(1 for p in props if p["kind"] == "road" and p["dubious"])
    assert drawn["deadEnds"] and set(drawn["deadEnds"]) == {"#ff8c00"}
    bbox = [float(v) for v in drawn["bounds"].split(",")]
    assert bbox == pytest.approx(products["image"]["bbox"], abs=1e-9)
    table = chrome.find_element("css selector", "#report table.scores").text
    assert f"{report['evaluation']['completeness']:.3f}" in table and "APLS" in table
    assert "mask points" in chrome.find_element("css selector", "#report table.counts").text
    assert console_errors(chrome) == []


def test_the_layer_toggles_show_and_hide_each_layer(chrome, viewer_server, submitted):
    open_job(chrome, submitted)
    labels = chrome.find_elements("css selector", ".leaflet-control-layers-overlays label")
    assert [label.text.strip() for label in labels] == LAYERS
    for label in labels:
        name = label.text.strip()
        shown = f"return delineate.map.hasLayer(delineate.view.layers[{json.dumps(name)}])"
        before = chrome.execute_script(shown)
        assert before == (name in ("Orthophoto", "Road graph"))
        label.find_element("css selector", "input").click()
        assert chrome.execute_script(shown) is (not before), name
        label.find_element("css selector", "input").click()
        assert chrome.execute_script(shown) is before, name
    tp = chrome.execute_script("return delineate.view.layers['TP'].getLayers().length")
    assert tp > 0
    assert console_errors(chrome) == []


def test_downloads_of_geojson_and_geopackage(chrome, viewer_server, submitted, downloads):
    open_job(chrome, submitted)
    chrome.find_element("id", "download-geojson").click()
    chrome.find_element("id", "download-gpkg").click()
    short = submitted[:8]
    gj = until(lambda: next(downloads.glob(f"roads-{short}.geojson"), None), what="the GeoJSON download")
    gpkg = until(lambda: next(downloads.glob(f"roads-{short}.gpkg"), None), what="the GeoPackage download")
    until(lambda: not list(downloads.glob("*.crdownload")), what="the downloads to finish")
    with viewer_server.client(KEYS[0]) as client:
        assert json.loads(gj.read_text()) == client.get(f"/jobs/{submitted}/graph").json()
    assert gpkg.read_bytes().startswith(b"SQLite format 3")


def test_jobs_of_another_key_are_not_shown(chrome, viewer_server, submitted, viewer_scene):
    with viewer_server.client(KEYS[1]) as other:
        theirs = submit(other, {"image": {"href": str(viewer_scene / "image.tif")}}).json()["jobID"]
        wait_job(other, theirs)
    open_viewer(chrome, viewer_server.base, KEYS[0])
    time.sleep(1.5)  # a poll or two
    listed = chrome.execute_script(
        "return [...document.querySelectorAll('#jobs li')].map(li => li.dataset.jobId)")
    with viewer_server.client(KEYS[0]) as mine:
        own = [j["jobID"] for j in mine.get("/jobs").json()["jobs"]]
    assert submitted in listed and theirs not in listed and sorted(listed) == sorted(own)


def test_a_screenshot_of_a_job_is_saved(chrome, viewer_server, submitted, tmp_path):
    import cv2

    open_job(chrome, submitted)
    chrome.find_element("css selector", ".leaflet-control-layers-overlays label:nth-child(8) input").click()
    out = tmp_path / "viewer.png"
    assert chrome.save_screenshot(str(out))
    img = cv2.imread(str(out))
    width = chrome.execute_script("return window.innerWidth")
    assert img is not None and img.shape[1] == width and img.shape[0] > 600
    assert img.std() > 20  # a picture, not a blank page
    assert console_errors(chrome) == []


def test_the_page_asks_for_a_key_and_keeps_it(chrome, viewer_server, submitted):
    chrome.get(f"{viewer_server.base}/viewer/static/viewer.css")
    chrome.execute_script("localStorage.removeItem(arguments[0])", KEY_STORE)
    chrome.get(f"{viewer_server.base}/viewer")
    until(lambda: "API key is needed" in chrome.find_element("id", "key-state").text, what="the key prompt")
    assert chrome.find_elements("css selector", "#jobs li") == []
    chrome.find_element("id", "api-key").send_keys(KEYS[0])
    chrome.find_element("css selector", "#key-form button").click()
    until(lambda: chrome.find_elements("css selector", f"li[data-job-id='{submitted}']"), what="the jobs")
    assert chrome.execute_script("return localStorage.getItem(arguments[0])", KEY_STORE) == KEYS[0]
    chrome.refresh()  # the key is remembered
    until(lambda: chrome.find_elements("css selector", f"li[data-job-id='{submitted}']"),
          what="the jobs again")


def test_without_keys_on_the_server_the_page_asks_for_none(chrome, make_server):
    srv = make_server(keys=[], workers=1).start()
    open_viewer(chrome, srv.base, None)  # waits for the first job list
    assert chrome.find_element("id", "key-state").text == ""
    assert chrome.find_element("id", "jobs-state").text == "No jobs yet."
    assert console_errors(chrome) == []
