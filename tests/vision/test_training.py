"""Training and evaluation end to end on a tiny Minari dataset, through the CLI."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from reward_vision import RewardEnsemble, TrainConfig, evaluate, train_ensemble
from reward_vision.cli import main
from reward_vision.evaluation import PERTURBATIONS, perturb
from reward_vision.model import images_to_tensor
from reward_vision.training import train_model

from .helpers import constant_ensemble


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


def test_cli_train_then_eval(tiny_dataset_id, tiny_data, tmp_path, capsys):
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
    # the figures are evaluate()'s on the held-out episodes the training recorded
    val = tiny_data.select_episodes(cfg["val_episodes"])
    expected = evaluate(RewardEnsemble.load(out), val, perturbations=False)
    assert m["n_images"] == len(val) > 0
    assert m["ensemble"]["n_inserted"] == int(val.inserted.sum())
    assert m["ensemble"] == expected["ensemble"] and m["models"] == expected["models"]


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
    assert e["n_inserted"] == int(tiny_data.inserted.sum())
    assert e["n_not_inserted"] == int((~tiny_data.inserted).sum())


def test_evaluate_gives_exact_figures_for_constant_logits(tiny_data):
    """Ensembles whose logits are known: above the threshold (2.0) every frame is called
    inserted, below it none; the ensemble calls a frame inserted only if every model does."""
    y = tiny_data.inserted
    share = float(y.mean())
    assert 0.0 < share < 1.0  # both classes present, so every rate below is defined
    always = evaluate(constant_ensemble(3.0, 3.0), tiny_data)
    assert always["ensemble"]["false_positive_rate"] == 1.0
    assert always["ensemble"]["false_negative_rate"] == 0.0
    assert always["ensemble"]["accuracy"] == pytest.approx(share)
    assert always["ensemble"]["false_positives"] == int((~y).sum())
    for model in always["models"]:
        assert model["logit_inserted_mean"] == model["logit_not_inserted_mean"] == 3.0
        assert model["logit_inserted_std"] == model["logit_not_inserted_std"] == 0.0
    never = evaluate(constant_ensemble(1.0, -2.0), tiny_data, perturbations=False)
    assert never["ensemble"]["false_positive_rate"] == 0.0
    assert never["ensemble"]["false_negative_rate"] == 1.0
    assert never["ensemble"]["accuracy"] == pytest.approx(1.0 - share)
    assert never["ensemble"]["false_negatives"] == int(y.sum())
    assert [mm["logit_inserted_mean"] for mm in never["models"]] == [1.0, -2.0]
    assert [mm["logit_not_inserted_mean"] for mm in never["models"]] == [1.0, -2.0]
    # one model says inserted, the other not: that model's rates are "always", the ensemble's
    # are "never"
    split = evaluate(constant_ensemble(3.0, 1.0), tiny_data, perturbations=False)
    assert split["models"][0]["false_positive_rate"] == 1.0
    assert split["models"][1]["false_positive_rate"] == 0.0
    assert split["ensemble"] == never["ensemble"]
    # a constant logit does not see the lighting: every perturbed rate is the unperturbed one
    assert set(always["perturbed"]) == set(PERTURBATIONS)
    for rates in always["perturbed"].values():
        assert rates["ensemble"] == always["ensemble"]


def test_perturb_identity_and_gamma_direction(images):
    np.testing.assert_array_equal(perturb(images, 1.0, (1.0, 1.0, 1.0)), images)
    darker = perturb(images, 1.6, (1.0, 1.0, 1.0))
    brighter = perturb(images, 0.6, (1.0, 1.0, 1.0))
    assert darker.dtype == np.uint8 and darker.shape == images.shape
    assert darker.mean() < images.mean() < brighter.mean()
    # x ** gamma on [0, 1] never raises a pixel for gamma > 1 (nor lowers it for gamma < 1)
    assert (darker <= images).all() and (brighter >= images).all()
    shifted = perturb(images, 1.0, (1.25, 1.0, 0.8))  # red darker, green kept, blue brighter
    means, before = shifted.mean((0, 1, 2)), images.mean((0, 1, 2))
    assert means[0] < before[0] and means[2] > before[2]
    np.testing.assert_array_equal(shifted[..., 1], images[..., 1])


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
