"""Save / load round trips, the model-dir checks, input checks and the both-models reward rule."""

import json

import numpy as np
import pytest

from reward_vision import FORMAT_VERSION, ImageInputError, ModelDirError, RewardEnsemble

from .helpers import constant_ensemble


def test_reward_needs_both_models_above_threshold(images):
    assert constant_ensemble(3.0, 3.0).reward(images).tolist() == [1.0] * 5
    assert constant_ensemble(3.0, 1.0).reward(images).tolist() == [0.0] * 5
    assert constant_ensemble(1.0, 3.0).reward(images).tolist() == [0.0] * 5
    # strictly above logit 2 (p 0.8808)
    assert constant_ensemble(2.0, 2.0).reward(images).tolist() == [0.0] * 5
    assert constant_ensemble(2.01, 2.01).reward(images).tolist() == [1.0] * 5


def test_probabilities_and_threshold(images):
    ens = constant_ensemble(2.0, -1.0)
    p = ens.probabilities(images)
    assert p.shape == (5, 2)
    np.testing.assert_allclose(p[0], [0.8808, 0.2689], atol=1e-4)
    assert ens.threshold_probability == pytest.approx(0.8808, abs=1e-4)
    f, r = ens.features_and_reward(images)
    assert f.shape == (5, 8) and r.shape == (5,)
    np.testing.assert_array_equal(f, ens.features(images))


def test_save_load_round_trip(tmp_path, images):
    ens = constant_ensemble(3.0, 1.0)
    ens.save(tmp_path, {"seeds": [0, 1]})
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["format_version"] == FORMAT_VERSION
    assert cfg["threshold_logit"] == 2.0 and cfg["num_models"] == 2 and cfg["image_size"] == 128
    assert cfg["architecture"]["channels"] == [16, 32, 16]
    assert set(cfg["files"]) == {"model_0.safetensors", "model_1.safetensors"}
    assert all(len(v["sha256"]) == 64 for v in cfg["files"].values())
    loaded = RewardEnsemble.load(tmp_path)
    a, b = ens.predict(images), loaded.predict(images)
    np.testing.assert_array_equal(a.features, b.features)
    np.testing.assert_array_equal(a.logits, b.logits)
    assert loaded.config["seeds"] == [0, 1]


def test_trained_model_dir_loads(tiny_model_dir, images):
    ens = RewardEnsemble.load(tiny_model_dir)
    cfg = ens.config
    assert cfg["seeds"] == [0, 1] and cfg["val_episodes"] and cfg["train_episodes"]
    assert not set(cfg["val_episodes"]) & set(cfg["train_episodes"])
    assert cfg["training"]["loss"]["noise"] == 1.0
    assert ens.reward(images).shape == (5,)


def test_checksum_mismatch(tmp_path):
    constant_ensemble(3.0, 1.0).save(tmp_path)
    other = tmp_path / "other"
    constant_ensemble(-3.0, 1.0).save(other)
    (tmp_path / "model_1.safetensors").write_bytes((other / "model_0.safetensors").read_bytes())
    with pytest.raises(ModelDirError, match="checksum mismatch.*model_1"):
        RewardEnsemble.load(tmp_path)


def test_missing_files_and_bad_config(tmp_path):
    with pytest.raises(ModelDirError, match="does not exist"):
        RewardEnsemble.load(tmp_path / "nope")
    with pytest.raises(ModelDirError, match="config.json not found"):
        RewardEnsemble.load(tmp_path)
    constant_ensemble(3.0, 1.0).save(tmp_path)
    (tmp_path / "model_0.safetensors").unlink()
    with pytest.raises(ModelDirError, match="model_0.safetensors is missing"):
        RewardEnsemble.load(tmp_path)
    cfg = json.loads((tmp_path / "config.json").read_text())
    cfg["format_version"] = 99
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelDirError, match="format_version 99"):
        RewardEnsemble.load(tmp_path)
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(ModelDirError, match="not valid JSON"):
        RewardEnsemble.load(tmp_path)


def test_weights_of_another_architecture(tmp_path):
    constant_ensemble(3.0, 1.0).save(tmp_path)
    cfg = json.loads((tmp_path / "config.json").read_text())
    cfg["architecture"]["feature_dim"] = 4
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelDirError, match="does not match the architecture"):
        RewardEnsemble.load(tmp_path)
    cfg["architecture"]["image_size"] = 8  # too small for its convolutions
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelDirError, match="architecture cannot be built: image_size 8"):
        RewardEnsemble.load(tmp_path)


def test_weights_the_config_records_no_checksum_of(tmp_path):
    constant_ensemble(3.0, 1.0).save(tmp_path)
    cfg = json.loads((tmp_path / "config.json").read_text())
    del cfg["files"]["model_1.safetensors"]
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelDirError, match="records no checksum of model_1.safetensors"):
        RewardEnsemble.load(tmp_path)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.zeros((2, 64, 64, 3), np.uint8), r"shape \(B, 128, 128, 3\)"),
        (np.zeros((128, 128, 3), np.uint8), r"shape \(B, 128, 128, 3\)"),
        (np.zeros((2, 3, 128, 128), np.uint8), "channels last"),
        (np.zeros((2, 128, 128, 3), np.float32), "uint8"),
        ([[0]], "numpy array"),
    ],
)
def test_bad_images(bad, match):
    with pytest.raises(ImageInputError, match=match):
        constant_ensemble(3.0, 3.0).reward(bad)


def test_predict_restores_torch_threads(images):
    import torch

    before = torch.get_num_threads()
    ens = constant_ensemble(3.0, 3.0)
    assert ens.num_threads == 1
    ens.reward(images)
    assert torch.get_num_threads() == before
