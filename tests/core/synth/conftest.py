"""Scenes generated once per test session (small: 512 px at 2 m, a 1 km square)."""

from __future__ import annotations

from typing import Any

import pytest

from delineate.core.synth import generate_scene

from .helpers import RES, SIZE, Scene, load


def _make(tmp_path_factory: pytest.TempPathFactory, name: str, **kw: Any) -> Scene:
    out = tmp_path_factory.mktemp(name) / "scene"
    files = generate_scene(out, size=SIZE, resolution=RES, **kw)
    return load(files, kw["kind"], kw.get("seed", 0), kw.get("erase", 0.0))
@pytest.fixture(scope="session")
def rural(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _make(tmp_path_factory, "rural", kind="rural", seed=0)


@pytest.fixture(scope="session")
def rural_rgb(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _make(tmp_path_factory, "rural_rgb", kind="rural", seed=0, rgb=True)


@pytest.fixture(scope="session")
def grid(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _make(tmp_path_factory, "grid", kind="grid", seed=1)


@pytest.fixture(scope="session")
def grid_erased(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _make(tmp_path_factory, "grid_erased", kind="grid", seed=1, erase=0.3)


@pytest.fixture(scope="session")
def mountain(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _make(tmp_path_factory, "mountain", kind="mountain", seed=0)


@pytest.fixture(scope="session")
def scenes(rural: Scene, rural_rgb: Scene, grid: Scene, grid_erased: Scene,
           mountain: Scene) -> dict[str, Scene]:
    return {"rural": rural, "rural_rgb": rural_rgb, "grid": grid, "grid_erased": grid_erased,
            "mountain": mountain}
