"""bench/report.py: docs/benchmarks.md and the README's accuracy table from bench/results/*.json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPORT = Path(__file__).resolve().parents[1] / "bench" / "report.py"


def _scores(c: float, r: float, q: float, apls: float, jr: float) -> dict[str, float]:
    return {"completeness": c, "correctness": r, "quality": q, "apls": apls, "junction_recall": jr}


def _accuracy(first_seed: int, *, kinds: tuple[str, ...], real: bool) -> dict:
    synthetic = {}
    for i, kind in enumerate(kinds):
        graph = _scores(0.9012 - i / 10, 0.95, 0.8766, 0.7, 0.8)
        synthetic[kind] = {"mean_segments": _scores(0.8, 0.9, 0.7, 0.1, 0.3), "mean_graph": graph,
                           "scenes": [{"segments": _scores(0.8, 0.9, 0.7, 0.1, 0.3), "graph": graph,
                                       "seconds": 0.35, "edges": 30, "seed": first_seed}]}
    out = {"resolution_m": 4.0, "tolerance_m": 8.0, "operating_point": "balanced",
           "second_resolution_m": None, "seeds": [first_seed, first_seed + 9], "synthetic": synthetic}
    if real:
        def tile(c8: float, base_c: float) -> dict:
            at4 = _scores(0.3, 0.2, 0.1, 0.05, 0.0)
            return {"2m_complete": {"segments": at4, "graph": at4, "seconds": 1.0, "edges": 400,
                                    "graph_at_8m": _scores(c8, 0.3, 0.2, 0.06, 0.2)},
                    "4m_balanced": {"segments": at4, "graph": _scores(0.2, 0.7, 0.15, 0.02, 0.0),
                                    "seconds": 0.4, "edges": 11},
                    "skimage_baseline": _scores(base_c, 0.15, 0.12, 0.004, 0.06)}
        out["real"] = {"massachusetts/a": tile(0.381, 0.7), "massachusetts/b": tile(0.679, 0.83),
                       "spacenet_vegas0": {**tile(0.16, 0.0004), "note": "a 0.3 m chip"}}
    return out


LD = {"resolution_m": 4.0, "scaling": [
    {"image": "rural_1024_4m", "stage": "segments", "workers": 2, "runs": 3, "median_wall_s": 1.25,
     "walls_s": [1.2, 1.25, 1.3], "ld_pixels": 1048576, "median_mpx_per_s": 0.84, "peak_rss_mb": 250.0,
     "workers_peak_rss_mb": 180.0, "road_segs": 321, "edges": None}],
    "time_ratios": {}, "graph_time_ratios": {}}

README = "# Project\n\nIntro.\n\n<!-- accuracy:begin -->\nan old table\n<!-- accuracy:end -->\n\nMore text.\n"


def _run(tmp_path: Path, results: dict[str, dict], readme: str = README) -> subprocess.CompletedProcess:
    folder = tmp_path / "results"
    folder.mkdir(exist_ok=True)
    for name, data in results.items():
        (folder / f"{name}.json").write_text(json.dumps(data))
    (tmp_path / "README.md").write_text(readme)
    return subprocess.run([sys.executable, str(REPORT), "--results", str(folder),
                           "--doc", str(tmp_path / "docs" / "benchmarks.md"),
                           "--readme", str(tmp_path / "README.md")], capture_output=True, text=True)


def _row(text: str, start: str) -> list[str]:
    """The cells of the first table row of `text` whose first cell starts with `start`."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0].startswith(start):
            return cells
    raise AssertionError(f"no row starting {start!r} in:\n{text}")


def test_the_readme_table_is_written_between_the_markers_from_the_json(tmp_path: Path) -> None:
    results = {"accuracy": _accuracy(1, kinds=("rural", "grid", "mountain"), real=True),
               "accuracy_heldout": _accuracy(11, kinds=("rural",), real=False)}
    done = _run(tmp_path, results)
    assert done.returncode == 0, done.stderr
    readme = (tmp_path / "README.md").read_text()
    assert readme.startswith("# Project\n\nIntro.\n\n<!-- accuracy:begin -->\n")
    assert readme.endswith("\n<!-- accuracy:end -->\n\nMore text.\n")
    assert "an old table" not in readme
    block = readme.split("<!-- accuracy:begin -->")[1].split("<!-- accuracy:end -->")[0]
    assert _row(block, "10 synthetic rural scenes (seeds 1–10)")[1:] == [
        "4 m balanced", "8 m", "0.901", "0.950", "0.925", "0.877", "0.700", "0.800"]  # F1 from c and r
    assert _row(block, "10 held-out rural scenes (seeds 11–20")[3] == "0.901"
    assert _row(block, "10 synthetic grid")[3] == "0.801"
    assert _row(block, "10 synthetic mountain")[3] == "0.701"
    mass = _row(block, "2 Massachusetts")
    assert mass[1:4] == ["2 m complete", "8 m", "0.381–0.679"]  # scored at 8 m, a range over the tiles
    lines = block.splitlines()
    baseline = lines[lines.index("| " + " | ".join(mass) + " |") + 1]
    assert "scikit-image skeleton baseline" in baseline and "0.700–0.830" in baseline
    vegas = _row(block, "SpaceNet Las Vegas")
    assert vegas[3] == "0.160"
    assert "<0.001" in lines[lines.index("| " + " | ".join(vegas) + " |") + 1]  # the baseline's 0.0004


def test_the_defaults_on_fine_scenes_get_their_own_rows(tmp_path: Path) -> None:
    fine = _accuracy(11, kinds=("rural", "grid"), real=False)
    fine.update(resolution_m=None, scene_resolution_m=1.0, seeds=[11, 15])
    for block in fine["synthetic"].values():
        for scene in block["scenes"]:
            scene.update(detector="learned", ld_resolution_m=1.0)
    done = _run(tmp_path, {"accuracy": _accuracy(1, kinds=("rural",), real=False), "accuracy_fine": fine})
    assert done.returncode == 0, done.stderr
    readme = (tmp_path / "README.md").read_text()
    assert _row(readme, "5 synthetic rural scenes at 1 m (seeds 11–15)")[1:4] == [
        "defaults (learned detector, 1 m)", "8 m", "0.901"]
    assert _row(readme, "5 synthetic grid scenes at 1 m")[3] == "0.801"
    doc = (tmp_path / "docs" / "benchmarks.md").read_text()
    assert "### accuracy_fine: defaults (learned detector, 1 m), scenes drawn at 1 m, tolerance 8 m" in doc
    assert "## accuracy_fine\n" not in doc  # not also as an unknown benchmark
    # without its results the README says how to make them
    (tmp_path / "again").mkdir()
    done = _run(tmp_path / "again", {"accuracy": _accuracy(1, kinds=("rural",), real=False)})
    assert "not run: `make bench-accuracy_fine`" in (tmp_path / "again" / "README.md").read_text()


def test_the_benchmarks_document_has_every_section_and_says_what_was_not_run(tmp_path: Path) -> None:
    results = {"accuracy": _accuracy(1, kinds=("rural",), real=True), "ld": LD,
               "newbench": {"answer": 42, "nested": {"ok": True}}}
    done = _run(tmp_path, results)
    assert done.returncode == 0, done.stderr
    doc = (tmp_path / "docs" / "benchmarks.md").read_text()
    for title in ("## Accuracy", "## LD speed", "## Reading a huge orthophoto", "## High-resolution analysis",
                  "## Stereo", "## Service throughput", "## Editing effort", "## Evaluation speed",
                  "## newbench"):
        assert title in doc
    ld = doc.split("## LD speed")[1].split("\n## ")[0]
    assert _row(ld, "rural_1024_4m")[1:6] == ["segments", "2", "3", "1.250", "1048576"]
    stereo = doc.split("## Stereo")[1].split("\n## ")[0]
    assert "Not run." in stereo
    assert "`accuracy_heldout.json`: not run." in doc
    assert _row(doc, "`nested.ok`")[1] == "yes"
    tile = doc.split("Real tiles")[1]
    assert _row(tile, "massachusetts/a")[1:3] == ["2 m complete", "segments"]
    readme = (tmp_path / "README.md").read_text()
    assert "not run: `make bench-accuracy_heldout`" in readme


def test_a_second_run_changes_nothing_and_new_figures_replace_old_ones(tmp_path: Path) -> None:
    acc = _accuracy(1, kinds=("rural",), real=False)
    assert _run(tmp_path, {"accuracy": acc}).returncode == 0
    first = (tmp_path / "README.md").read_text()
    (tmp_path / "README.md").write_text(first)
    subprocess.run([sys.executable, str(REPORT), "--results", str(tmp_path / "results"), "--doc",
                    str(tmp_path / "docs" / "benchmarks.md"), "--readme", str(tmp_path / "README.md")],
                   check=True, capture_output=True)
    assert (tmp_path / "README.md").read_text() == first
    acc["synthetic"]["rural"]["mean_graph"]["completeness"] = 0.5
    assert _run(tmp_path, {"accuracy": acc}, readme=first).returncode == 0
    assert _row((tmp_path / "README.md").read_text(), "10 synthetic rural")[3] == "0.500"


def test_without_accuracy_results_the_table_says_so(tmp_path: Path) -> None:
    assert _run(tmp_path, {}).returncode == 0
    readme = (tmp_path / "README.md").read_text()
    assert "Not run yet: `make bench-accuracy`" in readme
    assert (tmp_path / "docs" / "benchmarks.md").read_text().count("Not run.") >= 7


BEGIN, END = "<!-- accuracy:begin -->\n", "<!-- accuracy:end -->\n"


def _real_row(f1: float, apls: float, **extra: object) -> dict:
    return {"completeness": 0.9, "correctness": 0.8, "f1": f1, "quality": 0.7, "apls": apls,
            "junction_recall": 0.5, **extra}


def test_real_imagery_comes_first_and_replaces_the_real_rows_of_accuracy(tmp_path: Path) -> None:
    def tile(f1: float) -> dict:
        return {"default": _real_row(f1, 0.6, detector="learned", resolution_m=2.0, edges=40, seconds=3.0,
                                     confidence={"confident_correct": 0.93, "wrong_flagged_dubious": 0.71,
                                                 "right_flagged_dubious": 0.2}),
                "classic": _real_row(0.3, 0.05, detector="classic", resolution_m=4.0),
                "naive": _real_row(0.8, 0.4), "skimage_baseline": _real_row(0.35, 0.01), "beats_naive": True}
    real = {"tolerance_m": 8.0, "model": {"path": "/x/roads_1m.onnx", "version": "v1", "resolution_m": 1.0,
                                          "threshold": 0.4},
            "tiles": {"massachusetts/a": tile(0.86), "massachusetts/b": tile(0.91),
                      "spacenet_vegas0": tile(0.72),
                      "training-val/cil/x": {k: v for k, v in tile(0.7).items() if k != "skimage_baseline"}},
            "training_validation_mean": {"default": _real_row(0.7, 0.5), "classic": _real_row(0.2, 0.1),
                                         "naive": _real_row(0.6, 0.3)},
            "training_validation_beats_naive": 1.0,
            "throughput": {"image": "a.tif", "working_pixels": 10, "runs": 3, "median_wall_s": 1.0,
                           "median_mpx_per_s": 2.5}}
    done = _run(tmp_path, {"realdata": real, "accuracy": _accuracy(1, kinds=("rural",), real=True)})
    assert done.returncode == 0, done.stderr
    block = (tmp_path / "README.md").read_text().split(BEGIN)[1].split(END)[0]
    rows = [line for line in block.splitlines() if line.startswith("| ") and not line.startswith("| data")]
    assert rows[0].startswith("| 2 public Massachusetts tiles (1 m suburban) | defaults (learned detector,")
    assert _row(block, "2 public Massachusetts")[5] == "0.860–0.910"
    assert "naive model" in rows[1] and "classic detector" in rows[2] and "scikit-image" in rows[3]
    assert "held-out training tiles" not in block  # they chose the learned table: docs/benchmarks.md only
    assert "2 m complete" not in block  # accuracy.json's real rows give way to realdata.json's
    doc = (tmp_path / "docs" / "benchmarks.md").read_text()
    assert doc.index("## Real imagery") < doc.index("## Accuracy")
    assert _row(doc, "1 held-out training tiles (mean)")[5] == "0.700"
    real = doc.split("## Real imagery")[1]
    assert _row(real, "massachusetts/a")[-5:] == ["0.930", "0.710", "0.200", "40", "3.000"]
    assert "2.500 Mpx/s" in doc


@pytest.mark.parametrize("readme", ["# no markers\n", END + BEGIN, BEGIN + BEGIN + END])
def test_a_readme_without_one_pair_of_markers_is_refused_and_left_alone(tmp_path: Path, readme: str) -> None:
    done = _run(tmp_path, {"ld": LD}, readme=readme)
    assert done.returncode == 2
    assert "accuracy:begin" in done.stderr and done.stderr.count("\n") == 1
    assert (tmp_path / "README.md").read_text() == readme
    assert not (tmp_path / "docs").exists()
