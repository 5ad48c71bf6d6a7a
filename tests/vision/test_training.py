"""Training and evaluation end to end on a tiny Minari dataset, through the CLI."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from reward_vision import RewardEnsemble, TrainConfig, evaluate, train_ensemble
from reward_vision.cli import main
from reward_vision.model import images_to_tensor
from reward_vision.training import train_model


def test_cli_train_refuses_a_folder_that_holds_models(tmp_path, capsys):
    out = tmp_path / "model"
    out.mkdir()
    (out / "config.json").write_text("{}")
    assert main(["train", "--data", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "already holds reward models" in capsys.readouterr().err
    assert (out / "config.json").read_text() == "{}"


@pytest.mark.parametrize(
    "change, named",
    [({"steps": 0}, "steps"), ({"batch_size": 0}, "batch_size"), ({"lr": 0.0}, "lr"),
     ({"seeds": ()}, "seeds")],
)  # fmt: skip
def test_train_config_refuses_settings_that_cannot_train(change, named):
    with pytest.raises(ValueError, match=named):
        TrainConfig(**change)


def test_cli_train_then_eval(tiny_dataset_id, tmp_path, capsys):
    out = tmp_path / "model"
    args = ["train", "--data", tiny_dataset_id, "--out", str(out), "--steps", "6"]
    assert main([*args, "--batch-size", "8", "--no-progress", "--threads", "1"]) == 0
    assert {p.name for p in out.iterdir()} == {
        "config.json",
        "model_0.safetensors",
        "model_1.safetensors",
    }
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["training"]["steps"] == 6 and cfg["seeds"] == [0, 1]
    assert "ensemble" in cfg["val_metrics"]
    capsys.readouterr()
    metrics_path = tmp_path / "metrics.json"
    assert (
        main(["eval", "--data", tiny_dataset_id, "--model", str(out), "--json", str(metrics_path)])
        == 0
    )
    text = capsys.readouterr().out
    assert "ensemble: acc" in text and "darker" in text
    m = json.loads(metrics_path.read_text())
    assert m["n_episodes"] == len(cfg["val_episodes"]) and m["split"] == "val"
    assert len(m["models"]) == 2 and len(m["feature_covariance"]) == 8
    assert set(m["perturbed"]) == {
        "darker (gamma 1.6)",
        "brighter (gamma 0.6)",
        "colour shift (gamma 1.25/1/0.8)",
    }
    for key in ("accuracy", "false_positive_rate", "false_negative_rate"):
        assert 0.0 <= m["ensemble"][key] <= 1.0


def test_cli_reports_errors(tmp_path, capsys, minari_root):
    assert main(["eval", "--data", "x", "--model", str(tmp_path / "none")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_seeds_give_different_models_and_are_reproducible(tiny_data):
    torch.set_num_threads(1)
    imgs = torch.from_numpy(tiny_data.images)
    cfg = TrainConfig(steps=3, batch_size=4)
    a, _ = train_model(imgs, tiny_data.inserted, cfg, seed=0, progress=False)
    b, _ = train_model(imgs, tiny_data.inserted, cfg, seed=0, progress=False)
    c, _ = train_model(imgs, tiny_data.inserted, cfg, seed=1, progress=False)
    x = images_to_tensor(imgs[:4])
    with torch.no_grad():
        torch.testing.assert_close(a(x)[1], b(x)[1])
        assert not torch.allclose(a(x)[1], c(x)[1])


def test_loss_decreases(tiny_data):
    torch.set_num_threads(1)
    imgs = torch.from_numpy(tiny_data.images)
    cfg = TrainConfig(steps=40, batch_size=8, log_every=1)
    _, hist = train_model(imgs, tiny_data.inserted, cfg, seed=0, progress=False)
    first = np.mean([h["total"] for h in hist[:5]])
    last = np.mean([h["total"] for h in hist[-5:]])
    assert last < first


def test_evaluate_on_trained_dir(tiny_model_dir, tiny_data):
    ens = RewardEnsemble.load(tiny_model_dir)
    m = evaluate(ens, tiny_data, perturbations=False)
    assert m["n_images"] == len(tiny_data)
    e = m["ensemble"]
    assert e["n_inserted"] + e["n_not_inserted"] == len(tiny_data)


def test_training_needs_both_classes(tiny_data):
    from reward_vision.data import DataError, LabelledImages

    neg = LabelledImages(tiny_data.images, np.zeros(len(tiny_data), bool), tiny_data.episodes)
    with pytest.raises(DataError, match="both inserted and not-inserted"):
        train_ensemble(neg, TrainConfig(steps=1), progress=False)


def test_offset_term_is_learnt_and_saved(tiny_data, tmp_path):
    """Offsets known on half the episodes (here a function of the image, so learnable): the
    trained head predicts them better than the untrained one, and the ensemble reloads."""
    from reward_vision import ArchitectureConfig, InsertionClassifier, LossWeights
    from reward_vision.data import DataError
    from reward_vision.losses import offset_loss

    torch.set_num_threads(1)
    brightness = tiny_data.images.reshape(len(tiny_data), -1).mean(1) / 255.0
    scaled = 0.002 * (brightness - brightness.mean()) / brightness.std()
    offset = np.c_[scaled, np.zeros(len(tiny_data))].astype(np.float32)
    offset[~np.isin(tiny_data.episodes, tiny_data.episode_ids[::2])] = np.nan
    arch = ArchitectureConfig(offset_outputs=2)
    cfg = TrainConfig(steps=400, batch_size=8, loss=LossWeights(offset=1.0), arch=arch)
    images = torch.from_numpy(tiny_data.images)

    def error(model):
        with torch.no_grad():
            f, _ = model(images_to_tensor(images))
            return float(offset_loss(model.offset_from_features(f), torch.from_numpy(offset)))

    torch.manual_seed(0)
    before = error(InsertionClassifier(arch))
    model, _ = train_model(images, tiny_data.inserted, cfg, 0, False, offsets=offset)
    assert error(model) < 0.5 * before
    data = dataclasses.replace(tiny_data, offset=offset)
    short = dataclasses.replace(cfg, steps=2, seeds=(0,))
    _, report = train_ensemble(data, short, tmp_path / "m", progress=False)
    assert "offset" in report.history[0][-1]
    assert RewardEnsemble.load(tmp_path / "m").arch.offset_outputs == 2
    first_only = dataclasses.replace(short, seeds=(0, 1), offset_models=(0,))
    _, report = train_ensemble(data, first_only, tmp_path / "m2", progress=False)
    assert ["offset" in h[-1] for h in report.history] == [True, False]
    saved = json.loads((tmp_path / "m2" / "config.json").read_text())
    assert saved["training"]["offset_models"] == [0]
    with pytest.raises(DataError, match="no offsets"):
        train_ensemble(tiny_data, short, progress=False)
    with pytest.raises(DataError, match="offset must be"):
        dataclasses.replace(tiny_data, offset=offset[:-1])
