"""Loaders (Minari dataset, image folder) and the episode-level split."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from reward_vision.data import (
    DataError,
    LabelledImages,
    load_data,
    load_folder,
    load_minari,
    split_episodes,
)
from reward_vision.synthetic import make_folder_dataset, scripted_episodes


def test_minari_loader_reads_images_labels_and_pan(tiny_data, tiny_dataset_id):
    d = tiny_data
    assert d.images.shape == (8 * 13, 128, 128, 3) and d.images.dtype == np.uint8
    assert d.inserted.dtype == bool and 0 < d.inserted.sum() < len(d)
    assert d.episode_ids.tolist() == list(range(8))
    assert d.pan is not None and np.all(np.abs(d.pan) <= 0.2)
    # pan is constant within an episode
    assert all(np.ptp(d.pan[d.episodes == e]) == 0 for e in d.episode_ids)
    assert d.source == f"minari:{tiny_dataset_id}"


def test_minari_labels_match_the_demos(tiny_data):
    eps = scripted_episodes(4, 4, seed=3, steps=12)
    np.testing.assert_array_equal(tiny_data.inserted, np.concatenate([e["inserted"] for e in eps]))


def test_minari_by_path(tiny_data, tiny_dataset_id, minari_root):
    d = load_data(str(minari_root / tiny_dataset_id))
    np.testing.assert_array_equal(d.inserted, tiny_data.inserted)


def test_missing_minari_dataset(minari_root):
    with pytest.raises(DataError, match="no Minari dataset"):
        load_data("test/does-not-exist-v0")


def test_folder_round_trip(tmp_path):
    root = make_folder_dataset(tmp_path / "robot", 1, 1, seed=3, steps=5)
    d = load_data(str(root))
    assert d.source.startswith("folder:")
    assert d.images.shape == (12, 128, 128, 3)
    assert d.episode_ids.tolist() == [0, 1]
    eps = scripted_episodes(1, 1, seed=3, steps=5)
    np.testing.assert_array_equal(d.inserted, np.concatenate([e["inserted"] for e in eps]))
    np.testing.assert_array_equal(d.images, np.concatenate([e["image"] for e in eps]))  # lossless
    assert d.pan is not None
    with pytest.raises(DataError, match="not empty"):
        make_folder_dataset(root, 1, 1)  # a folder that holds a dataset is never written over
    assert load_data(str(root)).images.shape == (12, 128, 128, 3)


def test_folder_errors(tmp_path):
    with pytest.raises(DataError, match="labels.csv"):
        load_folder(tmp_path)
    (tmp_path / "labels.csv").write_text("file,inserted\na.png,1\n")
    with pytest.raises(DataError, match="lacks columns"):
        load_folder(tmp_path)
    (tmp_path / "labels.csv").write_text("file,episode,inserted\na.png,0,1\n")
    with pytest.raises(DataError, match="cannot read image"):
        load_folder(tmp_path)


def test_folder_rows_that_cannot_be_read_are_named(tmp_path):
    root = make_folder_dataset(tmp_path / "robot", 1, 1, seed=3, steps=2)
    labels = (root / "labels.csv").read_text().splitlines()
    labels[2] = labels[2].replace(",0,", ",first,", 1)  # the episode column
    (root / "labels.csv").write_text("\n".join(labels) + "\n")
    with pytest.raises(DataError, match="the row of ep000_001.png: invalid literal"):
        load_folder(root)


def test_minari_images_must_be_uint8(monkeypatch):
    minari = pytest.importorskip("minari")
    t = 3
    episode = SimpleNamespace(
        id=0, observations={"image": np.zeros((t, 128, 128, 3), np.float32)},
        infos={"inserted": np.zeros(t, bool)},
    )  # fmt: skip
    dataset = SimpleNamespace(
        storage=SimpleNamespace(get_episode_metadata=lambda ids: [{"id": 0}]),
        episode_indices=[0], iterate_episodes=lambda: iter([episode]),
    )  # fmt: skip
    monkeypatch.setattr(minari, "load_dataset", lambda _id: dataset)
    with pytest.raises(DataError, match="episode 0: images are float32, expected uint8"):
        load_minari("some/float-images-v0")


def test_split_holds_out_whole_episodes_of_both_kinds(tiny_data):
    train, val = split_episodes(tiny_data, 0.25, seed=0)
    assert not set(train) & set(val) and set(train) | set(val) == set(range(8))
    has_pos = {e: tiny_data.inserted[tiny_data.episodes == e].any() for e in range(8)}
    assert {has_pos[e] for e in val} == {True, False}
    assert split_episodes(tiny_data, 0.25, seed=0)[1].tolist() == val.tolist()


def test_split_keeps_each_strategy_in_training(tiny_data):
    assert tiny_data.strategy is None  # the synthetic dataset records none
    negatives = [e for e in range(8) if not tiny_data.inserted[tiny_data.episodes == e].any()]
    names = {e: "insert" for e in range(8)} | {e: "b" for e in negatives[1:]}
    names[negatives[0]] = "solo"  # a failure mode shown once
    strategy = np.array([names[e] for e in tiny_data.episodes])
    named = dataclasses.replace(tiny_data, strategy=strategy)
    solo_held_out = 0
    for seed in range(12):
        plain_train, plain_val = split_episodes(tiny_data, 0.25, seed)
        train, val = split_episodes(named, 0.25, seed)
        assert negatives[0] in train and len(val) == len(plain_val)
        assert {e in negatives for e in val} == {True, False}  # both kinds still held out
        if negatives[0] in plain_val:  # swapped with another negative, one of the b's
            solo_held_out += 1
            assert set(val) - set(plain_val) <= set(negatives[1:])
        else:  # nothing to repair: the split is the plain one
            assert train.tolist() == plain_train.tolist()
    assert solo_held_out > 0  # the case happened
    assert named.select_episodes([negatives[0]]).strategy.tolist() == ["solo"] * int(
        (tiny_data.episodes == negatives[0]).sum()
    )


def test_bad_arrays():
    with pytest.raises(DataError, match="uint8"):
        LabelledImages(np.zeros((2, 8, 8, 3), np.float32), np.zeros(2, bool), np.zeros(2, int))
    with pytest.raises(DataError, match="same length"):
        LabelledImages(np.zeros((2, 8, 8, 3), np.uint8), np.zeros(3, bool), np.zeros(2, int))
    with pytest.raises(DataError, match="strategy"):
        image = np.zeros((2, 8, 8, 3), np.uint8)
        LabelledImages(image, np.zeros(2, bool), np.zeros(2, int), strategy=np.array(["a"]))
