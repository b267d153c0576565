"""Benchmark: how many editing actions bring an automatic result to 0.98 / 0.98.

The paper's measure of success is human time: at Ft. Benning 280 minutes of
manual digitising became under 3 minutes of editing (report Appendix 1 §7).
A scripted editor plays the user: while correctness is below 0.98 it deletes
the edge that is most false; while completeness is below 0.98 it traces the
longest missed piece of road with the tracing tool — two clicks at its ends,
and one more click (at the middle of the worst stretch) whenever the trace
strays beyond the tolerance. Every click and every deletion is an action.
The comparison: the vertices a person would digitise for the reference by
hand (the reference generalised at 1 m — every bend needs a click).

    .venv/bin/python bench/editing.py [--seeds 3] [--target 0.98]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import shapely

REPO = Path(__file__).resolve().parents[1]
CACHE = REPO / "out" / "bench" / "editing"


def _scene(seed: int) -> Path:
    from delineate.core.synth import generate_scene

    out = CACHE / f"rural_{seed}"
    if not (out / "scene.json").exists():
        generate_scene(out, seed=seed, kind="rural", size=1024, resolution=2.0, overwrite=True)
    return out


def _trace_piece(image: Path, piece: shapely.LineString, tol: float) -> tuple[shapely.LineString, int]:
    """Trace a missed piece with as few clicks as keep it within `tol`; returns the line and clicks."""
    from delineate.core.errors import InvalidInputError
    from delineate.core.roads.tracing import trace

    fractions = [0.0, 1.0]
    for _ in range(6):
        clicks = [piece.interpolate(f, normalized=True) for f in fractions]
        try:
            line = trace(str(image), [(p.x, p.y) for p in clicks]).line
        except InvalidInputError:
            return piece, len(fractions)
        samples = np.linspace(0, 1, 60)
        dev = np.array([piece.distance(line.interpolate(f, normalized=True)) for f in samples])
        if dev.max() <= tol:
            return line, len(fractions)
        worst = float(samples[int(np.argmax(dev))])
        fractions = sorted({*fractions, worst})
    return line, len(fractions)


def _remove_false(session: Any, fp: shapely.LineString) -> int:
    """Delete a false piece of road: the whole edge if it is mostly false, else cut it off first."""
    zone = fp.buffer(1.0)
    *_, d = max(session.current.edges(), key=lambda e: e[3]["geometry"].intersection(zone).length)
    geom = d["geometry"]
    if geom.intersection(zone).length >= 0.6 * geom.length:
        session.delete_edge(int(d["edge_id"]))
        return 1
    clicks = 1
    eid = int(d["edge_id"])
    for end in (fp.coords[0], fp.coords[-1]):  # cut at the false piece's ends that are inside the edge
        at = geom.project(shapely.Point(end))
        if 1.0 < at < geom.length - 1.0:
            session.split_edge(eid, end)
            clicks += 1
            g = session.current
            eid = int(max(g.edges(), key=lambda e: e[3]["geometry"].intersection(zone).length)[3]["edge_id"])
    session.delete_edge(eid)
    return clicks


def edit_scene(seed: int, *, target: float, tol: float, max_actions: int) -> dict[str, Any]:
    from delineate.core.evaluation import evaluate
    from delineate.core.roads.editing import EditSession
    from delineate.core.roads.job import extract_roads, operating_point
    from delineate.core.vector import read_lines, read_polygons, reproject

    sc = _scene(seed)
    auto = extract_roads(sc / "image.tif", params=operating_point("balanced")).graph
    ref_fc = read_lines(sc / "reference.geojson")
    ref = reproject(ref_fc.geometries, ref_fc.crs, auto.crs)
    dont_fc = read_polygons(sc / "dont_evaluate.geojson")
    dont = reproject(dont_fc.geometries, dont_fc.crs, auto.crs)
    session = EditSession.start(auto)
    actions, history = 0, []
    t0 = time.perf_counter()
    while True:
        rep = evaluate(session.current.lines(), ref, tolerance_m=tol, dont_evaluate=dont, with_apls=False,
                       metric_crs=auto.crs)
        history.append((actions, rep.completeness, rep.correctness))
        if (rep.completeness or 0) >= target and (rep.correctness or 0) >= target:
            break
        if actions >= max_actions:
            break
        pieces = rep.match.pieces()
        fps = sorted((g for g in pieces.fp if g.length >= tol), key=lambda g: -g.length)
        fns = sorted((g for g in pieces.fn if g.length >= 2 * tol), key=lambda g: -g.length)
        if (rep.correctness or 0) < target and fps:
            actions += _remove_false(session, fps[0])
            continue
        if not fns:
            break
        line, clicks = _trace_piece(sc / "image.tif", fns[0], tol / 2)
        session.add_line(line)
        actions += clicks
    digitise = sum(len(g.simplify(1.0).coords) for g in ref)
    first, last = history[0], history[-1]
    return {"seed": seed, "automatic": {"completeness": first[1], "correctness": first[2]},
            "edited": {"completeness": last[1], "correctness": last[2]}, "actions": actions,
            "edits": session.version, "digitise_vertices": digitise,
            "action_ratio": round(actions / max(digitise, 1), 4),
            "reached_target": (last[1] or 0) >= target and (last[2] or 0) >= target,
            "seconds": round(time.perf_counter() - t0, 1)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--target", type=float, default=0.98)
    parser.add_argument("--tolerance-m", type=float, default=8.0)
    parser.add_argument("--max-actions", type=int, default=400)
    args = parser.parse_args()
    rows = []
    for seed in range(1, args.seeds + 1):
        row = edit_scene(seed, target=args.target, tol=args.tolerance_m, max_actions=args.max_actions)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr)
    total_actions = sum(r["actions"] for r in rows)
    total_vertices = sum(r["digitise_vertices"] for r in rows)
    print(json.dumps({"target": args.target, "tolerance_m": args.tolerance_m, "scenes": rows,
                      "total_actions": total_actions, "total_digitise_vertices": total_vertices,
                      "action_ratio": round(total_actions / max(total_vertices, 1), 4)}, indent=2))


if __name__ == "__main__":
    main()
