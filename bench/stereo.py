"""Benchmark of core.stereo on the four Middlebury pairs, against OpenCV SIFT and StereoSGBM.

For each pair (Tsukuba, Venus, Teddy, Cones; ground-truth disparity, a
left pixel (x, y) matching right (x − d, y)):

* default — ``run_stereo(left, right)`` as a user runs it (N = "auto", the
  scene sketch on, the dense map): N sought, certified matches, gross
  errors (more than 2 px from the ground truth, over the matches whose left
  pixel has one), wall-clock and CPU time (medians of --repeat runs), the
  seconds per stage;
* indoor — the same without the scene sketch (the paper skips it for
  scenes that are not natural outdoor scenes, Appendix 3 §4.4; these are
  indoor);
* n300, n800, … — a fixed N (``--fixed``, the paper's nominal 300 first),
  otherwise the defaults;
* sift_lmeds — OpenCV SIFT, Lowe ratio 0.8, mutual best match, LMedS
  fundamental-matrix inliers; sift_ratio_lmeds — the same without the
  mutual check (SIFT + ratio test + LMedS as issue 29 counted it): matches,
  gross errors, time;
* dense — the indoor run's disparity map (the scene sketch, not made for
  indoor scenes, leaves holes where it sees sky or water) and OpenCV
  StereoSGBM (3-way, 3 × 3 blocks, P1 = 8·3·9, P2 = 32·3·9, uniqueness 10,
  left–right 1 px, speckles 100/2, the standard Middlebury disparity
  ranges, the images padded on the left by that range so SGBM answers up
  to the border): density and bad-2.0 over the ground-truth pixels, and
  both at equal density — the denser map cut down to its most confident
  pixels (ours by the result's confidence, SGBM by its left–right
  disagreement, then local disparity spread).

Prints JSON, with the process's nice level (the machines are shared; run it
under ``nice`` and the CPU time is the work done). Cite: D. Scharstein,
R. Szeliski, IJCV 47, 2002 (Tsukuba, Venus); CVPR 2003 (Teddy, Cones).

    python bench/stereo.py [--fixed 300,800] [--repeat 3] [--data ../shared/data/stereo]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from delineate.core.stereo import StereoParams, run_stereo

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "stereo"

#: name → (disparity file, scale, invalid border px, standard disparity range)
PAIRS = {
    "tsukuba": ("disp_left.pgm", 16.0, 18, 16),
    "venus": ("disp_left.pgm", 8.0, 0, 32),
    "teddy": ("disp_left.png", 4.0, 0, 64),
    "cones": ("disp_left.png", 4.0, 0, 64),
}


def ground_truth(folder: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(disparity, valid) of a pair's left view."""
    fname, scale, border, _ = PAIRS[name]
    gt = cv2.imread(str(folder / fname), cv2.IMREAD_UNCHANGED).astype(np.float32) / scale
    valid = gt > 0
    if border:
        valid[:border] = valid[-border:] = False
        valid[:, :border] = valid[:, -border:] = False
    return gt, valid


def gross_errors(left: np.ndarray, right: np.ndarray, gt: np.ndarray, valid: np.ndarray) -> dict[str, Any]:
    """Matches, those with ground truth, and those more than 2 px off it."""
    h, w = gt.shape
    x = np.clip(np.rint(left[:, 0]).astype(int), 0, w - 1)
    y = np.clip(np.rint(left[:, 1]).astype(int), 0, h - 1)
    ok = valid[y, x]
    err = np.hypot(left[:, 0] - gt[y, x] - right[:, 0], left[:, 1] - right[:, 1])
    n_gross = int((err[ok] > 2.0).sum())
    return {"matches": len(left), "evaluated": int(ok.sum()), "gross": n_gross,
            "gross_pct": round(100.0 * n_gross / max(int(ok.sum()), 1), 3)}


def sift_lmeds(left: np.ndarray, right: np.ndarray, *, mutual: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """SIFT, ratio 0.8, mutual best match (unless `mutual` is False), LMedS inliers."""
    sift = cv2.SIFT_create()
    k1, d1 = sift.detectAndCompute(cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), None)
    k2, d2 = sift.detectAndCompute(cv2.cvtColor(right, cv2.COLOR_BGR2GRAY), None)
    bf = cv2.BFMatcher(cv2.NORM_L2)
    back = {m.queryIdx: m.trainIdx for m in bf.match(d2, d1)}
    good = [m[0] for m in bf.knnMatch(d1, d2, k=2)
            if len(m) == 2 and m[0].distance < 0.8 * m[1].distance
            and (not mutual or back.get(m[0].trainIdx) == m[0].queryIdx)]
    p1 = np.float64([k1[m.queryIdx].pt for m in good])
    p2 = np.float64([k2[m.trainIdx].pt for m in good])
    _, mask = cv2.findFundamentalMat(p1, p2, cv2.FM_LMEDS)
    keep = mask.ravel().astype(bool)
    return p1[keep], p2[keep]


def sgbm(left: np.ndarray, right: np.ndarray, ndisp: int) -> tuple[np.ndarray, np.ndarray]:
    """StereoSGBM disparity (NaN unknown) and a confidence for ranking its pixels."""
    def run(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        bs = 3
        m = cv2.StereoSGBM_create(minDisparity=0, numDisparities=ndisp, blockSize=bs, P1=8 * 3 * bs * bs,
                                  P2=32 * 3 * bs * bs, disp12MaxDiff=1, uniquenessRatio=10,
                                  speckleWindowSize=100, speckleRange=2, mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)
        pa = cv2.copyMakeBorder(a, 0, 0, ndisp, 0, cv2.BORDER_REPLICATE)
        pb = cv2.copyMakeBorder(b, 0, 0, ndisp, 0, cv2.BORDER_REPLICATE)
        return m.compute(pa, pb).astype(np.float32)[:, ndisp:] / 16.0

    d = run(left, right)
    d_right = run(cv2.flip(right, 1), cv2.flip(left, 1))[:, ::-1]
    h, w = d.shape
    xr = np.clip(np.rint(np.arange(w)[None, :] - d).astype(int), 0, w - 1)
    disagreement = np.abs(d_right[np.arange(h)[:, None], xr] - d)
    known = d >= 0
    d[~known] = np.nan
    filled = np.nan_to_num(d)
    spread = np.sqrt(np.maximum(cv2.blur(filled ** 2, (5, 5)) - cv2.blur(filled, (5, 5)) ** 2, 0))
    conf = np.where(known & (d_right >= 0)[np.arange(h)[:, None], xr], -disagreement - 0.01 * spread, -1e3)
    return d, np.where(known, conf, -np.inf)


def most_confident(disp: np.ndarray, conf: np.ndarray, valid: np.ndarray, density: float) -> np.ndarray:
    """Mask of the `density` share of the ground-truth pixels with the most confident disparities."""
    c = np.where(np.isfinite(disp) & valid, conf, -np.inf)[valid]
    order = np.argsort(-c, kind="stable")[:round(density * valid.sum())]
    keep = np.zeros(valid.sum(), bool)
    keep[order] = True
    keep &= np.isfinite(c)
    out = np.zeros(disp.shape, bool)
    out[valid] = keep
    return out


def bad2(disp: np.ndarray, gt: np.ndarray, mask: np.ndarray) -> float:
    return round(100.0 * float((np.abs(disp - gt) > 2.0)[mask].mean()), 3) if mask.any() else float("nan")


def dense_scores(ours: Any, gt: np.ndarray, valid: np.ndarray, left: np.ndarray, right: np.ndarray,
                 ndisp: int) -> dict[str, Any]:
    d_o = ours.disparity
    c_o = np.where(np.isfinite(d_o), ours.confidence, -np.inf)
    t = time.perf_counter()
    d_s, c_s = sgbm(left, right, ndisp)
    t_s = time.perf_counter() - t
    dens_o = float(np.isfinite(d_o)[valid].mean())
    dens_s = float(np.isfinite(d_s)[valid].mean())
    f = min(dens_o, dens_s)
    return {
        "ours": {"density_pct": round(100 * dens_o, 2), "bad2_pct": bad2(d_o, gt, np.isfinite(d_o) & valid)},
        "sgbm": {"density_pct": round(100 * dens_s, 2), "bad2_pct": bad2(d_s, gt, np.isfinite(d_s) & valid),
                 "time_s": round(t_s, 3)},
        "equal_density": {"density_pct": round(100 * f, 2),
                          "ours_bad2_pct": bad2(d_o, gt, most_confident(d_o, c_o, valid, f)),
                          "sgbm_bad2_pct": bad2(d_s, gt, most_confident(d_s, c_s, valid, f))},
    }


def timed(fn: Any, repeat: int) -> tuple[Any, dict[str, float]]:
    """The last result, and the median wall-clock and CPU seconds of `repeat` calls.

    On a shared machine the wall clock includes the time other processes held
    the cores; the CPU time of this process (all its threads) is the work
    the call does, which an idle core would take about as long to do.
    """
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return out, {"time_s": round(statistics.median(wall), 3), "cpu_s": round(statistics.median(cpu), 3)}


def ours(left: str, right: str, gt: np.ndarray, valid: np.ndarray, params: StereoParams,
         repeat: int) -> tuple[Any, dict[str, Any]]:
    """One configuration of run_stereo: its result and its row."""
    result, t = timed(lambda: run_stereo(left, right, params=params), repeat)
    return result, {"n_sought": result.counts["sought"], **gross_errors(result.left, result.right, gt, valid),
                    **t, "stage_s": {k: round(v, 3) for k, v in result.timings.items()}}


def bench_pair(folder: Path, name: str, fixed: list[int], repeat: int) -> dict[str, Any]:
    gt, valid = ground_truth(folder, name)
    left, right = (str(folder / "left.png"), str(folder / "right.png"))
    limg, rimg = cv2.imread(left), cv2.imread(right)
    rows = {"default": ours(left, right, gt, valid, StereoParams(), repeat)[1]}
    indoor, rows["indoor"] = ours(left, right, gt, valid, StereoParams(semantic=False), repeat)
    for n in fixed:
        rows[f"n{n}"] = ours(left, right, gt, valid, StereoParams(n_matches=n), repeat)[1]
    (p1, p2), t_sift = timed(lambda: sift_lmeds(limg, rimg), repeat)
    (q1, q2), t_ratio = timed(lambda: sift_lmeds(limg, rimg, mutual=False), repeat)
    rows["sift_lmeds"] = {**gross_errors(p1, p2, gt, valid), **t_sift}
    rows["sift_ratio_lmeds"] = {**gross_errors(q1, q2, gt, valid), **t_ratio}
    return {"size_px": [int(gt.shape[1]), int(gt.shape[0])], **rows,
            "dense": dense_scores(indoor, gt, valid, limg, rimg, PAIRS[name][3])}


def methods(row: dict[str, Any]) -> list[str]:
    """The match-producing entries of a pair's row."""
    return [k for k, v in row.items() if isinstance(v, dict) and "matches" in v]


def pooled(rows: dict[str, Any], key: str) -> dict[str, Any]:
    ev = sum(r[key]["evaluated"] for r in rows.values())
    gross = sum(r[key]["gross"] for r in rows.values())
    return {"matches": sum(r[key]["matches"] for r in rows.values()), "evaluated": ev, "gross": gross,
            "gross_pct": round(100.0 * gross / max(ev, 1), 3)}


def targets(rows: dict[str, Any], pool: dict[str, Any]) -> dict[str, bool]:
    """Issue 29's targets for the default run, and the dense map's against SGBM."""
    return {
        "default_pooled_gross_le_0.5pct": pool["default"]["gross_pct"] <= 0.5,
        "default_matches_ge_sift_every_pair": all(
            r["default"]["matches"] >= max(r["sift_lmeds"]["matches"], r["sift_ratio_lmeds"]["matches"])
            for r in rows.values()),
        "default_time_le_5s_every_pair": all(r["default"]["time_s"] <= 5.0 for r in rows.values()),
        "default_cpu_le_5s_every_pair": all(r["default"]["cpu_s"] <= 5.0 for r in rows.values()),
        "dense_bad2_le_sgbm_at_equal_density": all(
            r["dense"]["equal_density"]["ours_bad2_pct"] <= r["dense"]["equal_density"]["sgbm_bad2_pct"]
            for r in rows.values()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description="Stereo benchmark on Middlebury (JSON on stdout).")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--fixed", default="300,800", help="Fixed N to compare (comma-separated).")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    if not args.data.is_dir():
        sys.exit(f"no Middlebury data at {args.data}")
    fixed = [int(v) for v in args.fixed.split(",") if v.strip()]
    rows = {name: bench_pair(args.data / name, name, fixed, args.repeat) for name in PAIRS}
    pool = {k: pooled(rows, k) for k in methods(next(iter(rows.values())))}
    out = {
        "benchmark": "delineate.core.stereo on Middlebury (Scharstein & Szeliski 2002, 2003)",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "opencv": cv2.__version__,
                    "nice": os.nice(0), "load_avg": [round(v, 2) for v in os.getloadavg()]},
        "settings": {"n_matches": "auto", "fixed": fixed, "repeat": args.repeat, "gross_error_px": 2.0},
        "pairs": rows,
        "pooled": pool,
        "targets": targets(rows, pool),
    }
    print(json.dumps(out, indent=2, allow_nan=False, default=str))


if __name__ == "__main__":
    main()
