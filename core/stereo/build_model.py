"""Build the built-in scene-sketch models from the project's synthetic scenes.

    python -m delineate.core.stereo.build_model [--scenes 64] [--out core/stereo/data]

draws ``--scenes`` labelled landscapes with :func:`delineate.core.stereo.scenes.synthetic_scene`
(seeds 0 … n − 1), trains one CART on their RGB 4 × 4-block features and one
on their grey ones (:func:`delineate.core.stereo.overlay.train_overlay`, depth 12,
10 samples per leaf), and writes ``overlay_rgb.yml.gz`` and
``overlay_grey.yml.gz``, the package data that :func:`builtin_model` loads.
The same training is ``delineate stereo train-overlay --synthetic 64 -o model.yml``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from delineate.core.stereo.overlay import OverlayModel, train_overlay
from delineate.core.stereo.scenes import synthetic_scene

__all__ = ["main", "synthetic_models", "synthetic_training_set"]

#: Scenes of the shipped models.
DEFAULT_SCENES = 64


def synthetic_training_set(n: int, *, seed: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """`n` labelled synthetic scenes: (RGB images, label images)."""
    pairs = [synthetic_scene(seed + i) for i in range(n)]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def synthetic_models(n: int = DEFAULT_SCENES) -> tuple[OverlayModel, OverlayModel]:
    """The (RGB, grey) models trained on `n` synthetic scenes."""
    images, labels = synthetic_training_set(n)
    rgb = train_overlay(images, labels, channels=3, source=f"synthetic:{n}")
    grey = train_overlay(images, labels, channels=1, source=f"synthetic:{n}")
    return rgb, grey


def main(argv: list[str] | None = None) -> None:
    """Write the two model files."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=DEFAULT_SCENES)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("data"))
    args = ap.parse_args(argv)
    rgb, grey = synthetic_models(args.scenes)
    for model, name in ((rgb, "overlay_rgb.yml.gz"), (grey, "overlay_grey.yml.gz")):
        path = model.save(args.out / name, overwrite=True)
        print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
