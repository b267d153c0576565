"""The parameters of the high-resolution analysis (HRA), with the report's defaults and their bounds.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1, "The High-Resolution Analysis Phase".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from delineate.core.errors import InvalidParameterError

__all__ = ["Refine3DParams"]

#: (name, low, high): inclusive bounds of the real-valued parameters.
_BOUNDS: tuple[tuple[str, float, float], ...] = (
    ("spacing_m", 0.25, 20.0),
    ("smoothing_m", 0.0, 200.0),
    ("generalize_tolerance_m", 0.0, 10.0),
    ("width_min_m", 1.0, 50.0),
    ("width_max_m", 1.0, 100.0),
    ("width_step_m", 0.25, 20.0),
    ("occlusion_height_m", 0.5, 100.0),
    ("occlusion_margin_m", 0.0, 100.0),
    ("min_contrast", 0.0, 1000.0),
    ("max_image_resolution_m", 0.05, 50.0),
    ("min_pixel_m", 0.05, 10.0),
    ("min_visible_fraction", 0.0, 1.0),
    ("max_offset_m", 0.0, 30.0),
    ("junction_clear_m", 0.0, 100.0),
    ("profile_step_m", 0.05, 2.0),
    ("offset_window_m", 0.1, 50.0),
    ("width_window_m", 0.1, 50.0),
    ("position_smoothing_m", 0.0, 500.0),
    ("width_smoothing_m", 0.0, 2000.0),
    ("converge_m", 0.0, 10.0),
    ("unstable_width_m", 0.1, 50.0),
    ("occluded_flag_fraction", 0.0, 1.0),
    ("grade_baseline_m", 1.0, 500.0),
    ("las_cell_m", 0.1, 100.0),
    ("edge_window_m", 0.0, 200.0),
    ("edge_fraction", 0.05, 1.0),
)


@dataclass(frozen=True)
class Refine3DParams:
    """Options of :func:`delineate.core.roads.refine3d.refine_3d`; every length is in metres on the ground.

    Attributes
    ----------
    spacing_m : float
        Resampling interval of the monoplotted centre lines (report: "resampled").
    smoothing_m : float
        Length scale of the smoothing snake (a discrete spline with the ends held fixed); 0: none.
    generalize_tolerance_m : float
        Douglas–Peucker tolerance, in 3-D, of the output LineStrings ("generalized").
    width_min_m, width_max_m, width_step_m : float
        The first optimisation phase's width search: "adjusted in 3 meter steps from 3 to 24 meters".
    occlusion_height_m : float
        DSM − DEM above this hides the road (tree canopy, buildings).
    occlusion_margin_m : float
        Occluded stretches are grown by this along the road (crown edges, shadows).
    min_contrast : float
        Least edge evidence (mean gradient across both ribbon edges, in noise units) for an image
        to pass the visibility table's contrast filter; an image of pure noise scores about 2.5,
        a plainly visible road 20–200.
    max_image_resolution_m : float
        Images coarser than this are left out ("filter ... on resolution"); the report asks for
        "less than 1 meter"; 2 m by default so that 2 m scenes can be refined.
    min_pixel_m : float
        Images finer than this are read at this pixel size (3–24 m widths need no finer).
    min_visible_fraction : float
        Least share of an edge an image must see to be used for it.
    max_images : int
        Images kept per edge, best first ("more than four or five images ... can degrade").
    max_offset_m : float
        Largest lateral move of a centre-line point in the per-point optimisation.
    junction_clear_m : float
        Samples this close to a junction take no part in the fit (the crossing road hides the
        edges); an edge that lies all within junctions takes its neighbours' width.
    profile_step_m : float
        Sampling step across the road of the gradient profiles.
    offset_window_m, width_window_m : float
        Trust region of one iteration: the largest change of a sample's offset and width (the
        search is exhaustive inside it, so it does not bias the optimum).
    position_smoothing_m, width_smoothing_m : float
        Stiffness of the ribbon: length scales of the second-difference (position) and
        first-difference (width) penalties ("slowly varying width, no sharp bends").
    max_iterations : int
        Iterations of the per-point optimisation (report: "to a maximum of five iterations").
    converge_m : float
        Stop when no position or width changes by more than this.
    unstable_width_m : float
        Flag an edge whose fitted widths spread (interquartile range) more than this.
    occluded_flag_fraction : float
        Flag an edge whose canopy-occluded share is above this.
    grade_baseline_m : float
        Along-road gradients are measured over this baseline (DEM noise is not a gradient).
    las_cell_m : float
        Cell size of the DEM/DSM gridded from a LAS/LAZ point cloud.
    edge_window_m : float
        Along-road length over which the brightness profiles are averaged before the road's edges
        are located, and over which the per-sample widths are given as their median.
    edge_fraction : float
        A road edge is the step nearest the centre whose gradient and level change are at least
        this share of the strongest within the ribbon's reach (shoulders and verges beyond it
        do not count).
    fix_dead_ends : bool
        Also hold the degree-1 vertices (road ends) fixed; junctions are always held.

    Raises
    ------
    InvalidParameterError
        A value out of its bounds, not a number, or ``width_min_m > width_max_m``.

    References
    ----------
    .. [1] SRI road-network report, Appendix 1 §5.1.
    """

    spacing_m: float = 2.0
    smoothing_m: float = 4.0
    generalize_tolerance_m: float = 0.25
    width_min_m: float = 3.0
    width_max_m: float = 24.0
    width_step_m: float = 3.0
    occlusion_height_m: float = 2.5
    occlusion_margin_m: float = 6.0
    min_contrast: float = 5.0
    max_image_resolution_m: float = 2.0
    min_pixel_m: float = 0.5
    min_visible_fraction: float = 0.1
    max_images: int = 5
    max_offset_m: float = 4.0
    junction_clear_m: float = 8.0
    profile_step_m: float = 0.25
    offset_window_m: float = 1.5
    width_window_m: float = 2.0
    position_smoothing_m: float = 8.0
    width_smoothing_m: float = 40.0
    max_iterations: int = 5
    converge_m: float = 0.05
    unstable_width_m: float = 3.0
    occluded_flag_fraction: float = 0.1
    grade_baseline_m: float = 20.0
    las_cell_m: float = 2.0
    edge_window_m: float = 10.0
    edge_fraction: float = 0.25
    fix_dead_ends: bool = False

    def __post_init__(self) -> None:
        for name, lo, hi in _BOUNDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise InvalidParameterError(f"{name} must be a number, got {value!r}")
            if not lo <= value <= hi:
                raise InvalidParameterError(f"{name} must be in {lo:g}..{hi:g}, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name, lo_i, hi_i in (("max_images", 1, 32), ("max_iterations", 0, 50)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not lo_i <= value <= hi_i:
                raise InvalidParameterError(f"{name} must be an integer in {lo_i}..{hi_i}, got {value!r}")
        if not isinstance(self.fix_dead_ends, bool):
            raise InvalidParameterError(f"fix_dead_ends must be true or false, got {self.fix_dead_ends!r}")
        if self.width_min_m > self.width_max_m:
            raise InvalidParameterError(
                f"width_min_m ({self.width_min_m:g}) is above width_max_m ({self.width_max_m:g})")

    def as_dict(self) -> dict[str, float | int | bool]:
        """The parameters as plain JSON values."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def width_candidates(self) -> tuple[float, ...]:
        """The widths of the first phase's search, ``width_min_m, +step, ..., <= width_max_m``."""
        n = math.floor((self.width_max_m - self.width_min_m) / self.width_step_m + 1e-9) + 1
        return tuple(self.width_min_m + i * self.width_step_m for i in range(n))
