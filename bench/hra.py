"""Benchmark of the high-resolution analysis (core.roads.refine3d.refine_3d): time per km of road.

A synthetic grid scene (core.synth, 1 m pixels) with DEM and DSM is refined
from its reference graph perturbed sideways (the ribbon fit has work to do)
with 1, 2, 3, 5 and 8 images of the same area: the orthophoto, then copies
resampled to other pixel sizes, on shifted lattices, in Web Mercator, and
cropped to half the scene, each with fresh sensor noise. Prints JSON: per image
count the median of the runs (seconds, seconds per km, the stages of the
median run, images per edge, width MAE and RMS offset against the reference)
and the growth of the time from one image count to the next.

    python bench/hra.py [--size 1024] [--images 1 2 3 5 8] [--repeat 3] [--seed 7]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from itertools import pairwise
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core" / "roads"))

from refine3d.hra_scenes import offsets, perturbed, reference, resampled_copy

from delineate.core.roads.refine3d import refine_3d
from delineate.core.synth import generate_scene

#: The copies after the orthophoto: (resolution_m, shift_px, crs, keep).
COPIES = [(1.25, 0.0, None, None), (1.0, 0.37, None, None), (1.0, 0.0, "EPSG:3857", None),
          (1.5, 0.21, None, None), (1.0, 0.0, None, "west"), (2.0, 0.0, None, None),
          (1.1, 0.53, None, "east")]


def make_images(scene: Path, n: int) -> list[Path]:
    """The orthophoto and n − 1 copies of it (see the module text)."""
    images = [scene / "image.tif"]
    for i, (res, shift, crs, keep) in enumerate(COPIES[: n - 1], start=1):
        path = scene / f"copy{i}.tif"
        if not path.exists():
            resampled_copy(scene / "image.tif", path, resolution_m=res, shift_px=shift, crs=crs, keep=keep,
                           seed=i)
        images.append(path)
    return images


def one_run(scene: Path, images: list[Path]) -> dict:
    truth = reference(scene)
    start = perturbed(truth)
    t0 = time.perf_counter()
    result = refine_3d(start, images, dem=scene / "dem.tif", dsm=scene / "dsm.tif")
    seconds = time.perf_counter() - t0
    widths = [abs(d["width_m"] - truth.graph.edges[u, v, k]["width_m"])
              for u, v, k, d in result.graph.edges() if d["width_m"] is not None
              and truth.graph.edges[u, v, k]["occluded_fraction"] == 0]
    km = result.report["road_length_km"]
    return {"seconds": seconds, "s_per_km": seconds / km, "road_km": km,
            "stages_s": result.report["timings_s"],
            "images_per_edge_max": result.report["counts"]["images_per_edge_max"],
            "width_mae_m": round(float(np.mean(widths)), 3) if widths else None,
            "rms_offset_before_m": round(float(np.sqrt(np.mean(offsets(start, truth) ** 2))), 3),
            "rms_offset_after_m": round(float(np.sqrt(np.mean(offsets(result.graph, truth) ** 2))), 3)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024, help="scene side in pixels (1 m each)")
    ap.add_argument("--images", type=int, nargs="+", default=[1, 2, 3, 5, 8])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--kind", default="grid")
    args = ap.parse_args()
    if max(args.images) > len(COPIES) + 1:
        ap.error(f"at most {len(COPIES) + 1} images")
    with tempfile.TemporaryDirectory(prefix="bench-hra-") as tmp:
        scene = generate_scene(Path(tmp) / "scene", seed=args.seed, kind=args.kind, size=args.size,
                               resolution=1.0).outdir
        rows = []
        for n in args.images:
            images = make_images(scene, n)
            runs = sorted((one_run(scene, images) for _ in range(args.repeat)), key=lambda r: r["seconds"])
            median = runs[len(runs) // 2]
            rows.append({"images": n, "seconds": round(statistics.median(r["seconds"] for r in runs), 3),
                         "s_per_km": round(statistics.median(r["s_per_km"] for r in runs), 3),
                         **{k: v for k, v in median.items() if k not in ("seconds", "s_per_km")}})
    growth = [{"from": a["images"], "to": b["images"], "time_ratio": round(b["seconds"] / a["seconds"], 3),
               "per_added_image_s": round((b["seconds"] - a["seconds"]) / (b["images"] - a["images"]), 3)}
              for a, b in pairwise(rows)]
    scene_info = {"kind": args.kind, "size_px": args.size, "resolution_m": 1.0, "seed": args.seed}
    machine = {"python": platform.python_version(), "cpus": os.cpu_count()}
    print(json.dumps({"benchmark": "hra", "scene": scene_info, "repeat": args.repeat, "machine": machine,
                      "results": rows, "growth": growth}, indent=2))


if __name__ == "__main__":
    main()
