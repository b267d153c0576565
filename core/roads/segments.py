"""The hand-off from the semantic filter to the linker: road-segs as a struct of arrays.

:class:`SegmentSet` holds every seg the linker may use, each with its role
(a road-seg, a rejected seg that may continue a road, or one that may only
close a gap) and what the filter measured of it. :func:`segment_set` makes
one from an :class:`~delineate.core.roads.pipeline.LDResult`;
:func:`~delineate.core.roads.linker.link_segments` takes it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from delineate.core.errors import InvalidParameterError

if TYPE_CHECKING:
    from delineate.core.roads.pipeline import LDResult, RoadSeg
    from delineate.core.roads.semantic_filter import SegScores, SemanticFilterParams

__all__ = ["SegRole", "SegmentSet", "StrongSegParams", "is_strong", "segment_set"]


class SegRole(enum.IntEnum):
    """What the linker may do with a seg."""

    #: a road-seg: the linker builds the graph of these
    ROAD = 0
    #: rejected, but may continue a road (a stretch under canopy): a dead end may be extended
    #: along it; it never starts a road (``RESCUABLE`` reasons)
    CANDIDATE = 1
    #: rejected, but may close a gap between two roads' segs and nothing else
    #: (``GAP_FILLING`` reasons)
    FILLER = 2


@dataclass(frozen=True)
class StrongSegParams:
    """When a road-seg's own evidence is strong: the linker spares spurs and small pieces of such segs.

    Attributes
    ----------
    min_snr : float
        Least line SNR (the detector's response over its noise).
    min_contrast_consistency : float
        Least share of the seg along which the contrast keeps its sign and size (0–1).
    min_length_px : float
        Least length in LD pixels.
    max_roughness : float
        Most roughness (relative spread of the contrast along the seg); a dark seg narrower
        than the filter's ``roughness.narrow_px`` may be rougher by its ``roughness.narrow_factor``.
    max_width_m : float
        A seg measured this wide (metres) or wider is not strong (river banks, field margins).
    min_probability : float
        On learned evidence, the least mean road probability along the seg (with
        `min_length_px`; the photometric bounds above do not apply).
    """

    min_snr: float = 3.0
    min_contrast_consistency: float = 0.7
    min_length_px: float = 15.0
    max_roughness: float = 0.10
    max_width_m: float = 16.0
    min_probability: float = 0.8

    def __post_init__(self) -> None:
        if not (self.min_length_px >= 0 and self.max_roughness >= 0 and self.max_width_m > 0):
            raise InvalidParameterError("strong-seg bounds must be >= 0 (max_width_m > 0)")


def is_strong(seg: RoadSeg, p: StrongSegParams, sf: SemanticFilterParams, resolution_m: float) -> bool:
    """Whether `seg` (measured at `resolution_m` metres per pixel) is a clear, consistent, smooth line."""
    sc = seg.scores
    if not math.isnan(sc.probability):
        return sc.probability >= p.min_probability and sc.length_px >= p.min_length_px
    narrow_dark = sc.polarity < 0 and sc.width_m / resolution_m < sf.roughness.narrow_px
    bound = p.max_roughness * (sf.roughness.narrow_factor if narrow_dark else 1.0)
    return (sc.snr >= p.min_snr and sc.contrast_consistency >= p.min_contrast_consistency
            and sc.length_px >= p.min_length_px and not sc.roughness > bound and sc.width_m < p.max_width_m)


@dataclass(frozen=True, eq=False)
class SegmentSet:
    """Segs for the linker, index-aligned arrays; paths in LD pixels (row, col).

    Attributes
    ----------
    rc : tuple of (n, 2) ndarray
        Each seg's path in pixel (row, col) of the LD grid.
    role : (N,) ndarray of int8
        :class:`SegRole` of each seg.
    strong : (N,) ndarray of bool
        Whether its own evidence is strong (:func:`is_strong`); False for rejected segs.
    weight : (N,) ndarray of float or None
        Strength of its evidence: SNR × contrast consistency (at most 1) × length in pixels,
        or on learned evidence mean probability × length in pixels; 0 where unknown.
        None: no weights at all (the linker then keeps duplicates and ranks by length).
    polarity : (N,) ndarray of int8
        +1 light, −1 dark, 0 unknown.
    width_m : (N,) ndarray of float
        Width the filter measured, metres; NaN unknown.
    one_sided : (N,) ndarray of bool
        The filter found it not clearly two-sided (sidedness under ``one_sided.clear_sidedness``).
    """

    rc: tuple[np.ndarray, ...]
    role: np.ndarray
    strong: np.ndarray
    weight: np.ndarray | None
    polarity: np.ndarray
    width_m: np.ndarray
    one_sided: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.rc)
        for name in ("role", "strong", "polarity", "width_m", "one_sided"):
            if len(getattr(self, name)) != n:
                raise InvalidParameterError(f"SegmentSet.{name} has {len(getattr(self, name))} entries "
                                            f"for {n} segs")
        if self.weight is not None and len(self.weight) != n:
            raise InvalidParameterError(f"SegmentSet.weight has {len(self.weight)} entries for {n} segs")

    def __len__(self) -> int:
        return len(self.rc)

    @classmethod
    def of(cls, roads: Sequence[np.ndarray], *, strong: Sequence[bool] | None = None,
           weight: Sequence[float] | None = None, polarity: Sequence[int] | None = None,
           width_m: Sequence[float] | None = None, one_sided: Sequence[bool] | None = None,
           candidates: Sequence[np.ndarray] = (), fillers: Sequence[np.ndarray] = ()) -> SegmentSet:
        """Road-segs (with what is known of them: missing entries unknown) and rejected ones, by role."""
        n, extra = len(roads), len(candidates) + len(fillers)

        def column(values: Sequence[float] | Sequence[bool] | Sequence[int] | None, fill: float,
                   dtype: type) -> np.ndarray:
            out: np.ndarray = np.full(n + extra, fill, dtype)
            if values is not None:
                vals: np.ndarray = np.asarray(list(values)[:n], dtype)
                out[:len(vals)] = vals
            return out

        role = np.r_[np.full(n, SegRole.ROAD), np.full(len(candidates), SegRole.CANDIDATE),
                     np.full(len(fillers), SegRole.FILLER)].astype(np.int8)
        return cls(rc=tuple(np.asarray(r, float) for r in (*roads, *candidates, *fillers)), role=role,
                   strong=column(strong, False, bool),
                   weight=None if weight is None else column(weight, 0.0, float),
                   polarity=column(polarity, 0, np.int8), width_m=column(width_m, np.nan, float),
                   one_sided=column(one_sided, False, bool))

    def where(self, role: SegRole) -> np.ndarray:
        """Indices of the segs of `role`, in order."""
        return np.flatnonzero(self.role == role)


def _weight(sc: SegScores) -> float:
    """Strength of a seg's evidence: SNR × contrast consistency × length, or probability × length."""
    if not math.isnan(sc.probability):
        return sc.probability * sc.length_px
    return sc.snr * min(1.0, sc.contrast_consistency) * sc.length_px


def segment_set(ld: LDResult, *, strong: StrongSegParams, gap_filling: frozenset[str] | set[str],
                extra: Sequence[np.ndarray] = ()) -> SegmentSet:
    """The linker's segs from LD → SF: the road-segs, `extra` road paths, and the usable rejected segs.

    Parameters
    ----------
    ld : LDResult
    strong : StrongSegParams
    gap_filling : set of rejection reasons
        A rejected seg with one of these (and only gap-filling or rescuable ones) is a
        :attr:`SegRole.FILLER`.
    extra : sequence of (n, 2) ndarray
        More road paths, in LD pixels, that the filter did not measure (a second
        resolution's arms): unknown look, weight 0, not strong.
    """
    from delineate.core.roads.semantic_filter import RESCUABLE, Rejection, fills_gaps

    segs, res = ld.segments, ld.params.resolution_m
    sf = ld.params.sf
    sc = [s.scores for s in segs]
    filling = frozenset(Rejection(r) for r in gap_filling)
    rescuable = [s.rc for s in ld.rejected if set(s.reasons) <= RESCUABLE]
    fillers = [s.rc for s in ld.rejected if fills_gaps(s.reasons, filling)]
    return SegmentSet.of(
        [*(s.rc for s in segs), *extra],
        strong=[is_strong(s, strong, sf, res) for s in segs],
        weight=[_weight(c) for c in sc],
        polarity=[c.polarity for c in sc], width_m=[c.width_m for c in sc],
        one_sided=[c.sidedness < sf.one_sided.clear_sidedness for c in sc],
        candidates=rescuable, fillers=fillers)
