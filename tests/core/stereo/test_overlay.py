from __future__ import annotations

import numpy as np
import pytest

from delineate.core.errors import InvalidInputError, OutputExistsError, RasterIOError
from delineate.core.stereo.overlay import (
    BLOCK,
    LABEL_COLOURS,
    LABELS,
    block_features,
    builtin_model,
    labels_from_picture,
    load_model,
    scene_sketch,
    train_overlay,
)
from delineate.core.stereo.scenes import class_patch, synthetic_scene

NATURAL = (1, 2, 3, 4)  # sky, water, vegetation, rock/soil


def majority(labels: np.ndarray) -> int:
    return int(np.bincount(labels.ravel(), minlength=len(LABELS)).argmax())


def test_block_features_are_mean_and_variance_of_4x4_blocks():
    img = np.zeros((8, 12, 3), np.float32)
    img[:4, :4] = [10, 20, 30]
    img[4:, 4:8, 0] = np.tile([0, 4], (4, 2))
    f = block_features(img)
    assert f.shape == (2, 3, 6)
    np.testing.assert_allclose(f[0, 0], [10, 20, 30, 0, 0, 0])
    np.testing.assert_allclose(f[1, 1], [2, 0, 0, 4, 0, 0])
    assert block_features(img[..., 0]).shape == (2, 3, 2)   # grey: mean and variance


@pytest.mark.parametrize(("label", "least"), [(1, 7), (2, 7), (3, 7), (4, 5)])
def test_builtin_model_labels_its_own_kinds_of_patches(label, least):
    hits = [majority(scene_sketch(class_patch(label, seed=s))) == label for s in range(2000, 2008)]
    assert sum(hits) >= least, (LABELS[label], hits)


def test_builtin_model_on_held_out_synthetic_scenes():
    scenes = [synthetic_scene(s) for s in (500, 501, 502)]
    acc = [float((scene_sketch(img) == lab).mean()) for img, lab in scenes]
    assert np.mean(acc) > 0.8, acc


def test_a_model_trained_on_patches_labels_new_patches():
    images = [class_patch(lab, seed=s) for lab in range(1, 6) for s in range(20)]
    labels = [np.full(images[i].shape[:2], 1 + i // 20, np.uint8) for i in range(len(images))]
    model = train_overlay(images, labels)
    assert model.channels == 3
    for lab in NATURAL:
        hits = [majority(model.predict_blocks(class_patch(lab, seed=s))) == lab for s in range(100, 110)]
        assert sum(hits) >= 8, (LABELS[lab], hits)



def test_man_made_is_recognised_above_chance():
    # the weak class of these features (flat paint looks like overcast sky, brick like soil): the built-in
    # model, trained on whole scenes, still labels its blocks far above chance (1/5)
    made = np.concatenate([scene_sketch(class_patch(5, seed=s)).ravel() for s in range(2000, 2016)])
    assert (made == 5).mean() > 0.4


def test_grey_images_use_the_grey_model():
    grey = class_patch(3, seed=9).mean(axis=2)
    out = scene_sketch(grey)
    assert out.shape == grey.shape and out.dtype == np.uint8
    assert builtin_model(1).channels == 1 and builtin_model(3).channels == 3


def test_save_and_load_round_trip(tmp_path):
    img, lab = synthetic_scene(7, shape=(64, 96))
    model = train_overlay([img], [lab])
    path = model.save(tmp_path / "m.yml.gz")
    again = load_model(path)
    np.testing.assert_array_equal(again.predict_blocks(img), model.predict_blocks(img))
    with pytest.raises(OutputExistsError):
        model.save(path)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temporary left behind


def test_load_model_refuses_other_files(tmp_path):
    with pytest.raises(RasterIOError):
        load_model(tmp_path / "missing.yml")
    (tmp_path / "x.yml").write_text("%YAML:1.0\nfoo: 1\n")
    with pytest.raises(RasterIOError):
        load_model(tmp_path / "x.yml")


def test_label_pictures_in_codes_or_overlay_colours():
    codes = np.array([[0, 1], [2, 5]], np.uint8)
    colours = np.array([[LABEL_COLOURS[c] for c in row] for row in codes], np.uint8)
    np.testing.assert_array_equal(labels_from_picture(codes), codes)
    np.testing.assert_array_equal(labels_from_picture(colours), codes)
    with pytest.raises(InvalidInputError):
        labels_from_picture(np.full((2, 2, 3), 7, np.uint8))
    with pytest.raises(InvalidInputError):
        labels_from_picture(np.full((2, 2), 9, np.uint8))


def test_training_needs_two_classes():
    img, _ = synthetic_scene(1, shape=(32, 32))
    with pytest.raises(InvalidInputError):
        train_overlay([img], [np.full((32, 32), 3, np.uint8)])


def test_sketch_is_full_resolution_and_input_not_modified():
    img, _ = synthetic_scene(3, shape=(66, 90))   # not a multiple of the block
    before = img.copy()
    out = scene_sketch(img)
    assert out.shape == (66, 90) and BLOCK == 4
    np.testing.assert_array_equal(img, before)
