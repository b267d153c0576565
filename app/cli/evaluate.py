"""``delineate evaluate``: score a derived road network against a reference."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import click

from delineate.app.cli.options import StageProgress, echo_json, input_file, overwrite_opt, quiet_opt
from delineate.core import __version__
from delineate.core.fileio import atomic_write_bytes, atomic_write_json, check_output
from delineate.core.stages import Stage

_out_file = click.Path(dir_okay=False, writable=True)


def _check_options(tolerance_m: float, apls_snap_m: float, overlay: str | None,
                   image: str | None) -> None:
    for value, hint in ((tolerance_m, "--tolerance-m"), (apls_snap_m, "--apls-snap-m")):
        if not (math.isfinite(value) and value > 0):
            raise click.BadParameter(f"must be a positive number of metres, got {value:g}",
                                     param_hint=hint)
    if image is not None and overlay is None:
        raise click.BadParameter("--image is only used with --overlay", param_hint="--image")


def _check_outputs(outputs: dict[str, str | None], inputs: list[str], *, overwrite: bool) -> None:
    seen: dict[Path, str] = {}
    inputs_resolved = {Path(p).resolve() for p in inputs}
    for hint, path in outputs.items():
        if path is None:
            continue
        resolved = Path(path).resolve()
        if resolved in seen:
            raise click.BadParameter(f"{path} is also given to {seen[resolved]}", param_hint=hint)
        if resolved in inputs_resolved:
            raise click.BadParameter(f"{path} is an input file", param_hint=hint)
        seen[resolved] = hint
        check_output(path, overwrite=overwrite)


def _pieces_members(report: Any) -> dict[str, Any]:
    return {"delineate": {"version": __version__, "evaluation": {
        "tolerance_m": report.inputs.tolerance_m, "completeness": report.completeness,
        "correctness": report.correctness, "quality": report.quality,
        "derived": report.inputs.derived, "reference": report.inputs.reference}}}


@click.command("evaluate")
@click.argument("derived", type=input_file)
@click.argument("reference", type=input_file)
@click.option("--tolerance-m", type=float, default=8.0, show_default=True,
              help="Buffer half-width: reference and derived lines closer than this match.")
@click.option("--dont-evaluate", type=input_file, default=None,
              help="Polygon file of regions left out of the evaluation on both sides.")
@click.option("-o", "--output", type=_out_file, default=None,
              help="Write the report here (JSON); without it the report goes to stdout.")
@click.option("--pieces", type=_out_file, default=None,
              help="Write the TP/FP/FN pieces as GeoJSON (properties class, side, length_m).")
@click.option("--overlay", type=_out_file, default=None,
              help="Write a PNG picture: TP green, FP red, FN blue.")
@click.option("--image", type=input_file, default=None,
              help="Orthophoto drawn faintly behind the overlay's lines.")
@click.option("--apls-snap-m", type=float, default=4.0, show_default=True,
              help="APLS: largest distance at which a control point finds the other graph.")
@overwrite_opt
@quiet_opt
def evaluate(derived: str, reference: str, tolerance_m: float, dont_evaluate: str | None,
             output: str | None, pieces: str | None, overlay: str | None, image: str | None,
             apls_snap_m: float, overwrite: bool, quiet: bool) -> None:
    """Score DERIVED road centrelines against REFERENCE ones.

    Both are line files (GeoJSON, GeoPackage, Shapefile) in any CRS; they are
    compared in the local UTM zone of the reference. The report gives
    completeness, correctness and quality by the buffer method, APLS, the
    centreline offsets, junction recall and precision and topology counts.
    """
    _check_options(tolerance_m, apls_snap_m, overlay, image)
    inputs = [derived, reference] + [p for p in (dont_evaluate, image) if p is not None]
    _check_outputs({"-o": output, "--pieces": pieces, "--overlay": overlay}, inputs,
                   overwrite=overwrite)
    from delineate.core.evaluation.report import evaluate_files  # deferred: keeps --help fast
    from delineate.core.vector import write_geojson

    if image is not None:
        from delineate.core.evaluation.overlay import image_grid
        image_grid(image)  # fail on a bad image before the evaluation runs
    progress = StageProgress(quiet)
    try:  # the progress lines stop with the work, also when it fails
        progress(Stage.EVALUATION, 0, 1)
        report = evaluate_files(derived, reference, tolerance_m=tolerance_m,
                                dont_evaluate=dont_evaluate, apls_snap_m=apls_snap_m)
        progress(Stage.EVALUATION, 1, 1)
        # everything is computed before anything is written: an error leaves no output behind
        piece_set = report.match.pieces() if (pieces or overlay) and report.match is not None else None
        png = None
        if overlay is not None and piece_set is not None:
            from delineate.core.evaluation.overlay import overlay_png, render_overlay
            progress("overlay picture", 0, 1)
            png = overlay_png(render_overlay(piece_set, crs=report.inputs.metric_crs, report=report,
                                             image=image))
            progress("overlay picture", 1, 1)
    finally:
        progress.close()
    doc = report.to_dict()
    if output is not None:
        atomic_write_json(output, doc, overwrite=overwrite)
    if pieces is not None and piece_set is not None:
        assert report.inputs.metric_crs is not None
        write_geojson(pieces, piece_set.features(), crs=report.inputs.metric_crs,
                      members=_pieces_members(report), overwrite=overwrite)
    if overlay is not None and png is not None:
        atomic_write_bytes(overlay, png, overwrite=overwrite)
    if output is None:
        echo_json(doc)
    elif not quiet:
        click.echo(f"{report.summary()} -> {os.fspath(output)}")
