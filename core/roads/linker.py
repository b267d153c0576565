"""SNL: the semantic network linker — road-segs into a topological road graph (SRI report, Appendix 2).

The linker turns the semantic filter's road-segs into a road graph: it
recovers the intersections the segs imply, fills gaps only on evidence, and
uses what a road network is (one connected network; spurs of 300 m or more;
no road isolated, §6) to throw out what cannot be road. Its bounds are
:class:`~delineate.core.roads.linker_params.LinkerParams`, one group per rule
(pixels of the LD grid unless ``_m``):

* **link decisions per pair of seg ends** (§3), candidates from a spatial
  index (a KD-tree over the ends, an STRtree over the segs), never all pairs;
* **the four searches** for the continuation of an end (§3.1): another seg
  within ``touch`` (join, no test); another end within ``continuation``
  (join on a dense MASK path found by the least-cost search F*,
  :mod:`delineate.core.roads.costpath`, or without evidence between two dead
  ends that continue each other); the ``tangent``'s straight extrapolation
  meeting one seg (a T-intersection); and, in the augmented linker, the
  ``focused`` search in a strip along a dead end's tangent, confirmed in the MASK;
* **vertices** (§3, criterion 1): ends that meet form a vertex at most
  ``vertices.diameter_px`` across, never holding both ends of a short seg;
* **network semantics** (§2 step 3, §6): the ``pruning`` rules delete short
  spurs and isolated pieces away from the border, and the linker runs again
  (``rounds``, 2–3), each round on a simpler, better connected graph;
* **conservative**: where an end has more than one obvious continuation of
  about the same quality, nothing is done (§2).

Our rules beside the report's, each in its group: ``bridge`` (long gaps between
dead ends), ``duplicates``, ``tail_trim``, ``hook``, ``hairpin`` before
linking; ``parallel_merge``, ``zip``, ``junction_merge`` and ``junction_fit`` on the
graph. The caller turns the result (pixels) into map coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely import LineString

from delineate.core.linework import acute_angle_deg, arc_lengths, chord_at, chords_at
from delineate.core.roads.costpath import least_cost_path, mask_cost
from delineate.core.roads.linker_params import LinkerParams
from delineate.core.roads.network import (
    LinkerResult,
    PixelEdge,
    Seg2,
    build_network,
    cluster_ends,
    drop_small_components,
    end_directions,
    hairpin_pairs,
    merge_close_junctions,
    merge_parallel_edges,
    prune_spurs,
    refine_junctions,
    split_at_arc,
    zip_shared_arms,
)
from delineate.core.roads.segments import SegmentSet, SegRole

__all__ = ["Link", "LinkerParams", "LinkerResult", "PixelEdge", "Seg2", "link_segments",
           "parallel_duplicates", "trim_hooked_ends", "trim_parallel_tails", "wiggle_deg"]


@dataclass(frozen=True)
class Link:
    """A link decision: a new seg (pixel path) joining one or two seg ends to the network."""

    rc: np.ndarray
    kind: str
    evidence: float
    ends: tuple[int, ...]


# ---------------------------------------------------------------------------- geometry helpers


def _length(rc: np.ndarray) -> float:
    return float(np.hypot(*np.diff(rc, axis=0).T).sum()) if len(rc) > 1 else 0.0


def wiggle_deg(rc: np.ndarray, resolution_m: float, step_m: float = 8.0) -> float:
    """How much a line winds: turning in degrees per 100 m, less its net turn.

    The line is resampled every `step_m`; the absolute turns between steps
    are summed and the absolute net turn subtracted, so a smooth bend (all
    turns one way) scores near 0 and a zigzag scores its whole turning.
    """
    rc = np.asarray(rc, float)
    length_m = _length(rc) * resolution_m
    if len(rc) < 2 or length_m < 3 * step_m:
        return 0.0
    arc = arc_lengths(rc) * resolution_m
    at = np.arange(0.0, arc[-1], step_m)
    pts = np.c_[np.interp(at, arc, rc[:, 0]), np.interp(at, arc, rc[:, 1])]
    heading = np.arctan2(*np.diff(pts, axis=0).T)
    turns = np.angle(np.exp(1j * np.diff(heading)))
    return float(np.degrees(np.abs(turns).sum() - abs(turns.sum())) / length_m * 100.0)


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in degrees between two unit vectors."""
    return math.degrees(math.acos(float(np.clip(a @ b, -1.0, 1.0))))


@dataclass
class _Ends:
    """Every seg end: position, outward direction, owner and whether it is a dead end."""

    pos: np.ndarray  # (2S, 2)
    dirs: np.ndarray  # (2S, 2)
    seg: np.ndarray  # (2S,)
    dead: np.ndarray  # (2S,) bool: degree-1 vertex of the current graph
    at_border: np.ndarray  # (2S,) bool
    partner: np.ndarray  # (2S,) int: the seg of the end's hairpin partner, else -1
    hidden: np.ndarray  # (2S,) bool: the weaker end of a hairpin, never searched from


@dataclass(frozen=True)
class _Hairpins:
    """The hairpins among the input segs, as (input seg index, end 0/1) pairs."""

    loose: frozenset[tuple[int, int]]  # the weaker ends: joined to nothing, searched from never
    partner: dict[tuple[int, int], int]  # the stronger end -> the weaker end's input seg


def _hairpins(rcs: Sequence[np.ndarray], live: Sequence[int], strength: Sequence[float],
              p: LinkerParams) -> _Hairpins:
    """Find the hairpins among the input segs once, before the rounds (see :func:`hairpin_pairs`).

    Of each pair, the stronger seg's end is searched from as a dead end and
    the weaker one's (the trace along some boundary) joins nothing: left
    free, it was the end of a spur, which the spur rule then judged.
    """
    if p.hairpin.max_angle_deg <= 0 or len(live) < 2:
        return _Hairpins(frozenset(), {})
    pos = np.array([rcs[i][k] for i in live for k in (0, -1)], float)
    dirs = end_directions([rcs[i] for i in live])
    owner = np.repeat(np.arange(len(live)), 2)
    pairs = hairpin_pairs(pos, dirs, owner, within_px=p.vertices.diameter_px,
                          max_angle_deg=p.hairpin.max_angle_deg, lines=[LineString(rcs[i]) for i in live],
                          clear_px=p.touch_px)
    loose, partner = set(), {}
    for a, b in pairs:
        ea, eb = (int(live[a // 2]), int(a % 2)), (int(live[b // 2]), int(b % 2))
        strong, weak = (ea, eb) if strength[ea[0]] >= strength[eb[0]] else (eb, ea)
        loose.add(weak)
        partner[strong] = weak[0]
    return _Hairpins(frozenset(loose), partner)


def _ends(segs: Sequence[Seg2], shape: tuple[int, int], p: LinkerParams,
          hairpins: _Hairpins | None = None) -> _Ends:
    pos = np.array([s.rc[k] for s in segs for k in (0, -1)], float).reshape(-1, 2)
    dirs = end_directions([s.rc for s in segs])
    seg = np.repeat(np.arange(len(segs)), 2)
    h, w = shape
    at_border = ((pos[:, 0] < p.pruning.border_px) | (pos[:, 1] < p.pruning.border_px)
                 | (pos[:, 0] > h - 1 - p.pruning.border_px) | (pos[:, 1] > w - 1 - p.pruning.border_px))
    # an end is dead when no other end is within the vertex tolerance (the clustering joins
    # those) and no other seg's interior within the touch distance (the touch search joins
    # those); an end between the two is dead, so the T and focused searches look from it
    lines = [LineString(s.rc) for s in segs]
    tree = shapely.STRtree(lines)
    pts = shapely.points(pos)
    near_e, near_l = tree.query(pts, predicate="dwithin", distance=p.touch_px)
    # ... except that the weaker end of a hairpin (:func:`_hairpins`) hides nothing and is
    # never searched from, and the stronger one is searched from
    partner = np.full(len(pos), -1)
    hidden = np.zeros(len(pos), bool)
    if hairpins is not None and hairpins.loose:
        at = {s.index: k for k, s in enumerate(segs) if s.index >= 0}
        for i, end in hairpins.loose:
            if i in at:
                hidden[2 * at[i] + end] = True
        for (i, end), j in hairpins.partner.items():
            if i in at:
                partner[2 * at[i] + end] = at.get(j, -1)
        drop = (partner[near_e] == near_l) | hidden[near_e]
        near_e, near_l = near_e[~drop], near_l[~drop]
    others = np.zeros(len(pos), int)
    np.add.at(others, near_e[near_l != seg[near_e]], 1)
    pairs = cKDTree(pos).query_pairs(p.vertices.diameter_px / 2, output_type="ndarray")
    pairs = pairs[(seg[pairs[:, 0]] != seg[pairs[:, 1]]) & ~hidden[pairs[:, 0]] & ~hidden[pairs[:, 1]]]
    np.add.at(others, pairs.ravel(), 1)
    # an end near the border may continue outside: it is still searched from (the deletion
    # rules are what spare it), so crossings near the border are completed too
    return _Ends(pos, dirs, seg, (others == 0) & ~hidden, at_border, partner, hidden)


# ---------------------------------------------------------------------------- MASK evidence


def _evidence(mask: object, a: np.ndarray, b: np.ndarray, margin: int = 6,
              corridor_px: float | None = None) -> tuple[float, np.ndarray | None]:
    """Density of the least-cost MASK path between two pixels, and the path (row, col).

    With `corridor_px` the path may not stray farther than that from the
    straight line between them.
    """
    r0 = math.floor(min(a[0], b[0])) - margin
    c0 = math.floor(min(a[1], b[1])) - margin
    r1 = math.ceil(max(a[0], b[0])) + margin + 1
    c1 = math.ceil(max(a[1], b[1])) + margin + 1
    win = mask.window(r0, r1, c0, c1)  # type: ignore[attr-defined]
    cost = mask_cost(win)
    if corridor_px is not None:
        rr, cc = np.mgrid[r0:r1, c0:c1]
        pts = np.stack([rr, cc], axis=-1).astype(float) - a
        ab = b - a
        t = np.clip((pts @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        off = np.hypot(*(pts - t[..., None] * ab).transpose(2, 0, 1))
        cost[off > corridor_px] = np.inf
    start = (round(a[0]) - r0, round(a[1]) - c0)
    goal = (round(b[0]) - r0, round(b[1]) - c0)
    path = least_cost_path(cost, start, goal)
    if path is None or len(path.rc) < 2:
        return 0.0, None
    straight = float(np.hypot(*(b - a)))
    if path.length > 1.6 * straight + 3:
        return 0.0, None
    on = cost[path.rc[:, 0], path.rc[:, 1]] <= 2.5  # on the MASK or next to it
    rc = path.rc.astype(float) + np.array([r0, c0])
    rc[0], rc[-1] = a, b
    return float(on.mean()), rc


# ---------------------------------------------------------------------------- the four searches


def _touch_links(segs: Sequence[Seg2], ends: _Ends, p: LinkerParams, tree: shapely.STRtree,
                 lines: list[LineString]) -> list[Link]:
    """Ends within `touch_m` of another seg's interior: join to the nearest point (no test)."""
    out: list[Link] = []
    pts = shapely.points(ends.pos)
    e_idx, l_idx = tree.query(pts, predicate="dwithin", distance=p.touch_px)
    if not len(e_idx):
        return out
    order = np.argsort(e_idx, kind="stable")  # group the hits by end in one pass
    e_idx, l_idx = e_idx[order], l_idx[order]
    starts = np.flatnonzero(np.r_[True, e_idx[1:] != e_idx[:-1]])
    for e, group in zip(e_idx[starts], np.split(l_idx, starts[1:]), strict=True):
        if ends.hidden[e]:
            continue
        cand = [int(j) for j in group if j != ends.seg[e] and j != ends.partner[e]]  # a hairpin stays apart
        if not cand:
            continue
        dists = sorted((float(lines[j].distance(pts[e])), j) for j in cand)
        d, j = dists[0]
        if len(dists) > 1 and dists[1][0] < 2 * d + 1:
            continue  # two segs about as near: not obvious
        line = lines[j]
        at = line.project(pts[e])
        if min(at, line.length - at) <= p.vertices.diameter_px / 2:
            continue  # that is near the other seg's end: the vertex clustering joins them
        hit = np.asarray(line.interpolate(at).coords[0])
        if d < 0.5:
            continue  # already on it: the noding makes the junction
        out.append(Link(np.vstack([ends.pos[e], hit]), "touch", 1.0, (int(e),)))
    return out


def _continuation_links(segs: Sequence[Seg2], ends: _Ends, mask: object, p: LinkerParams,
                        taken: set[int]) -> list[Link]:
    """Area search for another end: join on MASK evidence, or unverified between two dead ends."""
    out = []
    kd = cKDTree(ends.pos)
    pairs = kd.query_pairs(p.continuation.search_px, output_type="ndarray")
    best: dict[int, list[tuple[float, int]]] = {}
    for a, b in pairs:
        if ends.seg[a] == ends.seg[b] or a in taken or b in taken or ends.hidden[a] or ends.hidden[b]:
            continue
        # nearer than a vertex: the clustering's
        faced = _facing_within(ends, a, b, p.vertices.diameter_px, p.continuation.max_turn_deg)
        if faced is None:
            continue
        score = faced[0] * (1 + faced[1] / p.continuation.max_turn_deg)
        best.setdefault(int(a), []).append((score, int(b)))
        best.setdefault(int(b), []).append((score, int(a)))
    for a, options in sorted(best.items()):
        options.sort()
        score, b = options[0]
        if a > b or a in taken or b in taken:
            continue
        if len(options) > 1 and options[1][0] < 1.5 * score:
            continue  # conservative: more than one obvious choice
        partner_options = sorted(best.get(b, []))
        if partner_options and partner_options[0][1] != a:
            continue  # not mutual
        density, rc = _evidence(mask, ends.pos[a], ends.pos[b])
        if rc is not None and density >= p.evidence.density:
            out.append(Link(_simplify(rc), "continuation", density, (a, b)))
        elif p.evidence.free and ends.dead[a] and ends.dead[b]:
            straight = np.vstack([ends.pos[a], ends.pos[b]])
            out.append(Link(straight, "continuation-unverified", density, (a, b)))
        else:
            continue
        taken.update((a, b))
    return out


def _ray_hits_all(origins: np.ndarray, directions: np.ndarray, length: float, tree: shapely.STRtree,
                  lines: list[LineString], owns: np.ndarray) -> list[list[tuple[float, int, np.ndarray]]]:
    """Where each ray (from 0.5 px past its origin to `length`) crosses segs other than its own.

    Per ray, (distance from the origin, seg, point) of every crossing point,
    nearest first; all rays in one pass of vectorised queries.
    """
    out: list[list[tuple[float, int, np.ndarray]]] = [[] for _ in range(len(origins))]
    if not len(origins):
        return out
    starts, stops = origins + 0.5 * directions, origins + length * directions
    rays = shapely.linestrings(np.stack([starts, stops], axis=1))
    r_idx, l_idx = tree.query(rays, predicate="intersects")
    keep = l_idx != owns[r_idx]
    r_idx, l_idx = r_idx[keep], l_idx[keep]
    if not len(r_idx):
        return out
    parts, which = shapely.get_parts(shapely.intersection(rays[r_idx], np.asarray(lines, object)[l_idx]),
                                     return_index=True)
    point = shapely.get_type_id(parts) == 0
    parts, which = parts[point], which[point]
    if not len(parts):
        return out
    xy = shapely.get_coordinates(parts)
    ray_of, line_of = r_idx[which], l_idx[which]
    dist = np.hypot(*(xy - origins[ray_of]).T)
    for k in np.lexsort((dist, ray_of)):
        out[int(ray_of[k])].append((float(dist[k]), int(line_of[k]), xy[k]))
    return out


def _line_support(mask: object, a: np.ndarray, b: np.ndarray) -> float:
    """Share of the points along the straight line a → b (every half pixel) with a MASK point within 1 px."""
    n = max(2, math.ceil(2 * float(np.hypot(*(b - a)))) + 1)
    pts = np.rint(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)).astype(int)
    r0, c0 = pts.min(axis=0) - 1
    r1, c1 = pts.max(axis=0) + 2
    win = mask.window(int(r0), int(r1), int(c0), int(c1))  # type: ignore[attr-defined]
    near = ndimage.binary_dilation(win, np.ones((3, 3), bool))
    return float(near[pts[:, 0] - r0, pts[:, 1] - c0].mean())


def _tangent_links(ends: _Ends, p: LinkerParams, tree: shapely.STRtree, lines: list[LineString],
                   taken: set[int], mask: object = None) -> list[Link]:
    """The tangent search: a dead end's straight extrapolation meeting one other seg is a T (§3.1).

    The first hit stands unless another seg is hit within ``tangent.ambiguity``
    × its distance + ``vertices.diameter_px``: the arm cannot reach a seg beyond
    the first without meeting the first, so only two segs at about the same
    place are ambiguous (the report asks for exactly one hit).

    Where the arm meets the other road obliquely (under ``tangent.oblique_deg``)
    its last pixels lean towards that road and the tangent lands past the true
    junction; the junction is then pulled ``tangent.oblique_pull`` of the way
    back to the foot of the perpendicular from the arm's end (ours).

    With `mask` and ``tangent.min_evidence``, a T longer than
    ``tangent.evidence_px`` must run over MASK (ours: a long T across bare
    ground is most often an arm whose road ends or turns away short of the
    road its tangent hits). A refused end stays free for the focused and
    bridge searches.
    """
    out = []
    dead = np.array([e for e in np.flatnonzero(ends.dead) if int(e) not in taken], int)
    all_hits = _ray_hits_all(ends.pos[dead], ends.dirs[dead], p.tangent.search_px, tree, lines,
                             ends.seg[dead])
    for e, hits in zip(dead, all_hits, strict=True):
        if not hits:
            continue
        first, j0, pt = hits[0]
        if p.tangent.graze_px > 0 and _grazes(ends.pos[e], ends.dirs[e], first, tree, lines,
                                              (int(ends.seg[e]), j0), p):
            continue  # the arm runs into the road beside it, not into the one the ray hits
        # the paper asks for exactly one hit; a second seg beyond the first (a T near another
        # road, or the image corner) leaves the first as obvious as a single hit: the arm
        # cannot reach the second without meeting the first. Two segs hit at about the same
        # place (within vertex_px) are not obvious
        if any(j != j0 and d < p.tangent.ambiguity * first + p.vertices.diameter_px for d, j, _ in hits[1:]):
            continue  # more than one about as near: not obvious
        pt = _oblique_junction(lines[j0], ends.pos[e], ends.dirs[e], pt, p)
        if (mask is not None and p.tangent.min_evidence > 0
                and float(np.hypot(*(pt - ends.pos[e]))) > p.tangent.evidence_px
                and _line_support(mask, ends.pos[e], pt) < p.tangent.min_evidence):
            continue  # a long T across bare ground: the arm's road ends, or turns away; the end stays free
        out.append(Link(np.vstack([ends.pos[e], pt]), "t-junction", math.nan, (int(e),)))
        taken.add(int(e))
    return out


def _grazes(origin: np.ndarray, direction: np.ndarray, first: float, tree: shapely.STRtree,
            lines: list[LineString], skip: tuple[int, int], p: LinkerParams) -> bool:
    """Whether a dead end's tangent runs beside a seg (other than `skip`) before its first hit.

    Within ``tangent.graze_px`` of it for ``tangent.graze_run_px`` or more of
    its length (sampled every half pixel), and still beside it where the ray
    hits at `first` (pixels): the hit then lies on the line of the road the arm
    runs into. A ray that passes a short piece beside the road it continues (a
    duplicate) and goes on to that road's next seg is not refused.
    """
    if first < 1.5:
        return False
    probe = LineString([origin + 0.5 * direction, origin + (first - 0.5) * direction])
    pts = shapely.points(origin + np.arange(0.5, first - 0.5 + 1e-9, 0.5)[:, None] * direction)
    for j in tree.query(probe, predicate="dwithin", distance=p.tangent.graze_px):
        if int(j) in skip:
            continue
        beside = shapely.distance(pts, lines[int(j)]) <= p.tangent.graze_px
        if beside[-1] and beside.sum() * 0.5 >= p.tangent.graze_run_px:
            return True  # still beside it where the ray hits: the hit lies on that road's line
    return False


def _oblique_junction(line: LineString, origin: np.ndarray, direction: np.ndarray, hit: np.ndarray,
                      p: LinkerParams) -> np.ndarray:
    """The T's junction on `line`: the tangent's `hit`, pulled back towards the foot when oblique."""
    at = line.project(shapely.Point(hit))
    if acute_angle_deg(chord_at(line, at), direction) >= p.tangent.oblique_deg:
        return hit  # (a line of no length has no direction: 90°)
    moved = at + p.tangent.oblique_pull * (line.project(shapely.Point(origin)) - at)
    if min(moved, line.length - moved) <= p.vertices.diameter_px / 2:
        return hit  # that is near the other seg's end: leave it to the vertex clustering
    return np.asarray(line.interpolate(moved).coords[0])


def _focused_links(segs: Sequence[Seg2], ends: _Ends, mask: object, p: LinkerParams,
                   taken: set[int]) -> list[Link]:
    """The focused search of the augmented SNL: a vertex in a strip along a dead end's tangent (§3.1).

    The nearest end in the strip (``focused.search_px`` long,
    ``focused.halfwidth_px`` either side) is joined when a dense MASK path
    confirms it; that path must stay within ``focused.corridor_px`` of the
    straight line to the vertex (ours: unbounded, it wandered along field
    edges). The link follows the path only when the path runs smoothly; one
    winding more than ``focused.straight_wiggle_deg`` zigzags over clutter
    beside a road the MASK does not show, and the link is then the straight
    line (ours). Without evidence, two dead ends that continue each other are
    joined when ``evidence.free`` (§2, step 3).
    """
    out = []
    kd = cKDTree(ends.pos)
    for e in np.flatnonzero(ends.dead):
        if int(e) in taken:
            continue
        origin, d = ends.pos[e], ends.dirs[e]
        near = kd.query_ball_point(origin + 0.5 * p.focused.search_px * d, 0.5 * p.focused.search_px + 1)
        best = None
        for f in near:
            if ends.seg[f] == ends.seg[e]:
                continue
            rel = ends.pos[f] - origin
            along = float(rel @ d)
            across = abs(float(rel[0] * d[1] - rel[1] * d[0]))
            if not (p.vertices.diameter_px < along <= p.focused.search_px
                    and across <= p.focused.halfwidth_px):
                continue
            if best is None or along < best[0]:
                best = (along, int(f))
        if best is None:
            continue
        f = best[1]
        density, rc = _evidence(mask, origin, ends.pos[f], corridor_px=p.focused.corridor_px)
        if rc is not None and density >= p.evidence.density:
            rc = _simplify(rc)
            if wiggle_deg(rc, p.resolution_m) > p.focused.straight_wiggle_deg:
                rc = np.vstack([origin, ends.pos[f]])  # the path zigzags over clutter: the road is the chord
            out.append(Link(rc, "focused", density, (int(e), f)))
        elif p.evidence.free and ends.dead[f] and _facing(ends, int(e), f, p.continuation.max_turn_deg):
            # after the first round, lack of negative evidence is enough between two dead ends
            # that continue each other (Appendix 2 §2, step 3)
            out.append(Link(np.vstack([origin, ends.pos[f]]), "focused-unverified", density, (int(e), f)))
        else:
            continue
        taken.update((int(e), f))
    return out


def _gap_turns(ends: _Ends, a: int, b: int) -> tuple[float, float, float]:
    """The distance between two ends and how far each turns to face the other (degrees).

    Ends at the same place face nothing (180°).
    """
    gap = ends.pos[b] - ends.pos[a]
    dist = float(np.hypot(*gap))
    if dist == 0:
        return 0.0, 180.0, 180.0
    u = gap / dist
    return dist, _turn(ends.dirs[a], u), _turn(ends.dirs[b], -u)


def _facing_within(ends: _Ends, a: int, b: int, min_dist: float,
                   max_turn: float) -> tuple[float, float] | None:
    """(distance, sum of the two turns) of two ends that face each other, else None.

    They face each other when farther apart than `min_dist` and each turns
    at most `max_turn` towards the other.
    """
    dist, t_a, t_b = _gap_turns(ends, a, b)
    if dist <= min_dist or max(t_a, t_b) > max_turn:
        return None
    return dist, t_a + t_b


def _facing(ends: _Ends, a: int, b: int, max_turn: float) -> bool:
    return _facing_within(ends, a, b, 0.0, max_turn) is not None


def _hermite(a: np.ndarray, b: np.ndarray, da: np.ndarray, db: np.ndarray,
             step_px: float = 1.0) -> np.ndarray:
    """The cubic Hermite curve from `a` leaving along `da` to `b` arriving against `db`.

    Tangent lengths are the chord length (the usual choice for a curve that
    follows a road's bend without overshoot); sampled about every `step_px`.
    """
    chord = float(np.hypot(*(b - a)))
    t = np.linspace(0.0, 1.0, max(3, math.ceil(chord / step_px) + 1))[:, None]
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * a + (t3 - 2 * t2 + t) * chord * da
            + (-2 * t3 + 3 * t2) * b + (t3 - t2) * chord * (-db))


def _min_radius(rc: np.ndarray) -> float:
    """The tightest radius of curvature along a densely sampled polyline (pixels)."""
    d1 = np.gradient(rc, axis=0)
    d2 = np.gradient(d1, axis=0)
    speed = np.maximum(np.hypot(d1[:, 0], d1[:, 1]), 1e-9)
    curvature = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
    return float(1.0 / max(float(curvature.max()), 1e-12))


def _bridge_links(segs: Sequence[Seg2], ends: _Ends, p: LinkerParams, tree: shapely.STRtree,
                  attrs: Sequence[tuple[int, float] | None], taken: set[int]) -> list[Link]:
    """Bridge a long gap between two dead ends that continue each other (augmented SNL; ours).

    Where a road fades for a few hundred metres (a surface much like the
    fields beside it, a cloud shadow) LD leaves two dead ends facing each
    other across the gap, farther apart than the area search and, on a bend,
    off the focused search's strip. The report links such ends without MASK
    evidence when they continue each other well (Appendix 2 §2, step 3); we
    bound how well, since the gap may be up to ``bridge.search_m`` long:

    * both ends dead and away from the image border, each turning at most
      ``bridge.max_turn_deg`` to face the other;
    * the smooth (cubic Hermite) curve leaving one end along its direction
      and arriving along the other's bends no tighter than
      ``bridge.min_radius_m`` — a road's curve, not a zigzag;
    * the curve passes no other seg (a crossing would need a junction
      decision the gap gives no evidence for);
    * the two roads look alike where the filter measured them (`attrs`: per
      input seg, polarity and width in metres, or None): the same polarity,
      widths within ``bridge.max_width_ratio`` (unknown: no objection);
    * conservative: each end's best partner is the other's, and clearly
      better than its second (score 1.5×).

    The bridge is the Hermite curve, marked unverified (graded lower and
    flagged). The MASK holds nothing in such a gap, so the geometry and the
    two roads' looks are the evidence.
    """
    if not p.evidence.free or p.bridge.search_m <= 0:
        return []
    reach = p.bridge.search_m / p.resolution_m
    cand = np.flatnonzero(ends.dead & ~ends.at_border)
    cand = cand[[int(e) not in taken for e in cand]] if len(cand) else cand
    if len(cand) < 2:
        return []
    pairs = cKDTree(ends.pos[cand]).query_pairs(reach, output_type="ndarray")
    options: dict[int, list[tuple[float, int, np.ndarray]]] = {}
    for i, j in pairs:
        a, b = int(cand[i]), int(cand[j])
        sa, sb = int(ends.seg[a]), int(ends.seg[b])
        if sa == sb:
            continue
        # nearer: the area search's
        faced = _facing_within(ends, a, b, p.continuation.search_px, p.bridge.max_turn_deg)
        if faced is None:
            continue
        if not _alike(attrs, segs[sa].index, segs[sb].index, p.bridge.max_width_ratio):
            continue
        rc = _hermite(ends.pos[a], ends.pos[b], ends.dirs[a], ends.dirs[b])
        if _min_radius(rc) * p.resolution_m < p.bridge.min_radius_m:
            continue
        keep = p.touch_px + 1.0
        arc = arc_lengths(rc)
        inner = rc[(arc > keep) & (arc < arc[-1] - keep)]
        if len(inner) >= 2 and any(int(k) not in (sa, sb) for k in tree.query(
                LineString(inner), predicate="dwithin", distance=1.0)):
            continue
        score = faced[0] * (1 + faced[1] / p.bridge.max_turn_deg)
        options.setdefault(a, []).append((score, b, rc))
        options.setdefault(b, []).append((score, a, rc))
    for opts in options.values():
        opts.sort(key=lambda o: o[0])
    out = []
    for a, opts in sorted(options.items()):
        score, b, rc = opts[0]
        if a > b or a in taken or b in taken:
            continue
        if len(opts) > 1 and opts[1][0] < 1.5 * score:
            continue
        back = options[b]
        if back[0][1] != a or (len(back) > 1 and back[1][0] < 1.5 * back[0][0]):
            continue
        out.append(Link(_simplify(rc), "bridge-unverified", math.nan, (a, b)))
        taken.update((a, b))
    return out


def _alike(attrs: Sequence[tuple[int, float] | None], i: int, j: int, max_ratio: float) -> bool:
    """Whether two input segs (−1: a link) can be one road: same polarity, similar width."""
    pa = attrs[i] if 0 <= i < len(attrs) else None
    pb = attrs[j] if 0 <= j < len(attrs) else None
    if pa is None or pb is None:
        return True
    (pol_a, w_a), (pol_b, w_b) = pa, pb
    return pol_a == pol_b and max(w_a, w_b) <= max_ratio * max(min(w_a, w_b), 1e-9)


def _simplify(rc: np.ndarray) -> np.ndarray:
    line = LineString(rc).simplify(0.75)
    return np.asarray(line.coords)


# ---------------------------------------------------------------------------- duplicates


def _directions(line: LineString, at: np.ndarray) -> np.ndarray:
    """Unit directions of `line` at arc positions `at` (its chords over ±2 px)."""
    d = chords_at(line, at)
    return d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]


def parallel_duplicates(seg_rcs: Sequence[np.ndarray], weights: Sequence[float], *, within_px: float,
                        cover: float, min_cos: float = 0.9,
                        reach_px: Sequence[float] | None = None) -> set[int]:
    """Segs that are a stronger seg's road seen a second time.

    LD sometimes traces one road twice: its centre line and, 2–3 px aside,
    a verge, a ditch or a shadow edge that SF accepts too. The linker then
    joins the two with short links into ladders and spurs, and the second
    line is a false road beside a true one. Weakest first, a seg is a
    duplicate when at least `cover` of its length (sampled every pixel)
    lies between 1 px and `within_px` from a stronger seg that is not itself
    a duplicate, running parallel to it (|cos| ≥ `min_cos`). Lines closer
    than 1 px are the same line, not a duplicate. Ours, not the paper's.

    Parameters
    ----------
    seg_rcs : sequence of (n, 2) ndarray
        The segs in pixels.
    weights : sequence of float
        Strength of each seg's evidence (higher is kept).
    reach_px : sequence of float, optional
        Per seg, a larger bound than `within_px` for it as the weaker one.

    Returns
    -------
    set of int
        Indexes of the duplicates.
    """
    if len(seg_rcs) < 2:
        return set()
    lines = [LineString(rc) if len(rc) >= 2 else LineString() for rc in seg_rcs]
    tree = shapely.STRtree(lines)
    w = np.asarray(weights, float)
    reach = np.full(len(lines), within_px)
    if reach_px is not None:
        reach = np.maximum(reach, np.asarray(reach_px, float))
    near_i, near_j = tree.query(lines, predicate="dwithin", distance=float(reach.max()))
    keep = (near_i != near_j) & (w[near_j] >= w[near_i])
    near_i, near_j = near_i[keep], near_j[keep]
    order = np.argsort(near_i, kind="stable")
    near_i, near_j = near_i[order], near_j[order]
    starts = np.searchsorted(near_i, np.arange(len(lines) + 1))
    dropped: set[int] = set()
    for i in sorted(range(len(lines)), key=lambda k: (w[k], k)):
        cands = [int(j) for j in near_j[starts[i]:starts[i + 1]] if int(j) not in dropped]
        line = lines[i]
        bound = float(reach[i])
        if not cands or line.length < 2 * within_px:
            continue
        # most neighbours only touch it at a junction: a coarse look at all of them at once first
        coarse = shapely.distance(shapely.line_interpolate_point(line, np.arange(0.0, line.length, 4.0)),
                                  shapely.multilinestrings([lines[j] for j in cands]))
        if ((coarse <= bound + 1) & (coarse >= 0.5)).mean() < cover - 0.25:
            continue
        at = np.arange(0.0, line.length, 1.0)
        pts = shapely.line_interpolate_point(line, at)
        dirs = _directions(line, at)
        covered = np.zeros(len(at), bool)
        for j in cands:
            other = lines[j]
            dist = shapely.distance(pts, other)
            close = (dist <= bound) & (dist >= 1.0) & ~covered
            if not close.any():
                continue
            where = shapely.line_locate_point(other, pts[close])
            cos = np.abs((dirs[close] * _directions(other, where)).sum(axis=1))
            covered[np.flatnonzero(close)[cos >= min_cos]] = True
        if covered.mean() >= cover:
            dropped.add(i)
    return dropped


def _segs_near_ends(tree: shapely.STRtree, rcs: Sequence[np.ndarray], has: Sequence[int],
                    distance: float) -> dict[tuple[int, int], list[int]]:
    """For each end (seg index, 0/1) of the segs `has`, the other segs of `tree` within `distance` of it."""
    tips = shapely.points(np.array([rcs[i][k] for i in has for k in (0, -1)]).reshape(-1, 2))
    t_idx, s_idx = tree.query(tips, predicate="dwithin", distance=distance)
    near: dict[tuple[int, int], list[int]] = {}
    for t, j in zip(t_idx.tolist(), s_idx.tolist(), strict=True):
        i, end = has[t // 2], t % 2
        if j != i:
            near.setdefault((i, end), []).append(int(j))
    return near


def trim_hooked_ends(seg_rcs: Sequence[np.ndarray], *, hook_px: float, base_px: float,
                     min_turn_deg: float, max_turn_deg: float = 120.0, free_px: float = 4.0,
                     min_keep_px: float = 10.0, depart_px: float = 0.0, depart_max_turn_deg: float = 45.0,
                     straight_deg: float = 10.0) -> tuple[list[np.ndarray], int]:
    """Cut off the hook at a seg's free end: its last `hook_px` turning away from the road.

    A trace that reaches the end of what it can see of a road often turns
    for its last pixels onto whatever boundary lies there (a field edge, a
    forest's shadow), and the end's direction then points off the road: the
    T and focused searches look the wrong way and the hook itself is off the
    road. An end is cut back by `hook_px` of arc when the chord of those
    last `hook_px` turns by `min_turn_deg` to `max_turn_deg` from the chord
    of the `base_px` before it, no other seg lies within `free_px` of the end
    (there, a trace curving into its road is meeting it) and `min_keep_px`
    of the seg is left. Ours, not the paper's.

    With `depart_px`, a hook that turns by at most `depart_max_turn_deg` off
    a straight road (see :func:`_departure`) is cut back to where it leaves
    the road's line by more than `depart_px`: a turn that begins farther in
    than `hook_px`, cut only `hook_px` deep, leaves the new end off the road
    and pointing off it. A sharper turn or a curving road is cut by
    `hook_px` only: a hairpin bend cut back to its start loses its link across.

    Returns
    -------
    (list of ndarray, int)
        The segs (cut ones as new arrays) and the number of ends cut.
    """
    rcs = [np.asarray(rc, float) for rc in seg_rcs]
    has = [i for i in range(len(rcs)) if len(rcs[i]) >= 3]
    if not has or hook_px <= 0:
        return rcs, 0
    crowded: set[tuple[int, int]] = set()
    if free_px > 0 and len(rcs) > 1:
        lines = [LineString(rc) if len(rc) >= 2 else LineString() for rc in rcs]
        crowded = set(_segs_near_ends(shapely.STRtree(lines), rcs, has, free_px))
    cos_lo, cos_hi = math.cos(math.radians(max_turn_deg)), math.cos(math.radians(min_turn_deg))
    cos_depart = math.cos(math.radians(depart_max_turn_deg))
    cut = 0
    for i in has:
        rc = rcs[i]
        for end in (1, 0):
            if (i, end) in crowded:
                continue
            arc = arc_lengths(rc)
            total = float(arc[-1])
            if total < hook_px + base_px or total - hook_px < min_keep_px:
                continue
            s_hook = total - hook_px if end else hook_px
            s_base = s_hook - base_px if end else s_hook + base_px
            at = np.column_stack([np.interp([s_hook, s_base], arc, rc[:, 0]),
                                  np.interp([s_hook, s_base], arc, rc[:, 1])])
            u, v = (rc[-1] if end else rc[0]) - at[0], at[0] - at[1]
            c = float(u @ v) / (float(np.hypot(*u) * np.hypot(*v)) + 1e-12)
            if cos_lo <= c <= cos_hi:
                s_cut = s_hook
                if depart_px > 0 and c >= cos_depart:
                    s_cut = _departure(rc, arc, s_base, s_hook, end, depart_px, straight_deg)
                before, after = split_at_arc(rc, s_cut)
                rc = before if end else after
                cut += 1
        rcs[i] = rc
    return rcs, cut


def _departure(rc: np.ndarray, arc: np.ndarray, s_base: float, s_hook: float, end: int,
               depart_px: float, straight_deg: float) -> float:
    """Arc position where a hooked end leaves the line of its base by more than `depart_px`.

    The line is that of the base's inner half; it is searched from the
    middle of the base out to `s_hook` (the cut never lands farther out
    than the plain one). When the inner half turns by more than
    `straight_deg` from the stretch as long before it, the road curves
    there and `s_hook` stands.
    """
    mid = 0.5 * (s_base + s_hook)
    back = s_base - (mid - s_base)  # as far again before the base
    if not 0.0 <= back <= float(arc[-1]):
        return s_hook
    z, a, b = np.column_stack([np.interp([back, s_base, mid], arc, rc[:, 0]),
                               np.interp([back, s_base, mid], arc, rc[:, 1])])
    v = (b - a) / max(float(np.hypot(*(b - a))), 1e-12)  # the line of the base's inner half
    w = (a - z) / max(float(np.hypot(*(a - z))), 1e-12)
    if float(v @ w) < math.cos(math.radians(straight_deg)):
        return s_hook  # the road curves there: the turn is no hook's, cut no deeper
    at = np.arange(mid, s_hook, 0.5) if end else np.arange(mid, s_hook, -0.5)
    if not len(at):
        return s_hook
    pts = np.column_stack([np.interp(at, arc, rc[:, 0]), np.interp(at, arc, rc[:, 1])]) - a
    off = np.abs(pts[:, 0] * v[1] - pts[:, 1] * v[0])
    away = np.flatnonzero(off > depart_px)
    return float(at[away[0]]) if len(away) else s_hook


def trim_parallel_tails(seg_rcs: Sequence[np.ndarray], *, within_px: float, min_tail_px: float,
                        margin_px: float, min_keep_px: float = 5.0, min_cos: float = 0.97,
                        max_tail_px: float = 40.0,
                        weights: Sequence[float] | None = None) -> tuple[list[np.ndarray], int]:
    """Cut off the end of a seg that runs along another seg's road before it turns away.

    A path traced down a side road often turns at the junction and runs on
    along the main road, beside the main road's own seg, for tens of metres:
    the two are noded where the side road's trace ends, and the junction
    lands there, up the main road, or nowhere (the tail is a spur beside the
    road). Here a seg's end is cut back to where it departs from another
    seg when, from the end inward, it stays within `within_px` of that seg
    and parallel to it (|cos| ≥ `min_cos`, about 14°: a road that merges at
    a shallow angle, such as a frontage road, is not parallel) for at least
    `min_tail_px`, the other seg runs on at least `margin_px` past the
    departure point (else the two only overlap end to end, one road's
    pieces), and at least `min_keep_px` of the seg is left. The linker then
    joins the new end to the road where the side road meets it. Weakest
    first (`weights`), against the segs as trimmed so far; only ends that
    lie within `within_px` of another seg are looked at, and a tail is
    looked for over `max_tail_px` at most. Ours, not the paper's: its segs
    are cut at junctions by the RPATHS parsing.

    Returns
    -------
    (list of ndarray, int)
        The segs (trimmed ones as new arrays) and the number of ends cut.
    """
    rcs = [np.asarray(rc, float) for rc in seg_rcs]
    if len(rcs) < 2 or within_px <= 0:
        return rcs, 0
    lines = [LineString(rc) if len(rc) >= 2 else LineString() for rc in rcs]
    tree = shapely.STRtree(lines)
    # only an end that lies beside another seg can have a tail along it: one query for all ends
    near = _segs_near_ends(tree, rcs, [i for i in range(len(rcs)) if len(rcs[i]) >= 2], within_px)
    w = np.zeros(len(rcs)) if weights is None else np.asarray(weights, float)
    cut = 0
    for i in sorted({i for i, _ in near}, key=lambda k: (w[k], k)):
        for end in (0, 1):
            line = lines[i]
            length = line.length
            if (i, end) not in near or length < min_tail_px + min_keep_px:
                continue
            step = np.arange(0.0, min(length, max_tail_px + 1.0), 1.0)
            at = step if end == 0 else length - step
            pts = shapely.line_interpolate_point(line, at)
            dirs = _directions(line, at)
            best = 0.0
            probe = min(int(min_tail_px), len(step) - 1)  # a tail must reach this far: look there first
            for j in near[(i, end)]:
                other = lines[j]
                if other.is_empty:
                    continue
                w_probe = shapely.line_locate_point(other, pts[probe])
                if (shapely.distance(pts[probe], other) > within_px or abs(
                        float(dirs[probe] @ _directions(other, np.array([w_probe]))[0])) < min_cos):
                    continue
                where = shapely.line_locate_point(other, pts)
                cos = np.abs((dirs * _directions(other, where)).sum(axis=1))
                ok = (shapely.distance(pts, other) <= within_px) & ((cos >= min_cos) | (step < 2.0))
                if ok.all():
                    continue  # it never departs (within the look): a duplicate or the same line, not a tail
                run = int(np.argmin(ok))
                if run < 2:
                    continue
                tail = min(float(step[run - 1]), length - min_keep_px)
                s_dep, s_tip = float(where[run - 1]), float(where[0])
                beyond = s_dep if s_tip > s_dep else other.length - s_dep
                if tail >= max(min_tail_px, best) and beyond >= margin_px:
                    best = tail
            if best <= 0:
                continue
            rcs[i] = split_at_arc(rcs[i], best)[1] if end == 0 else split_at_arc(rcs[i], length - best)[0]
            lines[i] = LineString(rcs[i])
            cut += 1
    return rcs, cut


# ---------------------------------------------------------------------------- the linker


def _rpath_links(ends: _Ends, pool: list[np.ndarray | None], p: LinkerParams, taken: set[int],
                 closing: shapely.STRtree | None = None) -> list[Link]:
    """Extend dead ends along rejected segs that continue them (the extended linker's *rpaths*).

    A rejected seg whose nearer end lies within ``continuation.search_px`` of a dead
    end, with the gap and the seg itself both heading on in the dead end's
    direction (within ``continuation.max_turn_deg``), becomes part of the road. Used
    segs leave the pool. With `closing` (the tree of the round's segs), a
    seg is taken only when its far end lies within ``touch.distance_m`` of a seg
    other than the dead end's own: it closes the gap to another road and
    leaves no new dead end behind.
    """
    live = [i for i, c in enumerate(pool) if c is not None]
    if not live:
        return []
    cand_ends = np.array([pool[i][k] for i in live for k in (0, -1)])  # type: ignore[index]
    # the direction each candidate runs in, leaving the end a dead end would join it by
    heading = -end_directions([pool[i] for i in live])  # type: ignore[misc]
    touching: dict[int, set[int]] | None = None
    if closing is not None:  # the segs each candidate end touches (the far ends among them)
        pts, near = closing.query(shapely.points(cand_ends), predicate="dwithin", distance=p.touch_px)
        touching = {}
        for q, k in zip(pts.tolist(), near.tolist(), strict=True):
            touching.setdefault(q, set()).add(k)
    cos_max = math.cos(math.radians(p.continuation.max_turn_deg))
    kd = cKDTree(cand_ends)
    used = np.zeros(len(live), bool)
    out = []
    dead = np.array([e for e in np.flatnonzero(ends.dead) if int(e) not in taken], int)
    balls = kd.query_ball_point(ends.pos[dead], p.continuation.search_px) if len(dead) else []
    for e, ball in zip(dead, balls, strict=True):
        if not ball:
            continue
        js = np.asarray(ball, int)
        js = js[~used[js // 2]]
        gap = cand_ends[js] - ends.pos[e]
        dist = np.hypot(gap[:, 0], gap[:, 1])
        d = ends.dirs[e]
        toward = (gap @ d) / np.maximum(dist, 1e-12)
        ok = ((dist <= 0.5) | (np.clip(toward, -1.0, 1.0) >= cos_max)) & (
            np.clip(heading[js] @ d, -1.0, 1.0) >= cos_max)
        if touching is not None:
            own = int(ends.seg[e])
            ok &= np.array([bool(touching.get(int(j) ^ 1, set()) - {own}) for j in js], bool)
        if not ok.any():
            continue
        k = int(np.flatnonzero(ok)[np.argmin(dist[ok])])
        j = int(js[k])
        ci = live[j // 2]
        rc = pool[ci]
        assert rc is not None
        rc = rc if j % 2 == 0 else rc[::-1]  # run away from the dead end
        out.append(Link(np.vstack([ends.pos[e], rc]), "rpath", math.nan, (int(e),)))
        pool[ci] = None
        used[j // 2] = True
        taken.add(int(e))
    return out


def _round(segs: list[Seg2], mask: object, shape: tuple[int, int], p: LinkerParams,
           focused: bool, pool: list[np.ndarray | None],
           attrs: Sequence[tuple[int, float] | None] = (),
           hairpins: _Hairpins | None = None,
           filler_pool: list[np.ndarray | None] | None = None) -> list[Link]:
    """One pass of the searches over every seg end."""
    ends = _ends(segs, shape, p, hairpins)
    lines = [LineString(s.rc) for s in segs]
    tree = shapely.STRtree(lines)
    taken: set[int] = set()
    links = _touch_links(segs, ends, p, tree, lines)
    for link in links:
        taken.update(link.ends)
    links += _continuation_links(segs, ends, mask, p, taken)
    links += _rpath_links(ends, pool, p, taken)
    if filler_pool:
        links += _rpath_links(ends, filler_pool, p, taken, closing=tree)
    links += _tangent_links(ends, p, tree, lines, taken, mask)
    if focused:
        links += _focused_links(segs, ends, mask, p, taken)
        links += _bridge_links(segs, ends, p, tree, attrs, taken)
    return links


def link_segments(segs: SegmentSet, mask: object, shape: tuple[int, int], *,
                  params: LinkerParams | None = None) -> LinkerResult:
    """Link road-segs into a road graph (the SNL, Appendix 2 §2–3).

    Parameters
    ----------
    segs : SegmentSet
        The filter's segs in pixel (row, col) of the LD grid, by role: the
        graph is built of the ``ROAD`` segs; a dead end may be extended along a
        ``CANDIDATE`` that continues it, and along a ``FILLER`` only when the
        filler's far end touches another seg. ``strong`` segs are spared by the
        pruning down to ``pruning.strong_*``; with ``weight`` a seg duplicating
        a stronger one is left out; ``polarity`` and ``width_m`` are what the
        bridge search compares (polarity 0: no objection).
    mask : PackedMask
        The MASK on the same grid (``window(r0, r1, c0, c1)`` gives a bool
        window), searched for evidence of links.
    shape : (int, int)
        The LD grid's (height, width), for the border rules.
    params : LinkerParams, optional

    Returns
    -------
    LinkerResult
        The road graph in pixels, each edge with the segs and links it was
        made of; ``counts`` tells the links by kind, the vertices, the
        components and spurs deleted and the rounds run.

    References
    ----------
    SRI report, Appendix 2 §2 (link-pairs, vertex table), §3 (link criteria),
    §3.1 (the four searches), §6 (300 m spurs, isolated objects).
    """
    p = params or LinkerParams()
    roads = segs.where(SegRole.ROAD)
    seg_rcs = [np.asarray(segs.rc[i], float) for i in roads]
    weights = None if segs.weight is None else segs.weight[roads]
    strong = segs.strong[roads]
    looks = [(int(segs.polarity[i]), float(segs.width_m[i])) if segs.polarity[i] else None for i in roads]
    candidates = [segs.rc[i] for i in segs.where(SegRole.CANDIDATE)]
    fillers = [segs.rc[i] for i in segs.where(SegRole.FILLER)]
    duplicates: set[int] = set()
    if weights is not None and p.duplicates.within_m > 0:
        reach = [p.duplicates.one_sided_m / p.resolution_m if segs.one_sided[i] else 0.0 for i in roads]
        duplicates = parallel_duplicates(seg_rcs, weights, within_px=p.duplicates.within_m / p.resolution_m,
                                         cover=p.duplicates.cover, reach_px=reach)
    rcs = [np.asarray(rc, float) for rc in seg_rcs]
    tails_cut = 0
    hooks_cut = 0
    if p.hook.length_px > 0:
        rcs, hooks_cut = trim_hooked_ends(rcs, hook_px=p.hook.length_px, base_px=p.hook.base_px,
                                          min_turn_deg=p.hook.min_turn_deg, free_px=p.hook.free_px,
                                          depart_px=p.hook.depart_px)
    if p.tail_trim.within_px > 0:
        live = [i for i in range(len(rcs)) if len(rcs[i]) >= 2 and i not in duplicates]
        trimmed, tails_cut = trim_parallel_tails(
            [rcs[i] for i in live], within_px=p.tail_trim.within_px, min_tail_px=p.tail_trim.min_px,
            margin_px=p.tail_trim.margin_px, weights=None if weights is None else [weights[i] for i in live])
        for i, rc in zip(live, trimmed, strict=True):
            rcs[i] = rc
    segs2 = [Seg2(rc, "seg", i, 1.0) for i, rc in enumerate(rcs) if len(rc) >= 2 and i not in duplicates]
    strength = [weights[i] if weights is not None else _length(rc) for i, rc in enumerate(rcs)]
    hairpins = _hairpins(rcs, [s.index for s in segs2], strength, p)
    counts: dict[str, int] = {"input_segs": len(segs2) + len(duplicates),
                              "duplicates_dropped": len(duplicates), "hooks_trimmed": hooks_cut,
                              "tails_trimmed": tails_cut}
    min_comp_px = p.pruning.min_component_m / p.resolution_m
    rounds = 0
    pool: list[np.ndarray | None] = [np.asarray(c, float) for c in candidates if len(c) >= 2]
    filler_pool: list[np.ndarray | None] = [np.asarray(c, float) for c in fillers if len(c) >= 2]
    made: list[tuple[str, np.ndarray]] = []
    for r in range(p.rounds):
        rounds += 1
        segs2 = cluster_ends(segs2, vertex_px=p.vertices.diameter_px, min_seg_px=p.vertices.min_seg_px,
                             loose=hairpins.loose)
        links = _round(segs2, mask, shape, p, focused=p.augmented and r > 0, pool=pool, attrs=looks,
                       hairpins=hairpins, filler_pool=filler_pool)
        for link in links:
            counts[f"links_{link.kind}"] = counts.get(f"links_{link.kind}", 0) + 1
            made.append((link.kind, link.rc))
        segs2 += [Seg2(link.rc, link.kind, -1, link.evidence) for link in links]
        if r > 0 and not links:
            break
    net = build_network(cluster_ends(segs2, vertex_px=p.vertices.diameter_px,
                                     min_seg_px=p.vertices.min_seg_px, loose=hairpins.loose))
    counts["parallel_edges_merged"] = 0
    if p.parallel_merge.within_px > 0:
        net, counts["parallel_edges_merged"] = merge_parallel_edges(net, within_px=p.parallel_merge.within_px)
    is_strong = {i for i, s in enumerate(strong) if s}

    seg_len = {i: _length(rcs[i]) for i in is_strong if i < len(rcs)}

    def strong_len(e: PixelEdge) -> float:
        if not e.seg_indices:
            return 0.0
        if set(e.seg_indices) <= is_strong:
            return e.length_px
        if wiggle_deg(e.rc, p.resolution_m) > p.pruning.strong_max_wiggle_deg:
            return 0.0  # strong in part, and winding: a field edge or a hedgerow's shadow line
        return min(e.length_px, sum(seg_len.get(i, 0.0) for i in set(e.seg_indices) & is_strong))

    def keep_spur(e: PixelEdge) -> bool:
        if strong_len(e) * p.resolution_m >= p.pruning.strong_spur_m:
            return True
        # the end of a long strong seg beyond its last junction: the road itself, fading
        return (bool(e.seg_indices) and set(e.seg_indices) <= is_strong
                and e.length_px * p.resolution_m >= p.pruning.strong_tail_m
                and max(seg_len.get(i, 0.0) for i in e.seg_indices) * p.resolution_m
                >= p.pruning.strong_tail_seg_m)
    net, spurs = prune_spurs(net, shape=shape, min_length_px=p.pruning.min_spur_m / p.resolution_m,
                             border_px=p.pruning.border_px, keep=keep_spur)
    net, dropped = drop_small_components(
        net, shape=shape, min_length_px=min_comp_px, border_px=p.pruning.border_px,
        keep=lambda es: sum(strong_len(e) for e in es) * p.resolution_m >= p.pruning.strong_component_m)
    counts["spurs_deleted"] = spurs
    counts["components_deleted"] = counts.get("components_deleted", 0) + dropped
    counts["arms_unzipped"] = 0
    if p.zip.within_px > 0:
        net, counts["arms_unzipped"] = zip_shared_arms(
            net, within_px=p.zip.within_px, min_run_px=p.zip.min_run_px, max_run_px=p.zip.max_run_px)
    counts["junctions_merged"] = 0
    if p.junction_merge.within_m > 0:
        net, counts["junctions_merged"] = merge_close_junctions(net, within_px=p.junction_merge.within_m
                                                                / p.resolution_m)
    counts["junctions_refined"] = 0
    if p.junction_fit.far_px > 0:
        net, counts["junctions_refined"] = refine_junctions(net, near_px=p.junction_fit.near_px,
                                                            far_px=p.junction_fit.far_px,
                                                            max_move_px=p.junction_fit.near_px, shape=shape)
    counts["rounds"] = rounds
    counts["vertices"] = len({e.u for e in net.edges} | {e.v for e in net.edges})
    counts["edges"] = len(net.edges)
    return LinkerResult(net.nodes, net.edges, counts, tuple(made))


def _segs_of(net: LinkerResult) -> list[Seg2]:
    """Back from a graph to segs (one per edge), keeping where each came from."""
    out = []
    for e in net.edges:
        source = e.sources[0] if len(e.sources) == 1 else "seg"
        index = e.seg_indices[0] if e.seg_indices else -1
        out.append(Seg2(e.rc, source, index, e.evidence))
    return out
