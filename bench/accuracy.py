"""Benchmark: accuracy of road-segs (LD → SF) and of the road graph (→ SNL).

Synthetic scenes (``delineate.core.synth``; 10 seeds of each kind by default, 1024² at
2 m, cached under out/bench/accuracy/) and the real sets in ../shared/data/roads:
the three Massachusetts tiles (Mnih 2013; 1 m, no-data masked out) and the
SpaceNet 3 Las Vegas chip (CC BY-SA 4.0). The tolerance is 2 LD pixels (8 m
at 4 m). Prints JSON: per scene and mean completeness, correctness,
quality, APLS and junction recall, for segments and graph; on Massachusetts
(and on the Vegas chip, warped to 1 m UTM) also the plain scikit-image
skeleton pipeline the issues compare against
(sato ridges at σ 3, 5, 8 px, Otsu, small objects removed, skeleton, spurs
pruned, ends bridged within 20 px), scored at 8 m; so each of our settings on
those tiles is also scored at 8 m (``graph_at_8m``) to compare like with like.

    .venv/bin/python bench/accuracy.py [--seeds 10] [--first-seed 1] [--kinds rural grid mountain]
        [--no-real] [--operating-point balanced] [--resolution 4] [--second-resolution 2]
        [--scene-resolution 2] [--defaults]

The rules were tuned on seeds 1–10, the default; ``--first-seed 11`` runs ten
scenes they were never tuned on (the README gives both). ``--scene-resolution 1
--defaults --no-real`` runs ``delineate roads``'s defaults on scenes drawn at 1 m,
where ``auto`` takes the learned detector (``make bench-accuracy_fine``: seeds 11–15,
none of them among the scenes the shipped model was trained on, seeds 100–119).

The real tiles are run at their own settings (``REAL_SETTINGS``) plus the
one asked for, without a second resolution.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

REPO = Path(__file__).resolve().parents[1]
CACHE = REPO / "out" / "bench" / "accuracy"
#: tolerance of a --defaults run, in metres (the real-data benchmark's)
DEFAULTS_TOLERANCE_M = 8.0


def _scores(rep: Any) -> dict[str, Any]:
    return {"completeness": rep.completeness, "correctness": rep.correctness, "quality": rep.quality,
            "apls": rep.apls.apls if rep.apls is not None else None,
            "junction_recall": rep.junctions.recall if rep.junctions is not None else None}


def evaluate_job(image: Path, reference: list[Any], ref_crs: Any, dont: list[Any], *,
                 resolution: float | None, operating_point_name: str, assume_crs: Any = None,
                 also_at_m: float | None = None, second_resolution: float | None = None) -> dict[str, Any]:
    """The job on one image, scored at 2 LD pixels; `resolution` None: ``delineate roads``'s
    defaults (``auto`` detector and its resolution), scored at ``DEFAULTS_TOLERANCE_M``."""
    from delineate.core.evaluation import evaluate
    from delineate.core.roads.job import extract_roads, operating_point, road_params
    from delineate.core.vector import reproject

    t = time.perf_counter()
    if resolution is None:
        params = road_params(image, point=operating_point_name, assume_crs=assume_crs)
    else:
        params = operating_point(operating_point_name, resolution_m=resolution,
                                 second_resolution_m=second_resolution)
    result = extract_roads(image, params=params, assume_crs=assume_crs, workers=2)
    seconds = time.perf_counter() - t
    crs = result.graph.crs
    ref = reproject(reference, ref_crs, crs)
    dont_m = reproject(dont, ref_crs, crs) if dont else None
    tol = DEFAULTS_TOLERANCE_M if resolution is None else 2 * resolution
    seg = evaluate([s.geometry for s in result.ld.segments], ref, tolerance_m=tol, dont_evaluate=dont_m)
    graph = evaluate(result.graph.lines(), ref, tolerance_m=tol, dont_evaluate=dont_m)
    out = {"segments": _scores(seg), "graph": _scores(graph), "seconds": round(seconds, 2),
           "edges": result.graph.n_edges, "detector": params.detector,
           "ld_resolution_m": params.ld.resolution_m}
    if also_at_m is not None and also_at_m != tol:  # the baseline's tolerance, to compare like with like
        out[f"graph_at_{also_at_m:g}m"] = _scores(
            evaluate(result.graph.lines(), ref, tolerance_m=also_at_m, dont_evaluate=dont_m))
    return out


def synthetic(kind: str, seed: int, resolution: float = 2.0) -> tuple[Path, list[Any], Any, list[Any]]:
    """A scene of 1024² px at `resolution` m (cached): image, reference, its CRS, don't-evaluate."""
    from delineate.core.synth import generate_scene
    from delineate.core.vector import read_lines, read_polygons

    out = CACHE / (f"{kind}_{seed}" if resolution == 2.0 else f"{kind}_{seed}_{resolution:g}m")
    if not (out / "scene.json").exists():
        generate_scene(out, seed=seed, kind=kind, size=1024, resolution=resolution, overwrite=True)
    ref = read_lines(out / "reference.geojson")
    dont = read_polygons(out / "dont_evaluate.geojson")
    return out / "image.tif", ref.geometries, ref.crs, list(dont.geometries)


def _mean(rows: list[dict[str, Any]], stage: str) -> dict[str, float | None]:
    keys = ("completeness", "correctness", "quality", "apls", "junction_recall")
    out: dict[str, float | None] = {}
    for k in keys:
        vals = [r[stage][k] for r in rows if r[stage][k] is not None]
        out[k] = round(statistics.mean(vals), 4) if vals else None
    return out


def _read_metric(tile: Any) -> tuple[np.ndarray, np.ndarray, Any, list[Any], list[Any]]:
    """The tile's RGB and valid mask on a 1 m grid in a metric CRS, with reference and don't-evaluate there.

    The Massachusetts tiles are 1 m UTM already; the Vegas chip (0.3 m,
    lon/lat) is warped to its UTM zone at 1 m, so the pipeline's scales mean
    the same metres on both.
    """
    import rasterio
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    from delineate.core.raster import Grid
    from delineate.core.vector import local_metric_crs
    from delineate.core.vector import reproject as reproject_geoms

    with rasterio.open(tile.image) as ds:
        rgb = ds.read([1, 2, 3]).astype(np.float32)
        valid = ds.dataset_mask() > 0
        if ds.crs.is_projected and abs(ds.res[0] - 1.0) < 1e-6:
            grid = Grid(tile.reference_crs, ds.transform, ds.width, ds.height)
            return rgb, valid, grid, tile.reference, tile.dont_evaluate
        dst = local_metric_crs(tile.reference, tile.reference_crs)
        transform, width, height = calculate_default_transform(ds.crs, dst, ds.width, ds.height,
                                                               *ds.bounds, resolution=1.0)
        out = np.zeros((3, height, width), np.float32)
        for b in range(3):
            reproject(rgb[b], out[b], src_transform=ds.transform, src_crs=ds.crs, dst_transform=transform,
                      dst_crs=dst, resampling=Resampling.average)
        ok = np.zeros((height, width), np.uint8)
        reproject(valid.astype(np.uint8), ok, src_transform=ds.transform, src_crs=ds.crs,
                  dst_transform=transform, dst_crs=dst, resampling=Resampling.nearest)
    grid = Grid(dst, transform, width, height)
    return (out, ok > 0, grid, reproject_geoms(tile.reference, tile.reference_crs, dst),
            reproject_geoms(tile.dont_evaluate, tile.reference_crs, dst) if tile.dont_evaluate else [])


def skimage_baseline(tile: Any) -> dict[str, Any]:
    """The plain scikit-image pipeline of the issue, scored by our evaluation (on a 1 m grid)."""
    from realdata import mask_centrelines
    from scipy import ndimage
    from skimage.filters import sato, threshold_otsu
    from skimage.morphology import skeletonize

    from delineate.core.evaluation import evaluate

    rgb, valid, grid, reference, dont = _read_metric(tile)
    grey = (0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]) / 255.0
    ridge = sato(grey, sigmas=(3, 5, 8), black_ridges=False)
    ridge[~valid] = 0
    binary = ridge > threshold_otsu(ridge[valid])
    # objects of 200 px or fewer go: what scikit-image 0.26's remove_small_objects(min_size=200)
    # does (whose argument it deprecates), written out so that every version pinned does the same
    labels, _ = ndimage.label(binary)
    binary = (np.bincount(labels.ravel()) > 200)[labels] & binary
    skel = skeletonize(binary)
    # bridge ends within 20 px: dilate the skeleton by 10 px and thin it again
    bridged = skeletonize(ndimage.binary_dilation(skel, iterations=10))
    lines = mask_centrelines(bridged, grid)
    rep = evaluate(lines, reference, tolerance_m=8.0, dont_evaluate=dont or None)
    return _scores(rep)


#: Settings run on the real tiles: the default one, and 2 m (roads of 7–10 m are then 3.5–5 px,
#: the width the LD is designed for) at the complete operating point.
REAL_SETTINGS = ((4.0, "balanced"), (2.0, "complete"))


def _real_row(tile: Any, settings: set[tuple[float, str]]) -> dict[str, Any]:
    """One real tile: the job at each (resolution, operating point), in order, and the baseline."""
    row: dict[str, Any] = {}
    for res, op in sorted(settings):
        row[f"{res:g}m_{op}"] = evaluate_job(tile.image, tile.reference, tile.reference_crs,
                                             tile.dont_evaluate, resolution=res, operating_point_name=op,
                                             also_at_m=8.0)
    row["skimage_baseline"] = skimage_baseline(tile)
    return row


def real(resolution: float, operating_point_name: str) -> dict[str, Any]:
    import realdata

    if not realdata.available():
        return {"skipped": "../shared/data is absent"}
    out: dict[str, Any] = {}
    for name in realdata.MASSACHUSETTS:
        tile = realdata.massachusetts(name)
        out[tile.name] = _real_row(tile, {(resolution, operating_point_name), *REAL_SETTINGS})
    vegas = realdata.spacenet_vegas()
    # the chip is 390 m across: the finest LD resolution, with the asked-for operating point and
    # the same settings as the Massachusetts tiles
    out[vegas.name] = _real_row(vegas, {(2.0, operating_point_name), *REAL_SETTINGS})
    out[vegas.name]["note"] = "0.3 m chip of 390 m; the baseline on the chip warped to 1 m UTM"
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=10, help="how many scenes of each kind")
    parser.add_argument("--first-seed", type=int, default=1,
                        help="seed of the first scene (1-10 are the ones the rules were tuned on)")
    parser.add_argument("--kinds", nargs="+", default=["rural", "grid", "mountain"])
    parser.add_argument("--operating-point", default="balanced")
    parser.add_argument("--resolution", type=float, default=4.0)
    parser.add_argument("--second-resolution", type=float, default=None,
                        help="also delineate at this resolution and superimpose (as `delineate roads`)")
    parser.add_argument("--scene-resolution", type=float, default=2.0,
                        help="metres per pixel of the generated scenes")
    parser.add_argument("--defaults", action="store_true",
                        help="run `delineate roads`'s defaults (auto detector, its resolution) "
                             "instead of --resolution, scored at 8 m")
    parser.add_argument("--no-real", action="store_true")
    args = parser.parse_args()
    if args.seeds < 1 or args.first_seed < 0:
        parser.error("--seeds must be at least 1 and --first-seed at least 0")
    if args.defaults and (args.second_resolution is not None or not args.no_real):
        parser.error("--defaults goes with --no-real and without --second-resolution")
    resolution = None if args.defaults else args.resolution
    report: dict[str, Any] = {"resolution_m": resolution,
                              "tolerance_m": DEFAULTS_TOLERANCE_M if args.defaults else 2 * args.resolution,
                              "scene_resolution_m": args.scene_resolution,
                              "operating_point": args.operating_point,
                              "second_resolution_m": args.second_resolution,
                              "seeds": [args.first_seed, args.first_seed + args.seeds - 1], "synthetic": {}}
    for kind in args.kinds:
        rows = []
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            image, ref, crs, dont = synthetic(kind, seed, args.scene_resolution)
            row = evaluate_job(image, ref, crs, dont, resolution=resolution,
                               operating_point_name=args.operating_point,
                               second_resolution=args.second_resolution)
            row["seed"] = seed
            rows.append(row)
            print(f"{kind} {seed}: {row['graph']}", file=sys.stderr)
        report["synthetic"][kind] = {"mean_segments": _mean(rows, "segments"),
                                     "mean_graph": _mean(rows, "graph"), "scenes": rows}
    if not args.no_real:
        report["real"] = real(args.resolution, args.operating_point)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
