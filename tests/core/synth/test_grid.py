"""The grid test pattern (SRI report, Appendix 2, Figs. 2 and 4)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from delineate.core.errors import InvalidParameterError
from delineate.core.linework import build_line_graph
from delineate.core.synth import grid_pattern


def _interior(nodes: np.ndarray, e: float, margin: float) -> np.ndarray:
    return np.all((nodes > margin) & (nodes < e - margin), axis=1)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), e=st.floats(400.0, 2500.0))
def test_every_interior_crossing_is_degree_four(seed: int, e: float) -> None:
    g = grid_pattern(e, seed=seed)
    graph = build_line_graph(list(g.lines))
    inner = _interior(graph.nodes, e, 2 * g.width_m)
    assert np.all(graph.degree[inner] == 4)
    border = ~_interior(graph.nodes, e, 1e-6)
    assert np.all(graph.degree[border] == 1)
    assert inner.sum() >= 1


def test_density_and_size() -> None:
    g = grid_pattern(2048.0, seed=0)
    assert 150.0 <= g.spacing_m[0] <= 250.0 and 6.0 <= g.width_m <= 10.0
    length = sum(x.length for x in g.lines)
    # about ten times the rural density (report §4): several km per km²
    assert length / 2.048**2 / 1000.0 > 8.0


def test_fixed_parameters() -> None:
    g = grid_pattern(1000.0, seed=0, spacing_m=200.0, width_m=8.0, angle_deg=0.0)
    assert g.width_m == 8.0 and g.spacing_m[0] == 200.0
    ys = sorted({round(line.coords[0][1], 6) for line in g.lines
                 if abs(line.coords[0][1] - line.coords[-1][1]) < 1e-9})
    assert np.allclose(np.diff(ys), 200.0)


@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.6])
def test_erase_fraction(fraction: float) -> None:
    g = grid_pattern(1500.0, seed=4, erase=fraction)
    total = sum(x.length for x in g.lines)
    gone = sum(x.length for x in g.erased)
    assert fraction <= gone / total < fraction + 0.1
    assert sum(x.length for x in g.visible) == pytest.approx(total - gone, rel=1e-6)
    lengths = np.array([x.length for x in g.erased])
    assert np.any(lengths > 100.0)  # whole block sides
    assert np.any((lengths >= 20.0) & (lengths <= 80.0))  # gaps
    union = shapely.union_all(list(g.visible))
    for piece in g.erased:
        mid = piece.interpolate(0.5, normalized=True)
        assert mid.distance(union) > 0.0 or piece.length < 1.0


def test_erase_keeps_complete_lines() -> None:
    a, b = grid_pattern(800.0, seed=2), grid_pattern(800.0, seed=2, erase=0.4)
    assert [x.wkt for x in a.lines] == [x.wkt for x in b.lines]
    assert not a.erased and b.erased


def test_origin() -> None:
    g = grid_pattern(500.0, seed=1, origin=(420000.0, 4509500.0))
    x0, _, _, y1 = shapely.total_bounds(np.asarray(g.lines, dtype=object))
    assert x0 >= 420000.0 - 1e-6 and y1 <= 4510000.0 + 1e-6


@pytest.mark.parametrize("kw", [{"erase": -0.1}, {"erase": 0.7}, {"spacing_m": 0.0},
                                {"width_m": -1.0}])
def test_bad_arguments(kw) -> None:
    with pytest.raises(InvalidParameterError):
        grid_pattern(500.0, **kw)
