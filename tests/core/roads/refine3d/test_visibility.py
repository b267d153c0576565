from __future__ import annotations

import numpy as np
from affine import Affine
from pyproj import CRS
from shapely import LineString

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid
from delineate.core.roads.refine3d import Refine3DParams
from delineate.core.roads.refine3d.elevation import ElevationGrid
from delineate.core.roads.refine3d.monoplot import monoplot
from delineate.core.roads.refine3d.visibility import occlusion, select_images

UTM = CRS.from_epsg(32618)


class _Layer:
    def __init__(self, index, gsd):
        self.index, self.gsd_m, self.path = index, gsd, f"img{index}.tif"


def _line_graph():
    g = RoadGraph(crs=UTM)
    a, b = g.add_vertex((10, 100)), g.add_vertex((190, 100))
    g.add_edge(a, b, LineString([(10, 100), (190, 100)]))
    return g


def _models(block=None, height=15.0):
    grid = Grid(UTM, Affine(1.0, 0, 0, 0, -1.0, 200), 200, 200)
    dem = np.full((200, 200), 30.0)
    dsm = dem.copy()
    if block is not None:
        (x0, x1), (y0, y1) = block
        dsm[200 - y1:200 - y0, x0:x1] += height
    kw = {"unit_m": 1.0, "unit_source": "given", "source": "test"}
    ok = np.ones((200, 200), bool)
    return ElevationGrid.from_array(dem, ok, grid, **kw), ElevationGrid.from_array(dsm, ok, grid, **kw)


def test_canopy_over_the_road_hides_it_and_its_edges_keep_it_out_of_the_fit():
    g = _line_graph()
    p = Refine3DParams(occlusion_margin_m=4.0)
    dem, dsm = _models(block=((80, 120), (90, 110)))  # crowns over 40 m of road
    cl = monoplot(g, dem, spacing_m=2.0, smoothing_m=0.0)
    hidden, excluded, hag = occlusion(cl, dem, dsm, g, width_m=np.full(len(cl.z), 8.0), params=p)
    x = cl.xy[:, 0]
    assert hidden[(x > 82) & (x < 118)].all() and not hidden[(x < 70) | (x > 130)].any()
    assert excluded[(x > 77) & (x < 123)].all() and not excluded[(x < 70) | (x > 130)].any()
    assert hag[(x > 85) & (x < 115)].min() > 10
    dem, dsm = _models(block=((80, 120), (104, 110)))  # a tree row beside the road: an edge hidden
    hidden, excluded, _ = occlusion(cl, dem, dsm, g, width_m=np.full(len(cl.z), 8.0), params=p)
    assert not hidden.any() and excluded[(x > 85) & (x < 115)].all()
    dem, dsm = _models(block=((80, 120), (90, 110)), height=2.0)  # a hedge below the threshold
    hidden, excluded, _ = occlusion(cl, dem, dsm, g, width_m=np.full(len(cl.z), 8.0), params=p)
    assert not excluded.any()
    none = occlusion(cl, dem, None, g, width_m=np.full(len(cl.z), 8.0), params=p)
    assert not none[0].any() and not none[1].any()


def test_select_images_filters_ranks_and_caps():
    g = _line_graph()
    dem, _ = _models()
    cl = monoplot(g, dem, spacing_m=2.0, smoothing_m=0.0)
    n = len(cl.z)
    gsd = [0.5, 1.0, 1.0, 3.0, 1.0, 0.5, 0.7, 0.9]
    layers = [_Layer(i, s) for i, s in enumerate(gsd)]
    visible = np.ones((8, n), bool)
    visible[4, : n // 20] = True
    visible[4, n // 20:] = False  # sees 5 %
    contrast = np.array([[30.0, 25, 0.5, 40, 30, 20, 28, 26]])
    sel = select_images(cl, layers, in_footprint=visible, visible=visible, occluded=np.zeros(n, bool),
                        contrast=contrast, polarity=np.ones((1, 8), int),
                        params=Refine3DParams(min_visible_fraction=0.1))
    reasons = {row["image"]: row["reason"] for row in sel.rows}
    assert reasons[2] == "low contrast" and reasons[3] == "resolution" and reasons[4] == "little visible"
    assert len(sel.chosen[0]) == 5 and set(sel.chosen[0]) == {0, 1, 5, 6, 7}
    assert sel.chosen[0][0] == 0  # high contrast at the finest resolution first
    ranks = {row["image"]: row["rank"] for row in sel.rows if row["chosen"]}
    assert sorted(ranks.values()) == [0, 1, 2, 3, 4]
    one = select_images(cl, layers, in_footprint=visible, visible=visible, occluded=np.zeros(n, bool),
                        contrast=contrast, polarity=np.ones((1, 8), int), params=Refine3DParams(max_images=1))
    assert one.chosen == [[0]]
