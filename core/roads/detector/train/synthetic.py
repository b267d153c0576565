"""Rendered training tiles: scenes of Delineate's own generator with their road masks.

Aerial tiles never show the detector an image drawn by a renderer: flat-toned roads on
textured fields, a grid of plain dark streets, panchromatic bands. Added to a training run
(``delineate train --synthetic N``), these scenes teach it that such roads are roads too.

Scene ``i`` of ``N`` is :func:`~delineate.core.synth.generate_scene` with seed ``100 + i``,
kind rural, grid, rural, mountain in turn, RGB for odd ``i`` and panchromatic for even, and
0.5 m on 1,024² px when ``i`` is a multiple of 3, else 1 m on 512² px. Its mask is the
reference centre lines buffered to their ``width_m`` (flat ends), 255 on road and 0 off it,
on the image's grid. The tiles are written in the ``images/`` + ``masks/`` layout under
``<folder>/synthetic/``, georeferenced, so their ground resolution is read from the files; the
validation split treats ``synthetic`` as one more source. Same ``N``, byte-identical tiles.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["SEED0", "SOURCE", "scene_recipe", "write_synthetic_tiles"]

#: the source name of the rendered tiles (the folder under the one given)
SOURCE = "synthetic"
#: scene ``i`` has seed ``SEED0 + i``
SEED0 = 100
_KINDS = ("rural", "grid", "rural", "mountain")
#: the road width drawn for a reference line without ``width_m``, in metres
_DEFAULT_WIDTH_M = 6.0


def scene_recipe(i: int) -> dict[str, object]:
    """The :func:`~delineate.core.synth.generate_scene` arguments of scene `i`."""
    fine = i % 3 == 0
    return {"seed": SEED0 + i, "kind": _KINDS[i % len(_KINDS)], "size": 1024 if fine else 512,
            "resolution": 0.5 if fine else 1.0, "rgb": i % 2 == 1}


def _write_mask(image: Path, reference: Path, out: Path) -> None:
    import rasterio
    import rasterio.features

    from delineate.core.vector import read_lines, reproject

    ref = read_lines(reference)
    with rasterio.open(image) as ds:
        crs, transform, height, width = ds.crs, ds.transform, ds.height, ds.width
    lines = reproject([f.geometry for f in ref.features], ref.crs, crs)
    widths = [float(f.properties.get("width_m") or _DEFAULT_WIDTH_M) for f in ref.features]
    shapes = [(line.buffer(w / 2.0, cap_style="flat"), 255) for line, w in zip(lines, widths, strict=True)]
    mask = rasterio.features.rasterize([s for s in shapes if not s[0].is_empty],
                                       out_shape=(height, width), transform=transform, fill=0,
                                       dtype="uint8")
    profile = {"driver": "GTiff", "width": width, "height": height, "count": 1, "dtype": "uint8",
               "crs": crs, "transform": transform, "compress": "deflate"}
    with rasterio.open(out, "w", **profile) as dst:
        dst.write(mask[None])


def write_synthetic_tiles(folder: str | os.PathLike[str], count: int, *,
                          progress: Callable[[int, int], None] | None = None) -> Path:
    """Render `count` scenes into ``<folder>/synthetic/images|masks/synth_NN.tif``.

    Returns `folder`, ready to be given to :func:`~delineate.core.roads.detector.datasets.find_pairs`
    with the other tile folders. `progress` is called as ``progress(done, count)``.
    """
    from delineate.core.errors import InvalidParameterError
    from delineate.core.synth import generate_scene

    if not 0 <= count <= 1000:
        raise InvalidParameterError(f"the number of synthetic scenes must be 0..1000, got {count}")
    root = Path(folder)
    images, masks = root / SOURCE / "images", root / SOURCE / "masks"
    images.mkdir(parents=True, exist_ok=True)
    masks.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        with tempfile.TemporaryDirectory(prefix=".scene-", dir=root) as scratch:
            scene = generate_scene(Path(scratch) / "scene", **scene_recipe(i))  # type: ignore[arg-type]
            name = f"synth_{i:02d}.tif"
            _write_mask(scene.image, scene.reference, masks / name)
            shutil.copyfile(scene.image, images / name)
        if progress is not None:
            progress(i + 1, count)
    return root
