"""Benchmark: learned road detector throughput and memory, tiled, on 2 cores.

Working-resolution pixels per second of ``write_road_probability`` (the whole
job: brightness, reads, inference, blending, the GeoTIFF) on a synthetic
4096² 1 m RGB image and on a real 1500² 1 m Massachusetts tile (validation
data, read-only), with a 16-channel U-Net: the shipped model when it exists,
else ``testing.unet_model`` (random weights, the same layers and cost). Each
run is a fresh process (``--measure``), so its peak RSS is its own; the pool
workers' peak is reported apart. Two layouts: one process with a 2-thread
ONNX Runtime session, and two worker processes of one thread each.

Throughput is reported twice: ``mpx_per_s`` against wall time, and, for the
one-process layout, ``mpx_per_cpu_s`` against the CPU time the run got; on a
machine shared with other jobs the second, times the 2 cores, is what 2
dedicated cores would give (the pool's workers are the forkserver's children,
whose CPU time this process cannot read, so the two-worker layout has none).
The load average at the start of each run is recorded.

Target (issue 26): ≥ 1.5 Mpx/s of working-resolution pixels on 2 cores.

    .venv/bin/python bench/detector.py [--runs 3] [--model PATH.onnx] [-o bench/results/detector.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CACHE = REPO / "out" / "bench" / "detector"
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

LAYOUTS = {"1x2": (1, 2), "2x1": (2, 1)}  # workers × ONNX Runtime threads


def synthetic_image(size: int = 4096) -> Path:
    """A cached 8-bit RGB field at 1 m with a lattice of pale roads."""
    import numpy as np
    from affine import Affine
    from pyproj import CRS

    from delineate.core.raster import Grid, write_raster

    path = CACHE / f"synthetic_{size}.tif"
    if path.exists():
        return path
    CACHE.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(26)
    img = np.clip(90 + 25 * rng.standard_normal((3, size, size)), 0, 255).astype(np.uint8)
    for k in range(100, size, 400):
        img[:, k:k + 7, :] = 200
        img[:, :, k:k + 7] = 200
    grid = Grid(CRS.from_epsg(32619), Affine(1.0, 0, 300000.0, 0, -1.0, 4700000.0), size, size)
    write_raster(path, img, grid, colorinterp=["red", "green", "blue"])
    return path


def real_image() -> Path | None:
    """The largest public Massachusetts tile as a 1 m GeoTIFF (None without ../shared/data)."""
    import realdata

    if not realdata.available():
        return None
    return Path(realdata.massachusetts("10228660_15").image)


def bench_model(path: str | None) -> Path:
    """The model to time: `path`, else the shipped one, else a random-weight 16-channel U-Net."""
    from delineate.core.errors import InvalidInputError
    from delineate.core.roads.detector import default_model_path, testing

    if path:
        return Path(path)
    try:
        return default_model_path()
    except InvalidInputError:
        CACHE.mkdir(parents=True, exist_ok=True)
        out = CACHE / "unet16.onnx"
        if not out.exists():
            testing.unet_model(out, base=16, depth=3)
        return out


def measure(image: str, model: str, workers: int, threads: int) -> dict[str, object]:
    """One run in this process (called through --measure)."""
    from delineate.core.roads.detector import write_road_probability

    load = os.getloadavg()[0]
    cpu0 = os.times()
    with tempfile.TemporaryDirectory(dir=CACHE) as folder:
        t = time.perf_counter()
        report = write_road_probability(image, Path(folder) / "prob.tif", model=model, workers=workers,
                                        threads=threads)
        wall = time.perf_counter() - t
    cpu1 = os.times()
    cpu = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system) + \
        (cpu1.children_user - cpu0.children_user) + (cpu1.children_system - cpu0.children_system)
    pixels = report.working_grid.width * report.working_grid.height
    return {
        "wall_s": wall, "cpu_s": cpu, "pixels": pixels, "mpx_per_s": pixels / wall / 1e6,
        "mpx_per_cpu_s": pixels / cpu / 1e6 if workers == 1 else None, "tiles": report.counts["tiles"],
        "predict_s": report.timings["predict"], "read_s": report.timings["read"],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "workers_peak_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        if workers > 1 else None,
        "load_average_1min": load,
    }


def run(image: Path, model: Path, layout: str, runs: int) -> dict[str, object]:
    workers, threads = LAYOUTS[layout]
    results = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, __file__, "--measure", str(image), str(model), str(workers),
                              str(threads)], capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    med = statistics.median
    per_cpu = med(r["mpx_per_cpu_s"] for r in results) if workers == 1 else None
    return {
        "image": image.name, "layout": layout, "workers": workers, "threads": threads, "runs": runs,
        "pixels": results[0]["pixels"], "tiles": results[0]["tiles"],
        "median_wall_s": med(r["wall_s"] for r in results), "walls_s": [r["wall_s"] for r in results],
        "median_mpx_per_s": med(r["mpx_per_s"] for r in results),
        "median_mpx_per_cpu_s": per_cpu,
        "two_dedicated_cores_mpx_per_s": 2 * per_cpu if per_cpu is not None else None,
        "median_predict_s": med(r["predict_s"] for r in results),
        "peak_rss_mb": max(r["peak_rss_mb"] for r in results),
        "workers_peak_rss_mb": max((r["workers_peak_rss_mb"] or 0) for r in results) or None,
        "load_average_1min": [round(r["load_average_1min"], 2) for r in results],
    }


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--measure":
        print(json.dumps(measure(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]))))
        return
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--model", default=None, help="ONNX model [default: shipped, else a 16-ch U-Net]")
    parser.add_argument("--layouts", nargs="+", default=list(LAYOUTS), choices=list(LAYOUTS))
    parser.add_argument("-o", "--output", default=str(REPO / "bench" / "results" / "detector.json"))
    args = parser.parse_args()
    import onnxruntime

    from delineate.core.roads.detector import DEFAULT_BLEND_PX, DEFAULT_HALO_PX, DEFAULT_TILE_PX, load_model

    model = bench_model(args.model)
    info = load_model(model).info
    images = [synthetic_image()] + [p for p in (real_image(),) if p is not None]
    rows = []
    for image in images:
        for layout in args.layouts:
            rows.append(run(image, model, layout, args.runs))
            print(json.dumps(rows[-1]), file=sys.stderr)  # each result as soon as it is known
    report = {
        "target_mpx_per_s": 1.5,
        "model": {**info.to_dict(), "path": os.path.relpath(model, REPO), "bytes": model.stat().st_size},
        "tiling": {"tile_px": DEFAULT_TILE_PX, "halo_px": DEFAULT_HALO_PX, "blend_px": DEFAULT_BLEND_PX},
        "output_dtype": "uint8",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "onnxruntime": onnxruntime.__version__},
        "results": rows,
    }
    Path(args.output).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
