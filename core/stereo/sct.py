"""The self-consistency test (SCT) over three or more views of a scene.

Appendix 3 §3 evaluates matching without ground truth: "if we can find a
common point appearing in two or more asserted matches (across three or
more images), then a necessary condition that this set of matches are all
correct is that they all recover the same ground point" (Leclerc, Luong &
Fua's self-consistency). Without calibrated cameras we test it in the
images: every certified match (a, b) of views (i, j) is carried on from b to
view k by the pair (j, k), and straight from a to view k by the pair
(i, k); the two must land on the same point. A point is carried by the
pair's certified match at that pixel when there is one, by its dense
disparity otherwise.

References
----------
.. [1] SRI report, Appendix 3 §3 and §5 (Figure 20).
.. [2] Y. G. Leclerc, Q.-T. Luong, P. Fua, "Self-consistency: a novel
       approach to characterizing the accuracy and reliability of point
       correspondence algorithms", IUW 1998.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from itertools import combinations
from typing import Any

import numpy as np

from delineate.core.errors import InvalidInputError
from delineate.core.stereo.api import StereoResult, run_stereo
from delineate.core.stereo.geometry import Epipolar
from delineate.core.stereo.params import StereoParams

__all__ = ["self_consistency", "transfer"]


def transfer(result: StereoResult, points: np.ndarray) -> np.ndarray:
    """Where points of a result's left image lie in its right image.

    Parameters
    ----------
    result : StereoResult
        A pair's result (with its dense disparity for points off the matches).
    points : (n, 2) ndarray
        ``(x, y)`` in the left image.

    Returns
    -------
    (n, 2) ndarray
        Conjugates; NaN where the pair knows no disparity there.
    """
    pts = np.asarray(points, float).reshape(-1, 2)
    out = np.full(pts.shape, np.nan)
    h, w = result.image.shape
    px = np.rint(pts).astype(int)
    inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    if result.disparity is not None:
        d = np.full(len(pts), np.nan)
        d[inside] = result.disparity[px[inside, 1], px[inside, 0]]
        out[:, 0] = pts[:, 0] - d
        if result.rectified or result.fundamental is None:
            out[:, 1] = np.where(np.isfinite(d), pts[:, 1], np.nan)
        else:
            geom = Epipolar(result.fundamental, (h, w), False)
            out[:, 1] = np.where(np.isfinite(d), geom.row_at(pts[:, 0], pts[:, 1], out[:, 0]), np.nan)
    if result.n_matches:
        lookup = {(int(x), int(y)): i for i, (x, y) in enumerate(np.rint(result.left).astype(int))}
        for n, key in enumerate(map(tuple, px)):
            i = lookup.get((int(key[0]), int(key[1])))
            if i is not None:
                out[n] = result.right[i] + (pts[n] - result.left[i])
    return out


def _summary(errors: np.ndarray) -> dict[str, Any]:
    n = len(errors)
    return {
        "chains": n,
        "within_1px": round(float((errors <= 1.0).mean()), 4) if n else None,
        "within_2px": round(float((errors <= 2.0).mean()), 4) if n else None,
        "median_error_px": round(float(np.median(errors)), 3) if n else None,
    }


def self_consistency(images: Sequence[str | os.PathLike[str]], *, params: StereoParams | None = None,
                     ) -> dict[str, Any]:
    """How often matches chained across pairs of views land on the same point.

    Parameters
    ----------
    images : sequence of path-like
        Three or more views of one scene, in baseline order (each pair (i, j)
        with i < j is matched with view i on the left).
    params : StereoParams, optional
        Matcher parameters for every pair.

    Returns
    -------
    dict
        ``views``; ``pairs``: per pair ``"i-j"`` its matches and density;
        ``triples``: per triple (i, j, k) the chains tested and the share
        landing within 1 and 2 px, and the median discrepancy; and the same
        pooled over all triples at the top level. JSON-ready (None, not NaN).

    Raises
    ------
    InvalidInputError
        Fewer than three views.
    """
    paths = [os.fspath(p) for p in images]
    if len(paths) < 3:
        raise InvalidInputError(f"the self-consistency test needs three or more views, got {len(paths)}")
    results = {(i, j): run_stereo(paths[i], paths[j], params=params)
               for i, j in combinations(range(len(paths)), 2)}
    triples, pooled = [], []
    for i, j, k in combinations(range(len(paths)), 3):
        a, b = results[(i, j)].left, results[(i, j)].right
        chained = transfer(results[(j, k)], b)
        direct = transfer(results[(i, k)], a)
        ok = np.all(np.isfinite(chained), axis=1) & np.all(np.isfinite(direct), axis=1)
        errors = np.hypot(*(chained[ok] - direct[ok]).T) if ok.any() else np.zeros(0)
        pooled.append(errors)
        triples.append({"views": [i, j, k], **_summary(errors)})
    pairs = {f"{i}-{j}": {"matches": r.n_matches,
                          "density": None if r.density is None else round(r.density, 4)}
             for (i, j), r in results.items()}
    return {"views": paths, "pairs": pairs, "triples": triples, **_summary(np.concatenate(pooled))}
