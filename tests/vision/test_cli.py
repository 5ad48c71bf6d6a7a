"""The ``reward-vision`` command line: ``synthetic`` (both formats) and ``eval``'s options."""

import json

import numpy as np

from reward_vision import RewardEnsemble, evaluate
from reward_vision.cli import build_parser, main
from reward_vision.data import load_data
from reward_vision.synthetic import scripted_episodes


def test_synthetic_defaults_are_the_documented_dataset():
    """README: ``reward-vision synthetic --id synthetic/square-demos-v0`` writes 25 + 25
    scripted demos, "50 episodes, 1550 images" (T + 1 images per episode of T steps)."""
    a = build_parser().parse_args(["synthetic"])
    assert a.id == "synthetic/square-demos-v0" and a.folder is None
    assert (a.positive, a.negative) == (25, 25)
    assert a.positive + a.negative == 50 and (a.positive + a.negative) * (a.steps + 1) == 1550


def test_synthetic_writes_a_minari_dataset_of_the_counts_asked(minari_root, capsys):
    import minari

    args = ["synthetic", "--id", "test/cli-synth-v0", "--positive", "2", "--negative", "1"]
    assert main([*args, "--steps", "6", "--seed", "4"]) == 0
    assert "test/cli-synth-v0: 3 episodes, 18 steps" in capsys.readouterr().out
    assert minari.load_dataset("test/cli-synth-v0").total_episodes == 3
    data = load_data("test/cli-synth-v0", "minari")
    assert data.episode_ids.tolist() == [0, 1, 2] and len(data) == 3 * (6 + 1)
    expected = scripted_episodes(2, 1, seed=4, steps=6)  # the CLI's episodes, positives first
    np.testing.assert_array_equal(data.inserted, np.concatenate([e["inserted"] for e in expected]))
    # images go through Minari's (lossy) JPEG encoding; the socket's pan is stored exactly
    assert data.images.shape == (3 * (6 + 1), 128, 128, 3)
    np.testing.assert_array_equal(data.pan, np.concatenate([e["pan"] for e in expected]))


def test_synthetic_folder_format(tmp_path, capsys):
    root = tmp_path / "robot"
    args = ["synthetic", "--folder", str(root), "--positive", "1", "--negative", "2"]
    assert main([*args, "--steps", "4", "--seed", "5"]) == 0
    assert f"wrote {root}" in capsys.readouterr().out
    assert len(list((root / "images").glob("*.png"))) == 3 * (4 + 1)
    header = (root / "labels.csv").read_text().splitlines()[0]
    assert header == "file,episode,inserted,pan"
    data = load_data(str(root))
    assert data.source.startswith("folder:") and data.episode_ids.tolist() == [0, 1, 2]
    expected = scripted_episodes(1, 2, seed=5, steps=4)
    np.testing.assert_array_equal(data.inserted, np.concatenate([e["inserted"] for e in expected]))
    # never written over: the CLI reports it and exits 2
    assert main([*args, "--steps", "4"]) == 2
    assert "not empty" in capsys.readouterr().err
    assert len(list((root / "images").glob("*.png"))) == 3 * (4 + 1)


def test_eval_split_all_without_perturbations(tiny_dataset_id, tiny_data, tiny_model_dir,
                                              tmp_path, capsys):  # fmt: skip
    path = tmp_path / "all.json"
    args = ["eval", "--data", tiny_dataset_id, "--model", str(tiny_model_dir), "--split", "all"]
    assert main([*args, "--no-perturb", "--json", str(path)]) == 0
    assert "darker" not in capsys.readouterr().out
    m = json.loads(path.read_text())
    assert m["split"] == "all" and "perturbed" not in m
    assert m["n_episodes"] == len(tiny_data.episode_ids) == 8 and m["n_images"] == len(tiny_data)
    expected = evaluate(RewardEnsemble.load(tiny_model_dir), tiny_data, perturbations=False)
    assert m["ensemble"] == expected["ensemble"] and m["models"] == expected["models"]


def test_eval_kind_folder(tiny_model_dir, tmp_path, capsys):
    root = tmp_path / "robot"
    synth = ["synthetic", "--folder", str(root), "--positive", "1", "--negative", "1"]
    assert main([*synth, "--steps", "3"]) == 0
    path = tmp_path / "folder.json"
    args = ["eval", "--data", str(root), "--model", str(tiny_model_dir), "--split", "all"]
    assert main([*args, "--kind", "folder", "--no-perturb", "--json", str(path)]) == 0
    m = json.loads(path.read_text())
    assert m["n_episodes"] == 2 and m["n_images"] == 2 * (3 + 1)
    expected = evaluate(RewardEnsemble.load(tiny_model_dir), load_data(str(root), "folder"),
                        perturbations=False)  # fmt: skip
    assert m["ensemble"] == expected["ensemble"]
    capsys.readouterr()
    # the same folder read as a Minari dataset is an error the CLI reports (exit 2)
    assert main([*args, "--kind", "minari", "--no-perturb"]) == 2
    assert "reward-vision: error:" in capsys.readouterr().err
