"""The paper's experiments in examples/experiments.py: every variant names a registered env
and a known agent variant, so none fails at its first trial."""

from __future__ import annotations

import sys
from pathlib import Path

import edriad_agent
import insertion_envs
from edriad_agent.experiments import load_experiments

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
EXPERIMENTS = EXAMPLES / "experiments.py"
sys.path.insert(0, str(EXAMPLES))

from experiments import shared_name, trial_agent_config  # noqa: E402
from pipeline import PipelineConfig  # noqa: E402


def test_every_experiment_variant_is_runnable():
    experiments = load_experiments(EXPERIMENTS)
    assert {"peg_random", "clip_random", "visual_features", "clip_bc", "peg_ablations",
            "pretraining", "clip_long"} <= set(experiments)  # fmt: skip
    for name, experiment in experiments.items():
        assert experiment.description, name
        for variant, params in experiment.variants.items():
            assert params["env_id"] in insertion_envs.ENV_IDS, (name, variant)
            assert params.get("agent_variant", "edriad") in edriad_agent.VARIANTS, (name, variant)
            # config changes name real fields with valid values (raises otherwise)
            trial_agent_config({**params, "seed": 0})


def test_pretraining_arms_pretrain_as_question_4_asks():
    """Question 4's baseline pretrains with the TD loss alone (the named ``baseline`` variant
    does not pretrain at all), without the gradual increase of the critic's gradient."""
    experiments = load_experiments(EXPERIMENTS)
    for name in ("pretraining", "pretraining_layer_norm"):
        for variant, params in experiments[name].variants.items():
            agent, n = variant.split("-pretrain")
            config = trial_agent_config({**params, "seed": 0})
            assert config.use_pretraining == (int(n) > 0 or agent == "edriad"), variant
            assert config.pretrain_updates == int(n), variant
            if agent == "baseline":
                assert config.ac_ramp == "constant" and not config.use_bc, variant
                assert not (config.use_classification or config.use_progress), variant
                assert not config.use_negative_demos, variant
            else:  # the full agent, the paper's ramp
                assert config.use_bc and config.use_classification and config.use_progress
                assert config.use_negative_demos and config.ac_ramp == "quadratic", variant
            assert config.critic_layer_norm == (name == "pretraining_layer_norm"), variant


def test_demos_and_classifiers_made_otherwise_are_not_shared_with_the_default():
    default = PipelineConfig(env_id="ClipInsertRandom-v0")
    assert shared_name(default) == "ClipInsertRandom-v0-vision"
    names = {
        shared_name(PipelineConfig(env_id="ClipInsertRandom-v0", **change))
        for change in (
            {},
            {"vision": False},
            {"reward_steps": 2000},
            {"reward_offset_weight": 1.0},
            {"negative": 30},
            {"reward_offset_weight": 1.0, "reward_steps": 2000},
            {"reward_offset_weight": 1.0, "reward_offset_orientation": True},
            {"demos_tilt_blind": True},
            {"demos_tilt_blind": True, "vision": False},
        )
    }
    assert len(names) == 9
    # without vision there are no classifiers: their settings do not split the demos
    assert (
        shared_name(PipelineConfig(env_id="ClipInsertRandom-v0", vision=False, reward_steps=2000))
        == "ClipInsertRandom-v0-state"
    )
