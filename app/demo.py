"""``make demo``: a sample scene, the road job on it, the evaluation, and where the files are.

Runs with the embedded defaults and nothing to install beyond the project:

1. a synthetic rural scene (``delineate synth``) into ``OUT/scene``;
2. the road job on its orthophoto (``delineate roads``: LD → SF → SNL) → ``OUT/roads.geojson``
   (and ``OUT/roads.gpkg``, ``OUT/roads.png``: the graph on the image);
3. the evaluation against the scene's reference (``delineate evaluate``) →
   ``OUT/report.json`` and ``OUT/overlay.png`` (TP green, FP red, FN blue).

It prints the paths and the scores. ``python -m delineate.app.demo --out DIR``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from delineate.core.errors import CoreError


def run(out: Path, *, seed: int = 7, size: int = 1024, resolution: float = 2.0) -> dict[str, object]:
    """Run the demo into `out` (replacing an earlier demo there) and return its summary."""
    from delineate.core.evaluation.overlay import render_overlay, write_overlay
    from delineate.core.evaluation.report import evaluate_files
    from delineate.core.fileio import atomic_write_json
    from delineate.core.parallel import default_workers
    from delineate.core.roads.job import extract_roads, operating_point
    from delineate.core.roads.outputs import write_roads_overlay
    from delineate.core.synth import generate_scene

    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scene = generate_scene(out / "scene", seed=seed, kind="rural", size=size, resolution=resolution,
                           overwrite=True)
    t1 = time.perf_counter()
    params = operating_point("balanced")
    result = extract_roads(scene.image, params=params, workers=default_workers())
    roads = result.graph.write_geojson(out / "roads.geojson", overwrite=True)
    result.graph.write_gpkg(out / "roads.gpkg", overwrite=True)
    write_roads_overlay(out / "roads.png", scene.image, result.graph.lines(), result.graph.crs,
                        graph=result.graph, overwrite=True)
    t2 = time.perf_counter()
    report = evaluate_files(roads, scene.reference, tolerance_m=2 * params.ld.resolution_m,
                            dont_evaluate=scene.dont_evaluate)
    atomic_write_json(out / "report.json", report.to_dict(), overwrite=True)
    overlay = out / "overlay.png"
    if report.match is not None:
        write_overlay(overlay, render_overlay(report.match.pieces(), crs=report.inputs.metric_crs,
                                              report=report, image=scene.image), overwrite=True)
    t3 = time.perf_counter()
    return {
        "scene": str(scene.outdir),
        "image": str(scene.image),
        "reference": str(scene.reference),
        "roads": str(roads),
        "roads_gpkg": str(out / "roads.gpkg"),
        "roads_picture": str(out / "roads.png"),
        "report": str(out / "report.json"),
        "overlay": str(overlay),
        "stage": "graph (LD → SF → SNL), balanced operating point",
        "scores": {"completeness": report.completeness, "correctness": report.correctness,
                   "quality": report.quality,
                   "apls": report.apls.apls if report.apls is not None else None,
                   "tolerance_m": report.inputs.tolerance_m},
        "counts": result.graph.metadata.get("counts"),
        "seconds": {"synth": round(t1 - t0, 2), "roads": round(t2 - t1, 2),
                    "evaluate": round(t3 - t2, 2)},
    }


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m delineate.app.demo [--out DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m delineate.app.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out") / "demo", help="output folder")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    try:
        summary = run(args.out, seed=args.seed)
    except CoreError as err:
        print(f"demo: error: {err}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=2))
    scores = summary["scores"]
    assert isinstance(scores, dict)
    print(f"\nDemo written to {args.out}/: open {summary['overlay']} to see the roads and the errors.")
    print("completeness {completeness:.3f}  correctness {correctness:.3f}  quality {quality:.3f}"
          .format(**{k: (v if v is not None else float('nan')) for k, v in scores.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
