"""The grid test pattern of the SRI report and its randomly erased variant.

Fischler & Heller, "Automated Techniques for Road Network Modeling", SRI
report, Appendix 2, §4 "Algorithm Performance", Figs. 2–7: a regular street
grid "with a line and intersection density of approximately 10 times that
expected" of a rural scene, on which the linker must recover every
intersection without adding links; and the same grid with random pieces
erased (Fig. 4), where the reference stays the complete grid. Here the grid
has blocks of 150–250 m, roads 6–10 m wide, straight lines that run off the
image, and every crossing is a degree-4 vertex; erasing removes gaps of
20–80 m and some whole block sides until the asked fraction of the grid
length is gone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.ops
from numpy.random import Generator
from shapely import LineString

from delineate.core.errors import InvalidParameterError
from delineate.core.synth.layout import Field, Layout, Road, clip_lines
from delineate.core.synth.noise import rng

__all__ = ["GridPattern", "grid_layout", "grid_pattern"]

#: Grid lines run this far past the extent.
_MARGIN = 60.0


@dataclass(frozen=True)
class GridPattern:
    """A street grid: the complete lines, what is visible, and what was erased.

    Attributes
    ----------
    lines : tuple of shapely.LineString
        The complete grid lines clipped to the extent (the reference).
    visible : tuple of shapely.LineString
        The drawn pieces clipped to the extent (``lines`` minus ``erased``).
    erased : tuple of shapely.LineString
        The pieces left out, clipped to the extent.
    drawn : tuple of shapely.LineString
        The complete lines as drawn, running past the extent.
    hidden : tuple of tuple of (float, float)
        Per drawn line, the erased arc-length intervals along it.
    spacing_m : (float, float)
        Block spacing across the two line families.
    width_m : float
        Road width.
    angle_deg : float
        Direction of the first family, degrees from east.
    """

    lines: tuple[LineString, ...]
    visible: tuple[LineString, ...]
    erased: tuple[LineString, ...]
    drawn: tuple[LineString, ...]
    hidden: tuple[tuple[tuple[float, float], ...], ...]
    spacing_m: tuple[float, float]
    width_m: float
    angle_deg: float


def _family(centre: np.ndarray, angle: float, spacing: float, phase: float,
            e: float) -> list[LineString]:
    d = np.array([math.cos(angle), math.sin(angle)])
    n = np.array([-d[1], d[0]])
    half = e * 0.75 + _MARGIN
    k_max = math.ceil(half / spacing) + 1
    frame = shapely.box(-_MARGIN, -_MARGIN, e + _MARGIN, e + _MARGIN)
    extent = shapely.box(0.0, 0.0, e, e)
    out = []
    for k in range(-k_max, k_max + 1):
        mid = centre + (k * spacing + phase) * n
        line = LineString([mid - 1.5 * e * d - 2 * _MARGIN * d, mid + 1.5 * e * d + 2 * _MARGIN * d])
        clipped = line.intersection(frame)
        if clipped.geom_type == "LineString" and clipped.intersection(extent).length > 1.0:
            out.append(LineString(_ordered(clipped, d)))
    return out


def _ordered(line: LineString, d: np.ndarray) -> np.ndarray:
    c = np.asarray(line.coords)
    return c if np.dot(c[-1] - c[0], d) >= 0 else c[::-1]


def _erase(gen: Generator, drawn: list[LineString], crossings: list[list[float]], e: float,
           fraction: float) -> list[list[tuple[float, float]]]:
    """Erased intervals per line: gaps of 20–80 m and some whole block sides."""
    extent = shapely.box(0.0, 0.0, e, e)
    inside = [line.intersection(extent) for line in drawn]
    total = sum(g.length for g in inside)
    hidden: list[list[tuple[float, float]]] = [[] for _ in drawn]
    gone, attempts = 0.0, 0
    while gone < fraction * total and attempts < 5000:
        attempts += 1
        i = int(gen.integers(len(drawn)))
        a0 = drawn[i].project(shapely.Point(inside[i].coords[0]))
        a1 = drawn[i].project(shapely.Point(inside[i].coords[-1]))
        xs = [s for s in crossings[i] if a0 <= s <= a1]
        if gen.random() < 0.3 and len(xs) >= 2:
            j = int(gen.integers(len(xs) - 1))
            lo, hi = xs[j], xs[j + 1]
        else:
            length = float(gen.uniform(20.0, 80.0))
            lo = float(gen.uniform(a0, max(a1 - length, a0)))
            hi = lo + length
        if any(lo < b + 5.0 and hi > a - 5.0 for a, b in hidden[i]):
            continue
        hidden[i].append((lo, hi))
        gone += shapely.ops.substring(drawn[i], lo, hi).intersection(extent).length
    return [sorted(h) for h in hidden]


def grid_pattern(extent_m: float, *, seed: int = 0, erase: float = 0.0,
                 spacing_m: float | None = None, width_m: float | None = None,
                 angle_deg: float | None = None,
                 origin: tuple[float, float] = (0.0, 0.0)) -> GridPattern:
    """The grid test pattern (report Appendix 2, Fig. 2; erased: Fig. 4).

    Parameters
    ----------
    extent_m : float
        Side of the square scene, metres.
    seed : int
        Draws what is not given, and the erased pieces.
    erase : float
        Fraction of the grid length (inside the extent) to erase, 0..0.6.
    spacing_m : float, optional
        Block spacing of the first family (default 150–250 m; the second
        family is within ±15 % of it).
    width_m : float, optional
        Road width (default 6–10 m).
    angle_deg : float, optional
        Direction of the first family (default within ±12° of east).
    origin : (float, float)
        Lower-left corner of the scene.

    Returns
    -------
    GridPattern

    Raises
    ------
    InvalidParameterError
        `erase` outside 0..0.6, or a non-positive extent, spacing or width.
    """
    if not 0.0 <= erase <= 0.6:
        raise InvalidParameterError(f"erase must be in 0..0.6, got {erase}")
    if not extent_m > 0 or (spacing_m is not None and not spacing_m > 0) or (
            width_m is not None and not width_m > 0):
        raise InvalidParameterError("extent, spacing and width must be positive")
    gen = rng(seed, "grid")
    e = float(extent_m)
    s1 = float(spacing_m) if spacing_m is not None else float(gen.uniform(150.0, 250.0))
    s2 = s1 * float(gen.uniform(0.85, 1.15))
    width = float(width_m) if width_m is not None else float(gen.uniform(6.0, 10.0))
    angle = math.radians(float(angle_deg) if angle_deg is not None else float(gen.uniform(-12, 12)))
    centre = np.array([e / 2, e / 2]) + gen.uniform(-0.5, 0.5, 2) * min(s1, s2)
    fam_a = _family(centre, angle, s1, 0.0, e)
    fam_b = _family(centre, angle + math.pi / 2, s2, 0.0, e)
    drawn = fam_a + fam_b
    crossings = [sorted(float(line.project(line.intersection(o))) for o in (fam_b if i < len(fam_a)
                                                                           else fam_a)
                        if line.intersects(o)) for i, line in enumerate(drawn)]
    hidden = _erase(rng(seed, "grid", "erase"), drawn, crossings, e, erase) if erase > 0 else [
        [] for _ in drawn]
    return _pattern(drawn, hidden, e, (s1, s2), width, math.degrees(angle), origin)


def _pattern(drawn: list[LineString], hidden: list[list[tuple[float, float]]], e: float,
             spacing: tuple[float, float], width: float, angle: float,
             origin: tuple[float, float]) -> GridPattern:
    extent = shapely.box(0.0, 0.0, e, e)
    visible: list[LineString] = []
    erased: list[LineString] = []
    for line, gaps in zip(drawn, hidden, strict=True):
        cuts = [0.0] + [v for g in gaps for v in g] + [line.length]
        for k in range(0, len(cuts), 2):
            if cuts[k + 1] > cuts[k]:
                visible.append(shapely.ops.substring(line, cuts[k], cuts[k + 1]))
        erased.extend(shapely.ops.substring(line, a, b) for a, b in gaps)

    def clip(lines: list[LineString]) -> tuple[LineString, ...]:
        return tuple(_move(p, origin) for _, p in clip_lines(lines, extent))

    return GridPattern(lines=clip(drawn), visible=clip(visible), erased=clip(erased),
                       drawn=tuple(_move(g, origin) for g in drawn),
                       hidden=tuple(tuple(h) for h in hidden), spacing_m=spacing, width_m=width,
                       angle_deg=angle)


def _move(line: LineString, origin: tuple[float, float]) -> LineString:
    if origin == (0.0, 0.0):
        return line
    return shapely.transform(line, lambda c: c + np.asarray(origin))


def grid_layout(*, seed: int, extent_m: float, erase: float = 0.0) -> Layout:
    """The grid scene's layout: the grid's roads on a plain background.

    Parameters
    ----------
    seed : int
    extent_m : float
    erase : float
        Fraction of the grid length left out of the image.

    Returns
    -------
    Layout
        ``roads`` hold the complete lines (with their ``hidden`` intervals),
        ``erased`` the pieces left out.
    """
    g = grid_pattern(extent_m, seed=seed, erase=erase)
    gen = rng(seed, "grid", "style")
    surface, material = ("dark", "asphalt") if gen.random() < 0.6 else ("light", "concrete")
    roads = tuple(Road(i, line, "grid", g.width_m, surface, material, hidden=h)
                  for i, (line, h) in enumerate(zip(g.drawn, g.hidden, strict=True)))
    e = float(extent_m)
    ground = Field(shapely.box(-_MARGIN, -_MARGIN, e + _MARGIN, e + _MARGIN), "plain", 1.0, 0.0,
                   0.0, 0.0)
    return Layout(kind="grid", seed=seed, bounds=(0.0, 0.0, e, e), roads=roads,
                  fields=(ground,), erased=g.erased, relief_m=4.0)
