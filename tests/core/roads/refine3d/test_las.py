from __future__ import annotations

import builtins

import numpy as np
import pytest
from pyproj import CRS

from delineate.core.errors import CoreError, CRSError, RasterIOError
from delineate.core.roads.refine3d.las import grid_point_cloud, read_las

laspy = pytest.importorskip("laspy")

FT_CRS = CRS.from_epsg(2263)  # NAD83 / New York Long Island (ftUS)


def _write_las(path, *, crs=None, n=4000, seed=0):
    """Ground on a tilted plane (z = 100 + 0.02 x ft) and a block of 'trees' 40 ft up."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(1000, 2000, n)
    y = rng.uniform(5000, 6000, n)
    z = 100 + 0.02 * (x - 1000)
    cls = np.full(n, 2, np.uint8)
    trees = (x > 1400) & (x < 1600) & (y > 5400) & (y < 5600)
    tall = trees & (rng.random(n) < 0.9)  # first returns on the crowns, a few through to the ground
    z = np.where(tall, z + 40, z)
    cls[tall] = 1
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = [0.01, 0.01, 0.01]
    header.offsets = [0, 0, 0]
    if crs is not None:
        header.add_crs(crs)
    las = laspy.LasData(header)
    las.x, las.y, las.z, las.classification = x, y, z, cls
    las.write(path)
    return x, y, z, cls


def test_ground_tin_and_dsm_in_metres(tmp_path):
    _x, _y, z, _cls = _write_las(tmp_path / "c.las", crs=FT_CRS)
    cloud = read_las(tmp_path / "c.las")
    assert cloud.unit_source == "horizontal CRS unit"
    np.testing.assert_allclose(cloud.z, z * 1200 / 3937, atol=0.01)  # LAS stores 0.01 ft steps
    dem, dsm = grid_point_cloud(cloud, cell_m=2.0)
    assert dem.grid.crs == FT_CRS and dem.resolution_m == pytest.approx(2.0)
    qx, qy = np.array([1100.0, 1500.0, 1900.0]), np.array([5100.0, 5500.0, 5900.0])
    zg, gap = dem.sample(qx, qy, FT_CRS)
    assert not gap.any()
    np.testing.assert_allclose(zg, (100 + 0.02 * (qx - 1000)) * 1200 / 3937, atol=0.02)
    top, _ = dsm.sample(qx, qy, FT_CRS)
    assert top[1] - zg[1] > 10.0 and abs(top[0] - zg[0]) < 0.2  # open ground: DSM on the DEM
    assert np.all(dsm.values >= dem.values - 1e-9)


def test_units_flag_and_assumed_crs(tmp_path):
    _, _, z, _ = _write_las(tmp_path / "nocrs.las")
    with pytest.raises(CRSError, match="no CRS"):
        read_las(tmp_path / "nocrs.las")
    cloud = read_las(tmp_path / "nocrs.las", assume_crs="EPSG:32618", units="ft")
    assert cloud.unit_source == "given"
    np.testing.assert_allclose(cloud.z, z * 0.3048, atol=0.01)


def test_missing_file_bad_file_and_missing_laspy(tmp_path, monkeypatch):
    with pytest.raises(RasterIOError, match="no such"):
        read_las(tmp_path / "missing.las")
    (tmp_path / "bad.las").write_text("not a point cloud")
    with pytest.raises(RasterIOError, match="not a readable"):
        read_las(tmp_path / "bad.las")
    real_import = builtins.__import__

    def no_laspy(name, *args, **kwargs):
        if name == "laspy":
            raise ImportError("no laspy")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_laspy)
    with pytest.raises(CoreError, match=r"pip install 'delineate\[las\]'"):
        read_las(tmp_path / "bad.las")
