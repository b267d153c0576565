"""Road scenes for width tests, drawn without core.synth: known widths, chosen edge profiles.

Each road is a centre line with a width; its surface covers the points closer
to the line than half the width. Every pixel's brightness is integrated over
its footprint (4 × 4 sub-samples) from an edge profile of the distance to the
line, so a hard step is anti-aliased the way a sensor sees it; a Gaussian
point-spread function then blurs the whole image, and sensor noise is added.
The profiles (``Look.edge``):

* ``"step"``: the surface ends at half the width;
* ``"ramp"``: brightness falls linearly over ``ramp_m``, centred on the edge
  (the true edge is the half-level point);
* ``"shoulder"``: a band of ``shoulder_m`` beyond the edge at its own
  brightness (gravel or grass verges, a kerb's shadow), then the ground.

The ground has a low-frequency texture and the road surface its own grain;
optional lane markings (a dashed centre line, solid edge lines inside the
surface) or a solid light centre line ``centre_m`` wide (a double yellow
line). A DEM (a tilted plane with hills) and a DSM (the DEM plus tree crowns
that hide some of the roads) go with each image.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import shapely
from affine import Affine
from pyproj import CRS
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely import LineString

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid, write_raster

UTM = CRS.from_epsg(32618)
X0, Y0 = 430000.0, 4520000.0


@dataclass(frozen=True)
class Look:
    """How the roads of a scene look (grey levels are 8-bit DN)."""

    edge: str = "step"
    blur_px: float = 0.0
    ramp_m: float = 0.0
    shoulder_m: float = 0.0
    shoulder_dn: float = 0.0
    road_dn: float = 150.0
    ground_dn: float = 90.0
    noise_dn: float = 3.0
    texture_dn: float = 6.0
    grain_dn: float = 2.0
    markings: bool = False
    centre_m: float = 0.0


@dataclass(frozen=True)
class Scene:
    """A drawn scene: files and the truth (centre lines in UTM 18N metres, widths in metres)."""

    image: Path
    dem: Path
    dsm: Path
    resolution_m: float
    lines: list[LineString]
    widths: list[float]
    canopy: shapely.Geometry = field(default_factory=shapely.Polygon)


def layout(size_m: float, widths: list[float], *, angle_deg: float = 17.0, curve_m: float = 0.0,
           wavelength_m: float = 220.0, seed: int = 0) -> list[LineString]:
    """Roads of a parallel family across a square (local metres, origin at the top-left, y down).

    Spaced evenly across the square at `angle_deg` from the x axis, each bent by a sine of
    amplitude `curve_m` (phase per road), clipped 12 m inside the square.
    """
    rng = np.random.default_rng(seed)
    a = np.deg2rad(angle_deg)
    along, across = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    centre = np.array([size_m / 2, size_m / 2])
    spacing = size_m / (len(widths) + 1)
    box = shapely.box(12, 12, size_m - 12, size_m - 12)
    out = []
    for i, _ in enumerate(widths):
        s = np.arange(-size_m, size_m, 0.5)
        off = (i + 1) * spacing - size_m / 2
        bend = curve_m * np.sin(2 * np.pi * s / wavelength_m + rng.uniform(0, 2 * np.pi))
        pts = centre + s[:, None] * along + (off + bend)[:, None] * across
        line = LineString(pts).intersection(box)
        if line.geom_type != "LineString":
            line = max(shapely.get_parts(line), key=lambda g: g.length)
        out.append(line)
    return out


def _profile(u: np.ndarray, look: Look) -> tuple[np.ndarray, np.ndarray]:
    """Road-surface and shoulder cover at signed distance `u` beyond the edge (m)."""
    if look.edge == "ramp" and look.ramp_m > 0:
        road = np.clip(0.5 - u / look.ramp_m, 0.0, 1.0)
    else:
        road = (u < 0).astype(np.float32)
    shoulder = ((u >= 0) & (u < look.shoulder_m)).astype(np.float32) if look.edge == "shoulder" else 0 * road
    return road, shoulder


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], scale_px: float) -> np.ndarray:
    field_ = ndimage.gaussian_filter(rng.normal(0, 1, shape), scale_px)
    return field_ / max(float(field_.std()), 1e-9)


def render(lines: list[LineString], widths: list[float], *, size_px: int, res: float, look: Look,
           seed: int = 0, canopy: shapely.Geometry | None = None) -> np.ndarray:
    """The image (float DN, rows down) of roads in local metres (x right, y down)."""
    rng = np.random.default_rng(seed)
    img = look.ground_dn + look.texture_dn * _smooth_noise(rng, (size_px, size_px), 12.0 / res)
    rows, cols = np.mgrid[0:size_px, 0:size_px]
    pix = np.column_stack([(cols.ravel() + 0.5) * res, (rows.ravel() + 0.5) * res])
    sub = (np.arange(4) + 0.5) / 4 - 0.5
    sx, sy = (a.ravel() * res for a in np.meshgrid(sub, sub))
    for line, w in zip(lines, widths, strict=True):
        dense = shapely.get_coordinates(shapely.segmentize(line, 0.05))
        reach = w / 2 + max(look.ramp_m, look.shoulder_m) + 2 * res + 1.0
        dist, idx = cKDTree(dense).query(pix, distance_upper_bound=reach)
        near = np.isfinite(dist)
        p, j = pix[near], idx[near]
        v = p - dense[j]
        d = np.hypot(v[:, 0], v[:, 1])
        n = v / np.maximum(d, 1e-9)[:, None]
        # the distance at each sub-sample, linearised about the pixel centre
        u = d[:, None] + sx[None, :] * n[:, :1] + sy[None, :] * n[:, 1:] - w / 2
        road, shoulder = _profile(u, look)
        r, sh = road.mean(axis=1), shoulder.mean(axis=1)
        flat = img.ravel()
        surface = look.road_dn + look.grain_dn * rng.normal(0, 1, len(r))
        # road surface, shoulder band and what lay there before share each pixel by area
        flat[near] = (1 - r - sh) * flat[near] + sh * (look.ground_dn + look.shoulder_dn) + r * surface
        if look.markings:  # solid lines 0.35 m inside the edges, a dashed centre line; 0.15 m wide
            t = np.cumsum(np.r_[0, np.hypot(*np.diff(dense, axis=0).T)])[j]
            dd = u + w / 2
            paint = (np.abs(dd - (w / 2 - 0.35)) < 0.075) | ((dd < 0.075) & (np.mod(t, 12.0) < 4.0)[:, None])
            cover = paint.mean(axis=1)
            flat[near] = flat[near] + cover * (235.0 - flat[near])
        if look.centre_m > 0:
            cover = (np.abs(u + w / 2) < look.centre_m / 2).mean(axis=1)
            flat[near] = flat[near] + cover * (200.0 - flat[near])
        img = flat.reshape(size_px, size_px)
    if canopy is not None and not canopy.is_empty:
        inside = shapely.contains_xy(canopy, pix[:, 0], pix[:, 1]).reshape(size_px, size_px)
        crowns = 55 + 10 * _smooth_noise(rng, (size_px, size_px), 1.5 / res)
        img = np.where(inside, crowns, img)
    if look.blur_px > 0:
        img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), look.blur_px)
    return img + rng.normal(0, look.noise_dn, img.shape)


def draw(outdir: Path, widths: list[float], *, res: float = 1.0, size_m: float = 320.0,
         look: Look | None = None, curve_m: float = 0.0, angle_deg: float = 17.0, seed: int = 0,
         trees: int = 0) -> Scene:
    """Draw a scene of parallel roads of the given widths; write image, DEM (2 m) and DSM."""
    look = look or Look()
    outdir.mkdir(parents=True, exist_ok=True)
    lines = layout(size_m, widths, angle_deg=angle_deg, curve_m=curve_m, seed=seed)
    rng = np.random.default_rng(seed + 1)
    crowns = []
    for _ in range(trees):  # crowns on roads: the DSM hides them
        line = lines[int(rng.integers(len(lines)))]
        c = line.interpolate(float(rng.uniform(0.2, 0.8)), normalized=True)
        crowns.append(c.buffer(float(rng.uniform(6.0, 10.0))))
    canopy = shapely.union_all(crowns) if crowns else shapely.Polygon()
    n = round(size_m / res)
    img = render(lines, widths, size_px=n, res=res, look=look, seed=seed, canopy=canopy)
    grid = Grid(UTM, Affine(res, 0, X0, 0, -res, Y0), n, n)
    image = write_raster(outdir / "image.tif", np.clip(np.round(img), 1, 255).astype(np.uint8), grid,
                         overwrite=True)
    m = round(size_m / 2.0)
    rows, cols = np.mgrid[0:m, 0:m]
    x, y = (cols + 0.5) * 2.0, (rows + 0.5) * 2.0
    dem = 120.0 + 0.02 * x - 0.01 * y + 3.0 * np.sin(x / 70.0) * np.cos(y / 90.0)
    tree = (shapely.contains_xy(canopy, x.ravel(), y.ravel()).reshape(m, m) if crowns
            else np.zeros((m, m), bool))
    dsm = dem + np.where(ndimage.binary_dilation(tree), 14.0, 0.0)
    dgrid = Grid(UTM, Affine(2.0, 0, X0, 0, -2.0, Y0), m, m)
    dem_path = write_raster(outdir / "dem.tif", dem.astype(np.float32), dgrid, overwrite=True)
    dsm_path = write_raster(outdir / "dsm.tif", dsm.astype(np.float32), dgrid, overwrite=True)
    def to_map(p: np.ndarray) -> np.ndarray:
        return np.column_stack([X0 + p[:, 0], Y0 - p[:, 1]])

    world = [shapely.transform(line, to_map) for line in lines]
    canopy_w = shapely.transform(canopy, to_map)
    return Scene(image, dem_path, dsm_path, res, world, list(widths), canopy_w)


def truth_graph(scene: Scene, *, shift_m: float = 1.5, width_m: float | None = None) -> RoadGraph:
    """The roads as a graph, each moved sideways by a wave of `shift_m` that vanishes at its ends."""
    g = RoadGraph(crs=UTM)
    for i, line in enumerate(scene.lines):
        s = np.linspace(0, line.length, max(4, int(line.length / 2)))
        pts = shapely.get_coordinates(shapely.line_interpolate_point(line, s))
        t = np.gradient(pts, axis=0)
        t /= np.maximum(np.linalg.norm(t, axis=1), 1e-9)[:, None]
        off = shift_m * np.sin(np.pi * s / line.length) * np.sin(2 * np.pi * s / 90.0 + i)
        pts = pts + off[:, None] * np.column_stack([-t[:, 1], t[:, 0]])
        a, b = g.add_vertex(tuple(pts[0])), g.add_vertex(tuple(pts[-1]))
        g.add_edge(a, b, LineString(pts), width_m=width_m)
    return g


def width_pairs(graph: RoadGraph, scene: Scene, *, step_m: float = 5.0,
                near_m: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """(measured, true) widths at points every `step_m` along the result's edges within `near_m` of a
    true road (the issue's protocol), leaving out points under the canopy."""
    measured, true = [], []
    for *_, d in graph.edges():
        if d.get("width_m") is None:
            continue
        line = LineString(np.asarray(d["geometry"].coords)[:, :2])
        pts = shapely.line_interpolate_point(line, np.arange(step_m / 2, line.length, step_m))
        dist = np.array([[shapely.distance(p, t) for t in scene.lines] for p in pts]).reshape(len(pts), -1)
        best = dist.argmin(axis=1)
        ok = (dist.min(axis=1) <= near_m) & ~shapely.intersects(pts, scene.canopy.buffer(2.0))
        measured += [d["width_m"]] * int(ok.sum())
        true += [scene.widths[i] for i in best[ok]]
    return np.asarray(measured, float), np.asarray(true, float)


def scores(measured: np.ndarray, true: np.ndarray) -> dict[str, float | None]:
    """Bias (mean signed error), MAE, median error, Pearson correlation (None: a constant), count."""
    err = measured - true
    r = (float(np.corrcoef(measured, true)[0, 1]) if len(err) > 2 and measured.std() > 0 and true.std() > 0
         else None)
    return {"bias_m": float(err.mean()), "mae_m": float(np.abs(err).mean()),
            "median_error_m": float(np.median(err)), "pearson_r": r, "n": len(err)}


#: True widths of the scenes of `CASES`, metres.
WIDTHS = [4.0, 5.5, 7.0, 8.5, 10.5, 12.5, 15.0]

#: (name, resolution m, look); shoulders at least about two blur σ wide (narrower ones merge with the edge)
CASES = [
    ("hard step", 1.0, Look()),
    ("blur 0.5 px", 1.0, Look(blur_px=0.5)),
    ("blur 1.5 px", 1.0, Look(blur_px=1.5)),
    ("ramp 2 m", 1.0, Look(edge="ramp", ramp_m=2.0, blur_px=0.5)),
    ("dark shoulder 2 m", 1.0, Look(edge="shoulder", shoulder_m=2.0, shoulder_dn=35, blur_px=0.4)),
    ("dark shoulder 3 m", 1.0, Look(edge="shoulder", shoulder_m=3.0, shoulder_dn=35, blur_px=0.8)),
    ("dark on light", 1.0, Look(road_dn=60, ground_dn=120, blur_px=0.7)),
    ("dark road, light verge", 1.0, Look(road_dn=60, ground_dn=120, edge="shoulder", shoulder_m=1.5,
                                          shoulder_dn=40, blur_px=0.8)),
    ("contrast 10", 1.0, Look(road_dn=100, ground_dn=90, noise_dn=3, blur_px=0.8)),
    ("contrast 15, dark", 1.0, Look(road_dn=80, ground_dn=95, noise_dn=4, blur_px=1.0)),
    ("lane markings", 1.0, Look(markings=True, blur_px=0.6)),
    ("dark road, centre line", 1.0, Look(road_dn=70, ground_dn=100, centre_m=0.5, blur_px=0.6)),
    ("noise and texture", 1.0, Look(noise_dn=10, texture_dn=12, grain_dn=6, blur_px=0.8)),
    ("hard step", 0.5, Look()),
    ("blur 1.5 px", 0.5, Look(blur_px=1.5)),
    ("ramp 2 m", 0.5, Look(edge="ramp", ramp_m=2.0, blur_px=0.5)),
    ("dark shoulder 1 m", 0.5, Look(edge="shoulder", shoulder_m=1.0, shoulder_dn=20, blur_px=0.7)),
    ("dark road, centre line", 0.5, Look(road_dn=70, ground_dn=100, centre_m=0.5, blur_px=0.6)),
    ("dark on light", 0.5, Look(road_dn=60, ground_dn=120, blur_px=0.7)),
    ("contrast 10", 0.5, Look(road_dn=100, ground_dn=90, noise_dn=3, blur_px=0.8)),
    ("lane markings", 0.5, Look(markings=True, blur_px=0.6)),
]


def case_scene(outdir: Path, name: str, res: float, look: Look) -> Scene:
    """The scene of one of `CASES`: hard steps straight (17° off the pixel axes), the rest bent."""
    curve = 0.0 if "step" in name else 8.0
    return draw(outdir, WIDTHS, res=res, size_m=300, look=look, curve_m=curve, seed=len(name), trees=2)
