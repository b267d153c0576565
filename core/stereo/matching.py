"""Initial matching: about N pairs in order of increasing ambiguity (Appendix 3 §4.3).

The unambiguous candidates of :func:`delineate.core.stereo.uniqueness.ambiguity` are
visited by increasing A (steps 1–4, 11) and a pair (p, q*) is accepted when

* step 5, the global ambiguity check: no matchable point of the right image
  outside the neighbourhood of q* is closer to p than t2 — the band test of
  §4.2 widened to the whole image;
* steps 6–7, mutual consistency: the best match of q* in its band of the
  left image lies within 1 px of p;
* steps 8–10, distinctness: p's best match in both images, outside the
  neighbourhoods of p and q*, is farther than d(p, q*), and so is q*'s.

"The entire two images" of steps 4–10 are searched over the *matchable
points* — not homogeneous, on the candidate lattice — of both images, the
"set of unique points" the paper's summary of §4.3 speaks of. This keeps the
search at (N × points) rather than (N × pixels), an order of magnitude
less work, and a homogeneous pixel cannot be confused with a textured one
anyway. An accepted match suppresses the candidates within
``min_separation`` px of it, so the N pairs spread over the image instead
of piling up on the single most unique corner.

References
----------
.. [1] SRI report, Appendix 3 §4.3 "Initial matching", steps 1–11.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from delineate.core.stereo.features import FeatureImage, descriptor_at, query_weights
from delineate.core.stereo.uniqueness import BANDS, Ambiguity, grouped_squares, weighted_sq_distances

__all__ = ["InitialMatches", "Targets", "auto_count", "initial_matches", "matchable_targets"]


@dataclass(frozen=True, eq=False)
class Targets:
    """The matchable points of one image, with their descriptors.

    Attributes
    ----------
    xy : (n, 2) ndarray of int
        Positions ``(x, y)``.
    desc_t : (63, n) ndarray of float32
        Descriptors (transposed, contiguous).
    desc2_t : (9, n) ndarray of float32
        Their squares summed over the 7 bands of each lattice sample.
    index : (H, W) ndarray of int
        Target index of each pixel, −1 where none.
    """

    xy: np.ndarray
    desc_t: np.ndarray
    desc2_t: np.ndarray
    index: np.ndarray


@dataclass(frozen=True, eq=False)
class InitialMatches:
    """Accepted pairs and what happened to the candidates examined.

    Attributes
    ----------
    index : (m,) ndarray of int
        Indexes into the :class:`Ambiguity` arrays, in acceptance order.
    examined : int
        Candidates visited before N were accepted (or all ran out).
    rejected : dict of str to int
        Rejections by reason: ``global``, ``mutual``, ``distinct``, ``crowded``.
    """

    index: np.ndarray
    examined: int
    rejected: dict[str, int]


def auto_count(amb: Ambiguity, shape: tuple[int, int], *, per_px: float) -> int:
    """N of ``n_matches="auto"``: one per unambiguous candidate, at most `per_px` per px of the longer side.

    The candidates that passed the uniqueness test (§4.2 steps 8 and 10)
    measure the pair itself: their number grows with the image's area and
    its texture, and falls where the texture is homogeneous or repetitive.
    The cap bounds the time: each match sought compares two descriptors
    with every matchable point of both images (§4.3 steps 5–10), while the
    band search compared each candidate with one band of epipolar lines as
    long as the image's side; at the cap the first costs a small multiple
    of the second, so the time grows with the area times the side rather
    than with the area squared.

    Parameters
    ----------
    amb : Ambiguity
        The uniqueness evaluation of the candidates.
    shape : (int, int)
        ``(H, W)`` of the images.
    per_px : float
        Largest N per pixel of ``max(H, W)``.

    Returns
    -------
    int
        At least 1.
    """
    cap = int(per_px * max(shape))
    return max(1, min(int(amb.unambiguous.sum()), cap))


def matchable_targets(img: FeatureImage, step: int) -> Targets:
    """The matchable points of an image on the lattice of `step` pixels."""
    lattice = np.zeros(img.shape, bool)
    lattice[::step, ::step] = True
    ys, xs = np.nonzero(img.matchable & lattice)
    desc_t = np.ascontiguousarray(descriptor_at(img, ys, xs).T)
    index = np.full(img.shape, -1, np.int64)
    index[ys, xs] = np.arange(len(ys))
    return Targets(np.c_[xs, ys], desc_t, grouped_squares(desc_t, BANDS), index)


def _nearest_outside(P: np.ndarray, Wq: np.ndarray, tg: Targets, centre: np.ndarray, s2: int) -> np.ndarray:
    """Per query, the distance to the closest target outside the s2-disc around `centre`."""
    if len(tg.xy) == 0:
        return np.full(len(P), np.inf, np.float32)
    D = weighted_sq_distances(P, Wq, tg.desc_t, tg.desc2_t, group=BANDS)
    h, w = tg.index.shape
    disc = np.array([(a, b) for a in range(-s2, s2 + 1) for b in range(-s2, s2 + 1)
                     if a * a + b * b < s2 * s2])
    yy = np.clip(centre[:, 1:2] + disc[None, :, 0], 0, h - 1)
    xx = np.clip(centre[:, 0:1] + disc[None, :, 1], 0, w - 1)
    near = tg.index[yy, xx]                                  # (k, |disc|), −1 where no target
    rows = np.broadcast_to(np.arange(len(P))[:, None], near.shape)
    D[rows[near >= 0], near[near >= 0]] = np.inf
    return np.sqrt(D.min(1))


def _batch_tests(left: FeatureImage, right: FeatureImage, amb: Ambiguity, idx: np.ndarray, tl: Targets,
                 tr: Targets, s2: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps 5, 7 and 10 for a batch of candidates: (global ok, mutual ok, distinct ok)."""
    p = np.c_[amb.xs[idx], amb.ys[idx]]
    q = np.c_[amb.qx[idx], amb.qy[idx]]
    P, Wp = descriptor_at(left, p[:, 1], p[:, 0]), query_weights(left, p[:, 1], p[:, 0])
    Q, Wq = descriptor_at(right, q[:, 1], q[:, 0]), query_weights(right, q[:, 1], q[:, 0])
    p_left = _nearest_outside(P, Wp, tl, p, s2)
    p_right = _nearest_outside(P, Wp, tr, q, s2)
    q_left = _nearest_outside(Q, Wq, tl, p, s2)
    q_right = _nearest_outside(Q, Wq, tr, q, s2)
    global_ok = p_right >= amb.t2[idx]                                        # step 5
    mutual_ok = (np.abs(amb.back_x[idx] - p[:, 0]) <= 1) & (np.abs(amb.back_y[idx] - p[:, 1]) <= 1)  # 7
    distinct_ok = ((amb.dstar[idx] < np.minimum(p_left, p_right))             # steps 8–10
                   & (amb.dstar_back[idx] < np.minimum(q_left, q_right)))
    return global_ok, mutual_ok, distinct_ok


def initial_matches(left: FeatureImage, right: FeatureImage, amb: Ambiguity, *, n: int, s2: int, step: int,
                    min_separation: int, batch: int = 128) -> InitialMatches:
    """About `n` certified-unique pairs in order of increasing ambiguity (§4.3).

    Parameters
    ----------
    left, right : FeatureImage
        The pair's features.
    amb : Ambiguity
        The uniqueness evaluation of the candidates.
    n : int
        N, the number of pairs sought.
    s2 : int
        Neighbourhood radius excluded from the global searches.
    step : int
        Lattice step of the matchable points searched.
    min_separation : int
        Chebyshev radius within which an accepted match suppresses others.
    batch : int
        Candidates tested at once.

    Returns
    -------
    InitialMatches

    References
    ----------
    Appendix 3 §4.3 steps 1–11.
    """
    order = np.flatnonzero(amb.unambiguous)
    order = order[np.argsort(amb.score[order], kind="stable")]             # step 1
    tl, tr = matchable_targets(left, step), matchable_targets(right, step)
    taken = np.zeros(left.shape, bool)
    accepted: list[int] = []
    rejected = {"global": 0, "mutual": 0, "distinct": 0, "crowded": 0}
    examined = 0
    for start in range(0, len(order), batch):
        if len(accepted) >= n:                                              # step 3
            break
        idx = order[start:start + batch]
        idx = idx[~taken[amb.ys[idx], amb.xs[idx]]]
        g_ok, m_ok, d_ok = _batch_tests(left, right, amb, idx, tl, tr, s2)
        for k, i in enumerate(idx):
            if len(accepted) >= n:
                break
            examined += 1
            reason = _reason(taken, amb, i, bool(g_ok[k]), bool(m_ok[k]), bool(d_ok[k]))
            if reason:
                rejected[reason] += 1
                continue
            accepted.append(int(i))
            y, x, r = int(amb.ys[i]), int(amb.xs[i]), min_separation
            taken[max(y - r, 0):y + r + 1, max(x - r, 0):x + r + 1] = True
    return InitialMatches(np.asarray(accepted, np.int64), examined, rejected)


def _reason(taken: np.ndarray, amb: Ambiguity, i: int, g_ok: bool, m_ok: bool, d_ok: bool) -> str:
    if taken[amb.ys[i], amb.xs[i]]:
        return "crowded"
    if not g_ok:
        return "global"
    if not m_ok:
        return "mutual"
    if not d_ok:
        return "distinct"
    return ""
