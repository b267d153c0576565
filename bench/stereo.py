"""Benchmark of core.stereo on the four Middlebury pairs, against OpenCV SIFT and StereoGBM.

For each pair (Tsukuba, Venus, Teddy, Cones; ground-truth disparity, a
left pixel (x, y) matching right (x − d, y)):

* ours — run_stereo with --matches N (default 800) and the scene sketch off
  (the paper skips it for scenes that are not natural outdoor scenes,
  Appendix 3 §4.4; these are indoor): certified matches, gross errors
  (more than 2 px from the ground truth, over the matches whose left pixel
  has one), wall-clock and CPU time (medians of --repeat runs);
* ours_semantic — the same with the built-in scene sketch on (the default);
* ours_n300 — the paper's N = 300 (the default), without the scene sketch:
  matches, gross errors (the dense map is not kept; its model still runs
  for the consensus filter);
* SIFT — OpenCV SIFT, Lowe ratio 0.8, mutual best match, LMedS fundamental
  matrix filter: matches, gross errors, time;
* dense — our disparity map and OpenCV StereoSGBM (3-way, 3 × 3 blocks,
  P1 = 8·3·9, P2 = 32·3·9, uniqueness 10, left–right 1 px, speckles 100/2,
  the standard Middlebury disparity ranges, the images padded on the left by
  that range so SGBM answers up to the border): density and bad-2.0 over the
  ground-truth pixels, and both at equal density — the denser map cut down
  to its most confident pixels (ours by the result's confidence, SGBM by its
  left–right disagreement, then local disparity spread).

Prints JSON. Cite: D. Scharstein, R. Szeliski, IJCV 47, 2002 (Tsukuba,
Venus); CVPR 2003 (Teddy, Cones).

    python bench/stereo.py [--matches 800] [--repeat 3] [--data ../shared/data/stereo]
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


def sift_lmeds(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SIFT, ratio 0.8, mutual best match, LMedS inliers."""
    sift = cv2.SIFT_create()
    k1, d1 = sift.detectAndCompute(cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), None)
    k2, d2 = sift.detectAndCompute(cv2.cvtColor(right, cv2.COLOR_BGR2GRAY), None)
    bf = cv2.BFMatcher(cv2.NORM_L2)
    back = {m.queryIdx: m.trainIdx for m in bf.match(d2, d1)}
    good = [m[0] for m in bf.knnMatch(d1, d2, k=2)
            if len(m) == 2 and m[0].distance < 0.8 * m[1].distance
            and back.get(m[0].trainIdx) == m[0].queryIdx]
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


def bench_pair(folder: Path, name: str, n: int, repeat: int) -> dict[str, Any]:
    gt, valid = ground_truth(folder, name)
    left, right = (str(folder / "left.png"), str(folder / "right.png"))
    limg, rimg = cv2.imread(left), cv2.imread(right)
    indoor = StereoParams(n_matches=n, semantic=False)
    ours, t_ours = timed(lambda: run_stereo(left, right, params=indoor), repeat)
    semantic = run_stereo(left, right, params=StereoParams(n_matches=n))
    default_n = run_stereo(left, right, params=StereoParams(semantic=False), dense=False)
    known = np.isfinite(semantic.disparity)
    (p1, p2), t_sift = timed(lambda: sift_lmeds(limg, rimg), repeat)
    return {
        "ours": {**gross_errors(ours.left, ours.right, gt, valid), **t_ours,
                 "stage_s": {k: round(v, 3) for k, v in ours.timings.items()}},
        "ours_semantic": {**gross_errors(semantic.left, semantic.right, gt, valid),
                          "time_s": round(semantic.timings["total"], 3),
                          "dense_density_pct": round(100 * float(known[valid].mean()), 2),
                          "dense_bad2_pct": bad2(semantic.disparity, gt, known & valid)},
        "ours_n300": {**gross_errors(default_n.left, default_n.right, gt, valid),
                      "time_s": round(default_n.timings["total"], 3)},
        "sift_lmeds": {**gross_errors(p1, p2, gt, valid), **t_sift},
        "dense": dense_scores(ours, gt, valid, limg, rimg, PAIRS[name][3]),
    }


def pooled(rows: dict[str, Any], key: str) -> dict[str, Any]:
    ev = sum(r[key]["evaluated"] for r in rows.values())
    gross = sum(r[key]["gross"] for r in rows.values())
    return {"matches": sum(r[key]["matches"] for r in rows.values()), "evaluated": ev, "gross": gross,
            "gross_pct": round(100.0 * gross / max(ev, 1), 3)}


def targets(rows: dict[str, Any], pool: dict[str, Any]) -> dict[str, bool]:
    return {
        "pooled_gross_le_0.5pct": pool["ours"]["gross_pct"] <= 0.5,
        "matches_ge_sift_every_pair": all(r["ours"]["matches"] >= r["sift_lmeds"]["matches"]
                                          for r in rows.values()),
        "time_lt_5s_every_pair": all(r["ours"]["time_s"] < 5.0 for r in rows.values()),
        "cpu_lt_5s_every_pair": all(r["ours"]["cpu_s"] < 5.0 for r in rows.values()),
        "dense_bad2_le_sgbm_at_equal_density": all(
            r["dense"]["equal_density"]["ours_bad2_pct"] <= r["dense"]["equal_density"]["sgbm_bad2_pct"]
            for r in rows.values()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description="Stereo benchmark on Middlebury (JSON on stdout).")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--matches", type=int, default=800)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    if not args.data.is_dir():
        sys.exit(f"no Middlebury data at {args.data}")
    rows = {name: bench_pair(args.data / name, name, args.matches, args.repeat) for name in PAIRS}
    pool = {k: pooled(rows, k) for k in ("ours", "ours_semantic", "ours_n300", "sift_lmeds")}
    out = {
        "benchmark": "delineate.core.stereo on Middlebury (Scharstein & Szeliski 2002, 2003)",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "opencv": cv2.__version__,
                    "load_avg": [round(v, 2) for v in os.getloadavg()]},
        "settings": {"n_matches": args.matches, "repeat": args.repeat, "gross_error_px": 2.0},
        "pairs": rows,
        "pooled": pool,
        "targets": targets(rows, pool),
    }
    print(json.dumps(out, indent=2, allow_nan=False, default=str))


if __name__ == "__main__":
    main()
