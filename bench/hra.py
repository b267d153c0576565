"""Benchmark of the high-resolution analysis (core.roads.refine3d.refine_3d): time per km, widths.

Time: a synthetic grid scene (core.synth, 1 m pixels) with DEM and DSM is
refined from its reference graph perturbed sideways (the ribbon fit has work to
do) with 1, 2, 3, 5 and 8 images of the same area: the orthophoto, then copies
resampled to other pixel sizes, on shifted lattices, in Web Mercator, and
cropped to half the scene, each with fresh sensor noise. Per image count the
median of the runs (seconds, seconds per km, the stages of the median run,
images per edge, width MAE and bias and RMS offset against the reference) and
the growth of the time from one image count to the next.

Widths (``widths``), each as bias (mean signed error), MAE, median error and
Pearson correlation with the true width:

* ``foreign``: scenes drawn without core.synth (tests/core/roads/refine3d/
  hra_width_scenes.py: hard steps, blur, ramps, shoulders, low contrast, both
  polarities, lane markings, at 1 m and 0.5 m, roads 4–15 m), from their true
  centre lines moved sideways, by the issue's protocol (points every 5 m along
  the result within 4 m of a true road);
* ``foreign_cli``: two such scenes of plain roads 5–11 m at 1 m with DEM and
  DSM through ``delineate roads IMAGE --dem --dsm`` (the line detector's graph);
* ``own``: the project's own synthetic scenes (core.synth), per visible edge;
* ``massachusetts``: the three public 1 m tiles (../shared/data/roads), from
  their OSM centre lines, flat DEM: the distribution of the measured widths.
  The data set gives no widths (its labels are centre lines drawn 7 px wide):
  a plausibility check against suburban two-lane streets of 7–10 m, not a
  validation.

``--baseline DIR`` runs this script once more on the package of an earlier
source tree (``git archive REV | tar -x -C DIR``) for its widths (under
``baseline``), then times both trees in turns (``--rounds``, one and three
images, ``--repeat`` runs each) so that both see the same load on the machine:
``baseline.time`` holds the median seconds of each and their ratio.

    python bench/hra.py [--size 1024] [--images 1 2 3 5 8] [--repeat 3] [--seed 7]
        [--baseline DIR [--label REV] [--rounds 3]]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from itertools import pairwise
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core" / "roads"))

from refine3d.hra_scenes import offsets, perturbed, reference, resampled_copy, visible_edges
from refine3d.hra_width_scenes import CASES, Look, case_scene, draw, scores, truth_graph, width_pairs

from delineate.core.graph import RoadGraph
from delineate.core.roads.refine3d import refine_3d
from delineate.core.synth import generate_scene

#: The project's own scenes for the width figures: (kind, seed, size px, resolution m).
OWN = [("rural", 3, 512, 1.0), ("rural", 5, 512, 2.0), ("grid", 7, 512, 1.0)]

#: The CLI scenes: plain roads 5–11 m at 1 m (name, look).
CLI_SCENES = [("plain, blur 0.7 px", Look(blur_px=0.7, noise_dn=4)),
              ("shoulder 2 m", Look(edge="shoulder", shoulder_m=2.0, shoulder_dn=30, blur_px=0.5,
                                    noise_dn=4))]
CLI_WIDTHS = [5.0, 6.7, 7.3, 9.0, 11.0]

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
    widths = [d["width_m"] - truth.graph.edges[u, v, k]["width_m"]
              for u, v, k, d in result.graph.edges() if d["width_m"] is not None
              and truth.graph.edges[u, v, k]["occluded_fraction"] == 0]
    km = result.report["road_length_km"]
    return {"seconds": seconds, "s_per_km": seconds / km, "road_km": km,
            "stages_s": result.report["timings_s"],
            "images_per_edge_max": result.report["counts"]["images_per_edge_max"],
            "width_mae_m": round(float(np.mean(np.abs(widths))), 3) if widths else None,
            "width_bias_m": round(float(np.mean(widths)), 3) if widths else None,
            "rms_offset_before_m": round(float(np.sqrt(np.mean(offsets(start, truth) ** 2))), 3),
            "rms_offset_after_m": round(float(np.sqrt(np.mean(offsets(result.graph, truth) ** 2))), 3)}


def _rounded(d: dict) -> dict:
    return {k: round(v, 3) if isinstance(v, float) else v for k, v in d.items()}


def foreign(tmp: Path) -> dict:
    """Widths on the scenes of the width tests (see the module text)."""
    rows, pooled_m, pooled_t = [], [], []
    for i, (name, res, look) in enumerate(CASES):
        scene = case_scene(tmp / f"foreign{i}", name, res, look)
        t0 = time.perf_counter()
        result = refine_3d(truth_graph(scene), [scene.image], dem=scene.dem, dsm=scene.dsm)
        seconds = time.perf_counter() - t0
        m, t = width_pairs(result.graph, scene)
        pooled_m.append(m)
        pooled_t.append(t)
        rows.append({"case": name, "resolution_m": res, **_rounded(scores(m, t)),
                     "seconds": round(seconds, 3)})
    pooled = _rounded(scores(np.concatenate(pooled_m), np.concatenate(pooled_t)))
    worst = {"abs_bias_m": max(abs(r["bias_m"]) for r in rows), "mae_m": max(r["mae_m"] for r in rows),
             "pearson_r": min(r["pearson_r"] or 0.0 for r in rows)}
    return {"cases": rows, "pooled": pooled, "worst_case": worst,
            "targets_met": {"bias_within_0.5_m": worst["abs_bias_m"] <= 0.5,
                            "mae_at_most_1_m": worst["mae_m"] <= 1.0,
                            "pearson_at_least_0.8": pooled["pearson_r"] >= 0.8}}


def foreign_cli(tmp: Path) -> dict:
    """Widths through ``delineate roads IMAGE --dem --dsm`` on plain roads 5–11 m at 1 m."""
    rows = []
    for i, (name, look) in enumerate(CLI_SCENES):
        scene = draw(tmp / f"cli{i}", CLI_WIDTHS, res=1.0, size_m=500, look=look, curve_m=6.0, seed=2 + i,
                     trees=3)
        out = tmp / f"cli{i}" / "roads.geojson"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "delineate.app.cli", "roads", str(scene.image), "--detector",
                        "classic", "--dem", str(scene.dem), "--dsm", str(scene.dsm), "-o", str(out), "-q"],
                       check=True, cwd=tmp)  # the package on the path, not the working directory's
        seconds = time.perf_counter() - t0
        m, t = width_pairs(RoadGraph.read_geojson(out), scene)
        rows.append({"scene": name, "widths_m": CLI_WIDTHS, **_rounded(scores(m, t)),
                     "seconds": round(seconds, 2)})
    return {"scenes": rows}


def own(tmp: Path) -> dict:
    """Widths on the project's own scenes, per visible edge."""
    rows = []
    for kind, seed, size, res in OWN:
        scene = generate_scene(tmp / f"own-{kind}-{seed}", seed=seed, kind=kind, size=size,
                               resolution=res).outdir
        result = refine_3d(perturbed(reference(scene)), [scene / "image.tif"], dem=scene / "dem.tif",
                           dsm=scene / "dsm.tif")
        pairs = visible_edges(result.graph, reference(scene), scene)
        m = np.array([d["width_m"] for d, _ in pairs], float)
        t = np.array([r["width_m"] for _, r in pairs], float)
        rows.append({"kind": kind, "seed": seed, "size_px": size, "resolution_m": res, "edges": len(pairs),
                     **_rounded(scores(m, t))})
    return {"scenes": rows}


def massachusetts() -> dict | None:
    """Measured widths on the Massachusetts tiles from their OSM centre lines (a plausibility check)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import realdata
    from affine import Affine

    from delineate.core.raster import Grid, write_raster

    if not realdata.available():
        return None
    tiles = {}
    with tempfile.TemporaryDirectory(prefix="bench-hra-mass-") as tmp:
        for name in realdata.MASSACHUSETTS:
            tile = realdata.massachusetts(name)
            graph = RoadGraph(crs=realdata.UTM19)
            for line in tile.reference:
                if line.length >= 30.0:
                    c = np.asarray(line.coords)
                    graph.add_edge(graph.add_vertex(tuple(c[0])), graph.add_vertex(tuple(c[-1])), line)
            grid = Grid(realdata.UTM19, Affine(10.0, 0, 299900.0, 0, -10.0, 4700100.0), 170, 170)
            dem = write_raster(Path(tmp) / f"{name}_dem.tif", np.full((170, 170), 50.0, np.float32), grid)
            t0 = time.perf_counter()
            result = refine_3d(graph, [tile.image], dem=dem)
            seconds = time.perf_counter() - t0
            edges = [d for *_, d in result.graph.edges()]
            done = [d for d in edges if d["width_m"] is not None and "width not measured" not in d["flags"]]
            w = np.array([d["width_m"] for d in done])
            km = np.array([d["length_3d_m"] for d in done]) / 1000.0
            order = np.argsort(w)
            cum = np.cumsum(km[order]) / max(km.sum(), 1e-9)
            pct = ({f"p{q}": round(float(w[order][min(np.searchsorted(cum, q / 100), len(w) - 1)]), 2)
                    for q in (10, 25, 50, 75, 90)} if len(w) else {})
            tiles[name] = {"edges": len(edges), "measured": len(done),
                           "not_measured": sum("width not measured" in d["flags"] for d in edges),
                           "no_image": sum(d["width_m"] is None for d in edges),
                           "measured_km": round(float(km.sum()), 3), "width_m_by_length": pct,
                           "share_7_to_10_m": round(float(km[(w >= 7) & (w <= 10)].sum() / km.sum()), 3)
                           if len(w) else None,
                           "median_iqr_m": round(float(np.median([d["width_iqr_m"] for d in done])), 2)
                           if done else None,
                           "seconds": round(seconds, 2)}
    return {"note": "no width labels in the data set (centre lines drawn 7 px wide): a plausibility check "
                    "against suburban two-lane streets of 7-10 m curb to curb, not a validation",
            "tiles": tiles}


def _this(tree: Path, *args: str) -> dict:
    """This script's JSON, run on the package of source tree `tree`."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    with tempfile.TemporaryDirectory(prefix="bench-hra-run-") as cwd:  # not the checkout's package
        out = subprocess.run([sys.executable, str(Path(__file__).resolve()), *args], env=env, cwd=cwd,
                             check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def baseline(args: argparse.Namespace) -> dict:
    """The baseline tree's widths, and both trees timed in turns (see the module text)."""
    here = Path(__file__).resolve().parents[1]
    common = ["--size", str(args.size), "--seed", str(args.seed), "--kind", args.kind]
    then = _this(args.baseline, *common, "--images", "1", "--repeat", "1")
    timing: dict[str, dict[str, list[float]]] = {"baseline": {}, "this": {}}
    for _ in range(args.rounds):
        for name, tree in (("baseline", args.baseline), ("this", here)):
            run = _this(tree, *common, "--images", "1", "3", "--repeat", str(args.repeat), "--no-widths")
            for r in run["results"]:
                timing[name].setdefault(str(r["images"]), []).append(r["seconds"])
    med = {name: {n: statistics.median(v) for n, v in t.items()} for name, t in timing.items()}
    time_rows = {n: {"baseline_s": round(med["baseline"][n], 3), "this_s": round(med["this"][n], 3),
                     "ratio": round(med["this"][n] / med["baseline"][n], 3)} for n in med["this"]}
    return {"label": args.label, "widths": then.get("widths"), "results": then.get("results"),
            "time": {"rounds": args.rounds, "repeat": args.repeat, "images": time_rows}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024, help="scene side in pixels (1 m each)")
    ap.add_argument("--images", type=int, nargs="+", default=[1, 2, 3, 5, 8])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--kind", default="grid")
    ap.add_argument("--baseline", type=Path, help="an earlier source tree to compare with (module text)")
    ap.add_argument("--label", default=None, help="what the baseline is (a revision)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--no-widths", action="store_true", help="time only")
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
        widths = None if args.no_widths else {
            "foreign": foreign(Path(tmp)), "foreign_cli": foreign_cli(Path(tmp)), "own": own(Path(tmp)),
            "massachusetts": massachusetts()}
    growth = [{"from": a["images"], "to": b["images"], "time_ratio": round(b["seconds"] / a["seconds"], 3),
               "per_added_image_s": round((b["seconds"] - a["seconds"]) / (b["images"] - a["images"]), 3)}
              for a, b in pairwise(rows)]
    scene_info = {"kind": args.kind, "size_px": args.size, "resolution_m": 1.0, "seed": args.seed}
    machine = {"python": platform.python_version(), "cpus": os.cpu_count()}
    doc = {"benchmark": "hra", "scene": scene_info, "repeat": args.repeat, "machine": machine,
           "results": rows, "growth": growth, "widths": widths}
    if args.baseline is not None:
        doc["baseline"] = baseline(args)
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
