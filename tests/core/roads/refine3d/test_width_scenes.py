"""HRA widths on roads drawn without core.synth: edge profiles, blur, shoulders, contrast, polarity.

The issue's protocol (#29): points every 5 m along the result within 4 m of a
true road, the result's ``width_m`` against the true width; bias (mean signed
error) within ±0.5 m, MAE ≤ 1.0 m, Pearson correlation ≥ 0.8 over roads 4–15 m
wide. Scenes: :mod:`.hra_width_scenes`.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from delineate.core.graph import RoadGraph
from delineate.core.roads.refine3d import refine_3d
from delineate.core.roads.refine3d.ribbon import deblur_width

from .hra_scenes import resampled_copy
from .hra_width_scenes import CASES, WIDTHS, Look, case_scene, draw, scores, truth_graph, width_pairs


def _check(result: RoadGraph, scene) -> dict[str, float]:
    measured, true = width_pairs(result, scene)
    s = scores(measured, true)
    assert s["n"] >= 200 and len(set(true)) == len(WIDTHS), s
    assert abs(s["bias_m"]) <= 0.5, s
    assert s["mae_m"] <= 1.0, s
    assert s["pearson_r"] >= 0.8, s
    return s


@pytest.mark.parametrize("name, res, look", CASES, ids=[f"{n} at {r:g} m" for n, r, _ in CASES])
def test_widths_follow_the_truth(tmp_path, name, res, look):
    scene = case_scene(tmp_path, name, res, look)
    result = refine_3d(truth_graph(scene), [scene.image], dem=scene.dem, dsm=scene.dsm)
    _check(result.graph, scene)
    edges = [d for *_, d in result.graph.edges()]
    assert not any({"width not measured", "unstable width"} & set(d["flags"]) for d in edges)


def test_the_start_width_does_not_matter(tmp_path):
    scene = draw(tmp_path, WIDTHS, res=1.0, size_m=300, look=Look(edge="shoulder", shoulder_m=2.0,
                                                                   shoulder_dn=35, blur_px=0.4), curve_m=6.0)
    out = [refine_3d(truth_graph(scene, width_m=w), [scene.image], dem=scene.dem).graph
           for w in (4.0, 9.4, 20.0)]
    widths = np.array([[d["width_m"] for *_, d in g.edges()] for g in out])
    assert np.ptp(widths, axis=0).max() < 0.3, widths
    np.testing.assert_allclose(widths.mean(axis=0), WIDTHS, atol=0.5)


def test_the_ribbons_outer_edge_is_not_the_road(tmp_path):
    """A verge darker than the road and darker again beyond: the strongest edge pair is the verge's."""
    look = Look(edge="shoulder", shoulder_m=2.5, shoulder_dn=30, road_dn=140, ground_dn=60, blur_px=0.5)
    scene = draw(tmp_path, WIDTHS, res=1.0, size_m=300, look=look, curve_m=5.0, seed=4)
    result = refine_3d(truth_graph(scene), [scene.image], dem=scene.dem)
    s = _check(result.graph, scene)
    assert s["mae_m"] < 0.4


def test_two_images_at_their_own_resolutions(tmp_path):
    look = Look(edge="shoulder", shoulder_m=2.0, shoulder_dn=30, blur_px=0.6, noise_dn=6)
    scene = draw(tmp_path, WIDTHS, res=0.5, size_m=300, look=look, curve_m=6.0, seed=9, trees=2)
    coarse = resampled_copy(scene.image, tmp_path / "coarse.tif", resolution_m=1.25, shift_px=0.37, seed=3)
    result = refine_3d(truth_graph(scene), [scene.image, coarse], dem=scene.dem, dsm=scene.dsm)
    assert result.report["counts"]["images_per_edge_max"] == 2
    both = _check(result.graph, scene)
    # at 1.25 m the 2 m shoulder is 1.6 pixels: merged with the road's edge, it widens the road
    alone = scores(*width_pairs(refine_3d(truth_graph(scene), [coarse], dem=scene.dem, dsm=scene.dsm).graph,
                                scene))
    assert alone["bias_m"] > 0.5 and both["mae_m"] < 0.5 * alone["mae_m"], (both, alone)


def test_a_road_under_canopy_keeps_its_width(tmp_path):
    """Crowns over a third of the roads (dark texture in the image, 14 m in the DSM): those samples are
    left out, so the crowns' edges do not become the road's."""
    scene = draw(tmp_path, WIDTHS, res=1.0, size_m=300, look=Look(blur_px=0.6), curve_m=6.0, seed=2, trees=12)
    result = refine_3d(truth_graph(scene), [scene.image], dem=scene.dem, dsm=scene.dsm)
    assert max(d["occluded_fraction"] for *_, d in result.graph.edges()) > 0.15
    _check(result.graph, scene)


def test_no_contrast_is_not_a_measured_width(tmp_path):
    """A road 2 grey levels off its surroundings under noise of 4: no width is claimed from the image."""
    look = Look(road_dn=92, ground_dn=90, noise_dn=4, texture_dn=3, blur_px=0.8)
    scene = draw(tmp_path, [6.0, 9.0, 12.0], res=1.0, size_m=240, look=look, seed=5)
    result = refine_3d(truth_graph(scene), [scene.image], dem=scene.dem)
    for *_, d in result.graph.edges():
        assert d["width_m"] is None or {"width not measured", "low contrast"} & set(d["flags"]) \
            or d["width_iqr_m"] > 1.5, d


def test_deblur_beyond_its_table_is_the_identity():
    np.testing.assert_allclose(deblur_width(np.array([30.0, 45.0, 120.0]), 1.0), [30.0, 45.0, 120.0],
                               atol=0.05)
    np.testing.assert_allclose(deblur_width(np.array([15.0]), 0.3), [15.0], atol=0.02)


def test_the_cli_with_dem_and_dsm(tmp_path):
    """``delineate roads image.tif --dem dem.tif --dsm dsm.tif`` from the line detector's graph."""
    look = Look(edge="shoulder", shoulder_m=2.0, shoulder_dn=30, blur_px=0.5, noise_dn=4)
    widths = [5.0, 6.7, 7.3, 9.0, 11.0]
    scene = draw(tmp_path, widths, res=1.0, size_m=360, look=look, curve_m=6.0, seed=2, trees=2)
    out = tmp_path / "roads.geojson"
    r = subprocess.run([sys.executable, "-m", "delineate.app.cli", "roads", str(scene.image), "--detector",
                        "classic", "--dem", str(scene.dem), "--dsm", str(scene.dsm), "-o", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stderr.strip().splitlines()[-1])
    assert summary["hra"]["counts"]["edges"] >= 3
    measured, true = width_pairs(RoadGraph.read_geojson(out), scene)
    s = scores(measured, true)
    assert s["n"] >= 150 and len(set(true)) >= 4, s
    assert abs(s["bias_m"]) <= 0.5 and s["mae_m"] <= 1.0 and s["pearson_r"] >= 0.8, s
