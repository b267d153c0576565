"""The road graph: a networkx MultiGraph with a LineString per edge, and its files.

Vertices are road intersections and road ends; edges are the road stretches
between them, each with its centre line in the graph's native CRS (a
projected CRS in metres or feet), so parallel edges between two vertices
and loops (a road that leaves and comes back to one intersection) are
allowed — a real network has both (report Appendix 2 §1).

Files follow the contract of ``docs/architecture.md``:

* GeoJSON (RFC 7946, WGS 84 lon/lat; z in metres when there is a DEM): one
  LineString feature per edge (``kind: "road"``, ``edge_id``, ``from``,
  ``to``, ``length_m``, ``width_m``, ``confidence``, ``dubious``, ``flags``
  and any further attributes) and one Point feature per vertex
  (``kind: "vertex"``, ``vertex_id``, ``degree``), with a ``delineate``
  foreign member carrying the version, the native CRS, the resolution, the
  parameters and the per-stage counts. :meth:`RoadGraph.read_geojson` reads
  it back into the same graph (coordinates to 0.1 mm).
* GeoPackage with two layers, ``edges`` and ``vertices``, in the native CRS,
  for QGIS users.
* The same two layers as GeoJSON files of one geometry type each
  (:meth:`RoadGraph.write_layer`), which GIS tools open as one layer and
  ``ogr2ogr`` turns into a Shapefile or a CSV: no ``kind``, and list values
  (``flags``, ``segs``, ``link``) as comma-separated text.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import shapely
from pyproj import CRS
from shapely import LineString, Point

from delineate.core import __version__
from delineate.core.errors import CRSError, InvalidInputError, VectorIOError
from delineate.core.fileio import check_output
from delineate.core.linework import build_line_graph
from delineate.core.vector import Feature, jsonable, read_features, reproject, write_geojson

__all__ = ["EDGE_FIELDS", "RoadGraph"]

#: Edge attributes every edge has, in the order files list them.
EDGE_FIELDS = ("edge_id", "from", "to", "length_m", "width_m", "confidence", "dubious", "flags")


@dataclass
class RoadGraph:
    """A road network: topology (networkx MultiGraph), geometry and provenance.

    Attributes
    ----------
    graph : networkx.MultiGraph
        Nodes are int vertex ids with attribute ``xy`` (tuple of 2 or 3
        floats); edges carry ``geometry`` (LineString from the ``u`` vertex
        to the ``v`` vertex) and ``width_m``, ``confidence``, ``dubious``,
        ``flags`` and any further attributes.
    crs : pyproj.CRS
        The native (projected) CRS of every coordinate.
    metadata : dict
        Version, resolution, parameters, per-stage counts and timings.
    """

    graph: nx.MultiGraph = field(default_factory=nx.MultiGraph)
    crs: CRS = field(default_factory=lambda: CRS.from_epsg(3857))
    metadata: dict[str, Any] = field(default_factory=dict)
    # The largest vertex id and the vertex count it was taken at, so that adding V vertices
    # is O(V), not O(V²) (a large scene's graph has ~10⁵ vertices): rescanned when the count differs
    # (a change made to ``graph`` directly) or the next id turns out to be taken.
    _top_vertex: tuple[int, int] | None = field(default=None, init=False, repr=False, compare=False)

    # ------------------------------------------------------------------ building

    def add_vertex(self, xy: Sequence[float]) -> int:
        """Add a vertex at `xy` and return its id (one more than the largest in use)."""
        n = self.graph.number_of_nodes()
        top = self._top_vertex
        if top is None or top[1] != n or top[0] + 1 in self.graph:
            top = (int(max(self.graph.nodes, default=-1)), n)
        vid = top[0] + 1
        self.graph.add_node(vid, xy=tuple(float(v) for v in xy))
        self._top_vertex = (vid, n + 1)
        return int(vid)

    def add_edge(self, u: int, v: int, geometry: LineString, **attrs: Any) -> int:
        """Add an edge between existing vertices; its geometry's ends are moved onto them.

        Returns
        -------
        int
            The edge key (unique among the parallel edges of ``u, v``).

        Notes
        -----
        Without an ``edge_id`` attribute the edge gets one more than the
        largest in use, which takes a pass over the edges: builders of whole
        graphs pass their own ids.
        """
        if u not in self.graph or v not in self.graph:
            raise InvalidInputError(f"edge ({u}, {v}) names a vertex that does not exist")
        coords = np.asarray(geometry.coords, dtype=float)
        if len(coords) < 2:
            raise InvalidInputError("an edge needs at least two coordinates")
        ndim = coords.shape[1]
        pu = np.asarray(self.graph.nodes[u]["xy"][:2])
        pv = np.asarray(self.graph.nodes[v]["xy"][:2])
        forward = np.hypot(*(coords[0, :2] - pu)) + np.hypot(*(coords[-1, :2] - pv))
        backward = np.hypot(*(coords[-1, :2] - pu)) + np.hypot(*(coords[0, :2] - pv))
        if backward < forward:
            coords = coords[::-1].copy()  # the geometry runs from u to v
        coords[0, :2] = pu
        coords[-1, :2] = pv
        geom = LineString(coords[:, :ndim])
        data = {"width_m": None, "confidence": 1.0, "dubious": False, "flags": [], **attrs}
        if data.get("edge_id") is None:
            data["edge_id"] = self._next_edge_id()
        return int(self.graph.add_edge(u, v, geometry=geom, **data))

    def _next_edge_id(self) -> int:
        ids = [d.get("edge_id") for *_, d in self.graph.edges(data=True)]
        return 1 + max((int(i) for i in ids if i is not None), default=-1)

    def find_edge(self, edge_id: int) -> tuple[int, int, int]:
        """``(u, v, key)`` of the edge with this stable id.

        Raises
        ------
        InvalidInputError
            No such edge.
        """
        for u, v, k, d in self.edges():
            if d.get("edge_id") == edge_id:
                return u, v, k
        raise InvalidInputError(f"there is no edge {edge_id}")

    @classmethod
    def from_lines(cls, lines: Sequence[LineString], *, crs: CRS,
                   attrs: Sequence[Mapping[str, Any]] | None = None,
                   snap_tolerance: float = 0.5, metadata: Mapping[str, Any] | None = None) -> RoadGraph:
        """Node a set of centre lines into a graph (see :func:`delineate.core.linework.build_line_graph`).

        Parameters
        ----------
        lines : sequence of LineString
            In `crs`.
        crs : pyproj.CRS
        attrs : sequence of mapping, optional
            Attributes per input line, given to the edges cut from it (the
            edge takes those of the input line it overlaps most).
        snap_tolerance : float
            In CRS units.
        """
        lg = build_line_graph(lines, snap_tolerance=snap_tolerance)
        g = cls(crs=crs, metadata=dict(metadata or {}))
        for i, (x, y) in enumerate(lg.nodes):
            g.graph.add_node(i, xy=(float(x), float(y)))
        tree = shapely.STRtree(list(lines)) if attrs is not None and len(lines) else None
        own_ids = attrs is not None and any("edge_id" in a for a in attrs)
        for i, e in enumerate(lg.edges):
            extra: dict[str, Any] = {} if own_ids else {"edge_id": i}
            if tree is not None and attrs is not None:
                mid = e.geometry.interpolate(0.5, normalized=True)
                extra.update(attrs[int(tree.nearest(mid))])
            g.add_edge(e.u, e.v, e.geometry, **extra)
        return g

    # ------------------------------------------------------------------ queries

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return int(self.graph.number_of_nodes())

    @property
    def n_edges(self) -> int:
        """Number of edges."""
        return int(self.graph.number_of_edges())

    def edges(self) -> Iterator[tuple[int, int, int, dict[str, Any]]]:
        """``(u, v, key, attributes)`` of every edge."""
        for u, v, k, d in self.graph.edges(keys=True, data=True):
            yield int(u), int(v), int(k), d

    def lines(self) -> list[LineString]:
        """Every edge's geometry."""
        return [d["geometry"] for *_, d in self.edges()]

    def total_length(self) -> float:
        """Sum of the edges' planar lengths in CRS units."""
        return float(sum(d["geometry"].length for *_, d in self.edges()))

    def xy(self, v: int) -> tuple[float, ...]:
        """A vertex's coordinates."""
        return tuple(self.graph.nodes[v]["xy"])

    def copy(self) -> RoadGraph:
        """A deep copy (geometries are immutable and shared)."""
        return RoadGraph(self.graph.copy(), self.crs, json.loads(json.dumps(self.metadata, default=str)))

    # ------------------------------------------------------------------ files

    def _unit_m(self) -> float:
        if self.crs.is_projected:
            factor = self.crs.axis_info[0].unit_conversion_factor
            return float(factor) if factor else 1.0
        raise CRSError(f"the road graph's CRS {self.crs.name} is not projected")

    def features(self) -> list[Feature]:
        """GeoJSON-ready features: edges (``kind: road``) then vertices (``kind: vertex``)."""
        unit = self._unit_m()
        out: list[Feature] = []
        for u, v, _, d in sorted(self.edges(), key=lambda e: (e[3].get("edge_id", 0), e[0], e[1], e[2])):
            if self._runs_from(d["geometry"], v, u):  # networkx lists an undirected edge either way round
                u, v = v, u
            length = round(d["geometry"].length * unit, 3)
            as_read = d.get("_as_read")
            if as_read is not None and as_read[0] is d["geometry"] and isinstance(as_read[1], int | float):
                length = as_read[1]  # unedited since read: the length the file had
            props: dict[str, Any] = {"kind": "road", "edge_id": d.get("edge_id"), "from": u, "to": v,
                                     "length_m": length}
            for key in ("width_m", "confidence", "dubious", "flags"):
                props[key] = d.get(key)
            props.update({key: val for key, val in d.items()
                          if key not in props and key != "geometry" and not key.startswith("_")})
            out.append(Feature(d["geometry"], props))
        for vid in sorted(self.graph.nodes):
            xy = self.graph.nodes[vid]["xy"]
            out.append(Feature(Point(xy), {"kind": "vertex", "vertex_id": int(vid),
                                           "degree": int(self.graph.degree(vid))}))
        return out

    def layer_features(self, layer: str) -> list[Feature]:
        """The features of one layer, ``edges`` or ``vertices``, with :func:`flat_properties`."""
        kinds = {"edges": "road", "vertices": "vertex"}
        if layer not in kinds:
            raise InvalidInputError(f"a road graph has the layers edges and vertices, not {layer!r}")
        return [Feature(f.geometry, flat_properties(f.properties)) for f in self.features()
                if f.properties["kind"] == kinds[layer]]

    def write_layer(self, path: str | os.PathLike[str], layer: str, *, overwrite: bool = False) -> Path:
        """Write one layer (``edges`` or ``vertices``) as RFC 7946 GeoJSON of one geometry type."""
        return write_geojson(path, self.layer_features(layer), crs=self.crs,
                             members={"delineate": {**self.member(), "layer": layer}}, overwrite=overwrite)

    def _runs_from(self, geometry: LineString, a: int, b: int) -> bool:
        """Whether `geometry` starts at vertex `a` rather than at `b`."""
        start = np.asarray(geometry.coords[0][:2])
        return bool(np.hypot(*(start - self.xy(a)[:2])) < np.hypot(*(start - self.xy(b)[:2])))

    def member(self) -> dict[str, Any]:
        """The ``delineate`` foreign member, in JSON types (NaN and ±inf as None)."""
        auth = self.crs.to_authority()
        crs_text = f"{auth[0]}:{auth[1]}" if auth else self.crs.to_wkt()
        rest = {k: v for k, v in self.metadata.items() if k not in ("version", "crs", "crs_wkt")}
        # as it is written: JSON types, an unbounded parameter (inf) as null
        return jsonable({"version": __version__, "crs": crs_text, "crs_wkt": self.crs.to_wkt(), **rest})

    def write_geojson(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the graph as RFC 7946 GeoJSON (see the module text)."""
        return write_geojson(path, self.features(), crs=self.crs, members={"delineate": self.member()},
                             overwrite=overwrite)

    @classmethod
    def read_geojson(cls, path: str | os.PathLike[str]) -> RoadGraph:
        """Read a road-graph GeoJSON written by :meth:`write_geojson`.

        Raises
        ------
        VectorIOError
            The file is not a road graph (no ``delineate`` member with a CRS,
            edges without ``from``/``to``, or vertices missing).
        """
        fc = read_features(path)
        member = fc.members.get("delineate")
        if not isinstance(member, Mapping) or not (member.get("crs_wkt") or member.get("crs")):
            raise VectorIOError(f"{path}: not a Delineate road graph (no 'delineate' member with a CRS)")
        crs = CRS.from_user_input(member.get("crs_wkt") or member["crs"])
        geoms = reproject(fc.geometries, fc.crs, crs)
        g = cls(crs=crs, metadata={k: v for k, v in member.items() if k not in ("crs", "crs_wkt")})
        edges = []
        for geom, f in zip(geoms, fc.features, strict=True):
            kind = f.properties.get("kind")
            if kind == "vertex":
                g.graph.add_node(int(f.properties["vertex_id"]), xy=tuple(geom.coords[0]))
            elif kind == "road":
                edges.append((geom, f.properties))
        for geom, props in edges:
            try:
                u, v = int(props["from"]), int(props["to"])
            except (KeyError, TypeError, ValueError) as err:
                raise VectorIOError(f"{path}: edge {props.get('edge_id')} has no from/to vertex") from err
            attrs = {k: val for k, val in props.items() if k not in ("kind", "from", "to", "length_m")}
            attrs["flags"] = list(attrs.get("flags") or [])
            key = g.add_edge(u, v, geom, **attrs)
            # The geometry came back through lon/lat at 1e-9°, so its length may differ from
            # the written one in the last rounded digit; keep the file's while it is unedited,
            # so that reading and writing again gives the same file.
            data = g.graph.edges[u, v, key]
            data["_as_read"] = (data["geometry"], props.get("length_m"))
        return g

    def write_gpkg(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write a GeoPackage with ``edges`` and ``vertices`` layers in the native CRS, atomically."""
        import tempfile

        import pyogrio

        out = check_output(path, overwrite=overwrite)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".gpkg", dir=out.parent)
        os.close(fd)
        tmp = Path(tmp_name)
        tmp.unlink()
        try:
            feats = self.features()
            roads = [f for f in feats if f.properties["kind"] == "road"]
            verts = [f for f in feats if f.properties["kind"] == "vertex"]
            crs = self.crs.to_wkt()
            _write_layer(tmp, "edges", roads, crs, "LineString", pyogrio)
            _write_layer(tmp, "vertices", verts, crs, "Point", pyogrio, append=True)
            os.chmod(tmp, 0o644)
            os.replace(tmp, out)
        except BaseException as err:  # Ctrl-C and SIGTERM too: no temporary file is left
            tmp.unlink(missing_ok=True)
            if isinstance(err, VectorIOError) or not isinstance(err, Exception):
                raise
            raise VectorIOError(f"cannot write {out}: {err}") from err
        return out


#: The GeoPackage version written (see :func:`_write_layer`).
GPKG_VERSION = "1.2"


def flat_properties(properties: Mapping[str, Any]) -> dict[str, Any]:
    """What a Shapefile or a CSV can hold: no ``kind``, lists as comma-separated text, mappings as JSON."""
    out: dict[str, Any] = {}
    for key, value in properties.items():
        if key == "kind":
            continue
        if isinstance(value, list | tuple):
            value = ",".join(str(v) for v in value)
        elif isinstance(value, Mapping):
            value = json.dumps(jsonable(value), sort_keys=True)
        out[key] = value
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _write_layer(path: Path, layer: str, feats: list[Feature], crs: str, geom_type: str, pyogrio: Any,
                 *, append: bool = False) -> None:
    names = sorted({k for f in feats for k in f.properties} - {"kind"}) or ["id"]
    has_z = any(shapely.has_z(f.geometry) for f in feats)
    wkb = np.array([shapely.to_wkb(f.geometry) for f in feats], dtype=object)
    columns = []
    for name in names:
        values = [_plain(f.properties.get(name)) for f in feats]
        kinds = {type(v) for v in values if v is not None}
        if kinds <= {bool}:
            arr = np.array([bool(v) if v is not None else False for v in values])
        elif kinds <= {int, bool}:
            arr = np.array([int(v) if v is not None else -1 for v in values], dtype=np.int64)
        elif kinds <= {int, float, bool}:
            arr = np.array([float(v) if v is not None else np.nan for v in values])
        else:
            arr = np.array(["" if v is None else str(v) for v in values], dtype=object)
        columns.append(arr)
    # GeoPackage 1.2: what GDAL 3.6 (Debian 12, QGIS 3.22 and later) reads and validates without a
    # warning; GDAL's default of 1.4 has R-tree triggers GDAL 3.6 takes for missing ones
    options = {} if append else {"VERSION": GPKG_VERSION}
    pyogrio.raw.write(path, wkb, columns, fields=names, geometry_type=geom_type + (" Z" if has_z else ""),
                      crs=crs, driver="GPKG", layer=layer, append=append, dataset_options=options)
