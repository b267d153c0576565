"""Evaluation of extracted road networks against a reference.

- :mod:`~delineate.core.evaluation.buffer` — completeness, correctness and quality by
  the buffer method (Wiedemann et al. 1998; SRI report, Appendix 1 §6.1),
  and the TP / FP / FN pieces;
- :mod:`~delineate.core.evaluation.offset` — RMS, mean and 95th-percentile offset of the
  matched centrelines;
- :mod:`~delineate.core.evaluation.apls` — APLS (SpaceNet 3, Van Etten et al. 2018);
- :mod:`~delineate.core.evaluation.topology` — degree-2 contraction, junction matching
  and topology counts;
- :mod:`~delineate.core.evaluation.report` — :func:`evaluate` / :func:`evaluate_files`
  and the :class:`EvaluationReport`;
- :mod:`~delineate.core.evaluation.overlay` — the picture of TP, FP and FN over the
  orthophoto (imported on demand: it needs OpenCV).
"""

from delineate.core.evaluation.apls import APLSDirection, APLSParams, APLSResult, apls, apls_from_graphs
from delineate.core.evaluation.buffer import (
    BufferMatch,
    BufferMetrics,
    BufferPieces,
    Coverage,
    buffer_match,
    buffer_metrics,
    coverage,
    tp_fp_fn_pieces,
)
from delineate.core.evaluation.offset import OffsetStats, centerline_offset
from delineate.core.evaluation.report import EvaluationInputs, EvaluationReport, evaluate, evaluate_files
from delineate.core.evaluation.topology import (
    JunctionMatch,
    TopologyCounts,
    contract_degree_two,
    junction_points,
    match_junctions,
    topology_counts,
)

__all__ = [
    "APLSDirection",
    "APLSParams",
    "APLSResult",
    "BufferMatch",
    "BufferMetrics",
    "BufferPieces",
    "Coverage",
    "EvaluationInputs",
    "EvaluationReport",
    "JunctionMatch",
    "OffsetStats",
    "TopologyCounts",
    "apls",
    "apls_from_graphs",
    "buffer_match",
    "buffer_metrics",
    "centerline_offset",
    "contract_degree_two",
    "coverage",
    "evaluate",
    "evaluate_files",
    "junction_points",
    "match_junctions",
    "topology_counts",
    "tp_fp_fn_pieces",
]
