"""Benchmark: LD → SF speed, scaling and memory on synthetic scenes; a 1 m 20,000² input end to end.

Scenes are made once with ``delineate.core.synth`` and cached under out/bench/scenes/.
Every measurement runs in a fresh process (``--measure``) so peak RSS is its
own; the LD tiles run on a pool of 2 workers, whose peak RSS is reported
apart (``workers_peak_rss_mb`` is the largest worker). Prints JSON.

Targets (issue 3): ≥ 2 Mpx/s of LD-resolution pixels, 16k² ≤ 18 × the 4k²
time, peak RSS ≤ 2 GiB at 16k², the 20,000² 1 m input in ≤ 3 minutes.
The whole graph job (LD → SF → SNL, issue 4) is timed up to 4k², and with
``--big`` at 16k² too (one run), with its own time ratios: it must scale like
the segments do. ``--learned-big`` runs the road job with its defaults (the
learned detector, then LD at 2 m) on a 10,000² 1 m orthophoto end to end
(target, issue 26: ≤ 4 minutes, peak memory ≤ 2 GiB).

    .venv/bin/python bench/ld.py [--sizes 1024 4096 16384] [--big] [--learned-big] [--runs 3]
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CACHE = REPO / "out" / "bench" / "scenes"


def scene(size: int, resolution: float, seed: int = 11) -> Path:
    """A cached rural scene of `size`² pixels at `resolution` m."""
    from delineate.core.synth import generate_scene

    out = CACHE / f"rural_{size}_{resolution:g}m"
    if not (out / "scene.json").exists():
        t = time.perf_counter()
        generate_scene(out, seed=seed, kind="rural", size=size, resolution=resolution, overwrite=True)
        print(f"made {out.name} in {time.perf_counter() - t:.0f} s", file=sys.stderr)
    return out / "image.tif"


def measure(image: str, resolution: float, workers: int, stage: str) -> dict[str, object]:
    """One run in this process (called through --measure)."""
    from delineate.core.roads.job import extract_roads, operating_point
    from delineate.core.roads.pipeline import LDParams, delineate_segments

    t = time.perf_counter()
    if stage == "segments":
        result = delineate_segments(image, params=LDParams(resolution_m=resolution), workers=workers)
        counts, pixels = result.counts, result.counts["pixels"]
    elif stage == "defaults":  # the command line's defaults: the detector and resolution chosen for the image
        roads = extract_roads(image, workers=workers)
        counts, pixels = roads.graph.metadata["counts"], roads.ld.counts["pixels"]
    else:
        roads = extract_roads(image, params=operating_point(resolution_m=resolution), workers=workers)
        counts, pixels = roads.graph.metadata["counts"], roads.ld.counts["pixels"]
    wall = time.perf_counter() - t
    return {
        "wall_s": wall, "ld_pixels": pixels, "mpx_per_s": pixels / wall / 1e6,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "workers_peak_rss_mb": (result.counts if stage == "segments" else roads.ld.counts).get(
            "worker_peak_rss_mb"),
        "road_segs": counts.get("road_segs"), "edges": counts.get("snl_edges"),
        "detector": roads.graph.metadata.get("detector", {}).get("kind", "classic") if stage != "segments"
        else "classic",
        "children_peak_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    }


def run(image: Path, resolution: float, *, workers: int, stage: str, runs: int) -> dict[str, object]:
    results = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, __file__, "--measure", str(image), str(resolution),
                              str(workers), stage], capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    walls = [r["wall_s"] for r in results]
    return {
        "image": image.parent.name, "stage": stage, "workers": workers, "runs": runs,
        "median_wall_s": statistics.median(walls), "walls_s": walls,
        "ld_pixels": results[0]["ld_pixels"],
        "median_mpx_per_s": statistics.median(r["mpx_per_s"] for r in results),
        "peak_rss_mb": max(r["peak_rss_mb"] for r in results),
        "workers_peak_rss_mb": max(r["workers_peak_rss_mb"] for r in results),
        "road_segs": results[0]["road_segs"], "edges": results[0]["edges"],
        "detector": results[0]["detector"],
        "children_peak_rss_mb": max(r["children_peak_rss_mb"] for r in results),
    }


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--measure":
        print(json.dumps(measure(sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), sys.argv[5])))
        return
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096, 16384])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--big", action="store_true", help="also the 20,000² 1 m input end to end")
    parser.add_argument("--learned-big", action="store_true",
                        help="also the road job's defaults on a 10,000² 1 m orthophoto")
    args = parser.parse_args()
    report: dict[str, object] = {"resolution_m": 4.0, "scaling": []}
    rows = []
    for size in args.sizes:
        runs = args.runs if size <= 4096 else 1
        stages = ("segments", "graph") if size <= 4096 or args.big else ("segments",)
        for stage in stages:
            rows.append(run(scene(size, 4.0), 4.0, workers=args.workers, stage=stage, runs=runs))
            print(json.dumps(rows[-1]), file=sys.stderr)  # each result as soon as it is known
    report["scaling"] = rows
    for stage, key in (("segments", "time_ratios"), ("graph", "graph_time_ratios")):
        by_px = {r["ld_pixels"]: r for r in rows if r["stage"] == stage}
        report[key] = {
            f"{b}/{a} px": round(by_px[b]["median_wall_s"] / by_px[a]["median_wall_s"], 2)
            for a, b in itertools.pairwise(sorted(by_px))}
    if args.big:
        report["big_1m"] = run(scene(20000, 1.0), 4.0, workers=args.workers, stage="segments", runs=1)
    if args.learned_big:
        report["learned_10k_1m"] = run(scene(10000, 1.0), 0.0, workers=args.workers, stage="defaults", runs=1)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
