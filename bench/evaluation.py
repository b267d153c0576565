"""Benchmark of core.evaluation.evaluate on synthetic road networks of growing size.

Each network is a jittered grid of 100 m blocks (every block side bent at its
middle), evaluated against a perturbed copy: vertices moved by N(0, 1.5 m),
5 % of the roads dropped, 3 % spurious roads added, every tenth road split in
two. Prints JSON: per size the median of 3 runs (and the parts' timings of the
median run), and the growth ratio of the time between consecutive sizes.

    python bench/evaluation.py [--sizes 10 100 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time
from itertools import pairwise

import numpy as np
import shapely

from delineate.core.evaluation import evaluate

BLOCK_M = 100.0


def grid_network(km: float, rng: np.random.Generator) -> tuple[np.ndarray, list[tuple]]:
    """A jittered grid with about `km` kilometres of road: node array and (a, b, bend) edges."""
    n = max(2, round(math.sqrt(km * 1000.0 / (2 * BLOCK_M))))
    xs = np.arange(n + 1) * BLOCK_M
    nodes = np.stack(np.meshgrid(xs, xs), -1) + rng.normal(0, 5.0, (n + 1, n + 1, 2))
    edges = [(a, b, rng.normal(0, 3.0, 2)) for i in range(n + 1) for j in range(n)
             for a, b in (((i, j), (i, j + 1)), ((j, i), (j + 1, i)))]
    return nodes, edges


def as_lines(nodes: np.ndarray, edges: list[tuple], bend_noise: np.ndarray | None = None,
             ) -> list[shapely.LineString]:
    """One bent line per edge; the bend point moved by `bend_noise` rows if given."""
    out = []
    for k, (a, b, bend) in enumerate(edges):
        pa, pb = nodes[a], nodes[b]
        mid = 0.5 * (pa + pb) + bend + (bend_noise[k] if bend_noise is not None else 0.0)
        out.append(shapely.LineString([pa, mid, pb]))
    return out


def perturbed(nodes: np.ndarray, edges: list[tuple], rng: np.random.Generator,
              ) -> list[shapely.LineString]:
    """A derived-looking copy: noisy vertices (shared at junctions), missing, spurious, split roads."""
    moved = nodes + rng.normal(0, 1.5, nodes.shape)
    lines = as_lines(moved, edges, rng.normal(0, 1.5, (len(edges), 2)))
    out = []
    for k, line in enumerate(lines):
        if rng.random() < 0.05:
            continue
        if k % 10 == 0:
            coords = np.asarray(line.coords)
            out += [shapely.LineString(coords[:2]), shapely.LineString(coords[1:])]
        else:
            out.append(line)
    xmin, ymin = nodes.reshape(-1, 2).min(axis=0)
    xmax, ymax = nodes.reshape(-1, 2).max(axis=0)
    for _ in range(int(0.03 * len(lines))):
        start = rng.uniform([xmin, ymin], [xmax, ymax])
        angle = rng.uniform(0, 2 * math.pi)
        out.append(shapely.LineString([start, start + 40.0 * np.array([math.cos(angle),
                                                                        math.sin(angle)])]))
    return out


def run(km: float, repeat: int) -> dict[str, object]:
    rng = np.random.default_rng(int(km))
    nodes, edges = grid_network(km, rng)
    reference = as_lines(nodes, edges)
    derived = perturbed(nodes, edges, rng)
    times, reports = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        reports.append(evaluate(derived, reference))
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    rep = reports[times.index(sorted(times)[len(times) // 2])]
    return {
        "km_target": km,
        "reference_km": round(rep.buffer.reference_m / 1000.0, 3),
        "reference_lines": len(reference), "derived_lines": len(derived),
        "median_s": round(median, 4), "times_s": [round(t, 4) for t in times],
        "parts_s": dict(rep.timings_s),
        "completeness": rep.completeness, "correctness": rep.correctness,
        "quality": rep.quality, "apls": rep.apls.apls if rep.apls else None,
        "apls_control_points_used": rep.apls.gt_onto_proposal.used if rep.apls else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[10.0, 100.0, 1000.0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    runs = [run(km, args.repeat) for km in args.sizes]
    growth = {f"{b['km_target']:g}/{a['km_target']:g}": round(b["median_s"] / a["median_s"], 3)
              for a, b in pairwise(runs)}
    print(json.dumps({"benchmark": "delineate.core.evaluation.evaluate", "repeat": args.repeat,
                      "python": platform.python_version(), "cpus": os.cpu_count(),
                      "runs": runs, "growth_ratio": growth}, indent=2))


if __name__ == "__main__":
    main()
