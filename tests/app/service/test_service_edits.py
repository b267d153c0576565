"""The editing API through a real ``delineate serve``: trace, follow, versioned graph edits, evaluation."""

from __future__ import annotations

import json

import numpy as np
import pyogrio
import pytest
import shapely
import shapely.ops
from conftest import KEYS
from pyproj import CRS
from servicekit import submit, wait_job
from shapely.geometry import shape

from delineate.app.api.deps import key_owner
from delineate.core.vector import WGS84, read_lines, reproject

ALPHA, BETA = KEYS
PROBLEM = "application/problem+json"


def road_job(server, key, small, **inputs):
    with server.client(key) as c:
        r = submit(c, {"image": {"href": str(small / "image.tif")}, "resolution": 4, **inputs})
        assert r.status_code == 201, r.text
        status = wait_job(c, r.json()["jobID"])
    assert status["status"] == "successful", status
    return status["jobID"]


@pytest.fixture(scope="module")
def job(server, small):
    """ALPHA's road job on the small scene, with the scene's reference."""
    return road_job(server, ALPHA, small, reference={"href": str(small / "reference.geojson")})


@pytest.fixture(scope="module")
def reference(small):
    """The reference roads in their UTM zone, and that CRS."""
    fc = read_lines(small / "reference.geojson")
    utm = CRS.from_epsg(32618)
    return reproject(fc.geometries, fc.crs, utm), utm


@pytest.fixture(scope="module")
def clear_road(small, reference):
    """The longest main road of the scene in full view (a frontage road runs next to another)."""
    lines, _ = reference
    props = [f.properties for f in read_lines(small / "reference.geojson").features]
    clear = [g for g, p in zip(lines, props, strict=True)
             if p["road_class"] == "main" and not p["occluded_fraction"] and not p["low_contrast"]]
    return max(clear, key=lambda g: g.length)


def to_utm(geom, utm):
    return reproject([geom], WGS84, utm)[0]


def to_lonlat(geom, utm):
    return reproject([geom], utm, WGS84)[0]


def lonlat(point, utm):
    p = to_lonlat(point, utm)
    return [p.x, p.y]


def roads(doc):
    return {f["properties"]["edge_id"]: f for f in doc["features"] if f["properties"]["kind"] == "road"}


def vertices(doc):
    return {f["properties"]["vertex_id"]: f for f in doc["features"] if f["properties"]["kind"] == "vertex"}


def deviation(line, truth, n=100):
    return np.array([truth.distance(line.interpolate(f, normalized=True)) for f in np.linspace(0, 1, n)])


def open_pairs(doc, utm):
    """Pairs of dead ends of a graph whose straight join crosses no edge (and comes near none)."""
    ends = [v for v in vertices(doc).values() if v["properties"]["degree"] == 1]
    edges = shapely.union_all([to_utm(shape(f["geometry"]), utm) for f in roads(doc).values()])
    for i, a in enumerate(ends):
        for b in ends[i + 1:]:
            seg = shapely.LineString([to_utm(shape(v["geometry"]), utm) for v in (a, b)])
            if seg.length > 40 and shapely.ops.substring(seg, 12, seg.length - 12).distance(edges) > 7:
                yield a, b


def edit(c, job_id, **body):
    return c.post(f"/jobs/{job_id}/graph/edits", json=body)


def is_problem(r, status):
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == PROBLEM
    body = r.json()
    assert body["status"] == status and body["detail"] and "Traceback" not in r.text
    return body


def test_trace_and_follow_return_lines_along_a_road(server, small, job, reference, clear_road):
    lines, utm = reference
    road = clear_road
    a, m, b = (road.interpolate(f, normalized=True) for f in (0.2, 0.45, 0.7))
    stretch = shapely.ops.substring(road, 0.2 * road.length, 0.7 * road.length)
    with server.client(ALPHA) as c:
        for source in ({"image": {"href": str(small / "image.tif")}}, {"job": job}):
            r = c.post("/v1/trace", json={**source, "points": [lonlat(p, utm) for p in (a, m, b)]})
            assert r.status_code == 200, r.text
            assert r.headers["content-type"] == "application/geo+json"
            feature = r.json()
            assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
            line = to_utm(shape(feature["geometry"]), utm)
            assert np.median(deviation(line, stretch)) < 2.0  # metres, at 2 m a pixel
            assert feature["properties"]["length_m"] == pytest.approx(stretch.length, rel=0.1)
            assert feature["properties"]["cost"] > 0 and feature["properties"]["support"] > 0.7
        coarse = c.post("/v1/trace", json={"job": job, "points": [lonlat(a, utm), lonlat(b, utm)],
                                           "resolution": 4})
        assert coarse.json()["properties"]["resolution_m"] == 4.0
        ahead = road.interpolate(0.2 * road.length + 10)
        r = c.post("/v1/follow", json={"job": job, "seed": lonlat(a, utm), "towards": lonlat(ahead, utm),
                                       "max_length": 150})
        assert r.status_code == 200, r.text
        followed = r.json()
        line = to_utm(shape(followed["geometry"]), utm)
        assert followed["properties"]["stopped"] in ("lost the road", "left the image", "length limit")
        assert followed["properties"]["length_m"] > 40
        network = shapely.union_all(lines)
        assert np.percentile(deviation(line, network), 90) < 4.0
        # an azimuth pointing away from `ahead` follows the road the other way
        east, north = ahead.x - a.x, ahead.y - a.y
        back = (np.degrees(np.arctan2(east, north)) + 180) % 360
        r = c.post("/v1/follow", json={"image": {"href": str(small / "image.tif")}, "seed": lonlat(a, utm),
                                       "direction_deg": back, "max_length": 100})
        other = to_utm(shape(r.json()["geometry"]), utm)
        assert road.project(shapely.Point(other.coords[-1])) < road.project(a)


def test_add_delete_undo_move_join_split_as_versions(server, job, reference, tmp_path):
    _, utm = reference
    with server.client(ALPHA) as c:
        r = c.get(f"/jobs/{job}/graph")
        assert r.status_code == 200 and r.headers["content-type"] == "application/geo+json"
        start = int(r.headers["X-Graph-Version"])
        before = r.json()
        assert before["features"] == c.get(f"/jobs/{job}/graph", params={"version": 0}).json()["features"] \
            or start > 0
        # a straight road between two dead ends of the graph, crossing nothing
        pairs = list(open_pairs(before, utm))
        first = pairs[0]
        ids0 = {v["properties"]["vertex_id"] for v in first}
        second = next(pq for pq in pairs[1:] if not ids0 & {v["properties"]["vertex_id"] for v in pq})
        ends = [*first, *second]
        assert len({e["properties"]["vertex_id"] for e in ends}) == 4
        p, q = (shape(ends[i]["geometry"]) for i in (0, 1))
        mid = [(p.x + q.x) / 2, (p.y + q.y) / 2]
        r = edit(c, job, action="add_edge", points=[[p.x, p.y], mid, [q.x, q.y]], trace=False,
                 base_version=start)
        assert r.status_code == 201, r.text
        added = r.json()
        assert added["version"] == start + 1 == int(r.headers["X-Graph-Version"])
        assert r.headers["Location"].endswith(f"/jobs/{job}/graph?version={start + 1}")
        new_ids = set(roads(added["graph"])) - set(roads(before))
        assert len(new_ids) == 1 and min(new_ids) > max(roads(before))  # never a reused id
        (new_id,) = new_ids
        props = roads(added["graph"])[new_id]["properties"]
        ids = {ends[0]["properties"]["vertex_id"], ends[1]["properties"]["vertex_id"]}
        assert {props["from"], props["to"]} == ids  # both ends snapped onto the dead ends
        assert c.get(f"/jobs/{job}/graph").json()["features"] == added["graph"]["features"]
        # delete it: gone; undo: back
        r = edit(c, job, action="delete_edge", edge_id=new_id)
        assert r.status_code == 201 and new_id not in roads(r.json()["graph"])
        assert len(roads(r.json()["graph"])) == len(roads(before))
        r = c.post(f"/jobs/{job}/graph/undo")
        assert r.status_code == 201, r.text
        assert r.json()["version"] == start + 3 and new_id in roads(r.json()["graph"])
        assert roads(c.get(f"/jobs/{job}/graph").json()).keys() == roads(added["graph"]).keys()
        # move a dead end 6 m east: its edge now ends there
        vid = ends[0]["properties"]["vertex_id"]
        at = to_utm(shape(ends[0]["geometry"]), utm)
        to = lonlat(shapely.Point(at.x + 6, at.y), utm)
        moved = edit(c, job, action="move_vertex", vertex_id=vid, to=to).json()["graph"]
        assert shape(vertices(moved)[vid]["geometry"]).distance(shapely.Point(to)) < 1e-7
        touching = [f for f in roads(moved).values() if vid in (f["properties"][k] for k in ("from", "to"))]
        assert len(touching) == 2  # its own edge and the one added
        for edge in touching:
            coords = edge["geometry"]["coordinates"]
            end = coords[0] if edge["properties"]["from"] == vid else coords[-1]
            assert np.allclose(end, to, atol=1e-7)
        # join two dead ends with a straight edge; split it in the middle
        a, b = ends[2]["properties"]["vertex_id"], ends[3]["properties"]["vertex_id"]
        joined = edit(c, job, action="join", a=a, b=b).json()["graph"]
        (join_id,) = set(roads(joined)) - set(roads(moved))
        assert {roads(joined)[join_id]["properties"][k] for k in ("from", "to")} == {a, b}
        middle = shape(roads(joined)[join_id]["geometry"]).interpolate(0.5, normalized=True)
        r = edit(c, job, action="split_edge", edge_id=join_id, at=[middle.x, middle.y])
        split = r.json()["graph"]
        assert join_id not in roads(split) and len(roads(split)) == len(roads(joined)) + 1
        (new_vertex,) = set(vertices(split)) - set(vertices(joined))
        assert vertices(split)[new_vertex]["properties"]["degree"] == 2
        # the history
        listed = c.get(f"/jobs/{job}/graph/versions").json()
        assert listed["current"] == start + 6
        assert [v["action"] for v in listed["versions"][start + 1:]] == [
            "add_edge", "delete_edge", "undo", "move_vertex", "join", "split_edge"]
        assert listed["versions"][0]["action"] == "original" and listed["versions"][0]["version"] == 0
        assert listed["versions"][-1]["edges"] == len(roads(split))
        assert listed["versions"][start + 3]["detail"] == {"undid": start + 2, "restores": start + 1}
        old = c.get(f"/jobs/{job}/graph", params={"version": start + 1})
        assert old.headers["X-Graph-Version"] == str(start + 1) and old.json()["features"] == \
            added["graph"]["features"]
        # the GeoPackage of the current version opens, with both layers
        r = c.get(f"/jobs/{job}/graph", params={"f": "gpkg"})
        assert r.status_code == 200 and r.headers["content-type"] == "application/geopackage+sqlite3"
        gpkg = tmp_path / "roads.gpkg"
        gpkg.write_bytes(r.content)
        assert {name for name, _ in pyogrio.list_layers(gpkg)} == {"edges", "vertices"}
        assert pyogrio.read_info(gpkg, layer="edges")["features"] == len(roads(split))
        # a stale base version is refused, and so is an undo against one
        is_problem(edit(c, job, action="delete_edge", edge_id=new_id, base_version=start), 409)
        is_problem(c.post(f"/jobs/{job}/graph/undo", json={"base_version": start}), 409)


def test_evaluate_follows_the_edits(server, job, reference):
    lines, utm = reference
    with server.client(ALPHA) as c:
        def scores():
            r = c.post(f"/jobs/{job}/graph/evaluate")
            assert r.status_code == 200, r.text
            report = r.json()
            assert report["graph_version"] == int(r.headers["X-Graph-Version"])
            assert report["apls"] is not None and report["quality"] is not None
            return report["completeness"], report["correctness"]

        first = scores()
        graph = c.get(f"/jobs/{job}/graph").json()
        network = shapely.union_all(lines).buffer(8.0)
        # delete the edge with the most length off every road: correctness goes up
        false_m = {
            i: to_utm(shape(f["geometry"]), utm).difference(network).length for i, f in roads(graph).items()
        }
        worst = max(false_m, key=false_m.get)
        assert false_m[worst] > 50
        total = sum(to_utm(shape(f["geometry"]), utm).length for f in roads(graph).values())
        assert edit(c, job, action="delete_edge", edge_id=worst).status_code == 201
        deleted = scores()
        # correctness rises by at least half the share of the derived length that was false there
        assert deleted[1] > first[1] + 0.5 * false_m[worst] / total
        assert deleted[0] == pytest.approx(first[0], abs=0.01)
        # trace the reference road the automatic result covers least: completeness goes up (8 clicks:
        # on the small scene that is a faint road 15-20 m beside a bright one, which a trace through
        # 4 clicks leaves for the bright road between the clicks)
        edges = shapely.union_all([to_utm(shape(f["geometry"]), utm) for f in roads(graph).values()])
        missed = max(lines, key=lambda g: g.difference(edges.buffer(8.0)).length)
        clicks = [lonlat(missed.interpolate(f, normalized=True), utm) for f in np.linspace(0.02, 0.98, 8)]
        r = edit(c, job, action="add_edge", points=clicks)
        assert r.status_code == 201, r.text
        traced = scores()
        # the traced road should win back at least half of what was missed along it
        share = missed.difference(edges.buffer(8.0)).length / sum(g.length for g in lines)
        assert share > 0.01
        assert traced[0] > deleted[0] + 0.5 * share and traced[1] > first[1]
        # undo both: the automatic result's scores again
        for _ in range(2):
            assert c.post(f"/jobs/{job}/graph/undo").status_code == 201
        assert scores() == pytest.approx(first)
        r = c.post(f"/jobs/{job}/graph/evaluate", json={"version": 0, "tolerance": 2})
        assert r.json()["completeness"] < first[0]  # a tighter buffer, the original graph


def test_a_traced_join_follows_the_road_and_undone_ids_stay_used(server, job, reference):
    lines, utm = reference
    network = shapely.union_all(lines)
    with server.client(ALPHA) as c:
        graph = c.get(f"/jobs/{job}/graph").json()
        degree = {i: v["properties"]["degree"] for i, v in vertices(graph).items()}

        def apart(f):
            # no other edge, besides those meeting it at its ends, within 30 m: beside a parallel
            # road the least-cost trace may take the stronger line for a while, and is then noded
            # into it (in this scene an edge of the graph runs 16 m beside the first candidate)
            ends = {f["properties"]["from"], f["properties"]["to"]}
            others = [to_utm(shape(o["geometry"]), utm) for o in roads(graph).values()
                      if not ends & {o["properties"]["from"], o["properties"]["to"]}]
            return to_utm(shape(f["geometry"]), utm).distance(shapely.union_all(others)) > 30.0

        def on_road(f):
            line = to_utm(shape(f["geometry"]), utm)
            ends = (f["properties"]["from"], f["properties"]["to"])
            return (80 < line.length < 400 and ends[0] != ends[1] and min(degree[e] for e in ends) >= 2
                    and np.percentile(deviation(line, network), 90) < 2.0 and apart(f))

        edge = next(f for f in roads(graph).values() if on_road(f))
        a, b = edge["properties"]["from"], edge["properties"]["to"]
        assert edit(c, job, action="delete_edge", edge_id=edge["properties"]["edge_id"]).status_code == 201
        r = edit(c, job, action="join", a=a, b=b, trace=True)
        assert r.status_code == 201, r.text
        joined = r.json()["graph"]
        (new_id,) = set(roads(joined)) - set(roads(graph))
        props = roads(joined)[new_id]["properties"]
        assert {props["from"], props["to"]} == {a, b}
        traced = to_utm(shape(roads(joined)[new_id]["geometry"]), utm)
        assert np.median(deviation(traced, to_utm(shape(edge["geometry"]), utm))) < 2.0
        for _ in range(2):
            assert c.post(f"/jobs/{job}/graph/undo").status_code == 201
        assert roads(c.get(f"/jobs/{job}/graph").json()).keys() == roads(graph).keys()
        again = edit(c, job, action="join", a=a, b=b).json()["graph"]
        (another,) = set(roads(again)) - set(roads(graph))
        assert another > new_id  # the undone edge's id is not handed out again
        assert c.post(f"/jobs/{job}/graph/undo").status_code == 201


def test_edits_belong_to_their_key(server, small, job):
    theirs = road_job(server, BETA, small)
    with server.client(BETA) as b, server.client(ALPHA) as a:
        for r in (
            b.get(f"/jobs/{job}/graph"),
            b.get(f"/jobs/{job}/graph/versions"),
            edit(b, job, action="delete_edge", edge_id=0),
            b.post(f"/jobs/{job}/graph/undo"),
            b.post(f"/jobs/{job}/graph/evaluate"),
            b.post("/v1/trace", json={"job": job, "points": [[-75, 0], [-75, 0.001]]}),
        ):
            is_problem(r, 404)
        # BETA's own job: its edits are its own, and ALPHA cannot see them either
        is_problem(b.post(f"/jobs/{theirs}/graph/undo"), 409)  # nothing to undo yet
        original = b.get(f"/jobs/{theirs}/graph").json()
        first = min(roads(original))
        r = edit(b, theirs, action="delete_edge", edge_id=first)
        assert r.status_code == 201 and r.json()["version"] == 1
        assert first not in roads(b.get(f"/jobs/{theirs}/graph").json())
        is_problem(a.get(f"/jobs/{theirs}/graph"), 404)
        is_problem(edit(a, theirs, action="delete_edge", edge_id=first), 404)
        assert b.get(f"/jobs/{theirs}/graph/versions").json()["current"] == 1
        is_problem(b.post(f"/jobs/{theirs}/graph/evaluate"), 400)  # the job had no reference
        assert history_of(a, job) >= 0  # ALPHA's history is untouched by BETA's
        # dismissing the job forgets its edits
        assert b.delete(f"/jobs/{theirs}").status_code == 200
        is_problem(b.get(f"/jobs/{theirs}/graph/versions"), 404)
        assert server.store().graph_versions(theirs, key_owner(BETA)) == []


def history_of(client, job_id):
    listed = client.get(f"/jobs/{job_id}/graph/versions").json()
    assert [v["version"] for v in listed["versions"]] == list(range(listed["current"] + 1))
    return listed["current"]


@pytest.mark.parametrize(
    ("path", "body", "status"),
    [
        ("/v1/trace", {"points": [[-75, 0], [-75, 0.001]]}, 422),  # no image
        ("/v1/trace", {"image": {"href": "/etc/hostname"}, "points": [[-75, 0], [-75, 0.001]]}, 403),
        ("/v1/trace", {"image": {"href": "https://example.com/a.tif"}, "points": [[0, 0], [1, 1]]}, 400),
        ("/v1/trace", {"job": "no-such-job", "points": [[0, 0], [1, 1]]}, 404),
        ("/v1/trace", {"job": "JOB", "points": [[0, 0]]}, 422),  # one point
        ("/v1/trace", {"job": "JOB", "points": [[0, 0], [1, 1]]}, 422),  # off the image
        ("/v1/trace", {"job": "JOB", "points": [[0, 0], [1, 91]]}, 422),  # not a latitude
        ("/v1/follow", {"job": "JOB", "seed": [0, 0]}, 422),  # no direction
        ("/v1/follow", {"job": "JOB", "seed": [0, 0], "towards": [0, 0], "direction_deg": 3}, 422),
        ("/jobs/JOB/graph/edits", {"action": "paint"}, 422),
        ("/jobs/JOB/graph/edits", {"action": "delete_edge"}, 422),
        ("/jobs/JOB/graph/edits", {"action": "delete_edge", "edge_id": 999999}, 404),
        ("/jobs/JOB/graph/edits", {"action": "move_vertex", "vertex_id": 999999, "to": [0, 0]}, 404),
        ("/jobs/JOB/graph/edits", {"action": "join", "a": "VERTEX", "b": "VERTEX"}, 422),  # to itself
        ("/jobs/JOB/graph/edits", {"action": "add_edge", "points": [[0, 0], [0, 0.0001]]}, 422),  # off image
        ("/v1/trace", {"job": "JOB", "points": ["VXY", "VXY"]}, 422),  # one point twice
        ("/jobs/JOB/graph/edits", {"action": "add_edge", "points": ["VXY", "VXY"]}, 422),
        ("/jobs/JOB/graph/edits", {"action": "add_edge", "points": ["VXY", "VXY"], "trace": False}, 422),
        ("/jobs/no-such-job/graph/edits", {"action": "delete_edge", "edge_id": 1}, 404),
        ("/jobs/JOB/graph/evaluate", {"reference": {"href": "/etc/passwd"}}, 403),
        ("/jobs/JOB/graph/evaluate", {"nonsense": 1}, 422),
    ],
)
def test_bad_requests_are_problems(server, job, path, body, status):
    with server.client(ALPHA) as c:
        text = json.dumps(body).replace('"JOB"', json.dumps(job))
        if '"VERTEX"' in text:  # a vertex the job's current graph has
            vertex = min(vertices(c.get(f"/jobs/{job}/graph").json()))
            text = text.replace('"VERTEX"', str(vertex))
        if '"VXY"' in text:  # a point on the image (a vertex's)
            (first, *_) = vertices(c.get(f"/jobs/{job}/graph").json()).values()
            text = text.replace('"VXY"', json.dumps(first["geometry"]["coordinates"][:2]))
        sent = json.loads(text)
        is_problem(c.post(path.replace("JOB", job), json=sent), status)


def test_bad_graph_queries_and_unfinished_jobs(server, large, job):
    with server.client(ALPHA) as c:
        is_problem(c.get(f"/jobs/{job}/graph", params={"version": 10**6}), 404)
        is_problem(c.get(f"/jobs/{job}/graph", params={"f": "shp"}), 422)
        is_problem(c.get("/jobs/no-such-job/graph"), 404)
        slow = submit(c, {"image": {"href": str(large / "image.tif")}, "resolution": 2}).json()["jobID"]
        try:
            body = is_problem(c.get(f"/jobs/{slow}/graph"), 409)
            assert "no road graph" in body["detail"]
            is_problem(c.post("/v1/trace", json={"job": slow, "points": [[0, 0], [1, 1]]}), 409)
        finally:
            c.delete(f"/jobs/{slow}")
