"""What the editing endpoints do with core: trace, follow, edit a graph, evaluate it.

These run in the API process (in its thread pool), unlike jobs: each is an
interactive step bounded by core's windows (a trace reads at most
``max_window_px``² pixels), and at most :data:`MAX_TOOLS` run at once.
Graphs travel as the GeoJSON text :meth:`delineate.core.graph.RoadGraph.write_geojson`
writes, which is what the store keeps per version; coordinates come and go
as ``[lon, lat]``. Core modules are imported inside the functions, so the
API process loads them only when an editing endpoint is first used.

Edge and vertex ids are never reused within a job's history: the highest
ids handed out so far travel in the graph's ``delineate`` member
(``edit_ids``), and what an edit creates is numbered above them.
"""

from __future__ import annotations

import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from delineate.app.errors import NotFoundError
from delineate.schemas.editing import AddEdge, DeleteEdge, FollowRequest, Join, MoveVertex, SplitEdge

if TYPE_CHECKING:
    from pyproj import CRS
    from shapely import LineString

    from delineate.core.graph import RoadGraph

#: Tools (trace, follow, evaluate) running at once in the API process.
MAX_TOOLS = 2
_tools = threading.BoundedSemaphore(MAX_TOOLS)
GPKG = "application/geopackage+sqlite3"


@contextmanager
def _tool() -> Iterator[None]:
    with _tools:
        yield


def _wgs84() -> CRS:
    from pyproj import CRS

    return CRS.from_epsg(4326)


def _to_lonlat(line: LineString, crs: CRS) -> LineString:
    from delineate.core.vector import reproject

    out = reproject([line], crs, _wgs84())[0]
    assert out.geom_type == "LineString"
    return out


def _from_lonlat(points: Sequence[Sequence[float]], crs: CRS) -> list[tuple[float, float]]:
    from pyproj import Transformer

    to = Transformer.from_crs(_wgs84(), crs, always_xy=True)
    return [(float(x), float(y)) for x, y in (to.transform(p[0], p[1]) for p in points)]


def _feature(line_lonlat: LineString, **properties: Any) -> dict[str, Any]:
    from pyproj import Geod

    length = Geod(ellps="WGS84").geometry_length(line_lonlat)
    coords = [[round(x, 9), round(y, 9)] for x, y, *_ in line_lonlat.coords]
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": {"length_m": round(float(length), 3), **properties},
    }


# ---------------------------------------------------------------------- tools


def trace_feature(image: Path, points: Sequence[Sequence[float]], *, resolution: float | None = None
                  ) -> dict[str, Any]:
    """The traced road through lon/lat `points` as a GeoJSON Feature (``length_m``, ``cost``, ...)."""
    from delineate.core.roads.tracing import TraceParams, trace

    with _tool():
        result = trace(str(image), points, crs=_wgs84(), params=TraceParams(resolution_m=resolution))
    return _feature(
        _to_lonlat(result.line, result.crs),
        cost=round(result.cost, 3),
        support=round(result.support, 3),
        resolution_m=round(result.resolution_m, 3),
    )


def follow_feature(image: Path, body: FollowRequest) -> dict[str, Any]:
    """The followed road as a GeoJSON Feature (``length_m``, ``stopped``, ...)."""
    import math

    from delineate.core.errors import InvalidInputError
    from delineate.core.raster import inspect_raster
    from delineate.core.roads.tracing import FollowParams, follow

    crs = inspect_raster(image).grid.crs
    if crs is None:
        raise InvalidInputError(f"{image}: following needs an image with a CRS")
    (seed,) = _from_lonlat([body.seed], crs)
    if body.towards is not None:
        (ahead,) = _from_lonlat([body.towards], crs)
        direction = (ahead[0] - seed[0], ahead[1] - seed[1])
        if math.hypot(*direction) == 0:
            raise InvalidInputError("'towards' is the seed itself: it gives no direction")
    else:
        azimuth = math.radians(body.direction_deg or 0.0)
        direction = (math.sin(azimuth), math.cos(azimuth))  # (east, north)
    params = FollowParams(max_length_m=body.max_length)
    with _tool():
        result = follow(str(image), seed, direction, params=params)
    return _feature(
        _to_lonlat(result.line, result.crs),
        stopped=result.stopped,
        steps=result.steps,
        mean_ncc=round(result.mean_ncc, 3),
    )


# ---------------------------------------------------------------------- graphs as text


def read_graph(text: str) -> RoadGraph:
    """A road graph from its GeoJSON text."""
    from delineate.core.graph import RoadGraph

    with tempfile.TemporaryDirectory(prefix="delineate-graph-") as tmp:
        path = Path(tmp) / "roads.geojson"
        path.write_text(text, encoding="utf-8")
        return RoadGraph.read_geojson(path)


def graph_text(graph: RoadGraph) -> str:
    """The GeoJSON text of a road graph."""
    with tempfile.TemporaryDirectory(prefix="delineate-graph-") as tmp:
        return graph.write_geojson(Path(tmp) / "roads.geojson").read_text(encoding="utf-8")


def count_edges(text: str) -> int:
    """Edges of a graph's GeoJSON text."""
    import json

    features = json.loads(text).get("features") or []
    return sum(1 for f in features if (f.get("properties") or {}).get("kind") == "road")


def gpkg_bytes(text: str) -> bytes:
    """The graph as a GeoPackage (``edges`` and ``vertices`` layers, native CRS)."""
    with tempfile.TemporaryDirectory(prefix="delineate-graph-") as tmp:
        return read_graph(text).write_gpkg(Path(tmp) / "roads.gpkg").read_bytes()


# ---------------------------------------------------------------------- edits


def _ids(graph: RoadGraph) -> tuple[set[int], set[int]]:
    edges = {int(d["edge_id"]) for *_, d in graph.edges() if d.get("edge_id") is not None}
    return edges, {int(n) for n in graph.graph.nodes}


def _highs(graph: RoadGraph) -> dict[str, int]:
    edges, vertices = _ids(graph)
    seen = graph.metadata.get("edit_ids") or {}
    return {
        "edge": max([int(seen.get("edge", -1)), *edges], default=-1),
        "vertex": max([int(seen.get("vertex", -1)), *vertices], default=-1),
    }


def _fresh_ids(before: RoadGraph, after: RoadGraph) -> RoadGraph:
    """`after` with what the edit created numbered above every id `before`'s history handed out.

    An edge is the same edge when `before` has its id between the same two
    vertices (a moved vertex keeps its edges); the pieces of a split edge,
    which core may give the split edge's freed id, are new.
    """
    import networkx as nx

    highs = _highs(before)
    kept = {int(d["edge_id"]): {u, v} for u, v, _, d in before.edges()}
    new_edges = sorted(
        (d for u, v, _, d in after.edges() if kept.get(int(d["edge_id"])) != {u, v}),
        key=lambda d: int(d["edge_id"]),
    )
    for i, d in enumerate(new_edges):
        d["edge_id"] = highs["edge"] + 1 + i
    new_vertices = sorted(set(after.graph.nodes) - set(before.graph.nodes))
    mapping = {v: highs["vertex"] + 1 + i for i, v in enumerate(new_vertices)}
    if mapping:
        after.graph = nx.relabel_nodes(after.graph, mapping, copy=True)
    after.metadata["edit_ids"] = {"edge": highs["edge"] + len(new_edges),
                                  "vertex": highs["vertex"] + len(new_vertices)}
    return after


def _need_edge(graph: RoadGraph, edge_id: int) -> None:
    if not any(d.get("edge_id") == edge_id for *_, d in graph.edges()):
        raise NotFoundError(f"the graph has no edge {edge_id}")


def _need_vertex(graph: RoadGraph, vertex_id: int) -> None:
    if vertex_id not in graph.graph:
        raise NotFoundError(f"the graph has no vertex {vertex_id}")


def _traced(image: Path, points: Sequence[Sequence[float]], crs: CRS, graph_crs: CRS
            ) -> tuple[LineString, float]:
    """A traced line in the graph's CRS, and its support."""
    from delineate.core.roads.tracing import trace
    from delineate.core.vector import reproject

    with _tool():
        result = trace(str(image), points, crs=crs)
    line = reproject([result.line], result.crs, graph_crs)[0]
    return line, result.support


def apply_edit(text: str, edit: AddEdge | DeleteEdge | MoveVertex | Join | SplitEdge, *, image: Path
               ) -> tuple[str, dict[str, Any], int]:
    """Apply one edit to a graph's GeoJSON: the new text, what the edit did, and the edge count.

    Raises
    ------
    NotFoundError
        An edge or vertex the edit names is not in the graph.
    InvalidInputError
        An edit core refuses (a vertex joined to itself, a trace through no valid pixels).
    """
    from shapely import LineString

    from delineate.core.roads.editing import EditSession

    graph = read_graph(text)
    session = EditSession.start(graph)
    detail: dict[str, Any] = edit.model_dump(mode="json", exclude={"action", "base_version"})
    if isinstance(edit, AddEdge):
        if edit.trace:
            line, support = _traced(image, edit.points, _wgs84(), graph.crs)
            session.add_line(line, support=round(support, 3))
        else:
            session.add_line(LineString(_from_lonlat(edit.points, graph.crs)))
    elif isinstance(edit, DeleteEdge):
        _need_edge(graph, edit.edge_id)
        session.delete_edge(edit.edge_id)
    elif isinstance(edit, SplitEdge):
        _need_edge(graph, edit.edge_id)
        (xy,) = _from_lonlat([edit.at], graph.crs)
        session.split_edge(edit.edge_id, xy)
    elif isinstance(edit, MoveVertex):
        _need_vertex(graph, edit.vertex_id)
        (xy,) = _from_lonlat([edit.to], graph.crs)
        session.move_vertex(edit.vertex_id, xy)
    else:
        _need_vertex(graph, edit.a)
        _need_vertex(graph, edit.b)
        if edit.trace and edit.a != edit.b:
            ends = [graph.xy(edit.a)[:2], graph.xy(edit.b)[:2]]
            line, _ = _traced(image, ends, graph.crs, graph.crs)
            coords = [ends[0], *list(line.coords)[1:-1], ends[1]]  # exactly at the two vertices
            session.add_line(LineString(coords), kind="join", between=(edit.a, edit.b))
        else:
            session.join(edit.a, edit.b)
    detail.update(session.edits[-1].detail)
    edited = _fresh_ids(graph, session.current)
    return graph_text(edited), detail, edited.n_edges


def carry_ids(restored: str, undone: str) -> str:
    """The graph an undo restores, remembering the ids the undone versions handed out."""
    graph, later = read_graph(restored), read_graph(undone)
    graph.metadata["edit_ids"] = {k: max(a, b) for (k, a), b in
                                  zip(_highs(graph).items(), _highs(later).values(), strict=True)}
    return graph_text(graph)


def evaluate_graph(text: str, reference: Path, *, dont_evaluate: Path | None, tolerance: float,
                   apls_snap: float) -> dict[str, Any]:
    """The evaluation report of a graph against reference lines (as the road job's report has it)."""
    from delineate.core.evaluation.report import evaluate
    from delineate.core.vector import read_lines, read_polygons, reproject

    graph = read_graph(text)
    ref = read_lines(reference)
    regions = None
    if dont_evaluate is not None:
        polygons = read_polygons(dont_evaluate)
        regions = reproject(polygons.geometries, polygons.crs, graph.crs)
    with _tool():
        report = evaluate(graph.lines(), reproject(ref.geometries, ref.crs, graph.crs), tolerance_m=tolerance,
                          dont_evaluate=regions, apls_snap_m=apls_snap, metric_crs=graph.crs)
    return report.to_dict()
