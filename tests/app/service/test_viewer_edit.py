"""Editing a road job's graph in the viewer, in a real headless Chromium: add, delete, undo, review."""

from __future__ import annotations

import pytest
import shapely
from browserkit import console_errors, open_job, open_viewer, start_chromium, until
from conftest import KEYS
from selenium.webdriver.common.keys import Keys
from servicekit import finished_road_job

ALPHA, BETA = KEYS


@pytest.fixture(scope="module")
def job(viewer_server, viewer_scene) -> str:
    with viewer_server.client(ALPHA) as client:
        return finished_road_job(client, viewer_scene)


@pytest.fixture(scope="module")
def chrome(tmp_path_factory, viewer_server, job):
    browser = start_chromium(tmp_path_factory.mktemp("edit-downloads"))
    open_viewer(browser, viewer_server.base, ALPHA)
    open_job(browser, job)
    until(lambda: browser.execute_script("return document.body.dataset.graphVersion") == "0",
          what="the editable graph")
    yield browser
    browser.quit()


def _version(chrome) -> int:
    return int(chrome.execute_script("return document.body.dataset.graphVersion"))


def _wait_version(chrome, version: int) -> None:
    until(lambda: _version(chrome) == version, what=f"graph version {version}")


def _drawn_edges(chrome) -> set[int]:
    return set(chrome.execute_script(
        "return delineate.view.layers['Road graph'].getLayers()"
        ".filter(l => l.feature.properties.kind === 'road').map(l => l.feature.properties.edge_id)"))


def _served(viewer_server, job: str) -> tuple[int, dict]:
    with viewer_server.client(ALPHA) as client:
        r = client.get(f"/jobs/{job}/graph")
        return int(r.headers["X-Graph-Version"]), r.json()


def _edges(graph: dict) -> set[int]:
    return {f["properties"]["edge_id"] for f in graph["features"] if f["properties"]["kind"] == "road"}


def _key(chrome, *keys: str) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    chain = ActionChains(chrome)
    for k in keys:
        chain.send_keys(k)
    chain.perform()


def _show_all(chrome) -> None:
    """The whole image in view, at once, and no zoom animation left to move it afterwards.

    A zoom animation still running (the review's, after `n`) sets its own view when it ends,
    so the view is fitted again until none runs and the image is in it."""
    until(lambda: chrome.execute_script(
        "const map = delineate.map, image = delineate.view.layers['Orthophoto'].getBounds();"
        "map.stop(); if (!map._animatingZoom) map.fitBounds(image, {animate: false});"
        "return !map._animatingZoom && map.getBounds().pad(0.01).contains(image);"),
        what="the whole image in view")


def _click_at(chrome, lon: float, lat: float) -> None:
    """A real mouse click on the map at a lon/lat."""
    from selenium.webdriver.common.action_chains import ActionChains

    box = chrome.find_element("id", "map")
    x, y, w, h = chrome.execute_script(
        "const p = delineate.map.latLngToContainerPoint([arguments[1], arguments[0]]);"
        "const s = delineate.map.getSize(); return [p.x, p.y, s.x, s.y];", lon, lat)
    assert 0 <= x < w and 0 <= y < h
    ActionChains(chrome).move_to_element_with_offset(box, int(x - w / 2), int(y - h / 2)).click().perform()


def test_the_editing_tools_show_for_a_road_job(chrome, viewer_server, job):
    assert chrome.find_element("id", "edit-section").is_displayed()
    version, graph = _served(viewer_server, job)
    assert version == 0 and _drawn_edges(chrome) == _edges(graph)
    dubious = [f["properties"] for f in graph["features"]
               if f["properties"]["kind"] == "road" and f["properties"]["dubious"]]
    items = chrome.find_elements("css selector", "#dubious li")
    listed = [int(li.get_attribute("data-edge-id")) for li in items]
    assert sorted(listed) == sorted(p["edge_id"] for p in dubious) and dubious
    assert listed[0] == min(dubious, key=lambda p: p["confidence"])["edge_id"]  # the least sure first
    assert console_errors(chrome) == []


def test_n_zooms_to_the_next_dubious_edge(chrome):
    first = int(chrome.find_element("css selector", "#dubious li").get_attribute("data-edge-id"))
    _key(chrome, "n")
    until(lambda: chrome.execute_script("return document.body.dataset.reviewing") == str(first),
          what="the review of the first dubious edge")
    inside = chrome.execute_script(
        "const l = delineate.view.layers['Road graph'].getLayers()"
        ".find(l => l.feature.properties.edge_id === arguments[0]);"
        "return delineate.map.getBounds().contains(l.getBounds());", first)
    assert inside


def test_click_an_edge_to_delete_it(chrome, viewer_server, job):
    _show_all(chrome)
    _, graph = _served(viewer_server, job)
    roads = [f for f in graph["features"] if f["properties"]["kind"] == "road"]
    longest = max(roads, key=lambda f: shapely.geometry.shape(f["geometry"]).length)
    coords = longest["geometry"]["coordinates"]
    lon, lat = coords[len(coords) // 2][:2]  # a point of the line, far from its ends
    before = _edges(graph)
    _key(chrome, "d")
    assert chrome.execute_script("return document.body.dataset.editMode") == "delete"
    _click_at(chrome, lon, lat)
    _wait_version(chrome, 1)
    version, graph = _served(viewer_server, job)
    assert version == 1 and longest["properties"]["edge_id"] not in _edges(graph)
    assert _edges(graph) == before - {longest["properties"]["edge_id"]} == _drawn_edges(chrome)


def test_click_two_points_to_add_a_traced_road(chrome, viewer_server, job, tmp_path):
    with viewer_server.client(ALPHA) as client:
        pieces = client.get(f"/jobs/{job}/products/evaluation").json()["features"]
    missed = max((f for f in pieces if f["properties"]["class"] == "fn"),
                 key=lambda f: f["properties"]["length_m"])
    line = shapely.geometry.shape(missed["geometry"])
    assert missed["properties"]["length_m"] > 40
    a, b = line.interpolate(0.1, normalized=True), line.interpolate(0.9, normalized=True)
    before = _edges(_served(viewer_server, job)[1])
    _show_all(chrome)
    _key(chrome, "a")  # leaves delete, enters add
    assert chrome.execute_script("return document.body.dataset.editMode") == "add"
    _click_at(chrome, a.x, a.y)
    _click_at(chrome, b.x, b.y)
    _wait_version(chrome, 2)
    _, graph = _served(viewer_server, job)
    added = [shapely.geometry.shape(f["geometry"]) for f in graph["features"]
             if f["properties"]["kind"] == "road" and f["properties"]["edge_id"] not in before]
    assert added and _drawn_edges(chrome) == _edges(graph)
    near = shapely.union_all(added)
    assert near.distance(a) < 1e-4 and near.distance(b) < 1e-4  # through both clicks (~10 m)
    # the scores of the new version are shown
    until(lambda: chrome.find_element("id", "edit-scores").get_attribute("data-version") == "2",
          what="the scores of version 2")
    assert "completeness" in chrome.find_element("id", "edit-scores").text
    assert chrome.save_screenshot(str(tmp_path / "edited.png"))


def test_undo_with_u_then_ctrl_z_brings_the_graph_back(chrome, viewer_server, job):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    with viewer_server.client(ALPHA) as client:
        v1 = _edges(client.get(f"/jobs/{job}/graph", params={"version": 1}).json())
        v0 = _edges(client.get(f"/jobs/{job}/graph", params={"version": 0}).json())
    _key(chrome, Keys.ESCAPE)
    _key(chrome, "u")
    _wait_version(chrome, 3)
    assert _edges(_served(viewer_server, job)[1]) == v1 == _drawn_edges(chrome)  # the added road is gone
    ActionChains(chrome).key_down(Keys.CONTROL).send_keys("z").key_up(Keys.CONTROL).perform()
    _wait_version(chrome, 4)
    assert _edges(_served(viewer_server, job)[1]) == v0 == _drawn_edges(chrome)  # the deleted edge is back
    assert console_errors(chrome) == []


def test_escape_cancels_a_road_half_drawn(chrome, viewer_server, job):
    _show_all(chrome)
    _key(chrome, "a")
    box = chrome.execute_script("return delineate.view.layers['Orthophoto'].getBounds().getCenter()")
    _click_at(chrome, box["lng"], box["lat"])
    assert chrome.execute_script("return delineate.editor.points.length") == 1
    from selenium.webdriver.common.keys import Keys

    _key(chrome, Keys.ESCAPE)
    state = chrome.execute_script("return [delineate.editor.mode, delineate.editor.points.length]")
    assert state == ["idle", 0]
    assert _version(chrome) == 4 and _served(viewer_server, job)[0] == 4


def test_the_download_is_the_edited_graph_and_another_key_sees_no_edits(chrome, viewer_server, job):
    download = chrome.execute_script("return delineate.downloads.geojson")
    assert download == f"jobs/{job}/graph?f=geojson"
    with viewer_server.client(BETA) as other:
        assert other.get(f"/jobs/{job}/graph").status_code == 404
    with viewer_server.client(ALPHA) as client:
        versions = client.get(f"/jobs/{job}/graph/versions").json()
    actions = [v["action"] for v in versions["versions"]]
    assert actions == ["original", "delete_edge", "add_edge", "undo", "undo"] and versions["current"] == 4


def test_move_a_vertex_by_clicking_it_then_its_place(chrome, viewer_server, job):
    _show_all(chrome)
    version, graph = _served(viewer_server, job)
    ends = [f for f in graph["features"]
            if f["properties"]["kind"] == "vertex" and f["properties"]["degree"] == 1]
    lon, lat = ends[0]["geometry"]["coordinates"][:2]
    vertex = ends[0]["properties"]["vertex_id"]
    to = (lon + 0.0002, lat + 0.0001)  # ~20 m away, off the roads
    _key(chrome, "m")
    _click_at(chrome, lon, lat)
    assert chrome.execute_script("return delineate.editor.points") == [vertex]
    _click_at(chrome, *to)
    _wait_version(chrome, version + 1)
    _, graph = _served(viewer_server, job)
    moved = next(f for f in graph["features"]
                 if f["properties"]["kind"] == "vertex" and f["properties"]["vertex_id"] == vertex)
    assert moved["geometry"]["coordinates"][:2] == pytest.approx(to, abs=2e-5)  # within ~2 m of the click
    _key(chrome, Keys.ESCAPE)


def test_follow_a_road_from_a_click_towards_another(chrome, viewer_server, job):
    with viewer_server.client(ALPHA) as client:
        pieces = client.get(f"/jobs/{job}/products/evaluation").json()["features"]
    missed = max((f for f in pieces if f["properties"]["class"] == "fn"),
                 key=lambda f: f["properties"]["length_m"])
    line = shapely.geometry.shape(missed["geometry"])
    seed, ahead = line.interpolate(0.2, normalized=True), line.interpolate(0.35, normalized=True)
    version, _ = _served(viewer_server, job)
    before = _edges(_served(viewer_server, job)[1])
    _show_all(chrome)
    _key(chrome, "f")
    _click_at(chrome, seed.x, seed.y)
    _click_at(chrome, ahead.x, ahead.y)
    _wait_version(chrome, version + 1)
    _, graph = _served(viewer_server, job)
    added = [shapely.geometry.shape(f["geometry"]) for f in graph["features"]
             if f["properties"]["kind"] == "road" and f["properties"]["edge_id"] not in before]
    assert added and shapely.union_all(added).distance(seed) < 1e-4
    assert console_errors(chrome) == []


def test_split_an_edge_where_it_is_clicked(chrome, viewer_server, job):
    _show_all(chrome)
    version, graph = _served(viewer_server, job)
    roads = [f for f in graph["features"] if f["properties"]["kind"] == "road"]
    longest = max(roads, key=lambda f: shapely.geometry.shape(f["geometry"]).length)
    line = shapely.geometry.shape(longest["geometry"])
    at = line.interpolate(0.5, normalized=True)
    vertices = {f["properties"]["vertex_id"] for f in graph["features"]
                if f["properties"]["kind"] == "vertex"}
    _key(chrome, "s")
    assert chrome.execute_script("return document.body.dataset.editMode") == "split"
    _click_at(chrome, at.x, at.y)
    _wait_version(chrome, version + 1)
    _, after = _served(viewer_server, job)
    assert longest["properties"]["edge_id"] not in _edges(after)
    assert len(_edges(after)) == len(_edges(graph)) + 1 and _edges(after) == _drawn_edges(chrome)
    new = [f for f in after["features"]
           if f["properties"]["kind"] == "vertex" and f["properties"]["vertex_id"] not in vertices]
    assert len(new) == 1 and new[0]["properties"]["degree"] == 2
    assert shapely.geometry.shape(new[0]["geometry"]).distance(at) < 5e-5  # within ~5 m of the click
    pieces = [shapely.geometry.shape(f["geometry"]) for f in after["features"]
              if f["properties"]["kind"] == "road" and f["properties"]["edge_id"] not in _edges(graph)]
    assert sum(p.length for p in pieces) == pytest.approx(line.length, rel=1e-3)
    _key(chrome, Keys.ESCAPE)
    assert console_errors(chrome) == []
