"""The evaluation of a derived road network against a reference, as one report.

:func:`evaluate` takes two line sets in one metric CRS and runs every
measure of :mod:`delineate.core.evaluation` on them after cutting the don't-evaluate
regions out of both (SRI report, Appendix 1 §6): the buffer method's
completeness, correctness and quality, the centreline offsets of the matched
length, APLS, the junction matching and the topology counts.
:func:`evaluate_files` reads the two files (any CRS), puts both in the local
metric CRS of the reference and calls it. The :class:`EvaluationReport`
serialises with :meth:`~EvaluationReport.to_dict` into plain JSON (no NaN;
None where a ratio is undefined, with a note saying why).

References
----------
.. [1] SRI International, road-extraction report, Appendix 1 §6–6.1.
.. [2] C. Wiedemann, C. Heipke, H. Mayer, O. Jamet, "Empirical evaluation of
   automatically extracted road axes", 1998.
.. [3] A. Van Etten, D. Lindenbaum, T. M. Bacastow, "SpaceNet: A Remote
   Sensing Dataset and Challenge Series", arXiv:1807.01232, 2018.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import shapely
from pyproj import CRS
from shapely.geometry.base import BaseGeometry

from delineate.core import __version__
from delineate.core.errors import EmptyInputError
from delineate.core.evaluation.apls import APLSParams, APLSResult, apls_from_graphs
from delineate.core.evaluation.buffer import BufferMatch, BufferMetrics, buffer_match, check_tolerance
from delineate.core.evaluation.lines import as_lines, as_polygons, remove_regions, total_length
from delineate.core.evaluation.offset import OffsetStats, centerline_offset
from delineate.core.evaluation.topology import (
    JunctionMatch,
    TopologyCounts,
    contract_degree_two,
    junction_points,
    match_junctions,
    topology_counts,
)
from delineate.core.linework import build_line_graph
from delineate.core.vector import local_metric_crs, read_lines, read_polygons, reproject

__all__ = ["EvaluationInputs", "EvaluationReport", "crs_label", "evaluate", "evaluate_files"]


def crs_label(crs: CRS | None) -> str | None:
    """``"EPSG:32611"``-style name of a CRS (its name when it has no authority code)."""
    if crs is None:
        return None
    auth = crs.to_authority()
    return f"{auth[0]}:{auth[1]}" if auth else crs.name


def _clean(value: Any) -> Any:
    """Plain JSON: numpy scalars unwrapped, non-finite floats as None."""
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass(frozen=True)
class EvaluationInputs:
    """What was compared, and how.

    Attributes
    ----------
    tolerance_m : float
        Buffer half-width and junction matching distance.
    metric_crs : pyproj.CRS or None
        The CRS the lengths were measured in.
    derived, reference, dont_evaluate : str or None
        Source paths (None for in-memory geometry).
    derived_crs, reference_crs : str or None
        The files' own CRSs.
    derived_lines, reference_lines : int
        LineStrings compared, after the don't-evaluate regions were cut out.
    dont_evaluate_area_m2 : float
        Area of the don't-evaluate regions (overlaps counted once).
    """

    tolerance_m: float
    metric_crs: CRS | None = None
    derived: str | None = None
    reference: str | None = None
    dont_evaluate: str | None = None
    derived_crs: str | None = None
    reference_crs: str | None = None
    derived_lines: int = 0
    reference_lines: int = 0
    dont_evaluate_area_m2: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The report's ``inputs`` block."""
        return {"derived": self.derived, "reference": self.reference,
                "derived_crs": self.derived_crs, "reference_crs": self.reference_crs,
                "metric_crs": crs_label(self.metric_crs), "tolerance_m": self.tolerance_m,
                "derived_lines": self.derived_lines, "reference_lines": self.reference_lines,
                "dont_evaluate": self.dont_evaluate,
                "dont_evaluate_area_m2": self.dont_evaluate_area_m2}


@dataclass(frozen=True)
class EvaluationReport:
    """Every measure of one evaluation.

    Attributes
    ----------
    inputs : EvaluationInputs
    buffer : BufferMetrics
        Lengths, completeness, correctness, quality.
    removed_reference_m, removed_derived_m : float
        Length cut out by the don't-evaluate regions.
    centerline_offset : OffsetStats
    apls : APLSResult or None
        None when APLS was not asked for.
    junctions : JunctionMatch
    topology_reference, topology_derived : TopologyCounts
    timings_s : mapping of str to float
        Wall time of each part, in seconds.
    notes : tuple of str
        Why something is undefined, what was subsampled.
    match : BufferMatch or None
        The matched intervals, for :meth:`BufferMatch.pieces` (not serialised).
    """

    inputs: EvaluationInputs
    buffer: BufferMetrics
    removed_reference_m: float
    removed_derived_m: float
    centerline_offset: OffsetStats
    apls: APLSResult | None
    junctions: JunctionMatch
    topology_reference: TopologyCounts
    topology_derived: TopologyCounts
    timings_s: Mapping[str, float]
    notes: tuple[str, ...] = ()
    match: BufferMatch | None = field(default=None, repr=False, compare=False)

    @property
    def completeness(self) -> float | None:
        """``tp_reference / |R|`` (None when undefined)."""
        return self.buffer.completeness

    @property
    def correctness(self) -> float | None:
        """``tp_derived / |D|`` (None when undefined)."""
        return self.buffer.correctness

    @property
    def quality(self) -> float | None:
        """``tp_derived / (|D| + fn)`` (None when undefined)."""
        return self.buffer.quality

    def to_dict(self) -> dict[str, Any]:
        """The report as plain JSON types (no NaN; None where undefined)."""
        lengths: dict[str, Any] = dict(self.buffer.lengths_dict())
        lengths["removed_by_dont_evaluate"] = {"reference": self.removed_reference_m,
                                               "derived": self.removed_derived_m}
        return _clean({
            "delineate": {"version": __version__, "report": "evaluation"},
            "inputs": self.inputs.to_dict(),
            "lengths_m": lengths,
            "completeness": self.completeness,
            "correctness": self.correctness,
            "quality": self.quality,
            "apls": self.apls.to_dict() if self.apls is not None else None,
            "junctions": self.junctions.to_dict(),
            "centerline_offset_m": self.centerline_offset.to_dict(),
            "topology": {"reference": self.topology_reference.to_dict(),
                         "derived": self.topology_derived.to_dict()},
            "timings_s": dict(self.timings_s),
            "notes": list(self.notes),
        })

    def summary(self) -> str:
        """One line: the four headline numbers."""
        def fmt(x: float | None) -> str:
            return "n/a" if x is None else f"{x:.3f}"
        value = self.apls.apls if self.apls is not None else None
        return (f"completeness {fmt(self.completeness)}, correctness {fmt(self.correctness)}, "
                f"quality {fmt(self.quality)}, APLS {fmt(value)} "
                f"(tolerance {self.inputs.tolerance_m:g} m)")


class _Clock:
    def __init__(self) -> None:
        self.times: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.times[name] = round(now - self._t, 6)
        self._t = now


def _graph_parts(derived: np.ndarray, reference: np.ndarray, *, tolerance_m: float,
                 graph_snap_m: float, params: APLSParams | None, clock: _Clock,
                 ) -> tuple[APLSResult | None, JunctionMatch, TopologyCounts, TopologyCounts]:
    g_der = contract_degree_two(build_line_graph(list(derived), snap_tolerance=graph_snap_m))
    g_ref = contract_degree_two(build_line_graph(list(reference), snap_tolerance=graph_snap_m))
    clock.lap("graphs")
    result = apls_from_graphs(g_der, g_ref, params=params) if params is not None else None
    clock.lap("apls")
    junctions = match_junctions(junction_points(g_der), junction_points(g_ref),
                                tolerance_m=tolerance_m)
    clock.lap("junctions")
    counts = topology_counts(g_ref), topology_counts(g_der)
    clock.lap("topology")
    return result, junctions, counts[0], counts[1]


def _cut_regions(derived: np.ndarray, reference: np.ndarray, regions: np.ndarray,
                 ) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Both line sets without the regions, and the lengths removed (reference, derived)."""
    der, ref = remove_regions(derived, regions), remove_regions(reference, regions)
    removed = (max(total_length(reference) - total_length(ref), 0.0),
               max(total_length(derived) - total_length(der), 0.0))
    return der, ref, removed


def evaluate(derived_lines: Iterable[BaseGeometry], reference_lines: Iterable[BaseGeometry], *,
             tolerance_m: float = 8.0, dont_evaluate: Any = None, apls_snap_m: float = 4.0,
             apls_params: APLSParams | None = None, with_apls: bool = True,
             offset_spacing_m: float = 1.0, metric_crs: CRS | None = None) -> EvaluationReport:
    """Evaluate derived road centrelines against reference ones.

    Parameters
    ----------
    derived_lines, reference_lines : iterable of shapely geometry
        LineStrings or MultiLineStrings, both in one metric CRS (metres);
        z is ignored. The inputs are not modified.
    tolerance_m : float
        Buffer half-width of the buffer method and largest distance of a
        junction match (default 8 m: two pixels at the 4 m LD resolution).
    dont_evaluate : shapely geometry or iterable of them, optional
        Polygons cut out of both networks before anything is measured.
    apls_snap_m : float
        APLS ``max_snap_dist`` in metres (default 4 m, as SpaceNet 3).
    apls_params : APLSParams, optional
        The other APLS parameters (`apls_snap_m` overrides its snap
        distance); their ``graph_snap_m`` also builds the junction and
        topology graphs.
    with_apls : bool
        Compute APLS (the slowest part on large networks).
    offset_spacing_m : float
        Sampling step of the centreline offsets.
    metric_crs : pyproj.CRS, optional
        The CRS of the coordinates, recorded in the report.

    Returns
    -------
    EvaluationReport

    Raises
    ------
    InvalidParameterError
        A tolerance, snap distance or spacing that is not positive.

    References
    ----------
    .. [1] SRI report, Appendix 1 §6.1; Wiedemann et al. 1998; Van Etten
       et al. 2018 (see the module text).
    """
    tol = check_tolerance(tolerance_m)
    params = replace(apls_params or APLSParams(),
                     max_snap_dist_m=check_tolerance(apls_snap_m, "apls_snap_m"))
    clock = _Clock()
    regions = as_polygons(dont_evaluate)
    der, ref, removed = _cut_regions(as_lines(derived_lines), as_lines(reference_lines), regions)
    clock.lap("dont_evaluate")
    match = buffer_match(der, ref, tolerance_m=tol)
    clock.lap("buffer")
    offsets = centerline_offset(match.derived, match.reference.lines, spacing_m=offset_spacing_m,
                                max_distance_m=tol * (1 + 1e-9) + 1e-9)
    clock.lap("centerline_offset")
    result, junctions, topo_ref, topo_der = _graph_parts(
        der, ref, tolerance_m=tol, graph_snap_m=params.graph_snap_m,
        params=params if with_apls else None, clock=clock)
    metrics = match.metrics
    notes = list(metrics.notes()) + list(result.notes if result is not None else ())
    if regions.size:
        notes.append(f"don't-evaluate regions removed {removed[0]:.1f} m of the reference and "
                     f"{removed[1]:.1f} m of the derived lines")
    timings = dict(clock.times)
    timings["total"] = round(sum(clock.times.values()), 6)
    area = float(shapely.union_all(regions).area) if regions.size else 0.0
    inputs = EvaluationInputs(tolerance_m=tol, metric_crs=metric_crs, derived_lines=len(der),
                              reference_lines=len(ref), dont_evaluate_area_m2=area)
    return EvaluationReport(inputs=inputs, buffer=metrics, removed_reference_m=removed[0],
                            removed_derived_m=removed[1], centerline_offset=offsets,
                            apls=result, junctions=junctions, topology_reference=topo_ref,
                            topology_derived=topo_der, timings_s=timings, notes=tuple(notes),
                            match=match)


def evaluate_files(derived_path: str | os.PathLike[str], reference_path: str | os.PathLike[str], *,
                   tolerance_m: float = 8.0, dont_evaluate: str | os.PathLike[str] | None = None,
                   apls_snap_m: float = 4.0, apls_params: APLSParams | None = None,
                   with_apls: bool = True) -> EvaluationReport:
    """Read two line files, put them in one metric CRS and :func:`evaluate` them.

    Parameters
    ----------
    derived_path, reference_path : path-like
        Line files in any CRS (GeoJSON RFC 7946 or with a legacy ``crs``
        member, GeoPackage, Shapefile: whatever :func:`delineate.core.vector.read_lines`
        reads). Both are reprojected into the local metric (UTM) CRS of the
        reference (:func:`delineate.core.vector.local_metric_crs`).
    tolerance_m, apls_snap_m, apls_params, with_apls
        As for :func:`evaluate`.
    dont_evaluate : path-like, optional
        A polygon file of regions left out of the evaluation.

    Returns
    -------
    EvaluationReport
        With the paths and CRSs in ``inputs`` and the read time in ``timings_s``.

    Raises
    ------
    VectorIOError
        A missing or unreadable file.
    EmptyInputError
        A line file without lines, or a don't-evaluate file without polygons.
    CRSError
        An unknown CRS, or GeoJSON coordinates that are not lon/lat.
    InvalidParameterError
        A tolerance that is not positive.
    """
    check_tolerance(tolerance_m)
    t0 = time.perf_counter()
    ref_fc, der_fc = read_lines(reference_path), read_lines(derived_path)
    metric = local_metric_crs(ref_fc.geometries, ref_fc.crs)
    ref = reproject(ref_fc.geometries, ref_fc.crs, metric)
    der = reproject(der_fc.geometries, der_fc.crs, metric)
    regions = None
    if dont_evaluate is not None:
        poly_fc = read_polygons(dont_evaluate)
        if not poly_fc.features:
            raise EmptyInputError(f"{os.fspath(dont_evaluate)}: no polygon features")
        regions = reproject(poly_fc.geometries, poly_fc.crs, metric)
    read_s = round(time.perf_counter() - t0, 6)
    report = evaluate(der, ref, tolerance_m=tolerance_m, dont_evaluate=regions,
                      apls_snap_m=apls_snap_m, apls_params=apls_params, with_apls=with_apls,
                      metric_crs=metric)
    inputs = replace(report.inputs, derived=os.fspath(derived_path),
                     reference=os.fspath(reference_path),
                     dont_evaluate=os.fspath(dont_evaluate) if dont_evaluate is not None else None,
                     derived_crs=crs_label(der_fc.crs), reference_crs=crs_label(ref_fc.crs))
    timings = {"read": read_s, **report.timings_s}
    timings["total"] = round(timings["total"] + read_s, 6)
    return replace(report, inputs=inputs, timings_s=timings)
