"""Road attributes from the fitted 3-D ribbon: width, 3-D length, gradients, surface, visibility, flags.

The report lists the attributes the HRA is for — "road width, surface
material type, along- and across-road gradient" [1]_ — and asks that
"questionable decisions" be looked at; every edge gets:

* ``width_m``: median of the widths measured at the samples
  (:mod:`delineate.core.roads.refine3d.edges`); the ribbon's fitted width
  where too few were measured (flag ``width not measured``), phase 1's width
  where no image saw the edge, the LD width when there was no image at all;
  ``width_iqr_m``: the interquartile range of those per-sample widths;
* ``length_3d_m``: length of the 3-D centre line in metres;
* ``grade_mean_pct``, ``grade_max_pct``: along-road gradient, |Δz| over
  :attr:`Refine3DParams.grade_baseline_m` (shorter edges: end to end);
* ``cross_slope_pct``: mean across-road slope of the DEM between the two
  ribbon edges (the report's "surface normal");
* ``surface_brightness`` (0–1 in the best image), ``surface_contrast``
  (road − verges) and ``surface`` — a guess, ``"paved"`` for a dark or a
  smooth light surface (asphalt, concrete), ``"unpaved"`` for a light,
  grainy one (gravel, earth), None when no image saw the road;
* ``visible_fraction``, ``occluded_fraction`` (canopy or buildings),
  ``dem_gap_fraction``;
* ``confidence``: the mean of the incoming confidence and the HRA's own
  (seen share × evidence × width stability); ``dubious`` and ``flags``
  extended with ``occluded``, ``low contrast``, ``unstable width``,
  ``DEM gap`` (the earlier flags are kept).

References
----------
.. [1] SRI road-network report, Appendix 1 §3 and §5.1.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely
from shapely import LineString

from delineate.core.roads.refine3d.imagery import ImageLayer
from delineate.core.roads.refine3d.params import Refine3DParams

__all__ = ["edge_attributes", "grades", "ribbon_polygon", "surface_stats"]

#: Interior grain (brightness σ across the road, stretched units) above which a light surface is unpaved.
UNPAVED_GRAIN = 0.05


def grades(s_m: np.ndarray, z: np.ndarray, baseline_m: float) -> tuple[float, float]:
    """Mean and largest along-road gradient in per cent over a baseline.

    Parameters
    ----------
    s_m : (n,) ndarray
        Arc length, increasing.
    z : (n,) ndarray
        Metres.
    baseline_m : float

    Returns
    -------
    mean_pct, max_pct : float
    """
    length = float(s_m[-1] - s_m[0]) if len(s_m) > 1 else 0.0
    if length <= 0:
        return 0.0, 0.0
    if length <= baseline_m:
        g = abs(float(z[-1] - z[0])) / length * 100.0
        return g, g
    half = baseline_m / 2
    centre = np.clip(s_m, s_m[0] + half, s_m[-1] - half)
    dz = np.interp(centre + half, s_m, z) - np.interp(centre - half, s_m, z)
    slope = np.abs(dz) / baseline_m * 100.0
    return float(slope.mean()), float(slope.max())


def ribbon_polygon(xy: np.ndarray, normal: np.ndarray, width_m: np.ndarray, unit_m: float,
                   z: np.ndarray | None = None) -> shapely.Polygon:
    """The ribbon's outline: left edge forward, right edge back (made valid when it folds).

    Parameters
    ----------
    xy : (n, 2) ndarray
        Fitted centre line, CRS units.
    normal : (n, 2) ndarray
        Unit left normals.
    width_m : (n,) ndarray
    unit_m : float
        Metres per CRS unit.
    z : (n,) ndarray, optional
        Heights given to both edges.

    Returns
    -------
    shapely.Polygon or MultiPolygon
    """
    half = (width_m / 2 / unit_m)[:, None]
    left, right = xy + half * normal, xy - half * normal
    ring = np.vstack([left, right[::-1]])
    if z is not None:
        ring = np.column_stack([ring, np.r_[z, z[::-1]]])
    poly = shapely.Polygon(ring)
    if not poly.is_valid:
        poly = shapely.make_valid(poly)
        polys = [g for g in shapely.get_parts(poly) if g.geom_type == "Polygon"]
        poly = shapely.MultiPolygon(polys) if len(polys) > 1 else (polys[0] if polys else shapely.Polygon())
    return poly


def surface_stats(layer: ImageLayer, xy: np.ndarray, normal: np.ndarray, width_m: np.ndarray,
                  seen: np.ndarray, unit_m: float) -> tuple[float | None, float | None, float | None]:
    """Brightness inside the ribbon, its contrast with the verges, and its grain, in one image.

    Returns
    -------
    brightness, contrast, grain : float or None
        None when the image sees none of the samples.
    """
    if not seen.any():
        return None, None, None
    xy, normal, half = xy[seen], normal[seen], width_m[seen] / 2
    inner = np.linspace(-0.6, 0.6, 7)[None, :] * half[:, None]
    outer = np.concatenate([-(half[:, None] + [[2.0, 3.0, 4.0]]), half[:, None] + [[2.0, 3.0, 4.0]]], axis=1)

    def _at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = xy[:, :1] + t / unit_m * normal[:, :1]
        y = xy[:, 1:] + t / unit_m * normal[:, 1:]
        return layer.sample_pan(x, y)

    vin, okin = _at(inner)
    vout, okout = _at(outer)
    if not okin.any():
        return None, None, None
    brightness = float(np.median(vin[okin]))
    verge = float(np.median(vout[okout])) if okout.any() else brightness
    grain = float(np.median(np.std(np.where(okin, vin, np.nan), axis=1, where=okin)))
    return brightness, brightness - verge, grain


def _surface(brightness: float | None, contrast: float | None, grain: float | None) -> str | None:
    if brightness is None or contrast is None or grain is None:
        return None
    return "unpaved" if contrast > 0 and grain > UNPAVED_GRAIN else "paved"


def _flags(old: list[str], *, occluded: float, contrast: float, seen: float, iqr: float, gap: float,
           unmeasured: bool, p: Refine3DParams) -> list[str]:
    new = list(old)
    if unmeasured:
        new.append("width not measured")
    if occluded > p.occluded_flag_fraction:
        new.append("occluded")
    if seen <= 0.0 or contrast < p.min_contrast:
        new.append("low contrast")
    if iqr > p.unstable_width_m:
        new.append("unstable width")
    if gap > 0.0:
        new.append("DEM gap")
    return list(dict.fromkeys(new))


def edge_attributes(old: dict[str, Any], line: LineString, *, unit_m: float, s_m: np.ndarray,
                    z: np.ndarray, width_m: np.ndarray, data: np.ndarray, measured_m: np.ndarray | None,
                    cross_pct: np.ndarray,
                    occluded: np.ndarray, gap: np.ndarray, contrast: float, width0: float | None,
                    surface: tuple[float | None, float | None, float | None],
                    images: list[int], p: Refine3DParams) -> dict[str, Any]:
    """The attributes of one edge (see the module text).

    Parameters
    ----------
    old : dict
        The edge's incoming attributes (``confidence``, ``flags``, ``width_m``).
    line : shapely.LineString
        The final 3-D centre line (x, y in CRS units, z in metres).
    unit_m : float
    s_m, z, width_m, data, cross_pct, occluded, gap : (n,) ndarray
        Per-sample arc length, height, width, fitted or not, across slope (%), occluded, DEM gap.
    measured_m : (n,) ndarray or None
        Per-sample widths measured on the images (NaN: not measured).
    contrast : float
        Summed evidence of the chosen images (phase 1), noise units.
    width0 : float or None
        Phase 1's width (None: no image).
    surface : (brightness, contrast, grain)
    images : list of int
        The chosen images, best first.
    p : Refine3DParams

    Returns
    -------
    dict
    """
    xyz = np.asarray(line.coords)
    seg = np.diff(xyz, axis=0)
    length_3d = float(np.sum(np.sqrt((seg[:, 0] ** 2 + seg[:, 1] ** 2) * unit_m**2 + seg[:, 2] ** 2)))
    width: float | None
    measured = measured_m[np.isfinite(measured_m)] if measured_m is not None else np.zeros(0)
    unmeasured = bool(data.any()) and not len(measured)
    if len(measured):
        width = float(np.median(measured))
        q1, q3 = np.percentile(measured, [25, 75])
        iqr = float(q3 - q1)
    elif data.any():
        width = float(np.median(width_m[data]))
        q1, q3 = np.percentile(width_m[data], [25, 75])
        iqr = float(q3 - q1)
    else:
        width = width0 if width0 is not None else old.get("width_m")
        iqr = 0.0
    g_mean, g_max = grades(s_m, z, p.grade_baseline_m)
    seen, occ, gp = float(data.mean()), float(occluded.mean()), float(gap.mean())
    flags = _flags(list(old.get("flags") or []), occluded=occ, contrast=contrast, seen=seen, iqr=iqr,
                   gap=gp, unmeasured=unmeasured, p=p)
    hra = seen * min(1.0, contrast / (4.0 * p.min_contrast)) * (0.7 if iqr > p.unstable_width_m else 1.0)
    before = old.get("confidence")
    confidence = hra if before is None else 0.5 * (float(before) + hra)
    brightness, surf_contrast, _ = surface
    return {
        "width_m": None if width is None else round(float(width), 2),
        "length_3d_m": round(length_3d, 3),
        "grade_mean_pct": round(g_mean, 2), "grade_max_pct": round(g_max, 2),
        "cross_slope_pct": round(float(np.mean(np.abs(cross_pct))), 2) if len(cross_pct) else 0.0,
        "surface_brightness": None if brightness is None else round(brightness, 3),
        "surface_contrast": None if surf_contrast is None else round(surf_contrast, 3),
        "surface": _surface(*surface),
        "visible_fraction": round(seen, 4), "occluded_fraction": round(occ, 4),
        "dem_gap_fraction": round(gp, 4), "width_iqr_m": round(iqr, 2),
        "hra_contrast": round(float(contrast), 3), "images": list(images),
        "z_min_m": round(float(z.min()), 3), "z_max_m": round(float(z.max()), 3),
        "confidence": round(float(np.clip(confidence, 0.0, 1.0)), 3),
        "dubious": bool(flags), "flags": flags,
    }
