from __future__ import annotations

import json

import numpy as np
import pyogrio
import pytest
from pyproj import CRS
from shapely import LineString

from delineate.core.errors import InvalidInputError, OutputExistsError, VectorIOError
from delineate.core.graph import RoadGraph

UTM = CRS.from_epsg(32618)


def _cross():
    lines = [LineString([(420000, 4510000), (420200, 4510000)]),
             LineString([(420100, 4509900), (420100, 4510100)])]
    return RoadGraph.from_lines(lines, crs=UTM, attrs=[{"width_m": 6.0}, {"width_m": 9.0}],
                                metadata={"resolution_m": 4.0, "counts": {"road_segs": 2}})


def test_from_lines_nodes_the_crossing():
    g = _cross()
    assert g.n_vertices == 5 and g.n_edges == 4
    assert sorted(dict(g.graph.degree).values()) == [1, 1, 1, 1, 4]
    assert g.total_length() == pytest.approx(400.0)
    assert sorted(d["width_m"] for *_, d in g.edges()) == [6.0, 6.0, 9.0, 9.0]


def test_edge_geometry_runs_from_u_to_v_even_if_given_reversed():
    g = RoadGraph(crs=UTM)
    a, b = g.add_vertex((0, 0)), g.add_vertex((10, 0))
    g.add_edge(a, b, LineString([(10, 0.2), (5, 1), (0, 0.1)]))
    (_, _, _, d), = g.edges()
    assert d["geometry"].coords[0] == (0.0, 0.0) and d["geometry"].coords[-1] == (10.0, 0.0)


def test_new_ids_stay_unique_when_the_networkx_graph_is_changed_directly():
    g = RoadGraph(crs=UTM)
    vs = [g.add_vertex((float(i), 0.0)) for i in range(4)]
    for i in range(3):
        g.add_edge(vs[i], vs[i + 1], LineString([(i, 0), (i + 1, 0)]))
    assert vs == [0, 1, 2, 3] and [g.graph[i][i + 1][0]["edge_id"] for i in range(3)] == [0, 1, 2]
    # the largest id removed behind the graph's back is free again, as before
    g.graph.remove_edge(vs[2], vs[3])
    g.add_edge(vs[2], vs[3], LineString([(2, 0), (3, 0)]))
    assert sorted(d["edge_id"] for *_, d in g.edges()) == [0, 1, 2]
    # vertices and edges added directly, larger ids included, are never handed out again
    g.graph.add_node(40, xy=(9.0, 9.0))
    g.graph.add_edge(vs[0], 40, geometry=LineString([(0, 0), (9, 9)]), edge_id=70)
    assert g.add_vertex((5.0, 5.0)) == 41
    g.graph.remove_node(41)
    g.graph.add_node(42, xy=(1.0, 1.0))  # same count as before, so only the id check sees it
    assert g.add_vertex((6.0, 6.0)) == 43 and g.graph.nodes[42]["xy"] == (1.0, 1.0)
    g.add_edge(vs[3], 43, LineString([(3, 0), (6, 6)]))
    assert max(d["edge_id"] for *_, d in g.edges()) == 71
    assert len({d["edge_id"] for *_, d in g.edges()}) == g.n_edges == 5


def test_geojson_from_and_to_are_where_the_geometry_starts_and_ends():
    g = RoadGraph(crs=UTM)
    a, b = g.add_vertex((420000, 4510000)), g.add_vertex((420010, 4510000))
    g.add_edge(b, a, LineString([(420010, 4510000), (420005, 4510001), (420000, 4510000)]))
    (road,) = [f for f in g.features() if f.properties["kind"] == "road"]
    assert (road.properties["from"], road.properties["to"]) == (b, a)  # networkx lists it as (a, b)
    assert road.geometry.coords[0] == g.xy(b) and road.geometry.coords[-1] == g.xy(a)


def test_geojson_roundtrip_is_lossless(tmp_path):
    g = _cross()
    g.add_edge(0, 0, LineString([(420000, 4510000), (419950, 4510050), (420000, 4510100),
                                 (420000, 4510000)]), confidence=0.4, dubious=True, flags=["loop"])
    path = g.write_geojson(tmp_path / "g.geojson")
    doc = json.loads(path.read_text())
    assert doc["delineate"]["crs"] == "EPSG:32618" and doc["delineate"]["resolution_m"] == 4.0
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("road") == 5 and kinds.count("vertex") == 5
    road = next(f for f in doc["features"] if f["properties"]["kind"] == "road")
    assert set(road["properties"]) >= {"edge_id", "from", "to", "length_m", "width_m", "confidence",
                                       "dubious", "flags"}
    back = RoadGraph.read_geojson(path)
    assert back.crs == UTM and back.n_edges == g.n_edges and back.n_vertices == g.n_vertices
    assert back.total_length() == pytest.approx(g.total_length(), abs=1e-3)
    assert dict(back.graph.degree) == dict(g.graph.degree)
    loops = [d for u, v, _, d in back.edges() if u == v]
    assert loops and loops[0]["flags"] == ["loop"] and loops[0]["dubious"] is True
    for n in g.graph.nodes:
        np.testing.assert_allclose(back.xy(n), g.xy(n), atol=1e-3)


def test_written_read_and_written_again_is_the_same_file(tmp_path):
    """Lon/lat at 1e-9° moves a coordinate by up to 0.1 mm: a length must not change its last digit."""
    rng = np.random.default_rng(7)
    g = RoadGraph(crs=UTM)
    for k in range(200):
        start = np.array([420000.0 + 300 * (k % 20), 4510000.0 + 300 * (k // 20)])
        pts = start + np.cumsum(rng.uniform(-40, 40, size=(4, 2)), axis=0)
        a, b = g.add_vertex(pts[0]), g.add_vertex(pts[-1])
        g.add_edge(a, b, LineString(pts))
    first = g.write_geojson(tmp_path / "a.geojson")
    again = RoadGraph.read_geojson(first).write_geojson(tmp_path / "b.geojson")
    a_doc, b_doc = json.loads(first.read_text()), json.loads(again.read_text())
    assert a_doc["features"] == b_doc["features"]


def test_read_refuses_plain_geojson(tmp_path):
    p = tmp_path / "plain.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": []}))
    with pytest.raises(VectorIOError, match="not a Delineate road graph"):
        RoadGraph.read_geojson(p)


def test_geopackage_has_edges_and_vertices_layers(tmp_path):
    g = _cross()
    path = g.write_gpkg(tmp_path / "g.gpkg")
    layers = dict(pyogrio.list_layers(path))
    assert layers == {"edges": "LineString", "vertices": "Point"}
    info = pyogrio.read_info(path, layer="edges")
    assert info["features"] == 4 and "EPSG:32618" in info["crs"]
    assert {"edge_id", "from", "to", "width_m", "confidence"} <= set(info["fields"])
    with pytest.raises(OutputExistsError):
        g.write_gpkg(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.gpkg"]


def test_geopackage_is_version_1_2(tmp_path):
    import sqlite3

    path = _cross().write_gpkg(tmp_path / "g.gpkg")
    with sqlite3.connect(path) as db:
        application_id = db.execute("PRAGMA application_id").fetchone()[0]
        user_version = db.execute("PRAGMA user_version").fetchone()[0]
    assert application_id.to_bytes(4, "big") == b"GPKG" and user_version == 10200


def test_layers_have_one_geometry_type_and_flat_properties(tmp_path):
    g = _cross()
    g.add_edge(0, 1, LineString([(420000, 4510000), (420050, 4510020), (420100, 4510000)]),
               confidence=0.4, dubious=True, flags=["weak MASK support", "short dead end"], segs=[3, 7])
    edges = json.loads(g.write_layer(tmp_path / "edges.geojson", "edges").read_text())
    vertices = json.loads(g.write_layer(tmp_path / "vertices.geojson", "vertices").read_text())
    assert {f["geometry"]["type"] for f in edges["features"]} == {"LineString"}
    assert {f["geometry"]["type"] for f in vertices["features"]} == {"Point"}
    assert len(edges["features"]) == g.n_edges and len(vertices["features"]) == g.n_vertices
    assert edges["delineate"]["layer"] == "edges" and vertices["delineate"]["crs"] == "EPSG:32618"
    flagged = next(f["properties"] for f in edges["features"] if f["properties"]["dubious"])
    assert "kind" not in flagged
    assert flagged["flags"] == "weak MASK support,short dead end" and flagged["segs"] == "3,7"
    scalars = (str, int, float, bool, type(None))
    assert all(isinstance(v, scalars) for f in edges["features"] for v in f["properties"].values())
    assert set(vertices["features"][0]["properties"]) == {"vertex_id", "degree"}
    # GDAL reads each as a layer of one geometry type and writes it as a Shapefile and a CSV
    assert pyogrio.read_info(tmp_path / "edges.geojson")["geometry_type"] == "LineString"
    assert pyogrio.read_info(tmp_path / "vertices.geojson")["geometry_type"] == "Point"
    meta, _, wkb, fields = pyogrio.raw.read(tmp_path / "edges.geojson")
    for driver, name, options in (("ESRI Shapefile", "edges.shp", {}),
                                  ("CSV", "edges.csv", {"GEOMETRY": "AS_WKT"})):
        pyogrio.raw.write(tmp_path / name, wkb, fields, fields=meta["fields"], geometry_type="LineString",
                          crs=meta["crs"], driver=driver, layer_options=options)
    shp = pyogrio.raw.read(tmp_path / "edges.shp")
    assert len(shp[2]) == g.n_edges
    assert "weak MASK support,short dead end" in set(shp[3][list(shp[0]["fields"]).index("flags")])
    assert (tmp_path / "edges.csv").read_text().splitlines()[0].startswith("WKT,")
    with pytest.raises(InvalidInputError, match="edges and vertices"):
        g.layer_features("roads")
