from __future__ import annotations

import dataclasses

import pytest

from delineate.core.errors import InvalidParameterError
from delineate.core.roads.refine3d import Refine3DParams


def test_defaults_are_the_reports():
    p = Refine3DParams()
    assert p.width_candidates == (3.0, 6.0, 9.0, 12.0, 15.0, 18.0, 21.0, 24.0)  # "3 meter steps from 3 to 24"
    assert p.max_images == 5 and p.max_iterations == 5  # "four or five images", "maximum of five iterations"
    assert isinstance(p.as_dict()["spacing_m"], float)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Refine3DParams().spacing_m = 3.0  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, match", [
    ({"spacing_m": 0.0}, "spacing_m"),
    ({"spacing_m": float("nan")}, "spacing_m"),
    ({"width_min_m": 10.0, "width_max_m": 5.0}, "width_min_m"),
    ({"max_images": 0}, "max_images"),
    ({"max_images": 2.5}, "max_images"),
    ({"max_iterations": True}, "max_iterations"),
    ({"occlusion_height_m": "2"}, "occlusion_height_m"),
    ({"fix_dead_ends": 1}, "fix_dead_ends"),
])
def test_validation(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        Refine3DParams(**kwargs)


def test_integers_become_floats():
    p = Refine3DParams(spacing_m=1, width_step_m=2)
    assert p.spacing_m == 1.0 and isinstance(p.spacing_m, float)
    assert p.width_candidates[:3] == (3.0, 5.0, 7.0)
