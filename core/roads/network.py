"""The road graph the linker works on, in pixels: vertex clustering, noding, and network semantics.

:mod:`delineate.core.roads.linker` decides links; this module turns *road-segs2* (the
input segs plus the links) into a graph and applies what the SRI linker knows
about road networks (SRI report, Appendix 2 §2, §3, §6):

* :func:`cluster_ends` — seg ends that meet form one vertex at most
  ``vertices.diameter_px`` across (complete linkage, so a cluster that would be wider is
  never formed: it stays split), and a vertex never holds both ends of a seg
  shorter than ``vertices.min_seg_px``;
* :func:`hairpin_pairs` — two ends side by side pointing alike (a road's end and a
  trace turning back beside it) make no vertex (ours);
* :func:`build_network` — crossings and T-junctions noded, vertices of
  degree 2 contracted, each edge knowing which segs and links made it;
* :func:`merge_parallel_edges` — two edges between the same two vertices
  that run within a pixel or two of each other are one road traced twice
  (two segs or a seg and a link winding about one centre line, noded at
  every crossing into a braid of doubled edges): one of each pair stays, and
  a loop that never leaves its vertex goes;
* :func:`drop_small_components` — "a completely isolated road-like object is
  not a road": pieces with less road than a bound go, unless they reach the
  image border (the network continues outside; §6);
* :func:`prune_spurs` — "a spur is considered to be a road if it is at least
  300 m long" (§6): shorter dead-end edges go, repeatedly;
* :func:`zip_shared_arms` — two arms that leave a junction along one line
  for a few pixels are one stretch traced twice: the junction moves to
  where they part (ours);
* :func:`merge_close_junctions` — two junctions joined by an edge shorter
  than a road is wide are one crossing: thinning a crossing a few pixels
  wide makes two three-way vertices (ours);
* :func:`refine_junctions` — a junction moves to where the straight lines
  its arms follow a little way out meet (ours: the paper's vertex is where
  the seg ends were clustered, and an arm traced into a road obliquely or
  along its verge ends metres from the true crossing).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from shapely import LineString

from delineate.core.linework import arc_lengths, build_line_graph

__all__ = [
    "LinkerResult", "PixelEdge", "Seg2", "build_network", "cluster_ends", "drop_small_components",
    "end_direction", "end_directions", "hairpin_pairs", "merge_close_junctions", "merge_parallel_edges",
    "prune_spurs", "refine_junctions", "split_at_arc", "zip_shared_arms",
]


@dataclass(frozen=True, eq=False)
class Seg2:
    """A member of *road-segs2*: an input seg or a link the linker added.

    Attributes
    ----------
    rc : (n, 2) ndarray of float
        Pixel (row, col) along it.
    source : str
        ``"seg"`` for an input seg, else the kind of link: ``"touch"``,
        ``"continuation"``, ``"continuation-unverified"``, ``"t-junction"``,
        ``"focused"``, ``"focused-unverified"``, ``"rpath"``, ``"bridge-unverified"``.
    index : int
        The input seg it is (−1 for links).
    evidence : float
        MASK density along a link (1 for input segs; NaN when not checked).
    """

    rc: np.ndarray
    source: str = "seg"
    index: int = -1
    evidence: float = 1.0


@dataclass(frozen=True, eq=False)
class PixelEdge:
    """An edge of the linked graph in pixel coordinates, with what it was made of."""

    u: int
    v: int
    rc: np.ndarray
    sources: tuple[str, ...]
    seg_indices: tuple[int, ...]
    evidence: float

    @property
    def length_px(self) -> float:
        """Arc length in pixels."""
        return float(np.hypot(*np.diff(self.rc, axis=0).T).sum()) if len(self.rc) > 1 else 0.0


@dataclass(frozen=True, eq=False)
class LinkerResult:
    """The linked road graph in pixels of the LD grid.

    Attributes
    ----------
    nodes : (N, 2) ndarray of float
        Vertex (row, col).
    edges : tuple of PixelEdge
    counts : dict
        Links added by kind, spurs and components deleted, rounds run.
    links : tuple of (str, (n, 2) ndarray)
        Every link decision the linker made, as (kind, pixel path), in order,
        including links whose edge was later deleted with a spur or component.
    """

    nodes: np.ndarray
    edges: tuple[PixelEdge, ...]
    counts: dict[str, int] = field(default_factory=dict)
    links: tuple[tuple[str, np.ndarray], ...] = ()

    def to_networkx(self) -> nx.MultiGraph:
        """The graph: node attribute ``rc``, edge attribute ``edge`` (the PixelEdge)."""
        g = nx.MultiGraph()
        for i, rc in enumerate(self.nodes):
            g.add_node(i, rc=tuple(rc))
        for e in self.edges:
            g.add_edge(e.u, e.v, edge=e)
        return g


def _length(rc: np.ndarray) -> float:
    return float(np.hypot(*np.diff(rc, axis=0).T).sum()) if len(rc) > 1 else 0.0


def end_direction(rc: np.ndarray, end: int, arc_px: float = 6.0) -> np.ndarray:
    """Unit vector pointing out of a polyline at its start (end=0) or end (end=1)."""
    pts = rc if end == 1 else rc[::-1]
    tip = pts[-1]
    acc = 0.0
    far = pts[0]
    for k in range(len(pts) - 2, -1, -1):
        acc += float(np.hypot(*(pts[k + 1] - pts[k])))
        far = pts[k]
        if acc >= arc_px:
            break
    v = tip - far
    n = float(np.hypot(*v))
    return v / n if n > 0 else np.array([0.0, 0.0])


def end_directions(rcs: Sequence[np.ndarray], arc_px: float = 6.0) -> np.ndarray:
    """:func:`end_direction` of both ends of many polylines at once: (2 × len(rcs), 2), start then end.

    Every polyline needs two points or more.
    """
    if not len(rcs):
        return np.zeros((0, 2))
    pts = np.concatenate([np.asarray(rc, float)[:, :2] for rc in rcs])
    n = np.array([len(rc) for rc in rcs])
    last = np.cumsum(n) - 1
    first = last - n + 1
    step = np.hypot(*np.diff(pts, axis=0).T)
    step[last[:-1]] = 0.0  # no arc between one polyline's end and the next one's start
    cum = np.r_[0.0, np.cumsum(step)]
    # the first point back from each tip at `arc_px` of arc or more, else the other end
    far_end = np.maximum(np.searchsorted(cum, cum[last] - arc_px, side="right") - 1, first)
    far_start = np.minimum(np.searchsorted(cum, cum[first] + arc_px, side="left"), last)
    v = np.empty((2 * len(rcs), 2))
    v[0::2] = pts[first] - pts[far_start]
    v[1::2] = pts[last] - pts[far_end]
    norm = np.hypot(*v.T)
    out = np.zeros_like(v)
    ok = norm > 0
    out[ok] = v[ok] / norm[ok, None]
    return out


def hairpin_pairs(pos: np.ndarray, dirs: np.ndarray, owner: np.ndarray, *, within_px: float,
                  max_angle_deg: float, lines: Sequence[LineString] | None = None,
                  clear_px: float = 0.0) -> np.ndarray:
    """Pairs of seg ends that meet head to tail the wrong way: side by side, pointing alike.

    Two ends of different segs within `within_px` of each other whose
    outward directions (:func:`end_direction`) differ by less than
    `max_angle_deg`, with no third end within `within_px` of either: the two
    segs leave the spot the same way, a turn of more than 180° − the bound.
    A road does not turn back on itself in a vertex; what meets like this is
    a road's end and a trace along some other boundary beside it (a side
    road's dead end and a field edge's, joined into a hairpin that hides the
    side road's end from the T search). With `lines` (the segs, indexed like
    `owner`), a pair with a third seg within `clear_px` of either end is no
    hairpin: two arms converging on a road beside them are a fork at a junction.

    Returns
    -------
    (k, 2) ndarray of int
        Indices into `pos` (``a < b``).
    """
    if len(pos) < 2 or max_angle_deg <= 0:
        return np.zeros((0, 2), int)
    pairs = cKDTree(pos).query_pairs(within_px, output_type="ndarray")
    if not len(pairs):
        return np.zeros((0, 2), int)
    count = np.bincount(pairs.ravel(), minlength=len(pos))
    cos = np.einsum("ij,ij->i", dirs[pairs[:, 0]], dirs[pairs[:, 1]])
    keep = ((owner[pairs[:, 0]] != owner[pairs[:, 1]]) & (count[pairs[:, 0]] == 1) & (count[pairs[:, 1]] == 1)
            & (cos > np.cos(np.radians(max_angle_deg))))
    pairs = np.sort(pairs[keep], axis=1)
    if lines is not None and len(pairs):
        tree = shapely.STRtree(lines)
        flat = pairs.ravel()
        e_idx, l_idx = tree.query(shapely.points(pos[flat]), predicate="dwithin", distance=clear_px)
        mine = (l_idx == owner[flat[e_idx]]) | (l_idx == owner[flat[e_idx ^ 1]])
        crowded = np.zeros(len(flat), bool)
        crowded[e_idx[~mine]] = True
        pairs = pairs[~crowded.reshape(-1, 2).any(axis=1)]
    return pairs


def cluster_ends(segs: Sequence[Seg2], *, vertex_px: float, min_seg_px: float,
                 loose: frozenset[tuple[int, int]] = frozenset()) -> list[Seg2]:
    """Gather seg ends that meet into vertices at most `vertex_px` across; move the ends there.

    Parameters
    ----------
    segs : sequence of Seg2
    vertex_px : float
        Largest vertex diameter.
    min_seg_px : float
        Both ends of a seg shorter than this never join one vertex.
    loose : frozenset of (int, int)
        Ends, as (input seg index, 0 for the start or 1 for the end), that
        join no vertex (the weaker end of a hairpin, :func:`hairpin_pairs`).

    Returns
    -------
    list of Seg2
        New segs with their ends at the vertex centres; segs that collapse go.
    """
    if not segs:
        return []
    pos = np.array([s.rc[k] for s in segs for k in (0, -1)], float)
    owner = np.repeat(np.arange(len(segs)), 2)
    short = np.array([_length(s.rc) < min_seg_px for s in segs])
    apart = np.array([(s.index, k) in loose for s in segs for k in (0, 1)], bool) if loose else None
    pairs = cKDTree(pos).query_pairs(vertex_px, output_type="ndarray")
    if apart is not None and len(pairs):
        pairs = pairs[~(apart[pairs[:, 0]] | apart[pairs[:, 1]])]
    centre = pos.copy()
    if len(pairs):
        # most groups of ends within vertex_px of each other are cliques (every two of them that
        # near) with no short seg's both ends: the greedy complete linkage below would merge each
        # whole, so they are merged at once and only the others go through it
        n = len(pos)
        ncomp, comp = connected_components(
            coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)), directed=False)
        size = np.bincount(comp, minlength=ncomp)
        whole = np.bincount(comp[pairs[:, 0]], minlength=ncomp) == size * (size - 1) // 2
        so = np.flatnonzero(short)
        whole[comp[2 * so[comp[2 * so] == comp[2 * so + 1]]]] = False
        done = whole[comp] & (size[comp] > 1)
        for k in (0, 1):
            centre[done, k] = (np.bincount(comp, weights=pos[:, k], minlength=ncomp) / size)[comp[done]]
        pairs = pairs[~whole[comp[pairs[:, 0]]]]
    members: dict[int, list[int]] = {}
    root: dict[int, int] = {}
    if len(pairs):
        d = np.hypot(*(pos[pairs[:, 0]] - pos[pairs[:, 1]]).T)
        for a, b in pairs[np.argsort(d, kind="stable")].tolist():
            ra, rb = root.setdefault(a, a), root.setdefault(b, b)
            if ra == rb:
                continue
            ma, mb = members.setdefault(ra, [ra]), members.setdefault(rb, [rb])
            merged = ma + mb
            owners = owner[merged]
            if any(short[o] and np.sum(owners == o) > 1 for o in set(owners.tolist())):
                continue  # would hold both ends of a short seg
            diam = np.max(np.hypot(*(pos[ma][:, None, :] - pos[mb][None, :, :]).transpose(2, 0, 1)))
            if diam > vertex_px:
                continue  # complete linkage: the vertex would be too wide
            members[ra] = merged
            for m in mb:
                root[m] = ra
            del members[rb]
    for ms in members.values():
        if len(ms) > 1:
            centre[ms] = pos[ms].mean(axis=0)
    out = []
    for i, s in enumerate(segs):
        rc = s.rc.astype(float).copy()
        rc[0], rc[-1] = centre[2 * i], centre[2 * i + 1]
        if _length(rc) > 0.5:
            out.append(Seg2(rc, s.source, s.index, s.evidence))
    return out


def build_network(segs: Sequence[Seg2], *, snap_px: float = 0.5) -> LinkerResult:
    """Node *road-segs2* into a graph and contract its degree-2 vertices.

    Every edge records the sources, input segs and the weakest link
    evidence of the pieces it was made of.
    """
    if not segs:
        return LinkerResult(np.zeros((0, 2)), ())
    lines = [LineString(s.rc) for s in segs]
    lg = build_line_graph(lines, snap_tolerance=snap_px)
    tree = shapely.STRtree(lines)
    g = nx.MultiGraph()
    for i in range(len(lg.nodes)):
        g.add_node(i)
    mids = shapely.line_interpolate_point([e.geometry for e in lg.edges], 0.5, normalized=True)
    near = tree.nearest(mids) if lg.edges else []  # the seg each piece came from, for all pieces at once
    for e, k in zip(lg.edges, near, strict=True):
        s = segs[int(k)]
        g.add_edge(e.u, e.v, rc=np.asarray(e.geometry.coords), sources=(s.source,),
                   segs=((s.index,) if s.index >= 0 else ()), evidence=s.evidence)
    return _finish(g, lg.nodes)


def _finish(g: nx.MultiGraph, nodes: np.ndarray, counts: dict[str, int] | None = None) -> LinkerResult:
    """Contract degree-2 vertices, drop unused ones, renumber."""
    _contract(g, nodes)
    used = sorted(n for n in g.nodes if g.degree(n) > 0)
    remap = {n: i for i, n in enumerate(used)}
    edges = tuple(PixelEdge(remap[u], remap[v], _oriented(d["rc"], nodes[u], nodes[v]),
                            tuple(dict.fromkeys(d["sources"])), tuple(sorted(set(d["segs"]))),
                            float(d["evidence"]))
                  for u, v, d in g.edges(data=True))
    return LinkerResult(nodes[used] if used else np.zeros((0, 2)), edges, dict(counts or {}))


def _graph_of(edges: Sequence[PixelEdge], n_nodes: int) -> nx.MultiGraph:
    g = nx.MultiGraph()
    g.add_nodes_from(range(n_nodes))
    for e in edges:
        g.add_edge(e.u, e.v, rc=e.rc, sources=e.sources, segs=e.seg_indices, evidence=e.evidence)
    return g


def _contract(g: nx.MultiGraph, nodes: np.ndarray) -> None:
    """Merge the two edges at every degree-2 vertex (not at loops) into one."""
    changed = True
    while changed:
        changed = False
        for n in list(g.nodes):
            if g.degree(n) != 2:
                continue
            inc = list(g.edges(n, keys=True, data=True))
            if len(inc) != 2 or inc[0][1] == n or inc[1][1] == n:
                continue  # a loop
            (_, a, ka, da), (_, b, kb, db) = inc
            if a == n or b == n:
                continue
            ra = _oriented(da["rc"], nodes[a], nodes[n])  # a → n
            rb = _oriented(db["rc"], nodes[n], nodes[b])  # n → b
            g.remove_edge(n, a, ka)
            g.remove_edge(n, b, kb)
            ev = np.nanmin([da["evidence"], db["evidence"]]) if not (
                np.isnan(da["evidence"]) and np.isnan(db["evidence"])) else np.nan
            g.add_edge(a, b, rc=np.vstack([ra, rb[1:]]), sources=da["sources"] + db["sources"],
                       segs=da["segs"] + db["segs"], evidence=ev)
            changed = True


def _oriented(rc: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """The polyline running from `start` to `end`."""
    forward = np.hypot(*(rc[0] - start)) + np.hypot(*(rc[-1] - end))
    backward = np.hypot(*(rc[-1] - start)) + np.hypot(*(rc[0] - end))
    return rc if forward <= backward else rc[::-1]


def _touches_border(rc: np.ndarray, shape: tuple[int, int], border_px: float) -> np.ndarray:
    h, w = shape
    return ((rc[:, 0] < border_px) | (rc[:, 1] < border_px)
            | (rc[:, 0] > h - 1 - border_px) | (rc[:, 1] > w - 1 - border_px))


def merge_parallel_edges(net: LinkerResult, *, within_px: float) -> tuple[LinkerResult, int]:
    """Keep one of each set of parallel edges that lie within `within_px` of each other.

    Two lines along one road (a seg and a stretch of another seg that
    overshoots along it, or a link drawn beside a seg) cross each other every
    few pixels where they wind about the centre line; noded, they become a
    chain of doubled edges whose vertices all look like junctions. Between
    two vertices, an edge within `within_px` (Hausdorff distance) of another
    edge between the same vertices goes; of such a pair the edge made of
    more segs, then with more evidence, then the longer stays. A loop whose
    every point lies within `within_px` of its vertex goes too. Contracting
    the vertices left with degree 2 may bring further pairs together, so this
    repeats until nothing changes. Ours, not the paper's: its linker works on
    segs, not on a noded graph.

    Returns
    -------
    (LinkerResult, int)
        The graph and the number of edges removed.
    """
    removed = 0
    while True:
        edges = list(net.edges)
        groups: dict[tuple[int, int], list[int]] = {}
        gone: set[int] = set()
        for i, e in enumerate(edges):
            if e.u == e.v:
                if np.hypot(*(e.rc - net.nodes[e.u]).T).max() <= within_px:
                    gone.add(i)
                continue
            groups.setdefault((min(e.u, e.v), max(e.u, e.v)), []).append(i)
        for idx in groups.values():
            if len(idx) < 2:
                continue
            kept: list[LineString] = []
            for i in sorted(idx, key=lambda k: (-len(edges[k].seg_indices),
                                                -np.nan_to_num(edges[k].evidence, nan=-1.0),
                                                -edges[k].length_px, k)):
                line = LineString(edges[i].rc)
                if any(line.hausdorff_distance(other) <= within_px for other in kept):
                    gone.add(i)
                else:
                    kept.append(line)
        if not gone:
            return net, removed
        removed += len(gone)
        rest = [e for i, e in enumerate(edges) if i not in gone]
        net = _finish(_graph_of(rest, len(net.nodes)), net.nodes, net.counts)


def drop_small_components(net: LinkerResult, *, shape: tuple[int, int], min_length_px: float,
                          border_px: float, keep: Callable[[list[PixelEdge]], bool] | None = None
                          ) -> tuple[LinkerResult, int]:
    """Delete connected pieces with less road than `min_length_px` that do not reach the border.

    ``keep(edges)`` may spare a piece (strong evidence of its own).
    """
    g = net.to_networkx()
    doomed: set[int] = set()
    n_deleted = 0
    for comp in nx.connected_components(g):
        edges = [d["edge"] for _, _, d in g.subgraph(comp).edges(data=True)]
        total = sum(e.length_px for e in edges)
        if total >= min_length_px or (keep is not None and keep(edges)):
            continue
        if _touches_border(net.nodes[list(comp)], shape, border_px).any():
            continue
        doomed.update(comp)
        n_deleted += 1
    kept = tuple(e for e in net.edges if e.u not in doomed)
    return LinkerResult(net.nodes, kept, dict(net.counts)), n_deleted


def prune_spurs(net: LinkerResult, *, shape: tuple[int, int], min_length_px: float,
                border_px: float, keep: Callable[[PixelEdge], bool] | None = None
                ) -> tuple[LinkerResult, int]:
    """Delete dead-end edges shorter than `min_length_px` hanging off a junction, until none is left.

    A dead end at the image border is not a dead end (the road goes on), and
    an edge whose other end is not a junction (an isolated piece) is left to
    :func:`drop_small_components`. ``keep(edge)`` may spare a spur.
    """
    edges = list(net.edges)
    n_deleted = 0
    at_border = _touches_border(net.nodes, shape, border_px) if len(net.nodes) else np.zeros(0, bool)
    while True:
        deg = np.zeros(len(net.nodes), int)
        for e in edges:
            deg[e.u] += 1
            deg[e.v] += 1
        doomed = []
        for i, e in enumerate(edges):
            if e.u == e.v:
                continue
            for tip, other in ((e.u, e.v), (e.v, e.u)):
                if (deg[tip] == 1 and not at_border[tip] and deg[other] >= 3
                        and e.length_px < min_length_px and not (keep is not None and keep(e))):
                    doomed.append(i)
                    break
        if not doomed:
            break
        n_deleted += len(doomed)
        gone = set(doomed)
        kept = [e for i, e in enumerate(edges) if i not in gone]
        # vertices that pruning left with degree 2 are contracted again
        net = _finish(_graph_of(kept, len(net.nodes)), net.nodes, net.counts)
        edges = list(net.edges)
        at_border = _touches_border(net.nodes, shape, border_px) if len(net.nodes) else np.zeros(0, bool)
    return LinkerResult(net.nodes, tuple(edges), dict(net.counts)), n_deleted


def _arc_head(rc: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """The first points of a polyline that hold `length` of arc (all if it is shorter), and their arc."""
    head = rc[: int(4 * length) + 2]  # enough unless the points lie closer than 1/4 px
    arc = arc_lengths(head)
    if arc[-1] < length and len(head) < len(rc):
        head, arc = rc, arc_lengths(rc)
    return head, arc


def _head(rc: np.ndarray, length: float, step_px: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The first `length` of arc of a polyline, resampled every `step_px`: (points, their arc)."""
    head, arc = _arc_head(rc, length)
    at = np.arange(0.0, min(length, float(arc[-1])) + 1e-9, step_px)
    return np.column_stack([np.interp(at, arc, head[:, 0]), np.interp(at, arc, head[:, 1])]), at


def _to_polyline(pts: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per point: distance to the polyline `poly` and the arc position of the nearest point on it."""
    if len(poly) < 2:
        return np.hypot(*(pts - poly[0]).T), np.zeros(len(pts))
    a, ab = poly[:-1], np.diff(poly, axis=0)
    ab2 = np.maximum((ab * ab).sum(axis=1), 1e-12)
    t = np.clip((((pts[:, None, :] - a[None]) * ab[None]).sum(axis=2)) / ab2[None], 0.0, 1.0)
    d = np.hypot(*(pts[:, None, :] - (a[None] + t[..., None] * ab[None])).transpose(2, 0, 1))
    k = np.argmin(d, axis=1)
    rows = np.arange(len(pts))
    return d[rows, k], arc_lengths(poly)[k] + t[rows, k] * np.sqrt(ab2[k])


def _shared_run(a: np.ndarray, b: np.ndarray, within_px: float, reach_px: float,
                need_px: float = 0.0) -> tuple[float, float]:
    """How far from their common start `a` and `b` stay within `within_px` of each other.

    Looks `reach_px` of arc along each. Returns (the run along `a`, where
    its end lies along `b`); both are infinite when the two never part
    within it, and the run is 0 when `a`, `need_px` out, is already apart
    from `b` (a quick look first: most arms part at once).
    """
    # each is looked at over `reach_px`, and as the other's neighbour a little farther
    long_a, at_la = _head(a, reach_px + within_px + 1.0)
    long_b, at_lb = _head(b, reach_px + within_px + 1.0)
    if need_px > 0.5:  # apart 0.5 px before `need_px` (the last sample short of it): the run is shorter
        k = int((need_px - 0.5) // 0.5)
        if k < len(at_la) and _to_polyline(long_a[k:k + 1], long_b)[0][0] > within_px:
            return 0.0, 0.0
    pa, at_a = long_a[at_la <= reach_px + 1e-9], at_la[at_la <= reach_px + 1e-9]
    da, along_b = _to_polyline(pa, long_b)
    db, _ = _to_polyline(long_b[at_lb <= reach_px + 1e-9], long_a)
    far_a = np.flatnonzero(da > within_px)
    far_b = np.flatnonzero(db > within_px)
    run_a = float(at_a[far_a[0]]) if len(far_a) else np.inf
    run_b = float(far_b[0] * 0.5) if len(far_b) else np.inf
    run = min(run_a, run_b)
    if not np.isfinite(run):
        return np.inf, np.inf
    k = min(round(run / 0.5), len(pa) - 1)
    return run, float(along_b[k])


def split_at_arc(rc: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """`rc` cut at arc `s` into the part before and the part after."""
    arc = arc_lengths(rc)
    p = np.array([np.interp(s, arc, rc[:, 0]), np.interp(s, arc, rc[:, 1])])
    return np.vstack([rc[arc < s], p]), np.vstack([p, rc[arc > s]])


def zip_shared_arms(net: LinkerResult, *, within_px: float, min_run_px: float,
                    max_run_px: float = float("inf")) -> tuple[LinkerResult, int]:
    """Unzip two arms of a junction that leave it along one line: the junction is where they part.

    Two segs that overlap along a road for a few pixels before one turns off
    (an arm traced along its road's verge, or two traces of one stretch) are
    noded at their common end, not where they part: both edges leave that
    vertex together and the junction sits metres up the road from the true
    one. Here, at every vertex of degree 3 or more, the pair of arms that
    stay within `within_px` of each other the longest (`min_run_px` to
    `max_run_px` of arc, and each arm longer than the shared part by a
    pixel) is cut where they part: the shared stretch becomes one edge (the
    arm with more segs gives its shape; sources and segs of both), and a new
    vertex between the two cut points takes the two remainders. One pair per
    edge per pass; passes repeat until nothing changes, then degree-2
    vertices are contracted. Ours, not the paper's (its linker works on
    segs, not on a noded graph). The linker runs it after the spur and
    component rules (which see the graph as noded) and before
    :func:`refine_junctions`, which then moves the new vertex onto the
    arms' meeting point.

    Returns
    -------
    (LinkerResult, int)
        The graph and the number of pairs unzipped.
    """
    total = 0
    reach = min(max_run_px, 1e6) + 1.0
    todo: set[int] | None = None  # vertices to look at: all at first, then those a cut touched
    edges = list(net.edges)
    nodes = [np.asarray(q, float) for q in net.nodes]
    for _ in range(8):
        arms: dict[int, list[tuple[int, int]]] = {}
        for i, e in enumerate(edges):
            if e.u == e.v:
                continue
            arms.setdefault(e.u, []).append((i, 0))
            arms.setdefault(e.v, []).append((i, 1))
        busy: set[int] = set()
        made: list[PixelEdge] = []
        touched: set[int] = set()
        for n, ends in arms.items():
            if len(ends) < 3 or (todo is not None and n not in todo):
                continue
            best = None
            for x in range(len(ends)):
                for y in range(x + 1, len(ends)):
                    (i, ei), (j, ej) = ends[x], ends[y]
                    if i in busy or j in busy:
                        continue
                    a = edges[i].rc if ei == 0 else edges[i].rc[::-1]
                    b = edges[j].rc if ej == 0 else edges[j].rc[::-1]
                    s, sb = _shared_run(a, b, within_px, reach, need_px=min_run_px)
                    if not min_run_px <= s <= max_run_px or (best is not None and s <= best[0]):
                        continue
                    if s > edges[i].length_px - 1.0 or sb > edges[j].length_px - 1.0 or sb < min_run_px / 2:
                        continue
                    best = (s, sb, i, j, ei, ej, a, b)
            if best is None:
                continue
            s, sb, i, j, ei, ej, a, b = best
            if len(edges[j].seg_indices) > len(edges[i].seg_indices):
                s, sb, i, j, ei, ej, a, b = sb, s, j, i, ej, ei, b, a
            head_a, rest_a = split_at_arc(a, s)
            _, rest_b = split_at_arc(b, sb)
            q = 0.5 * (rest_a[0] + rest_b[0])
            m = len(nodes)
            nodes.append(q)
            head_a[-1], rest_a[0], rest_b[0] = q, q, q
            ea, eb = edges[i], edges[j]
            far_a = ea.v if ei == 0 else ea.u
            far_b = eb.v if ej == 0 else eb.u
            ev = [ea.evidence, eb.evidence]
            made += [
                PixelEdge(n, m, head_a, tuple(dict.fromkeys(ea.sources + eb.sources)),
                          tuple(sorted(set(ea.seg_indices) | set(eb.seg_indices))),
                          float(np.nan if np.isnan(ev).all() else np.nanmin(ev))),
                PixelEdge(m, far_a, rest_a, ea.sources, ea.seg_indices, ea.evidence),
                PixelEdge(m, far_b, rest_b, eb.sources, eb.seg_indices, eb.evidence),
            ]
            busy.update((i, j))
            touched.update((n, m, far_a, far_b))
        if not made:
            break
        total += len(made) // 3
        edges = [e for i, e in enumerate(edges) if i not in busy] + made
        todo = touched
    if not total:
        return net, 0
    # vertices left with degree 2 are contracted once, at the end (a rebuild per pass cost seconds
    # on a 16,384² scene)
    return _finish(_graph_of(edges, len(nodes)), np.array(nodes), net.counts), total


def _arm_line(rc: np.ndarray, near_px: float, far_px: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The straight line an arm follows between arc `near_px` and `far_px` from its start.

    Returns (a point on it, its unit direction), or None when the arm is
    shorter than `near_px` plus a pixel (no evidence of a direction).
    """
    if len(rc) < 2:
        return None
    head, arc = _arc_head(rc, far_px)
    if arc[-1] < near_px + 1.0:
        return None
    at = np.linspace(near_px, min(far_px, arc[-1]), 8)
    pts = np.column_stack([np.interp(at, arc, head[:, 0]), np.interp(at, arc, head[:, 1])])
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre)
    return centre, vt[0]


def _meeting_point(lines: list[tuple[np.ndarray, np.ndarray]], at: np.ndarray) -> np.ndarray:
    """The point nearest (least squares) to all the lines; only across them when they are all parallel."""
    a = np.zeros((2, 2))
    b = np.zeros(2)
    for centre, direction in lines:
        normal = np.array([-direction[1], direction[0]])
        proj = np.outer(normal, normal)
        a += proj
        b += proj @ centre
    w, vecs = np.linalg.eigh(a)
    if w[0] < 0.05 * w[1]:  # arms (nearly) parallel: their meeting point along them is undefined
        across = vecs[:, 1]
        target = np.linalg.lstsq(a, b, rcond=None)[0]
        return at + across * float(across @ (target - at))
    return np.linalg.solve(a, b)


def _reshaped(rc: np.ndarray, start: np.ndarray | None, end: np.ndarray | None, cut_px: float) -> np.ndarray:
    """`rc` with its first (last) `cut_px` of arc replaced by a straight piece from `start` (to `end`)."""
    arc = arc_lengths(rc)
    total = arc[-1]
    s0 = min(cut_px, total / 3) if start is not None else 0.0
    s1 = max(total - cut_px, 2 * total / 3) if end is not None else total

    def point(s: float) -> np.ndarray:
        return np.array([np.interp(s, arc, rc[:, 0]), np.interp(s, arc, rc[:, 1])])

    inner = rc[(arc > s0) & (arc < s1)]
    head = [start, point(s0)] if start is not None else [rc[0]]
    tail = [point(s1), end] if end is not None else [rc[-1]]
    out = np.vstack([*head, inner, *tail]) if len(inner) else np.vstack([*head, *tail])
    keep = np.r_[True, np.hypot(*np.diff(out, axis=0).T) > 1e-9]
    return out[keep]


def merge_close_junctions(net: LinkerResult, *, within_px: float) -> tuple[LinkerResult, int]:
    """Merge each two junctions joined by an edge shorter than `within_px` into one.

    The centre lines of a crossing of roads several pixels wide (the thinned
    road region of a probability at 1 m, say) are two three-way vertices a
    road's width apart joined by a short edge, not one four-way vertex. Such an
    edge (not a loop, both ends of degree three or more, no other edge between
    the same two vertices) goes, shortest first, each vertex merged at most
    once per call: the vertex moves to the middle of the edge and the other
    arms' first pixels (as far as the vertex moved, at most a third of an arm)
    are bent straight to it. Ours, not the paper's.

    Returns
    -------
    (LinkerResult, int)
        The graph and the number of edges merged away.
    """
    if within_px <= 0 or not net.edges:
        return net, 0
    degree = np.zeros(len(net.nodes), int)
    pairs: dict[tuple[int, int], int] = {}
    for e in net.edges:
        degree[e.u] += 1
        degree[e.v] += 1
        key = (min(e.u, e.v), max(e.u, e.v))
        pairs[key] = pairs.get(key, 0) + 1
    short = sorted((e.length_px, i) for i, e in enumerate(net.edges)
                   if e.u != e.v and degree[e.u] >= 3 and degree[e.v] >= 3 and e.length_px < within_px
                   and pairs[(min(e.u, e.v), max(e.u, e.v))] == 1)
    nodes = np.array(net.nodes, float, copy=True)
    into: dict[int, int] = {}  # merged vertex → the vertex it became
    moved: dict[int, float] = {}  # vertex → how far it moved (pixels)
    gone: set[int] = set()
    for _, i in short:
        e = net.edges[i]
        if e.u in moved or e.v in moved:
            continue
        arc = arc_lengths(e.rc)
        mid = np.array([np.interp(arc[-1] / 2, arc, e.rc[:, 0]), np.interp(arc[-1] / 2, arc, e.rc[:, 1])])
        moved[e.u] = float(np.hypot(*(mid - nodes[e.u])))
        moved[e.v] = float(np.hypot(*(mid - nodes[e.v])))
        nodes[e.u] = mid
        into[e.v] = e.u
        gone.add(i)
    if not gone:
        return net, 0
    edges = []
    for i, e in enumerate(net.edges):
        if i in gone:
            continue
        u, v = into.get(e.u, e.u), into.get(e.v, e.v)
        start = nodes[u] if e.u in moved else None
        end = nodes[v] if e.v in moved else None
        rc = e.rc
        if start is not None or end is not None:
            cut = max(moved.get(e.u, 0.0) if start is not None else 0.0,
                      moved.get(e.v, 0.0) if end is not None else 0.0, 1.0)
            rc = _reshaped(e.rc, start, end, cut)
        edges.append(PixelEdge(u, v, rc, e.sources, e.seg_indices, e.evidence))
    return LinkerResult(nodes, tuple(edges), dict(net.counts)), len(gone)


def refine_junctions(net: LinkerResult, *, near_px: float, far_px: float, max_move_px: float,
                     shape: tuple[int, int] | None = None) -> tuple[LinkerResult, int]:
    """Move each junction to where its arms' lines meet.

    A vertex holds the seg ends the linker clustered, or the point where a
    tangent hit a road: an arm that curves into its road, or was traced
    along the road's verge for its last metres, puts it metres from where
    the centre lines cross. Here every arm (an edge end at a vertex of
    degree 3 or more) is fitted with a straight line between arc `near_px`
    and `far_px` from the vertex (total least squares), the vertex moves to
    the point nearest all the lines (across them only, when all are
    parallel), by at most `max_move_px`, and each arm's first `max_move_px`
    of arc is replaced by a straight piece to it (at most a third of an
    edge). Vertices with fewer than three arms long enough to fit stay, and
    so do two junctions joined by an edge that moving would pull onto each
    other; with `shape`, no vertex leaves the image. Ours, not the paper's.

    Returns
    -------
    (LinkerResult, int)
        The graph (same vertices and edges, reshaped) and the number of
        vertices moved.
    """
    arms: dict[int, list[tuple[int, int]]] = {}
    for i, e in enumerate(net.edges):
        arms.setdefault(e.u, []).append((i, 0))
        arms.setdefault(e.v, []).append((i, 1))
    nodes = np.array(net.nodes, float, copy=True)
    moved: dict[int, np.ndarray] = {}
    for n, ends in arms.items():
        if len(ends) < 3:
            continue
        lines = [fit for i, end in ends
                 if (fit := _arm_line(net.edges[i].rc if end == 0 else net.edges[i].rc[::-1],
                                      near_px, far_px)) is not None]
        if len(lines) < 3:
            continue
        at = nodes[n]
        target = _meeting_point(lines, at)
        step = target - at
        dist = float(np.hypot(*step))
        if not np.isfinite(dist) or dist < 1e-6:
            continue
        if dist > max_move_px:
            step *= max_move_px / dist
        q = at + step
        if shape is not None:
            q = np.clip(q, 0.0, np.array(shape, float) - 1.0)
        moved[n] = q
    while True:  # two junctions joined by an edge must not be pulled onto each other: those two stay
        if not moved:
            return net, 0
        edges = []
        collapsed: set[int] = set()
        for e in net.edges:
            if e.u not in moved and e.v not in moved:
                edges.append(e)
                continue
            rc = _reshaped(e.rc, moved.get(e.u), moved.get(e.v), max_move_px)
            if e.u != e.v and (len(rc) < 2 or np.hypot(*(rc[-1] - rc[0])) < 0.5) and (
                    np.hypot(*(e.rc[-1] - e.rc[0])) >= 0.5):
                collapsed.update((e.u, e.v))
            edges.append(PixelEdge(e.u, e.v, rc, e.sources, e.seg_indices, e.evidence))
        if not collapsed:
            break
        for n in collapsed:
            moved.pop(n, None)
    for n, q in moved.items():
        nodes[n] = q
    return LinkerResult(nodes, tuple(edges), dict(net.counts)), len(moved)
