"""RPATHS: parse each spanning tree into disjoint smooth paths.

The report's parsing process (Appendix 1 §4.2) "involves (1) finding a
primary path through the tree (typically a diameter path), (2) trimming back
branches with ragged ends, (3) pruning short branches, (4) partitioning the
remaining collection of branches into disjoint paths which are pair-wise
linked at the MST nodes according to geometric and (original-image)
intensity smoothness criterion". On their example 55,480 MASK points gave
340 RPATHS holding 21,255 points.

How we do it
------------
1. **Prune** leaf branches shorter than ``prune_px`` (rounds of it, so a
   fringe of tiny twigs goes; a tree that is one simple path is never
   pruned away).
2. **Decompose** what remains into *branches*: maximal chains between
   terminal points (leaves and forks).
3. **Pair** branches at every fork by smoothness: for each two branch ends
   meeting there, the turn between their end tangents (measured over
   ``tangent_px`` of arc) and the difference of their image intensity; the
   smoothest pairs are joined first, greedily, and only if they turn less
   than ``max_turn_deg``. At a fork, the through road pairs and the side road
   ends — which is also what makes the diameter path come out whole where it
   is smooth, so we do not extract it separately: the paper's primary path is
   the special case of a fork where one pair is clearly the smoothest.
4. **Chain** the paired branches into paths, and **trim** ragged ends: a
   last stretch of ``trim_px`` that turns by more than ``trim_turn_deg``
   from the path's course is cut off.

Everything is O(n) in the number of points: one walk over each tree in
plain Python over adjacency lists.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from core.errors import InvalidInputError, InvalidParameterError
from core.roads.mst import SpanningForest

__all__ = ["PathParams", "RPath", "parse_paths"]


@dataclass(frozen=True)
class PathParams:
    """Parameters of the tree parser (lengths in pixels of the LD resolution).

    Attributes
    ----------
    prune_px : float
        Leaf branches shorter than this are pruned (step 3 of the paper).
    prune_rounds : int
        How many times pruning is repeated.
    tangent_px : float
        Arc length over which a branch's direction at a fork is measured.
    max_turn_deg : float
        Two branches are joined through a fork only if they turn less.
    intensity_scale : float
        An intensity difference of this much costs as much as turning by
        `max_turn_deg` when pairing branches.
    trim_px, trim_turn_deg : float
        A path end of `trim_px` that turns by more than `trim_turn_deg`
        from the course before it is ragged and is cut off.
    min_length_px : float
        Shorter paths are dropped.
    """

    prune_px: float = 5.0
    prune_rounds: int = 2
    tangent_px: float = 6.0
    max_turn_deg: float = 50.0
    intensity_scale: float = 0.15
    trim_px: float = 4.0
    trim_turn_deg: float = 50.0
    min_length_px: float = 6.0

    def __post_init__(self) -> None:
        for name in ("prune_px", "tangent_px", "trim_px", "min_length_px", "intensity_scale"):
            if getattr(self, name) <= 0:
                raise InvalidParameterError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.max_turn_deg < 180 or not 0 < self.trim_turn_deg < 180:
            raise InvalidParameterError("turn limits must be in (0, 180) degrees")
        if self.prune_rounds < 0:
            raise InvalidParameterError(f"prune_rounds must be >= 0, got {self.prune_rounds}")


@dataclass(frozen=True, eq=False)
class RPath:
    """One path: an ordered run of MASK points.

    Attributes
    ----------
    nodes : (n,) ndarray of int
        Indexes into the forest's points, in path order.
    rc : (n, 2) ndarray of float
        Sub-pixel (row, col) of those points.
    """

    nodes: np.ndarray
    rc: np.ndarray

    @property
    def length_px(self) -> float:
        """Arc length in pixels."""
        return float(np.hypot(*np.diff(self.rc, axis=0).T).sum()) if len(self.rc) > 1 else 0.0


def _adjacency(n: int, edges: np.ndarray) -> list[list[int]]:
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    return nbrs


class _Parser:
    """State of one parse: adjacency, liveness and geometry as Python lists (fast loops)."""

    def __init__(self, forest: SpanningForest, rc: np.ndarray, intensity: np.ndarray | None,
                 p: PathParams) -> None:
        self.p = p
        self.n = len(rc)
        self.nbrs = _adjacency(self.n, forest.edges)
        self.alive = [True] * self.n
        self.r = rc[:, 0].tolist()
        self.c = rc[:, 1].tolist()
        self.val = intensity.tolist() if intensity is not None else None

    def dist(self, a: int, b: int) -> float:
        return math.hypot(self.r[a] - self.r[b], self.c[a] - self.c[b])

    def live_nbrs(self, i: int) -> list[int]:
        alive = self.alive
        return [j for j in self.nbrs[i] if alive[j]]

    def walk(self, start: int, first: int) -> list[int]:
        """Nodes from `start` through `first` up to the next terminal (inclusive)."""
        chain = [start]
        prev, cur = start, first
        while True:
            chain.append(cur)
            nxt = self.live_nbrs(cur)
            if len(nxt) != 2:
                return chain
            prev, cur = cur, (nxt[0] if nxt[1] == prev else nxt[1])

    def prune(self) -> None:
        for _ in range(self.p.prune_rounds):
            doomed: list[list[int]] = []
            for leaf in range(self.n):
                if not self.alive[leaf]:
                    continue
                nb = self.live_nbrs(leaf)
                if len(nb) != 1:
                    continue
                chain = self.walk(leaf, nb[0])
                end = chain[-1]
                if len(self.live_nbrs(end)) < 3:
                    continue  # the tree is one simple path: nothing to prune it from
                length = sum(self.dist(a, b) for a, b in itertools.pairwise(chain))
                if length < self.p.prune_px:
                    doomed.append(chain[:-1])
            if not doomed:
                return
            for chain in doomed:
                for i in chain:
                    self.alive[i] = False

    def branches(self) -> list[list[int]]:
        seen_interior = bytearray(self.n)
        seen_pairs: set[tuple[int, int]] = set()
        out: list[list[int]] = []
        for t in range(self.n):
            if not self.alive[t]:
                continue
            nb = self.live_nbrs(t)
            if len(nb) == 2 or not nb:
                continue
            for j in nb:
                if len(self.live_nbrs(j)) == 2:
                    if seen_interior[j]:
                        continue
                    chain = self.walk(t, j)
                    for i in chain[1:-1]:
                        seen_interior[i] = 1
                else:
                    key = (min(t, j), max(t, j))
                    if key in seen_pairs:
                        continue
                    seen_pairs.add(key)
                    chain = [t, j]
                out.append(chain)
        return out

    def end_vector(self, chain: list[int]) -> tuple[float, float, float]:
        """Unit direction leaving chain[0] along the chain, and the mean intensity near it."""
        origin = chain[0]
        far = chain[-1]
        acc = 0.0
        vals = []
        for a, b in itertools.pairwise(chain):
            acc += self.dist(a, b)
            if self.val is not None:
                vals.append(self.val[b])
            if acc >= self.p.tangent_px:
                far = b
                break
        dr, dc = self.r[far] - self.r[origin], self.c[far] - self.c[origin]
        norm = math.hypot(dr, dc) or 1.0
        return dr / norm, dc / norm, (sum(vals) / len(vals) if vals else 0.0)


def _pair_at_forks(parser: _Parser, branches: list[list[int]]) -> dict[tuple[int, int], tuple[int, int]]:
    """Greedy smoothest pairing of branch ends at each fork → {(branch, end): (branch, end)}."""
    p = parser.p
    at_node: dict[int, list[tuple[int, int]]] = {}
    for k, chain in enumerate(branches):
        for end, node in ((0, chain[0]), (1, chain[-1])):
            at_node.setdefault(node, []).append((k, end))
    max_turn = math.radians(p.max_turn_deg)
    partner: dict[tuple[int, int], tuple[int, int]] = {}
    for ends in at_node.values():
        if len(ends) < 2:
            continue
        vecs = [parser.end_vector(branches[k] if e == 0 else branches[k][::-1]) for k, e in ends]
        options = []
        for a in range(len(ends)):
            for b in range(a + 1, len(ends)):
                if ends[a][0] == ends[b][0]:
                    continue
                cos = vecs[a][0] * vecs[b][0] + vecs[a][1] * vecs[b][1]
                turn = math.pi - math.acos(max(-1.0, min(1.0, cos)))
                if turn >= max_turn:
                    continue
                cost = turn / max_turn + abs(vecs[a][2] - vecs[b][2]) / p.intensity_scale
                options.append((cost, a, b))
        used: set[int] = set()
        for _cost, a, b in sorted(options):
            if a in used or b in used:
                continue
            used.update((a, b))
            partner[ends[a]] = ends[b]
            partner[ends[b]] = ends[a]
    return partner


_Ends = dict[tuple[int, int], tuple[int, int]]


def _chain_paths(branches: list[list[int]], partner: _Ends) -> list[list[int]]:
    """Concatenate paired branches into node sequences (each branch used once)."""
    used = [False] * len(branches)
    paths: list[list[int]] = []
    for k in range(len(branches)):
        if used[k]:
            continue
        # walk backwards from branch k's start to the first branch of its chain
        cur, cur_end = k, 0
        steps = 0
        while (cur, cur_end) in partner and steps <= len(branches):
            nk, ne = partner[(cur, cur_end)]
            cur, cur_end = nk, 1 - ne
            steps += 1
        seq: list[int] = []
        # now traverse forwards: enter branch `cur` at end `cur_end`
        while True:
            used[cur] = True
            chain = branches[cur] if cur_end == 0 else branches[cur][::-1]
            seq.extend(chain if not seq else chain[1:])
            out_end = 1 - cur_end
            nxt = partner.get((cur, out_end))
            if nxt is None or used[nxt[0]]:
                break
            cur, cur_end = nxt
        paths.append(seq)
    return paths


def _ragged_end(pts: np.ndarray, p: PathParams) -> int:
    """How many points to cut from the end of `pts` (0 if its end is not ragged)."""
    if len(pts) < 4:
        return 0
    cum = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    total = cum[-1]
    if total < 4 * p.trim_px:
        return 0
    cut = int(np.searchsorted(cum, total - p.trim_px))  # first point of the end stretch
    back = int(np.searchsorted(cum, total - 4 * p.trim_px))
    v_end, v_run = pts[-1] - pts[cut], pts[cut] - pts[back]
    denom = float(np.hypot(*v_end) * np.hypot(*v_run))
    if denom == 0:
        return 0
    turn = math.degrees(math.acos(float(np.clip(v_end @ v_run / denom, -1, 1))))
    return len(pts) - 1 - cut if turn > p.trim_turn_deg else 0


def _trim(rc: np.ndarray, p: PathParams) -> tuple[int, int]:
    """Index range [start, stop) of a path left after cutting its ragged ends (twice each)."""
    start, stop = 0, len(rc)
    for _ in range(2):
        stop -= _ragged_end(rc[start:stop], p)
        start += _ragged_end(rc[start:stop][::-1], p)
    return start, stop


def parse_paths(forest: SpanningForest, *, rc: np.ndarray | None = None,
                intensity: np.ndarray | None = None,
                params: PathParams | None = None) -> list[RPath]:
    """Parse a spanning forest into RPATHS.

    Parameters
    ----------
    forest : SpanningForest
        From :func:`core.roads.mst.spanning_forest`.
    rc : (N, 2) ndarray of float, optional
        Sub-pixel (row, col) of the forest's points (default: the integer
        points themselves).
    intensity : (N,) ndarray of float, optional
        Image brightness at each point (for the intensity-smoothness part
        of pairing; same scale as ``params.intensity_scale``).
    params : PathParams, optional

    Returns
    -------
    list of RPath
        Disjoint paths (they may share a fork point), longest first.

    Raises
    ------
    InvalidInputError
        `rc` or `intensity` do not have one row per forest point.

    References
    ----------
    SRI report Appendix 1 §4.2, parsing steps (1)–(4).
    """
    p = params or PathParams()
    n = len(forest.points)
    pos = forest.points.astype(float) if rc is None else np.asarray(rc, float)
    if pos.shape != (n, 2):
        raise InvalidInputError(f"rc must be ({n}, 2), got {pos.shape}")
    if intensity is not None and np.shape(intensity) != (n,):
        raise InvalidInputError(f"intensity must be ({n},), got {np.shape(intensity)}")
    if n == 0:
        return []
    parser = _Parser(forest, pos, intensity, p)
    parser.prune()
    branches = parser.branches()
    partner = _pair_at_forks(parser, branches)
    out = []
    for seq in _chain_paths(branches, partner):
        nodes = np.asarray(seq, dtype=np.int64)
        start, stop = _trim(pos[nodes], p)
        nodes = nodes[start:stop]
        path = RPath(nodes=nodes, rc=pos[nodes])
        if path.length_px >= p.min_length_px:
            out.append(path)
    out.sort(key=lambda q: -q.length_px)
    return out
