"""Benchmark: reading a huge orthophoto at the LD resolution never reads it whole.

Writes a 20,000² uint8 GeoTIFF at 0.5 m (once, cached under out/bench/), with
and without internal overviews, then reads it at 4 m in fresh processes and
prints JSON: median wall time of 3 runs and the peak RSS of each reader
process, against the 400 MB that the full-resolution pixels would take.

    .venv/bin/python bench/raster.py [--size 20000] [--runs 3]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from affine import Affine
from pyproj import CRS
from rasterio.windows import Window

from delineate.core.raster import Grid, RasterWriter, inspect_raster

CACHE = Path(__file__).resolve().parents[1] / "out" / "bench"


def make_image(path: Path, size: int, *, overviews: bool) -> None:
    if path.exists():
        return
    grid = Grid(CRS.from_epsg(32618), Affine(0.5, 0, 420000, 0, -0.5, 4510000), size, size)
    cols = np.arange(size)
    with RasterWriter(path, grid, count=1, dtype="uint8", overviews=overviews) as w:
        for row in range(0, size, 1000):
            h = min(1000, size - row)
            r = np.arange(row, row + h)[:, None]
            block = (128 + 60 * np.sin(cols[None, :] / 37.0) * np.cos(r / 53.0)).astype(np.uint8)
            w.write(block, Window(0, row, size, h))


READER = """
import json, resource, sys, time
from delineate.core.raster import read_raster
t = time.perf_counter()
r = read_raster(sys.argv[1], resolution=float(sys.argv[2]))
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "shape": list(r.shape), "overview_level": r.overview_level,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(path: Path, resolution: float, runs: int) -> dict[str, object]:
    results = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", READER, str(path), str(resolution)],
                             capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout))
    return {
        "median_seconds": statistics.median(r["seconds"] for r in results),
        "peak_rss_mb_max": max(r["peak_rss_mb"] for r in results),
        "shape": results[0]["shape"],
        "overview_level": results[0]["overview_level"],
    }


def baseline_rss_mb() -> float:
    code = ("import resource, delineate.core.raster; "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--size", type=int, default=20000)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--resolution", type=float, default=4.0)
    args = parser.parse_args()
    CACHE.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    report: dict[str, object] = {"size_px": args.size, "source_resolution_m": 0.5,
                                 "target_resolution_m": args.resolution,
                                 "full_image_mb": args.size * args.size / 2**20,
                                 "import_only_rss_mb": baseline_rss_mb()}
    for overviews in (True, False):
        path = CACHE / f"ortho_{args.size}_{'ovr' if overviews else 'plain'}.tif"
        make_image(path, args.size, overviews=overviews)
        info = inspect_raster(path)
        key = "with_overviews" if overviews else "without_overviews"
        report[key] = {"overviews": list(info.overviews), **measure(path, args.resolution, args.runs)}
    report["bench_seconds"] = time.perf_counter() - t
    report["bench_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
