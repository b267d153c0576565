"""Synthetic scenes for the HRA tests, generated once per session (512² at 1 m and at 2 m)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def scene1(tmp_path_factory) -> Path:
    """Rural scene, 512² at 1 m (seed 3): two crossing roads, one partly under a canopy patch."""
    from delineate.core.synth import generate_scene

    return generate_scene(tmp_path_factory.mktemp("hra-s1"), seed=3, size=512, resolution=1.0).outdir


@pytest.fixture(scope="session")
def scene2(tmp_path_factory) -> Path:
    """Rural scene, 512² at 2 m (seed 5): ten edges, two canopy patches, narrow and wide roads."""
    from delineate.core.synth import generate_scene

    return generate_scene(tmp_path_factory.mktemp("hra-s2"), seed=5, size=512, resolution=2.0).outdir


@pytest.fixture(scope="session")
def grid1(tmp_path_factory) -> Path:
    """Grid scene, 512² at 1 m (seed 7)."""
    from delineate.core.synth import generate_scene

    return generate_scene(tmp_path_factory.mktemp("hra-g1"), seed=7, size=512, resolution=1.0,
                          kind="grid").outdir
