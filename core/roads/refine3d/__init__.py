"""The high-resolution analysis (HRA): 3-D road ribbons with widths and attributes (Appendix 1 §5.1).

``refine_3d(graph, images, dem=..., dsm=..., las=...)`` turns a 2-D road
graph into 3-D centre lines on the DEM with fitted widths, the visibility
table of the images, ribbon polygons and per-edge attributes; see
:mod:`delineate.core.roads.refine3d.api` for the stages.
"""

from delineate.core.roads.refine3d.api import Refine3DResult, check_inputs, refine_3d, write_ribbons
from delineate.core.roads.refine3d.params import Refine3DParams

__all__ = ["Refine3DParams", "Refine3DResult", "check_inputs", "refine_3d", "write_ribbons"]
