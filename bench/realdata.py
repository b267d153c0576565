"""Benchmark on real imagery, and the real road data sets of ../shared/data made ready for benchmarks.

Run as a script it scores, on the three public Massachusetts tiles, the
Vegas chip and the validation split of ../shared/data/training (tiles the
shipped model was not trained on), each at 8 m: the graph of the defaults
(``auto`` detector), of the defaults with the learned detector averaged over
eight flips and quarter turns (``--views 8``), of the classic detector (4 m,
balanced), the naive
model (the same probability thresholded at the model's threshold and
skeletonized, no LD/SF/SNL) and the scikit-image ridge baseline:
completeness, correctness, F1, APLS; on the graphs also whether confidence
means something (share of the length of edges of confidence ≥ 0.8 that lies
within 8 m of a true road; shares of the wrong and of the right length flagged
dubious); and
the detector's throughput. Prints JSON; ``make bench-realdata`` writes it to
bench/results/realdata.json.

    .venv/bin/python bench/realdata.py [--runs 3] [--no-training-split] [--out FILE] > realdata.json

* Massachusetts (Mnih 2013; MassGIS imagery, OSM labels): 1500² RGB PNG tiles
  at 1 m with no georeferencing, partly white no-data, and OSM centre lines
  rasterised ~7 px wide. We wrap each tile into a GeoTIFF (EPSG:32619, 1 m,
  an internal mask for the no-data) as a user would, turn the label mask into
  centre lines (scikit-image skeleton → our own MST/RPATHS parser, T-junction
  ends joined to their road and split crossings merged, so that the reference
  is the connected network the OSM lines were), and give the no-data as a
  don't-evaluate region. The naive model's lines are made the same way.
* SpaceNet 3 Las Vegas (CC BY-SA 4.0, imagery Maxar): a 0.3 m pan-sharpened
  chip with 38 labelled centre lines, used as is.

Files are cached under out/bench/realdata/.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import rasterio.features
import shapely
from affine import Affine
from pyproj import CRS
from shapely.geometry import shape
from skimage.morphology import skeletonize

from delineate.core.raster import Grid, write_raster
from delineate.core.roads.mst import MSTParams, spanning_forest
from delineate.core.roads.paths import PathParams, parse_paths

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
CACHE = REPO / "out" / "bench" / "realdata"
MASSACHUSETTS = ("10228660_15", "10528795_15", "10078735_15")
UTM19 = CRS.from_epsg(32619)


@dataclass(frozen=True)
class RealTile:
    """One real image with its reference, ready for the pipeline and the evaluation."""

    name: str
    image: Path
    reference: list[shapely.LineString]
    reference_crs: CRS
    dont_evaluate: list[shapely.Polygon]
    source: str


def available() -> bool:
    """Whether ../shared/data is there."""
    return SHARED.exists()


#: A centre line's end this close to another (pixels) meets it: the skeleton's own junction pixel
#: and RPATHS' trimming of a branch's last pixels at a fork leave it up to this far away.
JOIN_PX = 5.0
#: Two junctions of the centre lines joined by a shorter edge (metres) are one crossing.
CROSSING_M = 10.0


def mask_centrelines(mask: np.ndarray, grid: Grid) -> list[shapely.LineString]:
    """Centre lines of a rasterised road mask, in the grid's CRS, as a road network.

    Skeleton → spanning forest → RPATHS; an end within :data:`JOIN_PX` of another
    line is joined to it (a T-junction the skeleton and RPATHS leave a few pixels
    open), and two junctions less than :data:`CROSSING_M` apart are one
    crossing (thinning a crossing of roads several pixels wide makes two
    three-way vertices), as a road map has them.
    """
    from delineate.core.roads.network import Seg2, build_network, merge_close_junctions

    skel = skeletonize(mask)
    forest = spanning_forest(skel, params=MSTParams(max_gap_px=1.5, direction_weight=0.0))
    paths = parse_paths(forest, params=PathParams(prune_px=8.0, min_length_px=10.0, max_turn_deg=60.0))
    rcs = [p.rc.astype(float) for p in paths]
    shapes = [shapely.LineString(rc) for rc in rcs]
    tree = shapely.STRtree(shapes)
    joined = []
    for i, rc in enumerate(rcs):
        ends = [rc[0], rc[-1]]
        for k, end in enumerate(list(ends)):
            point = shapely.Point(end)
            near = [j for j in tree.query(point.buffer(JOIN_PX)) if j != i]
            if not near:
                continue
            j = min(near, key=lambda j: shapes[j].distance(point))
            d = shapes[j].distance(point)
            if 1e-6 < d <= JOIN_PX:
                foot = np.asarray(shapes[j].interpolate(shapes[j].project(point)).coords[0])
                ends[k] = foot
        head = [ends[0]] if ends[0] is not rc[0] else []
        tail = [ends[1]] if ends[1] is not rc[-1] else []
        joined.append(np.vstack([*head, rc, *tail]))
    net = build_network([Seg2(rc) for rc in joined])
    net, _ = merge_close_junctions(net, within_px=CROSSING_M / abs(grid.transform.a))
    lines = []
    for e in net.edges:
        x, y = grid.xy(e.rc[:, 0], e.rc[:, 1])
        lines.append(shapely.LineString(np.column_stack([x, y])).simplify(0.5))
    return lines


def nodata_regions(valid: np.ndarray, grid: Grid) -> list[shapely.Polygon]:
    """Polygons of the invalid pixels."""
    shapes = rasterio.features.shapes((~valid).astype(np.uint8), mask=~valid, transform=grid.transform)
    return [shape(geom).buffer(0) for geom, value in shapes if value == 1]


def massachusetts(name: str) -> RealTile:
    """A Massachusetts tile wrapped as a GeoTIFF at 1 m with its centre-line reference."""
    folder = SHARED / "roads" / "massachusetts"
    rgb = cv2.imread(str(folder / f"{name}_image.png"), cv2.IMREAD_COLOR)[:, :, ::-1]
    labels = cv2.imread(str(folder / f"{name}_mask.png"), cv2.IMREAD_GRAYSCALE) > 127
    valid = ~(rgb >= 250).all(axis=2)
    grid = Grid(UTM19, Affine(1.0, 0, 300000.0, 0, -1.0, 4700000.0), rgb.shape[1], rgb.shape[0])
    CACHE.mkdir(parents=True, exist_ok=True)
    tif = CACHE / f"massachusetts_{name}.tif"
    if not tif.exists():
        write_raster(tif, np.moveaxis(rgb, 2, 0), grid, valid=valid, colorinterp=["red", "green", "blue"])
    return RealTile(name=f"massachusetts/{name}", image=tif, reference=mask_centrelines(labels, grid),
                    reference_crs=UTM19, dont_evaluate=nodata_regions(valid, grid),
                    source="Mnih, Massachusetts Roads Dataset (2013); MassGIS imagery, OSM labels")


def spacenet_vegas() -> RealTile:
    """The SpaceNet 3 Las Vegas chip with its 38 centre lines (lon/lat)."""
    from delineate.core.vector import read_lines

    folder = SHARED / "roads" / "spacenet_vegas0"
    ref = read_lines(folder / "reference.geojson")
    return RealTile(name="spacenet_vegas0", image=folder / "image.tif",
                    reference=[f.geometry for f in ref.features], reference_crs=ref.crs,
                    dont_evaluate=[], source="SpaceNet 3 (CC BY-SA 4.0), imagery Maxar, via CosmiQ apls")


# --------------------------------------------------------------------------- the benchmark

TRAINING = SHARED / "training"
TOLERANCE_M = 8.0


def training_validation() -> list[RealTile]:
    """The validation split of the training tiles (held out by ``delineate train``), as GeoTIFFs."""
    from delineate.core.roads.detector.datasets import load_tile, tile_resolution, validation_tiles

    tiles = []
    for pair in validation_tiles([TRAINING]):
        res = tile_resolution(pair, TRAINING_RESOLUTIONS)
        tile = load_tile(pair, resolution_m=res, resolutions=TRAINING_RESOLUTIONS)  # as it is
        rgb, labels, valid = tile.image, tile.road, tile.valid
        grid = Grid(UTM19, Affine(res, 0, 300000.0, 0, -res, 4700000.0), rgb.shape[1], rgb.shape[0])
        CACHE.mkdir(parents=True, exist_ok=True)
        tif = CACHE / f"training_val_{pair.source.replace('/', '_')}_{pair.name}.tif"
        if not tif.exists():
            write_raster(tif, np.moveaxis(rgb, 2, 0), grid, valid=valid, colorinterp=["red", "green", "blue"])
        tiles.append(RealTile(name=f"training-val/{pair.source}/{pair.name}", image=tif,
                              reference=mask_centrelines(labels & valid, grid), reference_crs=UTM19,
                              dont_evaluate=nodata_regions(valid, grid), source=pair.source))
    return tiles


#: Ground resolutions of the training sources (their README), metres per pixel.
TRAINING_RESOLUTIONS = {"cil*": 0.45, "massachusetts": 1.0}


def _f1(c: float | None, r: float | None) -> float | None:
    if c is None or r is None or c + r == 0:
        return None if c is None or r is None else 0.0
    return 2 * c * r / (c + r)


def score(lines: list[Any], crs: Any, tile: RealTile) -> dict[str, Any]:
    """Completeness, correctness, F1 and APLS at 8 m of `lines` (in `crs`) against the tile's roads."""
    from delineate.core.evaluation import evaluate
    from delineate.core.vector import reproject

    ref = reproject(tile.reference, tile.reference_crs, crs)
    dont = reproject(tile.dont_evaluate, tile.reference_crs, crs) if tile.dont_evaluate else None
    rep = evaluate(lines, ref, tolerance_m=TOLERANCE_M, dont_evaluate=dont)
    out = {"completeness": rep.completeness, "correctness": rep.correctness,
           "f1": _f1(rep.completeness, rep.correctness), "quality": rep.quality,
           "apls": rep.apls.apls if rep.apls is not None else None,
           "junction_recall": rep.junctions.recall if rep.junctions is not None else None}
    return {k: round(v, 4) if isinstance(v, float) else v for k, v in out.items()}


def confidence_check(graph: Any, tile: RealTile) -> dict[str, Any]:
    """Whether confidence and dubious mean something: length shares against the truth at 8 m."""
    from delineate.core.vector import reproject

    ref = reproject(tile.reference, tile.reference_crs, graph.crs)
    near = shapely.union_all(ref).buffer(TOLERANCE_M) if ref else shapely.Polygon()
    dont = (shapely.union_all(reproject(tile.dont_evaluate, tile.reference_crs, graph.crs))
            if tile.dont_evaluate else None)
    conf_len = conf_ok = wrong = wrong_flagged = right = right_flagged = 0.0
    for *_, d in graph.edges():
        line = d["geometry"] if dont is None else d["geometry"].difference(dont)
        length = line.length
        ok = line.intersection(near).length
        if d.get("confidence", 0.0) >= 0.8:
            conf_len += length
            conf_ok += ok
        wrong += length - ok
        right += ok
        if d.get("dubious"):
            wrong_flagged += length - ok
            right_flagged += ok
    return {"confident_length_m": round(conf_len, 1),
            "confident_correct": round(conf_ok / conf_len, 4) if conf_len else None,
            "wrong_length_m": round(wrong, 1),
            "wrong_flagged_dubious": round(wrong_flagged / wrong, 4) if wrong else None,
            "right_flagged_dubious": round(right_flagged / right, 4) if right else None}


def naive_lines(tile: RealTile, model: Any) -> tuple[list[Any], Any]:
    """The naive model: the probability at the model's threshold, skeletonized, as centre lines."""
    from delineate.core.roads.detector import road_probability

    prob = road_probability(tile.image, model=model, workers=2)
    road = (prob.data[0] >= model.threshold) & prob.valid
    return mask_centrelines(road, prob.grid), prob.grid.crs


def graph_row(tile: RealTile, detector: str, views: int = 1) -> dict[str, Any]:
    """The road graph with `detector` and its defaults (the learned one over `views`), scored."""
    import time
    from dataclasses import replace

    from delineate.core.roads.job import extract_roads, road_params

    t = time.perf_counter()
    params = replace(road_params(tile.image, detector=detector), detector_views=views)
    result = extract_roads(tile.image, params=params, workers=2)
    row = {"detector": params.detector if params.detector == "classic" else "learned",
           "resolution_m": params.ld.resolution_m, "seconds": round(time.perf_counter() - t, 2),
           "edges": result.graph.n_edges, **score(result.graph.lines(), result.graph.crs, tile),
           "confidence": confidence_check(result.graph, tile)}
    return row


def throughput(image: Path, model: Any, runs: int, views: int = 1) -> dict[str, Any]:
    """Detector throughput on `image` over `views`, as the road job runs it with 2 workers.

    Working-resolution Mpx/s, median of `runs`; the job runs small grids in
    one process on both CPUs (:func:`~delineate.core.roads.detector.pool_workers`).
    """
    import statistics
    import tempfile

    from delineate.core.raster import inspect_raster, target_grid
    from delineate.core.roads.detector import pool_workers, write_road_probability

    workers = pool_workers(target_grid(inspect_raster(image), model.resolution_m), 2, None)
    rates, walls = [], []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as folder:
            rep = write_road_probability(image, Path(folder) / "p.tif", model=model, workers=workers,
                                         views=views)
        walls.append(rep.timings["wall"])
        rates.append(rep.counts["pixels"] / rep.timings["wall"] / 1e6)
    return {"image": image.name, "views": views, "workers": workers,
            "working_pixels": rep.counts["pixels"], "runs": runs,
            "median_wall_s": round(statistics.median(walls), 3),
            "median_mpx_per_s": round(statistics.median(rates), 3)}


def _pooled(rows: list[dict[str, Any]], key: str) -> dict[str, Any]:
    keys = ("completeness", "correctness", "f1", "quality", "apls", "junction_recall")
    vals = {m: [r[key][m] for r in rows if r[key].get(m) is not None] for m in keys}
    return {m: round(float(np.mean(v)), 4) if v else None for m, v in vals.items()}


def main() -> None:
    import argparse
    import json
    import sys
    import time

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from accuracy import skimage_baseline

    from delineate.core.roads.detector import load_model

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="detector throughput runs (median)")
    parser.add_argument("--no-training-split", action="store_true",
                        help="skip the validation split of the training tiles")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = parser.parse_args()
    if not available():
        print(json.dumps({"skipped": "../shared/data is absent"}))
        return
    model = load_model()
    t0 = time.perf_counter()
    public = [massachusetts(n) for n in MASSACHUSETTS] + [spacenet_vegas()]
    held_out = [] if args.no_training_split else training_validation()
    report: dict[str, Any] = {"tolerance_m": TOLERANCE_M, "model": model.info.to_dict(), "tiles": {}}
    for tile in [*public, *held_out]:
        lines, crs = naive_lines(tile, model)
        row = {"source": tile.source, "default": graph_row(tile, "auto"),
               "views8": graph_row(tile, "auto", views=8), "classic": graph_row(tile, "classic"),
               "naive": score(lines, crs, tile)}
        if tile in public:
            base = skimage_baseline(tile)
            base["f1"] = _f1(base["completeness"], base["correctness"])
            keys = ("completeness", "correctness", "f1", "quality", "apls", "junction_recall")
            row["skimage_baseline"] = {k: base.get(k) for k in keys}
        for key, name in (("default", "beats_naive"), ("views8", "views8_beats_naive")):
            row[name] = all((row[key][m] or 0) > (row["naive"][m] or 0) for m in ("f1", "apls"))
        report["tiles"][tile.name] = row
        print(f"{tile.name}: default {row['default']['f1']} / {row['default']['apls']}, "
              f"naive {row['naive']['f1']} / {row['naive']['apls']}", file=sys.stderr)
    if held_out:
        rows = [report["tiles"][t.name] for t in held_out]
        report["training_validation_mean"] = {k: _pooled(rows, k) for k in ("default", "views8", "classic",
                                                                             "naive")}
        report["training_validation_beats_naive"] = sum(r["beats_naive"] for r in rows) / len(rows)
        views8 = sum(r["views8_beats_naive"] for r in rows)
        report["training_validation_views8_beats_naive"] = views8 / len(rows)
    report["throughput"] = throughput(public[0].image, model, args.runs)
    report["throughput_views8"] = throughput(public[0].image, model, args.runs, views=8)
    report["seconds"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(report, indent=2) + "\n"
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
