"""``delineate stereo``: certified stereo matches, dense disparity, the scene sketch and the SCT.

Three commands under one name::

    delineate stereo LEFT RIGHT -o matches.json [--fundamental F.txt] [--disparity disp.tif]
                     [--overlay F.png] [--matches auto|N] [--fundamental-method lmeds|ransac]
                     [--no-dense] [--no-semantic] [--overlay-model M] [--overwrite] [-q]
    delineate stereo train-overlay IMAGES... --labels LABELS... -o model.yml
    delineate stereo consistency IMG1 IMG2 IMG3 [...] [-o sct.json]

``delineate stereo LEFT RIGHT`` is short for ``delineate stereo match LEFT RIGHT``:
a first argument that is not a subcommand's name starts the matcher.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import click

from delineate.app.cli.options import StageProgress, echo_json, input_file, note, overwrite_opt, quiet_opt
from delineate.core.fileio import atomic_write_json, check_output
from delineate.core.stages import Stage

_out = click.Path(dir_okay=False)


class _MatchCount(click.ParamType):
    """``auto`` or a whole number of matches N within core's bounds."""

    name = "auto|N"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> int | str:
        from delineate.core.stereo.params import N_MATCHES_RANGE

        if isinstance(value, int) and not isinstance(value, bool):
            number = value
        elif str(value).strip().lower() == "auto":
            return "auto"
        else:
            try:
                number = int(str(value).strip())
            except ValueError:
                self.fail(f"{value!r} is neither auto nor a whole number", param, ctx)
        lo, hi = N_MATCHES_RANGE
        if not lo <= number <= hi:
            self.fail(f"{number} is not in the range {lo}<=x<={hi} (nor auto)", param, ctx)
        return number


_matches_help = ("N, the initial matches sought in order of increasing ambiguity; auto: one per "
                 "candidate that passes the uniqueness test, so N follows the pair's area and texture")


class _StereoGroup(click.Group):
    """A group whose default command is ``match``: ``stereo LEFT RIGHT ...`` works as is."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        """Route arguments that do not start with a subcommand to ``match``."""
        if args and args[0] not in self.commands and args[0] not in ctx.help_option_names:
            args = ["match", *args]
        return super().parse_args(ctx, args)


@click.group(cls=_StereoGroup, short_help="Certified stereo matches and dense disparity of an image pair.")
def stereo() -> None:
    """Stereo matching after Wang & Fischler (SRI report §6, Appendix 3).

    \b
    delineate stereo LEFT RIGHT -o matches.json [options]   (= stereo match ...)
    delineate stereo train-overlay IMAGES... --labels LABELS... -o model.yml
    delineate stereo consistency IMG1 IMG2 IMG3 [...]
    """  # noqa: D301 (click keeps a paragraph after a line of \b, the backspace character, unwrapped)


def _unique_outputs(paths: list[str], inputs: list[str], overwrite: bool) -> None:
    """Refuse outputs that collide with each other, name an input, or exist (without --overwrite)."""
    if len({Path(p).resolve() for p in paths}) < len(paths):
        raise click.BadParameter("two outputs name the same file")
    read = {Path(p).resolve() for p in inputs}
    for path in paths:
        if Path(path).resolve() in read:
            raise click.BadParameter(f"{path} is an input file")
        check_output(path, overwrite=overwrite)


def _write_all(writers: list[tuple[str, Callable[[], object]]]) -> None:
    """Run the writers in order; if one fails, remove the files the earlier ones created."""
    created: list[Path] = []
    try:
        for path, write in writers:
            existed = Path(path).exists()
            write()
            if not existed:
                created.append(Path(path))
    except BaseException:
        for done in created:
            done.unlink(missing_ok=True)
        raise


@stereo.command("match", short_help="Match LEFT and RIGHT (the default command).")
@click.argument("left", type=input_file)
@click.argument("right", type=input_file)
@click.option("-o", "--output", type=_out, required=True, help="JSON file for the matches.")
@click.option("--fundamental", type=input_file, default=None,
              help="Text file with the 3×3 fundamental matrix (x_rightᵀ F x_left = 0); "
                   "without it the pair is taken as rectified.")
@click.option("--disparity", type=_out, default=None,
              help="Dense disparity: float32 GeoTIFF (NaN unknown), or 16-bit PNG ×16 (0 unknown) for .png.")
@click.option("--overlay", type=_out, default=None, help="PNG picture: matches and the scene sketch.")
@click.option("--matches", "n_matches", type=_MatchCount(), default="auto", show_default=True,
              metavar="auto|N",
              help=_matches_help + ".")
@click.option("--fundamental-method", type=click.Choice(["lmeds", "ransac"]), default="lmeds",
              show_default=True,
              help="Robust estimator of F when --fundamental is not given.")
@click.option("--no-dense", is_flag=True, default=False, help="Skip the dense disparity map.")
@click.option("--no-semantic", is_flag=True, default=False,
              help="Skip the scene sketch (for scenes that are not natural outdoor scenes).")
@click.option("--overlay-model", type=input_file, default=None,
              help="Scene-sketch classifier from 'delineate stereo train-overlay' [default: built-in].")
@overwrite_opt
@quiet_opt
def match(left: str, right: str, output: str, fundamental: str | None, disparity: str | None,
          overlay: str | None, n_matches: int | Literal["auto"], fundamental_method: str, no_dense: bool,
          no_semantic: bool, overlay_model: str | None, overwrite: bool, quiet: bool) -> None:
    """Certified correspondences between LEFT and RIGHT (PNG/JPEG/TIFF, grey or RGB, same size).

    Writes matches.json: {"matches": [{"left": [x, y], "right": [x, y],
    "certainty": c, "label": ...}], "fundamental_matrix": ..., "counts": ...,
    "timings": ...}, pixel coordinates with (0, 0) at the centre of the
    top-left pixel. Every output is written only when all the work is done.
    """
    from delineate.core.stereo import StereoParams, run_stereo, write_disparity, write_stereo_overlay

    if disparity and no_dense:
        raise click.BadParameter("--disparity needs the dense stage (drop --no-dense)",
                                 param_hint="--disparity")
    inputs = [p for p in (left, right, fundamental, overlay_model) if p]
    _unique_outputs([p for p in (output, disparity, overlay) if p], inputs, overwrite)
    method: Literal["lmeds", "ransac"] = "ransac" if fundamental_method == "ransac" else "lmeds"
    params = StereoParams(n_matches=n_matches, semantic=not no_semantic, overlay_model=overlay_model,
                          fundamental_method=method)
    bars = StageProgress(quiet)  # off a terminal: a line as each stage is done, one every 30 s within
    try:
        bars(Stage.MATCHING, 0, 1)
        result = run_stereo(left, right, fundamental=fundamental, params=params, dense=not no_dense)
        bars(Stage.WRITING, 0, 1)
        writers: list[tuple[str, Callable[[], object]]] = [
            (output, lambda: atomic_write_json(output, result.document(), overwrite=overwrite))]
        if disparity:
            writers.append((disparity, lambda: write_disparity(disparity, result, overwrite=overwrite)))
        if overlay:
            writers.append((overlay, lambda: write_stereo_overlay(overlay, result, overwrite=overwrite)))
        _write_all(writers)
    finally:
        bars.close()
    density = ("" if result.density is None
               else f", dense disparity on {100 * result.density:.1f} % of the pixels")
    sought, seconds = result.counts["sought"], result.timings["total"]
    note(f"{result.n_matches} certified matches (N = {sought}){density} in {seconds:.1f} s → {output}",
         quiet=quiet)


def _read_labels(path: str) -> Any:
    """Label codes from a label image (one band of codes, or RGB in the overlay colours)."""
    from delineate.core.raster import read_raster
    from delineate.core.stereo.overlay import labels_from_picture

    raster = read_raster(path, require_crs=False)
    data = raster.data[0] if raster.count == 1 else raster.data[:3].transpose(1, 2, 0)
    return labels_from_picture(data)


@stereo.command("train-overlay", short_help="Train a scene-sketch classifier from labelled images.")
@click.argument("images", nargs=-1, type=input_file)
@click.option("--labels", "labels", multiple=True, type=input_file,
              help="Label image per IMAGE (codes 0–5 in one band, 0 unused, or the overlay colours in RGB); "
                   "repeat the option or list them after it.")
@click.option("--synthetic", type=click.IntRange(1, 10_000), default=None,
              help="Train on this many of the project's synthetic labelled scenes "
                   "(how the built-in model is made).")
@click.option("--grey", is_flag=True, default=False, help="Train on grey features (mean, variance) only.")
@click.option("-o", "--output", type=_out, required=True, help="Model file (.yml, .yml.gz, .xml).")
@overwrite_opt
@quiet_opt
def train_overlay(images: tuple[str, ...], labels: tuple[str, ...], synthetic: int | None, grey: bool,
                  output: str, overwrite: bool, quiet: bool) -> None:
    """Train the CART scene-sketch classifier on 4×4-block mean and variance (Appendix 3 §4.4).

    Labels: 1 sky, 2 water, 3 vegetation, 4 rock/soil, 5 man-made (0 unused).
    """
    from delineate.core.stereo.build_model import synthetic_training_set
    from delineate.core.stereo.io import load_image
    from delineate.core.stereo.overlay import train_overlay as train

    if not images and synthetic is None:
        raise click.BadParameter("give IMAGES with --labels, or --synthetic N")
    if len(images) != len(labels):
        raise click.BadParameter(f"{len(images)} images but {len(labels)} label images",
                                 param_hint="--labels")
    check_output(output, overwrite=overwrite)
    pictures, label_maps = [], []
    for img, lab in zip(images, labels, strict=True):
        pictures.append(load_image(img).picture)
        label_maps.append(_read_labels(lab))
    if synthetic:
        more_images, more_labels = synthetic_training_set(synthetic)
        pictures += list(more_images)
        label_maps += list(more_labels)
    model = train(pictures, label_maps, channels=1 if grey else None, source=output)
    model.save(output, overwrite=overwrite)
    note(f"trained a {'grey' if model.channels == 1 else 'colour'} overlay model on {len(pictures)} images "
         f"→ {output}", quiet=quiet)


@stereo.command("consistency", short_help="Self-consistency test over three or more views.")
@click.argument("images", nargs=-1, type=input_file)
@click.option("-o", "--output", type=_out, default=None, help="JSON file for the report [default: stdout].")
@click.option("--matches", "n_matches", type=_MatchCount(), default="auto", show_default=True,
              metavar="auto|N",
              help=_matches_help + ", per pair.")
@click.option("--no-semantic", is_flag=True, default=False, help="Skip the scene sketch.")
@overwrite_opt
@quiet_opt
def consistency(images: tuple[str, ...], output: str | None, n_matches: int | Literal["auto"],
                no_semantic: bool, overwrite: bool, quiet: bool) -> None:
    """How often matches chained across pairs of IMAGES land on the same point (the paper's SCT).

    Every pair (i, j), i < j, is matched; each certified match of (i, j) is
    carried to view k through (j, k) and directly through (i, k).
    """
    from delineate.core.stereo import StereoParams, self_consistency

    if len(images) < 3:
        raise click.BadParameter(f"give three or more images, got {len(images)}", param_hint="IMAGES")
    if output:
        check_output(output, overwrite=overwrite)
    report = self_consistency(images, params=StereoParams(n_matches=n_matches, semantic=not no_semantic))
    if output:
        atomic_write_json(output, report, overwrite=overwrite)
        note(f"{report['chains']} chains, {report['within_1px']} within 1 px → {output}", quiet=quiet)
    else:
        echo_json(report)
