"""Tiled road probability (core.roads.detector.tiled, .probability) on real GeoTIFFs with real ONNX models."""

from __future__ import annotations

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS

from delineate.core.errors import InvalidParameterError, OutputExistsError
from delineate.core.raster import Grid, read_raster, write_raster
from delineate.core.roads.detector import (
    load_model,
    pool_workers,
    road_probability,
    testing,
    working_grid,
    write_road_probability,
)

UTM = CRS.from_epsg(32619)


def _grid(h: int, w: int, res: float = 1.0) -> Grid:
    return Grid(UTM, Affine(res, 0, 300000.0, 0, -res, 4700000.0), w, h)


def _roads(h: int, w: int, seed: int = 0) -> np.ndarray:
    """An 8-bit RGB field with dark roads: a row, a column and a diagonal."""
    rng = np.random.default_rng(seed)
    img = np.clip(165 + 18 * rng.standard_normal((3, h, w)), 0, 255)
    img[:, h // 2 - 1:h // 2 + 2, :] = 35
    img[:, :, w // 3:w // 3 + 3] = 35
    rr = np.arange(h)
    for k in range(3):
        img[:, rr, np.clip(rr + k, 0, w - 1)] = 35
    return img.astype(np.uint8)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    return {"line": load_model(testing.line_model(folder / "line.onnx", multiple=8), threads=1),
            "unet": load_model(testing.unet_model(folder / "unet.onnx", base=4, depth=3, seed=3), threads=1)}


@pytest.fixture(scope="module")
def ortho(tmp_path_factory):
    path = tmp_path_factory.mktemp("ortho") / "ortho.tif"
    img = _roads(530, 700)
    write_raster(path, img, _grid(530, 700), colorinterp=["red", "green", "blue"])
    return path, img


@pytest.mark.parametrize(("tile", "halo", "blend"),
                         [(128, 32, 8), (200, 40, 16), (256, 64, 0), (1024, 64, 16)])
def test_tiled_equals_one_pass_when_the_context_covers_the_models_reach(models, ortho, tile, halo, blend):
    path, img = ortho
    model = models["line"]
    one_pass = model.predict(img / np.float32(255))
    prob = road_probability(path, model=model, tile_px=tile, halo_px=halo, blend_px=blend)
    assert prob.grid == _grid(530, 700) and prob.data.shape == (1, 530, 700)
    assert prob.data.dtype == np.float32 and prob.valid.all()
    np.testing.assert_allclose(prob.data[0], one_pass, atol=1e-5)
    assert prob.data[0, 265, 20:200].min() > 0.6  # the road across


def test_tiled_equals_one_pass_over_all_eight_views(models, ortho):
    path, img = ortho
    model = models["line"]
    one_pass = model.predict(img / np.float32(255), views=8)
    prob = road_probability(path, model=model, tile_px=128, halo_px=32, blend_px=8, views=8)
    np.testing.assert_allclose(prob.data[0], one_pass, atol=1e-5)
    with pytest.raises(InvalidParameterError, match="views must be one of"):
        road_probability(path, model=model, views=5)


def _seam_jump(prob: np.ndarray, seams: list[int]) -> float:
    """Mean |difference| between the columns either side of each seam, over the median elsewhere."""
    steps = np.abs(np.diff(prob, axis=1)).mean(axis=0)
    at = np.array([steps[s - 1] for s in seams])
    elsewhere = np.delete(steps, [s - 1 for s in seams])
    return float(at.max() / np.median(elsewhere))


def test_blended_seams_do_not_show_even_when_the_reach_exceeds_the_context(models, ortho):
    path, img = ortho
    model = models["unet"]  # three poolings: a reach of tens of pixels, more than 8 px of context
    one_pass = model.predict(img / np.float32(255), views=1)  # one view: averaging would hide the seams
    cut = road_probability(path, model=model, tile_px=128, halo_px=8, blend_px=0, views=1).data[0]
    blended = road_probability(path, model=model, tile_px=128, halo_px=16, blend_px=16, views=1).data[0]
    seams = [128, 256, 384, 512, 640]
    assert _seam_jump(cut, seams) > 1.5  # without blending the seams show
    assert _seam_jump(blended, seams) < 1.3
    away = np.ones(700, bool)
    for s in seams:
        away[s - 24:s + 24] = False
    np.testing.assert_allclose(blended[:, away], one_pass[:, away], atol=0.05)
    full_context = road_probability(path, model=model, tile_px=128, halo_px=96, blend_px=16, views=1).data[0]
    assert np.abs(full_context - one_pass).max() < np.abs(blended - one_pass).max()


def test_progress_is_called_after_every_tile(models, ortho):
    calls = []
    road_probability(ortho[0], model=models["line"], tile_px=128, progress=lambda d, t: calls.append((d, t)))
    n = 5 * 6  # 530 / 128 → 5 rows, 700 / 128 → 6 columns
    assert calls == [(i, n) for i in range(1, n + 1)]


def test_a_local_pool_gives_the_same_probability(models, ortho):
    here = road_probability(ortho[0], model=models["line"], tile_px=128)
    pool = road_probability(ortho[0], model=models["line"].path, tile_px=128, workers=2)
    np.testing.assert_array_equal(pool.data, here.data)


def test_a_pool_is_started_only_for_a_grid_large_enough_to_repay_it():
    from delineate.core.roads.detector.tiled import POOL_MIN_PIXELS

    side = int(POOL_MIN_PIXELS**0.5)
    assert pool_workers(_grid(1500, 1500), 2, None) == 1
    assert pool_workers(_grid(side - 1, side - 1), 4, None) == 1
    assert pool_workers(_grid(side + 1, side + 1), 2, None) == 2
    assert pool_workers(_grid(side + 1, side + 1), 1, None) == 1
    assert pool_workers(_grid(100, 100), 2, object()) == 2  # an executor takes the tiles whatever the size


def test_a_panchromatic_image_is_fed_as_grey_rgb(models, tmp_path, ortho):
    _, img = ortho
    grey = img[:1]
    write_raster(tmp_path / "pan.tif", grey, _grid(530, 700))
    write_raster(tmp_path / "rgb.tif", np.repeat(grey, 3, axis=0), _grid(530, 700),
                 colorinterp=["red", "green", "blue"])
    pan = road_probability(tmp_path / "pan.tif", model=models["line"], tile_px=256)
    rgb = road_probability(tmp_path / "rgb.tif", model=models["line"], tile_px=256)
    np.testing.assert_array_equal(pan.data, rgb.data)
    assert pan.data[0, 265, 20:200].min() > 0.6


def test_nodata_is_zero_and_masked_and_does_not_leak(models, tmp_path, ortho):
    _, img = ortho
    valid = np.ones((530, 700), bool)
    valid[:, 450:] = False  # the right part of the image holds no data
    write_raster(tmp_path / "nd.tif", img, _grid(530, 700), valid=valid, colorinterp=["red", "green", "blue"])
    prob = road_probability(tmp_path / "nd.tif", model=models["line"], tile_px=128)
    assert np.array_equal(prob.valid, valid)
    assert (prob.data[0, :, 450:] == 0).all()
    assert prob.data[0, 265, 20:200].min() > 0.6
    report = write_road_probability(tmp_path / "nd.tif", tmp_path / "p.tif", model=models["line"],
                                    tile_px=128)
    back = read_raster(tmp_path / "p.tif")
    assert np.array_equal(back.valid, valid) and report.counts["valid_pixels"] == valid.sum()


def test_a_finer_image_is_read_at_the_models_resolution_in_metres(models, tmp_path):
    img = np.repeat(np.repeat(_roads(160, 200), 2, axis=1), 2, axis=2)  # the same scene at 0.5 m
    write_raster(tmp_path / "fine.tif", img, _grid(320, 400, 0.5), colorinterp=["red", "green", "blue"])
    prob = road_probability(tmp_path / "fine.tif", model=models["line"], tile_px=128)
    assert prob.grid == _grid(160, 200, 1.0)
    assert prob.data[0, 80, 10:60].min() > 0.6


def test_a_lon_lat_image_gets_a_utm_working_grid(models, tmp_path):
    grid = Grid(CRS.from_epsg(4326), Affine(1e-5, 0, -71.0, 0, -1e-5, 42.0), 300, 300)
    write_raster(tmp_path / "ll.tif", _roads(300, 300), grid, colorinterp=["red", "green", "blue"])
    prob = road_probability(tmp_path / "ll.tif", model=models["line"], tile_px=128)
    assert prob.grid.crs.to_epsg() == 32619 and prob.grid.resolution == (1.0, 1.0)


@pytest.mark.parametrize("dtype", ["uint8", "float32"])
def test_the_geotiff_holds_the_probability_on_the_working_grid(models, tmp_path, ortho, dtype):
    out = tmp_path / f"prob-{dtype}.tif"
    report = write_road_probability(ortho[0], out, model=models["line"], tile_px=128, dtype=dtype)
    mem = road_probability(ortho[0], model=models["line"], tile_px=128)
    back = read_raster(out)
    assert back.grid == mem.grid == report.grid and back.data.dtype == np.dtype(dtype)
    scale = 255.0 if dtype == "uint8" else 1.0
    np.testing.assert_allclose(back.data[0] / scale, mem.data[0], atol=0.5 / 255 + 1e-6)
    assert report.counts["tiles"] == 30 and report.to_dict()["dtype"] == dtype


def test_on_a_coarser_grid_the_probability_is_the_block_mean(models, ortho):
    path, _ = ortho
    ld = _grid(530 // 4, 700 // 4, 4.0)
    fine = road_probability(path, model=models["line"], tile_px=128)
    coarse = road_probability(path, model=models["line"], grid=ld, tile_px=128)
    assert coarse.grid == ld and working_grid(ld, 1.0).shape == (528, 700)
    blocks = fine.data[0, :528, :700].reshape(132, 4, 175, 4).mean(axis=(1, 3))
    # the working grid stops at row 528 (not 530): the model sees another bottom edge there
    np.testing.assert_allclose(coarse.data[0, :128], blocks[:128], atol=1e-4)


def test_the_output_is_atomic_and_an_existing_file_is_kept(models, tmp_path, ortho):
    out = tmp_path / "prob.tif"
    out.write_bytes(b"keep me")
    with pytest.raises(OutputExistsError):
        write_road_probability(ortho[0], out, model=models["line"])
    assert out.read_bytes() == b"keep me"

    def interrupt(done: int, total: int) -> None:
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_road_probability(ortho[0], out, model=models["line"], tile_px=128, overwrite=True,
                               progress=interrupt)
    assert out.read_bytes() == b"keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["prob.tif"]
    with pytest.raises(KeyboardInterrupt):
        write_road_probability(ortho[0], tmp_path / "ld.tif", model=models["line"], tile_px=128,
                               grid=_grid(132, 175, 4.0), progress=interrupt)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["prob.tif"]


@pytest.mark.parametrize(("kw", "what"), [({"tile_px": 32}, "tile_px"), ({"halo_px": -1}, "halo_px"),
                                          ({"blend_px": 80, "halo_px": 64}, "blend_px"),
                                          ({"workers": 0}, "workers"), ({"threads": 0}, "threads")])
def test_tiling_parameters_out_of_range_are_refused(models, ortho, kw, what):
    with pytest.raises(InvalidParameterError, match=what):
        road_probability(ortho[0], model=models["line"], **kw)


def test_tiles_run_on_a_dask_cluster(models, ortho):
    distributed = pytest.importorskip("distributed")
    here = road_probability(ortho[0], model=models["line"], tile_px=128)
    with (distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                   dashboard_address=None) as cluster,
          distributed.Client(cluster) as client):
        calls = []
        prob = road_probability(ortho[0], model=models["line"].path, tile_px=128,
                                executor=client.get_executor(pure=False),
                                progress=lambda d, t: calls.append(d))
        ran_on = client.run(lambda: __import__("sys").modules.get("onnxruntime") is not None)
    np.testing.assert_array_equal(prob.data, here.data)
    assert calls == list(range(1, 31)) and any(ran_on.values())  # the workers ran the model
