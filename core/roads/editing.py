"""Editing a road graph: every change a new version, every version undoable.

The edits a person makes to an automatic result (report Appendix 1 §7):
add a road (a traced line, :func:`delineate.core.roads.tracing.trace`), delete an
edge, move a vertex, join two ends. An :class:`EditSession` keeps the
versions; :meth:`EditSession.undo` goes back one. A new line is noded into
the graph: its ends snap to a vertex within ``snap_m`` or split the edge
they touch, and edges it crosses are split at the crossing. A line that
meets an edge at under ``min_crossing_deg`` runs along it rather than
across it (a trace beside a duplicate line near a junction grazes it back
and forth): that is not a road crossing, and nothing is split there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from shapely import LineString, Point

from delineate.core.errors import InvalidInputError
from delineate.core.graph import RoadGraph
from delineate.core.linework import acute_angle_deg, chord_at, split_line

__all__ = ["Edit", "EditSession"]


@dataclass(frozen=True)
class Edit:
    """What one edit did (for the history and the action count)."""

    kind: str
    detail: dict[str, Any]


@dataclass
class EditSession:
    """A stack of road-graph versions with the edit that made each.

    Attributes
    ----------
    versions : list of RoadGraph
        ``versions[0]`` is the automatic result; the last is current.
    edits : list of Edit
        ``edits[i]`` made ``versions[i + 1]``.
    snap_m : float
        Ends of a new line this close to a vertex join it; this close to an
        edge, they split it.
    min_crossing_deg : float
        A new line crossing an edge at less than this angle grazes it: no
        crossing vertex is made there.
    """

    versions: list[RoadGraph]
    edits: list[Edit] = field(default_factory=list)
    snap_m: float = 6.0
    min_crossing_deg: float = 25.0

    @classmethod
    def start(cls, graph: RoadGraph, *, snap_m: float = 6.0) -> EditSession:
        """A session on a copy of `graph`."""
        return cls([graph.copy()], [], snap_m)

    @property
    def current(self) -> RoadGraph:
        """The latest version."""
        return self.versions[-1]

    @property
    def version(self) -> int:
        """Number of edits applied (0: the automatic result)."""
        return len(self.versions) - 1

    def _commit(self, graph: RoadGraph, kind: str, **detail: Any) -> int:
        graph.metadata["edits"] = len(self.edits) + 1
        self.versions.append(graph)
        self.edits.append(Edit(kind, detail))
        return self.version

    def undo(self) -> int:
        """Drop the last edit; returns the version now current.

        Raises
        ------
        InvalidInputError
            Nothing to undo.
        """
        if len(self.versions) == 1:
            raise InvalidInputError("nothing to undo")
        self.versions.pop()
        self.edits.pop()
        return self.version

    # ------------------------------------------------------------------ edits

    def delete_edge(self, edge_id: int) -> int:
        """Delete an edge (and vertices left with no edge)."""
        g = self.current.copy()
        u, v, k = g.find_edge(edge_id)
        g.graph.remove_edge(u, v, k)
        for n in {u, v}:
            if g.graph.degree(n) == 0:
                g.graph.remove_node(n)
        return self._commit(g, "delete_edge", edge_id=edge_id)

    def split_edge(self, edge_id: int, xy: tuple[float, float]) -> int:
        """Split an edge at the point of it nearest to `xy` (a new vertex there)."""
        g = self.current.copy()
        u, v, k = g.find_edge(edge_id)
        vid = self._split(g, u, v, k, Point(xy))
        return self._commit(g, "split_edge", edge_id=edge_id, vertex_id=vid)

    def move_vertex(self, vertex_id: int, xy: tuple[float, float]) -> int:
        """Move a vertex; the ends of its edges move with it."""
        g = self.current.copy()
        if vertex_id not in g.graph:
            raise InvalidInputError(f"there is no vertex {vertex_id}")
        g.graph.nodes[vertex_id]["xy"] = (float(xy[0]), float(xy[1]))
        for u, v, k, d in list(g.graph.edges(vertex_id, keys=True, data=True)):
            attrs = {a: b for a, b in d.items() if a != "geometry"}
            g.graph.remove_edge(u, v, k)
            g.add_edge(u, v, d["geometry"], **attrs)
        return self._commit(g, "move_vertex", vertex_id=vertex_id, xy=list(xy))

    def join(self, a: int, b: int) -> int:
        """Join two vertices with a straight edge."""
        g = self.current.copy()
        for n in (a, b):
            if n not in g.graph:
                raise InvalidInputError(f"there is no vertex {n}")
        if a == b:
            raise InvalidInputError("a vertex cannot be joined to itself")
        g.add_edge(a, b, LineString([g.xy(a)[:2], g.xy(b)[:2]]), confidence=1.0, source="edit")
        return self._commit(g, "join", vertices=[a, b])

    def add_line(self, line: LineString, *, kind: str = "add_edge",
                 between: tuple[int, int] | None = None, **attrs: Any) -> int:
        """Add a road along `line` (graph CRS), noded into the graph.

        `between` names the two vertices a traced join runs between: the
        edges that already meet at them are not split where the line
        crosses them (a trace wavering around its own end junction), since
        the new road meets them at that vertex.
        """
        if line.length <= 0:
            raise InvalidInputError("the new road has no length")
        g = self.current.copy()
        pieces = self._cut_crossings(g, line, spare=frozenset(between or ()))
        for piece in pieces:
            ends = [self._attach(g, np.asarray(piece.coords[k])[:2]) for k in (0, -1)]
            if ends[0] == ends[1] and piece.length < 2 * self.snap_m:
                continue
            g.add_edge(ends[0], ends[1], piece, confidence=1.0, dubious=False, flags=[], source="edit",
                       **attrs)
        return self._commit(g, kind, length=round(line.length, 2))

    # ------------------------------------------------------------------ noding helpers

    def _attach(self, g: RoadGraph, p: np.ndarray) -> int:
        """The vertex at p: an existing one within snap, a split of the nearest edge, or a new one."""
        best, best_d = None, self.snap_m
        for n in g.graph.nodes:
            d = float(np.hypot(*(np.asarray(g.xy(n)[:2]) - p)))
            if d <= best_d:
                best, best_d = n, d
        if best is not None:
            return int(best)
        pt = Point(p)
        near = [(d["geometry"].distance(pt), u, v, k) for u, v, k, d in g.edges()]
        near = [n for n in near if n[0] <= self.snap_m]
        if near:
            _, u, v, k = min(near)
            return self._split(g, u, v, k, pt)
        return g.add_vertex((float(p[0]), float(p[1])))

    def _split(self, g: RoadGraph, u: int, v: int, k: int, pt: Point) -> int:
        d = g.graph.edges[u, v, k]
        line = d["geometry"]
        if u != v and g._runs_from(line, v, u):  # networkx may list the edge either way round
            u, v = v, u
        at = line.project(pt)
        on = np.asarray(line.interpolate(at).coords[0])[:2]
        w = g.add_vertex((float(on[0]), float(on[1])))
        parts = split_line(line, [at])
        attrs = {a: b for a, b in d.items() if a not in ("geometry", "edge_id")}
        g.graph.remove_edge(u, v, k)
        if len(parts) == 2:
            g.add_edge(u, w, parts[0], **attrs)
            g.add_edge(w, v, parts[1], **attrs)
        else:  # the point was at an end after all
            g.add_edge(u, w, LineString([g.xy(u)[:2], on]), **attrs)
            g.add_edge(w, v, LineString([on, g.xy(v)[:2]]), **attrs)
        return w

    def _cut_crossings(self, g: RoadGraph, line: LineString,
                       spare: frozenset[int] = frozenset()) -> list[LineString]:
        """Split the new line, and the edges it crosses, at the crossings (not edges at `spare`)."""
        cuts: list[float] = []
        for u, v, k, d in list(g.edges()):
            if u in spare or v in spare:
                continue
            inter = line.intersection(d["geometry"])
            for q in shapely.get_parts(inter):
                if q.geom_type != "Point":
                    continue
                at = line.project(q)
                edge_dir = chord_at(d["geometry"], d["geometry"].project(q))
                if acute_angle_deg(chord_at(line, at), edge_dir) < self.min_crossing_deg:
                    continue  # grazing, not crossing
                if self.snap_m < at < line.length - self.snap_m:
                    cuts.append(at)
                    if (u, v, k) in g.graph.edges:
                        self._split(g, u, v, k, q)
        return split_line(line, sorted(cuts))

