"""Loading and validating road models (core.roads.detector.model) with real ONNX files and ONNX Runtime."""

from __future__ import annotations

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.roads.detector import testing
from delineate.core.roads.detector.model import RoadModel, default_model_path, load_model


@pytest.fixture(scope="module")
def line_onnx(tmp_path_factory):
    return testing.line_model(tmp_path_factory.mktemp("models") / "line.onnx", multiple=8)


def _road_image(h: int = 120, w: int = 136) -> np.ndarray:
    img = np.full((3, h, w), 0.8, np.float32)
    img[:, 60:63, :] = 0.15  # a 3-px dark road across the tile
    return img


def test_model_declares_its_metadata_and_predicts_the_input_shape(line_onnx):
    model = load_model(line_onnx, threads=1)
    assert model.resolution_m == 1.0 and model.multiple == 8 and model.threshold == 0.5
    assert model.info.version == "test-0" and model.info.to_dict()["multiple"] == 8
    img = _road_image()
    before = img.copy()
    prob = model.predict(img)
    assert prob.shape == (120, 136) and prob.dtype == np.float32
    assert np.array_equal(img, before)  # input not modified
    assert prob[61, 20:120].min() > 0.9 and prob[20, 20:120].max() < 0.1
    assert prob.min() >= 0.0 and prob.max() <= 1.0


@pytest.mark.parametrize("shape", [(64, 64), (61, 77), (1, 9), (9, 1)])
def test_any_size_is_padded_to_the_multiple_and_cropped_back(line_onnx, shape):
    prob = load_model(line_onnx, threads=1).predict(np.full((3, *shape), 0.5, np.float32))
    assert prob.shape == shape


def test_a_grey_image_is_fed_as_three_equal_channels(line_onnx):
    model = load_model(line_onnx, threads=1)
    rgb = _road_image()
    np.testing.assert_array_equal(model.predict(rgb[0]), model.predict(rgb))
    np.testing.assert_array_equal(model.predict(rgb[:1]), model.predict(rgb))


@pytest.mark.parametrize("shape", [(2, 16, 16), (4, 16, 16), (3, 0, 16), (16,)])
def test_other_band_counts_are_refused(line_onnx, shape):
    with pytest.raises(InvalidInputError, match="takes"):
        load_model(line_onnx, threads=1).predict(np.zeros(shape, np.float32))


def test_a_process_loads_a_file_once_and_again_when_it_changes(tmp_path):
    path = testing.line_model(tmp_path / "m.onnx")
    a = load_model(path, threads=1)
    assert load_model(path, threads=1) is a
    assert load_model(path, threads=2) is not a
    testing.line_model(path, gain=6.0)  # rewritten in place: another size or mtime
    assert load_model(path, threads=1) is not a


def test_threads_are_bounded(line_onnx):
    with pytest.raises(InvalidParameterError, match="threads"):
        RoadModel(line_onnx, threads=0)


def _broken(tmp_path, kind: str):
    path = tmp_path / f"{kind}.onnx"
    meta = testing.contract_metadata()
    if kind == "corrupt":
        path.write_bytes(b"\x08\x07not an onnx protobuf" * 10)
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "truncated":
        testing.line_model(path)
        path.write_bytes(path.read_bytes()[:200])
    elif kind == "four-channels":
        testing.line_model(path, in_channels=4)
    elif kind == "input-name":
        testing.line_model(path, input_name="input")
    elif kind == "output-name":
        testing.line_model(path, output_name="logits")
    elif kind == "no-metadata":
        testing.line_model(path, metadata={})
    elif kind in ("kind", "resolution_m", "multiple", "channels", "threshold"):
        bad = {"kind": "segmentation", "resolution_m": "-1", "multiple": "eight", "channels": "bgr",
               "threshold": "2"}[kind]
        testing.line_model(path, metadata={**meta, f"delineate.{kind}": bad})
    elif kind == "missing-resolution":
        testing.line_model(path, metadata={k: v for k, v in meta.items() if k != "delineate.resolution_m"})
    elif kind == "wrong-multiple":
        # pools by 8 but declares 3: a 6×6 probe image cannot pass through
        testing.line_model(path, metadata={**meta, "delineate.multiple": "3"})
    return path


@pytest.mark.parametrize("kind", ["corrupt", "empty", "truncated", "four-channels", "input-name",
                                  "output-name", "no-metadata", "kind", "resolution_m", "multiple",
                                  "channels", "threshold", "missing-resolution", "wrong-multiple"])
def test_a_model_that_breaks_the_contract_is_refused_in_one_line(tmp_path, kind):
    path = _broken(tmp_path, kind)
    with pytest.raises(InvalidInputError) as info:
        load_model(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message, message


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(InvalidInputError, match="no such road model file"):
        load_model(tmp_path / "nope.onnx")


def test_a_unet_runs_any_multiple_of_its_pooling(tmp_path):
    model = load_model(testing.unet_model(tmp_path / "unet.onnx", base=4, depth=2), threads=1)
    assert model.multiple == 4
    prob = model.predict(np.random.default_rng(0).random((3, 37, 50), dtype=np.float32))
    assert prob.shape == (37, 50) and np.isfinite(prob).all()


def test_the_shipped_model_loads_and_finds_a_road_drawn_in_a_tile():
    model = load_model(default_model_path())  # the package ships it: no skip
    assert model.info.metadata["delineate.kind"] == "road-probability" and model.resolution_m > 0
    rng = np.random.default_rng(1)
    img = np.clip(0.45 + 0.05 * rng.standard_normal((3, 256, 256)), 0, 1).astype(np.float32)
    img[:, 124:132, :] = 0.75  # an 8-m pale road across a textured field
    prob = model.predict(img)
    assert prob.shape == (256, 256)
    assert np.median(prob[126:130, 32:224]) > np.median(prob[32:96, 32:224]) + 0.2


def test_views_average_the_flips_and_quarter_turns_turned_back(tmp_path):
    model = load_model(testing.unet_model(tmp_path / "unet.onnx", base=4, depth=2), threads=1)
    img = np.random.default_rng(3).random((3, 36, 52), dtype=np.float32)  # padded to 36 × 52
    one = model.predict(img, views=1)
    # by hand: each view of the image through the model, turned back
    seen = [one,
            model.predict(img[:, :, ::-1], views=1)[:, ::-1],
            model.predict(img[:, ::-1, :], views=1)[::-1, :],
            model.predict(img[:, ::-1, ::-1], views=1)[::-1, ::-1],
            model.predict(img.transpose(0, 2, 1), views=1).T,
            model.predict(img.transpose(0, 2, 1)[:, :, ::-1], views=1)[:, ::-1].T,
            model.predict(img.transpose(0, 2, 1)[:, ::-1, :], views=1)[::-1, :].T,
            model.predict(img.transpose(0, 2, 1)[:, ::-1, ::-1], views=1)[::-1, ::-1].T]
    for n in (2, 4, 8):
        np.testing.assert_allclose(model.predict(img, views=n), np.mean(seen[:n], axis=0), atol=1e-6)
    assert np.abs(model.predict(img, views=8) - one).max() > 1e-4  # an untrained net is not symmetric
    np.testing.assert_array_equal(model.predict(img), one)  # the default: the image as it is


@pytest.mark.parametrize("views", [0, 3, 16])
def test_other_numbers_of_views_are_refused(line_onnx, views):
    with pytest.raises(InvalidParameterError, match="views must be one of 1, 2, 4, 8"):
        load_model(line_onnx, threads=1).predict(np.zeros((3, 16, 16), np.float32), views=views)
