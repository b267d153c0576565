"""Random road networks in general position, for the property tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from shapely import LineString


def random_network(seed: int, *, nodes: int = 6, max_edges: int = 5,
                   extent: float = 400.0) -> list[LineString]:
    """Bent edges between shared random nodes (junctions where edges meet).

    Networks come from seeds rather than from hypothesis's own floats: its
    favourite values put vertices exactly on other lines, endpoints within the
    0.5 m snap of build_line_graph, or path lengths exactly at APLS's 10 m,
    where an arbitrarily small change legitimately changes the result.
    """
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, extent, (nodes, 2))
    lines = []
    for _ in range(int(rng.integers(1, max_edges + 1))):
        a, b = rng.choice(nodes, size=2, replace=False)
        bend = 0.5 * (xy[a] + xy[b]) + rng.normal(0, 30, 2)
        lines.append(LineString([xy[a], bend, xy[b]]))
    return lines


def well_separated(lines: list[LineString], *, near_m: float = 1.0, max_m: float = 15.0) -> bool:
    """No two roads run side by side: each pair is within `near_m` for under `max_m` metres.

    A clean crossing or junction at angle θ keeps two roads that close for about
    ``2 near_m / sin θ``; roads that run together for longer are near-duplicates,
    whose noding in build_line_graph (0.5 m snap) may change with any split.
    """
    return all(lines[i].intersection(lines[j].buffer(near_m)).length < max_m
               for i in range(len(lines)) for j in range(i + 1, len(lines)))


networks = st.integers(0, 2**32 - 1).map(random_network).filter(well_separated)
