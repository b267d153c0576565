"""Write docs/benchmarks.md and the README's accuracy table from bench/results/*.json.

Every figure in those two places comes from a benchmark's JSON (``make bench``
writes them, one file per benchmark; ``NAME.meta.json`` beside each holds the
command and its wall time), so none is typed by hand. A benchmark whose JSON
is missing gets a section saying it was not run; a JSON this script has no
section for is listed key by key.

    .venv/bin/python bench/report.py [--results bench/results] [--doc docs/benchmarks.md]
        [--readme README.md]

The README's table goes between the lines ``<!-- accuracy:begin -->`` and
``<!-- accuracy:end -->``; a README without them is refused (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- accuracy:begin -->", "<!-- accuracy:end -->"
SCORES = ("completeness", "correctness", "f1", "quality", "apls", "junction_recall")
SCORE_HEADERS = ["completeness", "correctness", "F1", "quality", "APLS", "junction recall"]

Results = dict[str, Any]


# ---------------------------------------------------------------------------- formatting


def fmt(value: Any, digits: int | None = None) -> str:
    """A table cell, None as "–".

    A float gets `digits` decimals; by default 3 under 10 (scores, seconds),
    1 under 100 and none above. A non-zero value that would show as 0 is
    "<0.001".
    """
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if digits is None:
            digits = 3 if abs(value) < 10 else 1 if abs(value) < 100 else 0
        if value != 0 and abs(value) < 0.5 * 10**-digits:
            return f"<{10**-digits:.{digits}f}"
        return f"{value:.{digits}f}"
    if isinstance(value, list | tuple):
        return ", ".join(fmt(v, digits) for v in value)
    return str(value)


def span(values: Sequence[Any], digits: int | None = None) -> str:
    """One value, or the range "lo–hi" of several (None left out)."""
    vals = [v for v in values if v is not None]
    if not vals:
        return "–"
    lo, hi = fmt(min(vals), digits), fmt(max(vals), digits)
    return lo if lo == hi else f"{lo}–{hi}"


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A Markdown table; cells that are not strings go through :func:`fmt`."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for row in rows:
        lines.append("| " + " | ".join(c if isinstance(c, str) else fmt(c) for c in row) + " |")
    return "\n".join(lines)


def medians(repeat: Any) -> str:
    """ "medians of 3 runs", or "one run" when there was one."""
    return "one run" if repeat == 1 else f"medians of {repeat} runs"


def f1(s: dict[str, Any]) -> float | None:
    """F1 of completeness and correctness (the block's own when it has one)."""
    if s.get("f1") is not None:
        return float(s["f1"])
    c, r = s.get("completeness"), s.get("correctness")
    if c is None or r is None:
        return None
    return 0.0 if c + r == 0 else 2 * c * r / (c + r)


def scores(s: dict[str, Any] | None) -> list[Any]:
    """The scores of an evaluation block, in :data:`SCORES` order (F1 from the other two if absent)."""
    if s is None:
        return [None] * len(SCORES)
    return [f1(s) if k == "f1" else s.get(k) for k in SCORES]


# ---------------------------------------------------------------------------- accuracy


def _at_8m(row: dict[str, Any]) -> dict[str, Any]:
    """A setting's graph scored at 8 m (the baseline's tolerance): 2 m runs carry it apart."""
    return row.get("graph_at_8m", row["graph"])


def _setting(key: str) -> str:
    """ "2m_complete" → "2 m complete"."""
    res, _, point = key.partition("_")
    return f"{res.removesuffix('m')} m {point}"


def _synthetic_label(acc: Results, kind: str) -> str:
    first, last = acc["seeds"]
    return f"{last - first + 1} synthetic {kind} scenes (seeds {first}–{last})"


def _run_setting(acc: Results) -> str:
    if acc.get("resolution_m") is None:  # a --defaults run: what `auto` picked, from its scenes
        picked = {(sc.get("detector"), sc.get("ld_resolution_m"))
                  for block in acc.get("synthetic", {}).values() for sc in block.get("scenes", [])}
        if len(picked) == 1:
            detector, res = picked.pop()
            name = "classic detector" if detector == "classic" else "learned detector"
            return f"defaults ({name}, {res:g} m)"
        return "defaults"
    out = f"{acc['resolution_m']:g} m {acc['operating_point']}"
    if acc.get("second_resolution_m"):
        out += f" + {acc['second_resolution_m']:g} m"
    return out


def _real_tiles(acc: Results, prefix: str) -> list[dict[str, Any]]:
    real = acc.get("real") or {}
    return [v for k, v in real.items() if k.startswith(prefix) and isinstance(v, dict)]


def fine_rows(fine: Results | None) -> list[list[Any]]:
    """The README's rows of the defaults on scenes drawn at a finer resolution."""
    if fine is None:
        return [["synthetic scenes drawn at 1 m", "not run: `make bench-accuracy_fine`", "",
                 *[""] * len(SCORES)]]
    first, last = fine["seeds"]
    return [[f"{last - first + 1} synthetic {kind} scenes at {fine['scene_resolution_m']:g} m "
             f"(seeds {first}–{last})", _run_setting(fine), f"{fine['tolerance_m']:g} m",
             *scores(block["mean_graph"])] for kind, block in fine.get("synthetic", {}).items()]


def accuracy_rows(acc: Results | None, heldout: Results | None) -> list[list[Any]]:
    """The README's rows: rural, held-out rural, grid, mountain, Massachusetts, Vegas."""
    rows: list[list[Any]] = []
    if acc is None:
        return rows
    synth = acc.get("synthetic", {})
    tol = f"{acc['tolerance_m']:g} m"
    if "rural" in synth:
        rows.append([_synthetic_label(acc, "rural"), _run_setting(acc), tol,
                     *scores(synth["rural"]["mean_graph"])])
    if heldout is None:
        rows.append(["held-out rural scenes (seeds 11–20, never tuned on)", "not run: "
                     "`make bench-accuracy_heldout`", "", *[""] * len(SCORES)])
    elif "rural" in heldout.get("synthetic", {}):
        first, last = heldout["seeds"]
        rows.append([f"{last - first + 1} held-out rural scenes (seeds {first}–{last}, never tuned on)",
                     _run_setting(heldout), f"{heldout['tolerance_m']:g} m",
                     *scores(heldout["synthetic"]["rural"]["mean_graph"])])
    for kind in ("grid", "mountain"):
        if kind in synth:
            rows.append([_synthetic_label(acc, kind), _run_setting(acc), tol,
                         *scores(synth[kind]["mean_graph"])])
    real_sets = (("massachusetts/", "Massachusetts tiles (1 m suburban)", "2m_complete"),
                 ("spacenet_vegas", "SpaceNet Las Vegas chip (0.3 m, 390 m)", "2m_complete"))
    for prefix, label, setting in real_sets:
        tiles = [t for t in _real_tiles(acc, prefix) if setting in t]
        if not tiles:
            continue
        n = f"{len(tiles)} " if len(tiles) > 1 else ""
        ours = [scores(_at_8m(t[setting])) for t in tiles]
        base = [scores(t.get("skimage_baseline")) for t in tiles]
        rows.append([f"{n}{label}", _setting(setting), "8 m",
                     *(span(col) for col in zip(*ours, strict=True))])
        rows.append(["", "scikit-image skeleton baseline", "8 m",
                     *(span(col) for col in zip(*base, strict=True))])
    return rows


REALDATA_SETS = (("massachusetts/", "public Massachusetts tiles (1 m suburban)"),
                 ("spacenet_vegas", "SpaceNet Las Vegas chip (0.3 m urban)"))
REALDATA_ROWS = (("default", "defaults"), ("views8", "defaults, `--views 8`"),
                 ("naive", "naive model (threshold + skeleton)"),
                 ("classic", "classic detector, 4 m balanced"),
                 ("skimage_baseline", "scikit-image skeleton baseline"))


def _detector_label(row: dict[str, Any]) -> str:
    return f"defaults ({row.get('detector', '?')} detector, {fmt(row.get('resolution_m'), 0)} m)"


def realdata_rows(real: Results | None, *, with_training: bool = False) -> list[list[Any]]:
    """Rows of the real tiles never trained or tuned on (and the training tiles' validation split)."""
    if not real or "tiles" not in real:
        return []
    rows: list[list[Any]] = []
    tiles = real["tiles"]
    for prefix, label in REALDATA_SETS:
        group = [t for name, t in tiles.items() if name.startswith(prefix)]
        if not group:
            continue
        n = f"{len(group)} " if len(group) > 1 else ""
        for key, setting in REALDATA_ROWS:
            blocks = [t[key] for t in group if key in t]
            if not blocks:
                continue
            name = _detector_label(blocks[0]) if key == "default" else setting
            rows.append([f"{n}{label}" if key == "default" else "", name, "8 m",
                         *(span(col) for col in zip(*[scores(b) for b in blocks], strict=True))])
    mean = real.get("training_validation_mean")
    if mean and with_training:
        n = sum(1 for name in tiles if name.startswith("training-val/"))
        for key, setting in REALDATA_ROWS[:4]:
            if key in mean:
                rows.append([f"{n} held-out training tiles (mean)" if key == "default" else "",
                             "defaults" if key == "default" else setting, "8 m", *scores(mean[key])])
    return rows


def readme_table(results: dict[str, Results]) -> str:
    """The block that goes between the README's markers."""
    acc = results.get("accuracy")
    if results.get("realdata") and acc is not None:  # the real tiles are in realdata.json
        acc = {**acc, "real": {}}
    rows = realdata_rows(results.get("realdata")) + accuracy_rows(acc, results.get("accuracy_heldout"))
    if rows:
        rows += fine_rows(results.get("accuracy_fine"))
    if not rows:
        return "_Not run yet: `make bench-accuracy` writes bench/results/accuracy.json._"
    note = ("Road graph against the reference; ranges are over the tiles of a row. Generated by "
            "`bench/report.py` from `bench/results/realdata.json` and `accuracy*.json`; details in "
            "[docs/benchmarks.md](docs/benchmarks.md).")
    return table(["data", "setting", "tolerance", *SCORE_HEADERS], rows) + "\n\n" + note


def section_accuracy(results: dict[str, Results]) -> list[str]:
    out = ["## Accuracy (`bench/accuracy.py`)", ""]
    acc, held, fine = (results.get(n) for n in ("accuracy", "accuracy_heldout", "accuracy_fine"))
    if acc is None and held is None and fine is None:
        return [*out, "Not run.", ""]
    out += ["The road graph and, before linking, the road-segs (`segments`), scored against the "
            "reference (quality and APLS as the evaluation report defines them; junction recall: "
            "true junctions with a graph junction within the tolerance).", ""]
    for name, data in (("accuracy", acc), ("accuracy_heldout", held), ("accuracy_fine", fine)):
        if data is None:
            out += [f"`{name}.json`: not run.", ""]
            continue
        drawn = f", scenes drawn at {data.get('scene_resolution_m', 2.0):g} m"
        out += [f"### {name}: {_run_setting(data)}{drawn}, tolerance {data['tolerance_m']:g} m, "
                f"seeds {data['seeds'][0]}–{data['seeds'][1]}", "", *meta_line(results, name)]
        rows = []
        for kind, block in data.get("synthetic", {}).items():
            for stage in ("segments", "graph"):
                rows.append([kind, stage, *scores(block[f"mean_{stage}"])])
        if rows:
            out += ["Means over the scenes:", "", table(["kind", "stage", *SCORE_HEADERS], rows), ""]
        for kind, block in data.get("synthetic", {}).items():
            per = [[sc.get("seed"), *scores(sc["graph"]), sc.get("edges"), fmt(sc.get("seconds"), 2)]
                   for sc in block.get("scenes", [])]
            if per:
                out += [f"Per scene, {kind} (graph):", "",
                        table(["seed", *SCORE_HEADERS, "edges", "seconds"], per), ""]
        out += real_section(data.get("real"))
    return out


def real_section(real: dict[str, Any] | None) -> list[str]:
    if real is None:
        return []
    if "skipped" in real:
        return [f"Real tiles: skipped ({real['skipped']}).", ""]
    rows = []
    for tile, block in real.items():
        for key, row in block.items():
            if key == "note" or not isinstance(row, dict):
                continue
            if key == "skimage_baseline":
                rows.append([tile, "scikit-image skeleton baseline", "graph at 8 m", *scores(row),
                             None, None])
                continue
            rows.append([tile, _setting(key), "segments", *scores(row["segments"]), None, None])
            rows.append([tile, _setting(key), "graph", *scores(row["graph"]), row.get("edges"),
                         fmt(row.get("seconds"), 2)])
            if "graph_at_8m" in row:
                rows.append([tile, _setting(key), "graph at 8 m", *scores(row["graph_at_8m"]), None, None])
    notes = [f"* {tile}: {block['note']}" for tile, block in real.items() if "note" in block]
    return ["Real tiles (tolerance 2 LD pixels unless \"at 8 m\"):", "",
            table(["tile", "setting", "scored", *SCORE_HEADERS, "edges", "seconds"], rows), "",
            *notes, *([""] if notes else [])]


# ---------------------------------------------------------------------------- real imagery


def section_realdata(d: Results) -> list[str]:
    if "tiles" not in d:
        return [f"Skipped: {d.get('skipped', 'no tiles')}.", ""]
    model = d.get("model", {})
    out = [f"Model `{Path(str(model.get('path', '?'))).name}` (version {model.get('version')}, "
           f"{fmt(model.get('resolution_m'))} m, threshold {fmt(model.get('threshold'), 2)}); "
           f"tolerance {fmt(d.get('tolerance_m'), 0)} m. `confident`: share of the length of edges "
           "with confidence ≥ 0.8 within the tolerance of a true road; `dubious`: share of the wrong "
           "length flagged dubious; `dubious (right)`: share of the right length flagged dubious. "
           "The held-out training tiles chose the `learned` table of "
           "operating_points.toml: they are not unseen in that sense.", "",
           table(["data", "setting", "tolerance", *SCORE_HEADERS], realdata_rows(d, with_training=True)), ""]
    rows = []
    for name, t in d["tiles"].items():
        for key, setting in REALDATA_ROWS:
            if key not in t:
                continue
            b = t[key]
            label = _detector_label(b) if key == "default" else setting
            conf = b.get("confidence") or {}
            rows.append([name if key == "default" else "", label, *scores(b),
                         conf.get("confident_correct"), conf.get("wrong_flagged_dubious"),
                         conf.get("right_flagged_dubious"), b.get("edges"), b.get("seconds")])
        if "beats_naive" in t:
            rows.append(["", "graph beats the naive model (F1 and APLS)", *[""] * len(SCORES), "", "", "",
                         "", fmt(t["beats_naive"])])
    out += [table(["tile", "setting", *SCORE_HEADERS, "confident", "dubious", "dubious (right)", "edges",
                   "seconds"], rows), ""]
    if "training_validation_beats_naive" in d:
        out += [f"Held-out training tiles where the graph beats the naive model in both F1 and APLS: "
                f"{fmt(d['training_validation_beats_naive'])} of them"
                + (f" (`--views 8`: {fmt(d['training_validation_views8_beats_naive'])}, against the naive "
                   "model of one view)" if "training_validation_views8_beats_naive" in d else "") + ".", ""]
    if "throughput" in d:
        tp = d["throughput"]
        out += [f"Detector throughput on `{tp['image']}`: {fmt(tp['median_mpx_per_s'])} Mpx/s of "
                f"working-resolution pixels ({medians(tp['runs'])}, "
                + ("one process on both CPUs, as the road job runs a grid this small"
                   if tp.get("workers") == 1 else "two workers") + ")"
                + (f"; over eight views {fmt(d['throughput_views8']['median_mpx_per_s'])} Mpx/s"
                   if "throughput_views8" in d else "") + ".", ""]
    return out


def section_detector(d: Results) -> list[str]:
    model = d.get("model", {})
    out = [f"Model `{model.get('path')}` ({fmt(model.get('bytes', 0) / 1e6, 1)} MB), tiles of "
           f"{d['tiling']['tile_px']} px with a {d['tiling']['halo_px']} px halo; target "
           f"{fmt(d.get('target_mpx_per_s'), 1)} Mpx/s. `per CPU s × 2`: the rate two dedicated cores "
           "would give, from the CPU time the run got.", ""]
    rows = [[r["image"], r["layout"], r["pixels"], r["tiles"], r["median_wall_s"], r["median_mpx_per_s"],
             r["two_dedicated_cores_mpx_per_s"], r["peak_rss_mb"], r.get("workers_peak_rss_mb"),
             fmt(r["load_average_1min"], 1)] for r in d.get("results", [])]
    out += [table(["image", "workers × threads", "pixels", "tiles", "wall s", "Mpx/s", "per CPU s × 2",
                   "peak RSS MB", "worker peak MB", "load at start"], rows), ""]
    return out


# ---------------------------------------------------------------------------- the other benchmarks


def section_ld(d: Results) -> list[str]:
    rows = [[r["image"], r["stage"], r["workers"], r["runs"], r["median_wall_s"], r["ld_pixels"],
             r["median_mpx_per_s"], r["peak_rss_mb"], r["workers_peak_rss_mb"], r["road_segs"], r["edges"]]
            for r in d.get("scaling", [])]
    res = d.get("resolution_m", 4.0)
    out = [f"LD resolution {res:g} m; `segments` is LD → SF, `graph` the whole job.", "",
           table(["scene", "stage", "workers", "runs", "median s", "LD pixels", "Mpx/s", "peak RSS MB",
                  "worker RSS MB", "road-segs", "edges"], rows), ""]
    for key, label in (("time_ratios", "segments"), ("graph_time_ratios", "graph")):
        if d.get(key):
            out += [f"Time ratios ({label}): " + ", ".join(f"{k}: {v:g}" for k, v in d[key].items()), ""]
    if "big_1m" in d:
        b = d["big_1m"]
        out += [f"A 20,000² orthophoto at 1 m to road-segs at 4 m: {fmt(b['median_wall_s'], 1)} s, "
                f"peak RSS {fmt(b['peak_rss_mb'], 0)} MB.", ""]
    return out


def section_raster(d: Results) -> list[str]:
    rows = []
    for key in ("with_overviews", "without_overviews"):
        if key in d:
            r = d[key]
            rows.append([key.replace("_", " "), fmt(r.get("overviews")), r["median_seconds"],
                         r["peak_rss_mb_max"], "×".join(map(str, r["shape"])), r["overview_level"]])
    return [f"A {d['size_px']}² image at {d['source_resolution_m']:g} m ({fmt(d['full_image_mb'], 0)} MB of "
            f"pixels) read at {d['target_resolution_m']:g} m; a process that only imports the reader "
            f"peaks at {fmt(d['import_only_rss_mb'], 0)} MB.", "",
            table(["file", "overviews", "median s", "peak RSS MB", "read shape", "overview used"], rows), ""]


def section_hra(d: Results) -> list[str]:
    sc = d.get("scene", {})
    keys = ("images", "seconds", "s_per_km", "road_km", "images_per_edge_max", "width_mae_m",
            "width_bias_m", "rms_offset_before_m", "rms_offset_after_m")
    rows = [[r.get(k) for k in keys] for r in d.get("results", [])]
    growth = [[f"{g['from']} → {g['to']}", g["time_ratio"], g["per_added_image_s"]]
              for g in d.get("growth", [])]
    out = [f"Scene: {sc.get('kind')} {sc.get('size_px')}² at {sc.get('resolution_m')} m "
           f"(seed {sc.get('seed')}); {medians(d.get('repeat'))}.", "",
           table(["images", "seconds", "s per km", "road km", "images per edge (max)", "width MAE m",
                  "width bias m", "RMS offset before m", "after m"], rows), "",
           table(["images", "time ratio", "s per added image"], growth), ""]
    return out + _hra_widths(d.get("widths") or {}, d.get("baseline") or {})


def _hra_widths(w: Results, before: Results) -> list[str]:  # before: the run's baseline
    """The width figures of bench/hra.py: bias (mean signed error), MAE, correlation."""
    out: list[str] = []
    score = ("bias_m", "mae_m", "median_error_m", "pearson_r", "n")
    heads = ["bias m", "MAE m", "median error m", "Pearson r", "points"]
    if "foreign" in w:
        f = w["foreign"]
        earlier = ((before.get("widths") or {}).get("foreign") or {}).get("cases", [])
        then = {(r["case"], r["resolution_m"]): r for r in earlier}
        rows = [[r["case"], r["resolution_m"], *(r[k] for k in score),
                 then.get((r["case"], r["resolution_m"]), {}).get("bias_m")] for r in f["cases"]]
        rows.append(["pooled", "", *(f["pooled"][k] for k in score),
                     (((before.get("widths") or {}).get("foreign") or {}).get("pooled") or {}).get("bias_m")])
        out += ["Widths on scenes drawn without core.synth (roads 4–15 m; points every 5 m within 4 m of a "
                f"true road; the last column is the bias of the baseline, {before.get('label')}):", "",
                table(["profile", "pixel m", *heads, "bias before m"], rows), "",
                table(["target", "met"], [[k, v] for k, v in f.get("targets_met", {}).items()]), ""]
    if "foreign_cli" in w:
        rows = [[r["scene"], *(r[k] for k in score), r["seconds"]] for r in w["foreign_cli"]["scenes"]]
        out += ["Through `delineate roads IMAGE --dem --dsm` (plain roads 5–11 m at 1 m):", "",
                table(["scene", *heads, "wall s"], rows), ""]
    if "own" in w:
        rows = [[f"{r['kind']} seed {r['seed']} at {r['resolution_m']:g} m", r["edges"],
                 *(r[k] for k in score[:4])] for r in w["own"]["scenes"]]
        out += ["The project's own scenes (per visible edge):", "",
                table(["scene", "edges", *heads[:4]], rows), ""]
    mass = w.get("massachusetts")
    if mass:
        rows = [[name, t["edges"], t["measured"], t["not_measured"], t["measured_km"],
                 *(t["width_m_by_length"].get(q) for q in ("p10", "p25", "p50", "p75", "p90")),
                 t["share_7_to_10_m"]] for name, t in mass["tiles"].items()]
        out += [f"Massachusetts tiles, widths measured from their OSM centre lines ({mass['note']}):", "",
                table(["tile", "edges", "measured", "not measured", "measured km", "p10 m", "p25 m",
                       "median m", "p75 m", "p90 m", "share 7–10 m"], rows), ""]
    timed = (before.get("time") or {}).get("images")
    if timed:
        rows = [[n, t["baseline_s"], t["this_s"], t["ratio"]] for n, t in timed.items()]
        out += [f"Time against the baseline ({before.get('label')}), both timed in turns "
                f"({before['time']['rounds']} rounds of {medians(before['time']['repeat'])}):", "",
                table(["images", "baseline s", "this s", "ratio"], rows), ""]
    return out


def section_stereo(d: Results) -> list[str]:
    rows, dense = [], []
    for name, p in d.get("pairs", {}).items():
        for key, m in p.items():
            if not isinstance(m, dict) or "matches" not in m:
                continue
            rows.append([name, key, m.get("n_sought"), m["matches"], m["evaluated"], m["gross"],
                         m["gross_pct"], m.get("time_s"), m.get("cpu_s")])
        ours, sgbm, eq = p["dense"]["ours"], p["dense"]["sgbm"], p["dense"]["equal_density"]
        dense.append([name, ours["density_pct"], ours["bad2_pct"], sgbm["density_pct"], sgbm["bad2_pct"],
                      eq["density_pct"], eq["ours_bad2_pct"], eq["sgbm_bad2_pct"]])
    pooled = [[k, v["matches"], v["evaluated"], v["gross"], v["gross_pct"]]
              for k, v in d.get("pooled", {}).items()]
    targets = [[k, v] for k, v in d.get("targets", {}).items()]
    st, machine = d.get("settings", {}), d.get("machine", {})
    fixed = st.get("fixed")
    compared = f" (fixed N = {fmt(fixed)} for comparison)" if fixed else ""
    niced = f", nice {machine['nice']}" if machine.get("nice") else ""
    return [f"Middlebury pairs; N = {st.get('n_matches')}{compared}, {medians(st.get('repeat'))}, a gross "
            f"error is more than {st.get('gross_error_px')} px from the ground truth; "
            f"{machine.get('cpus')} CPUs{niced}.", "",
            table(["pair", "method", "N sought", "matches", "with ground truth", "gross", "gross %", "wall s",
                   "CPU s"], rows), "",
            "Pooled:", "", table(["method", "matches", "with ground truth", "gross", "gross %"], pooled), "",
            "Dense disparity against OpenCV StereoSGBM (bad-2.0 = % of pixels more than 2 px off):", "",
            table(["pair", "ours density %", "ours bad-2 %", "SGBM density %", "SGBM bad-2 %",
                   "equal density %", "ours bad-2 %", "SGBM bad-2 %"], dense), "",
            table(["target", "met"], targets), ""]


def section_service(d: Results) -> list[str]:
    rows = [[r["workers"], r["ld_resolution_m"], r["jobs"], r["seconds"], r["jobs_per_minute"],
             *(r["get_job_latency_ms"][k] for k in ("requests", "p50", "p95", "p99", "max"))]
            for r in d.get("runs", [])]
    return [f"Road jobs on a {d.get('scene')}, {d.get('store')} store, {d.get('cpus')} CPUs.", "",
            table(["workers", "LD m", "jobs", "seconds", "jobs/min", "GET /jobs/{id} requests", "p50 ms",
                   "p95 ms", "p99 ms", "max ms"], rows), ""]


def section_editing(d: Results) -> list[str]:
    rows = [[r["seed"], *scores(r["automatic"])[:2], *scores(r["edited"])[:2], r["actions"],
             r["digitise_vertices"], r["action_ratio"], r["reached_target"], r["seconds"]]
            for r in d.get("scenes", [])]
    return [f"A scripted editor brings the automatic graph to {d.get('target')} / {d.get('target')} at "
            f"{d.get('tolerance_m')} m; an action is a click or a deletion, against the vertices a person "
            "would digitise by hand.", "",
            table(["seed", "auto completeness", "auto correctness", "edited completeness",
                   "edited correctness", "actions", "digitise vertices", "action ratio", "reached",
                   "seconds"], rows), "",
            f"In all: {d.get('total_actions')} actions for {d.get('total_digitise_vertices')} vertices "
            f"(ratio {fmt(d.get('action_ratio'))}).", ""]


def section_evaluation(d: Results) -> list[str]:
    rows = [[r["km_target"], r["reference_km"], r["reference_lines"], r["derived_lines"], r["median_s"],
             r["parts_s"].get("buffer"), r["parts_s"].get("apls"), r["completeness"], r["correctness"],
             r["quality"], r["apls"]] for r in d.get("runs", [])]
    growth = ", ".join(f"{k} km: {v:g}" for k, v in d.get("growth_ratio", {}).items())
    return [f"`evaluate` on jittered grids against perturbed copies; {medians(d.get('repeat'))}.", "",
            table(["km", "reference km", "reference lines", "derived lines", "median s", "buffer s", "APLS s",
                   "completeness", "correctness", "quality", "APLS"], rows), "",
            f"Time growth: {growth}.", ""]


def section_other(d: Results) -> list[str]:
    """A JSON this script has no section for: its leaves, key by key."""
    rows: list[list[Any]] = []

    def walk(prefix: str, v: Any) -> None:
        if isinstance(v, dict):
            for k, w in v.items():
                walk(f"{prefix}.{k}" if prefix else str(k), w)
        else:
            rows.append([f"`{prefix}`", json.dumps(v) if isinstance(v, list) else v])

    walk("", d)
    return [table(["key", "value"], rows), ""]


#: name → (title, section writer), in the order of the document
SECTIONS: dict[str, tuple[str, Callable[[Results], list[str]]]] = {
    "realdata": ("Real imagery (`bench/realdata.py`)", section_realdata),
    "detector": ("Learned detector throughput (`bench/detector.py`)", section_detector),
    "ld": ("LD speed, scaling and memory (`bench/ld.py`)", section_ld),
    "raster": ("Reading a huge orthophoto (`bench/raster.py`)", section_raster),
    "hra": ("High-resolution analysis (`bench/hra.py`)", section_hra),
    "stereo": ("Stereo (`bench/stereo.py`)", section_stereo),
    "service": ("Service throughput (`bench/service.py`)", section_service),
    "editing": ("Editing effort (`bench/editing.py`)", section_editing),
    "evaluation": ("Evaluation speed (`bench/evaluation.py`)", section_evaluation),
}
ACCURACY = ("accuracy", "accuracy_heldout", "accuracy_fine")


def meta_line(results: dict[str, Results], name: str) -> list[str]:
    meta = results.get(f"{name}.meta")
    if not meta:
        return []
    return [f"Command: `{meta['command']}` ({meta['wall_s']} s).", ""]


def _section(results: dict[str, Results], name: str) -> list[str]:
    title, writer = SECTIONS[name]
    if name not in results:
        return [f"## {title}", "", "Not run.", ""]
    return [f"## {title}", "", *meta_line(results, name), *writer(results[name])]


def document(results: dict[str, Results]) -> str:
    """docs/benchmarks.md."""
    out = ["# Benchmarks", "",
           "Generated by `bench/report.py` from `bench/results/*.json`; do not edit by hand. "
           "`make bench` runs every benchmark and writes this file again; `make bench-NAME` runs one "
           "(see the Makefile). Times are on the machine that ran them (shared, two cores, unless "
           "the section says otherwise).", ""]
    first = ("realdata", "detector")
    for name in first:
        out += _section(results, name)
    out += section_accuracy(results)
    for name in SECTIONS:
        if name not in first:
            out += _section(results, name)
    for name in sorted(set(results) - set(SECTIONS) - set(ACCURACY)):
        if not name.endswith(".meta"):
            out += [f"## {name}", "", *meta_line(results, name), *section_other(results[name])]
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------------------- files


def load_results(folder: Path) -> dict[str, Results]:
    """Every ``NAME.json`` (and ``NAME.meta.json``) of `folder`, by name."""
    out = {}
    for path in sorted(folder.glob("*.json")):
        if not path.name.startswith("."):
            out[path.name.removesuffix(".json")] = json.loads(path.read_text())
    return out


def with_accuracy(readme: str, block: str) -> str:
    """`readme` with `block` between its accuracy markers."""
    if readme.count(BEGIN) != 1 or readme.count(END) != 1 or readme.index(BEGIN) > readme.index(END):
        raise ValueError(f"the README must hold one {BEGIN} line before one {END} line")
    head, rest = readme.split(BEGIN)
    _, tail = rest.split(END)
    return f"{head}{BEGIN}\n{block}\n{END}{tail}"


def write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(text)
        tmp.replace(path)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=REPO / "bench" / "results")
    ap.add_argument("--doc", type=Path, default=REPO / "docs" / "benchmarks.md")
    ap.add_argument("--readme", type=Path, default=REPO / "README.md")
    args = ap.parse_args(argv)
    results = load_results(args.results)
    try:
        readme = with_accuracy(args.readme.read_text(), readme_table(results))
    except (OSError, ValueError) as err:
        print(f"bench/report.py: {args.readme}: {err}", file=sys.stderr)
        return 2
    write_if_changed(args.doc, document(results))
    write_if_changed(args.readme, readme)
    print(f"wrote {args.doc} and the accuracy table of {args.readme}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
