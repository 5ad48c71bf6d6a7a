"""The presets' hyperparameters as documented: ``paper()`` against the config table of
packages/edriad_agent/README.md and the agent section of the shared DESIGN.md, ``fast()``
against the values the README lists for it."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from edriad_agent import VARIANTS, Learner, fast, paper, with_variant
from edriad_agent.schedule import ac_weight, demo_weight

# README "Config reference" (paper defaults); DESIGN.md "Agent" gives the same paper values.
PAPER = {
    # networks: actor 600-400-act; critic 800-600-60-60 (softmax over 60 bins on [0, 1])
    "actor_hidden": (600, 400),
    "critic_hidden": (800, 600, 60),
    "num_atoms": 60,
    "v_min": 0.0,
    "v_max": 1.0,
    "clipped_double_q": False,
    "critic_layer_norm": False,
    # losses
    "discount": 0.95,
    "lambda_c": 100.0,
    "lambda_p": 1000.0,
    "lambda_bc": 5.0,
    "lambda_e": 500.0,
    "demo_weight_floor": 0.0,
    "self_imitation": False,
    "lambda_ac": 500.0,
    "ac_ramp": "quadratic",
    # optimisation
    "actor_lr": 1e-5,
    "critic_lr": 0.0024,
    "adam_beta1": 0.88,
    "adam_beta2": 0.92,
    "batch_size": 256,
    "pretrain_updates": 1000,
    "updates_per_step": 40,
    "target_update_period": 10,
    "bootstrap_truncated": True,
    "policy_average_env_steps": 0,
    "explore_with_average": False,
    # exploration
    "noise": "gaussian",
    "noise_std": 0.1,
    "ou_theta": 0.15,
    # observations
    "obs_groups": None,
    "obs_offset_groups": None,
    "obs_clip": None,
    # variants: everything on
    "use_bc": True,
    "use_classification": True,
    "use_progress": True,
    "use_negative_demos": True,
    "use_pretraining": True,
    "distributional": True,
    "bc_only": False,
    # run
    "total_env_steps": 6000,
    "seed": 0,
    "precision": "float32",
    "torch_threads": 0,
    "fused_update": True,
    "tune_allocator": True,
    "checkpoint_every_episodes": 10,
    "policy_every_env_steps": 1000,
    "tensorboard": True,
    "progress_bar": True,
}

# README: "fast() (tests, quick runs): actor 64-64, critic 64-64-32 with 31 atoms, lr 1e-3,
# batch 64, 200 pretraining updates, 2 updates per step, lambda_e=1000, 2000 steps, one torch
# thread, no TensorBoard."
FAST = {
    "actor_hidden": (64, 64),
    "critic_hidden": (64, 64, 32),
    "num_atoms": 31,
    "actor_lr": 1e-3,
    "critic_lr": 1e-3,
    "batch_size": 64,
    "pretrain_updates": 200,
    "updates_per_step": 2,
    "lambda_e": 1000.0,
    "total_env_steps": 2000,
    "torch_threads": 1,
    "tensorboard": False,
}


def test_paper_preset_is_the_documented_table():
    config = paper().to_dict()
    assert set(config) == set(PAPER)  # every field is in the table, and no other
    assert {k: v for k, v in config.items() if v != PAPER[k]} == {}


def test_fast_preset_is_what_the_readme_lists_and_else_the_paper():
    config = fast().to_dict()
    assert {k: config[k] for k in FAST} == FAST
    # not listed in the README: fast() writes a checkpoint only at the end of a run
    assert config["checkpoint_every_episodes"] == 0
    others = set(PAPER) - set(FAST) - {"checkpoint_every_episodes"}
    assert {k: config[k] for k in others} == {k: PAPER[k] for k in others}


def test_paper_learner_builds_the_documented_networks_and_optimisers():
    obs_dim, act_dim = 32, 7  # DESIGN.md: the 32-d observation, 7 joint velocities
    learner = Learner(obs_dim, act_dim, paper().replace(tune_allocator=False))
    actor = [(m.in_features, m.out_features) for m in learner.actor.layers]
    assert actor == [(obs_dim, 600), (600, 400), (400, act_dim)]
    critic = [(m.in_features, m.out_features) for m in learner.critic.layers]
    # the last layer: 60 softmax logits, the classification logit and the progress estimate
    assert critic == [(obs_dim + act_dim, 800), (800, 600), (600, 60), (60, 60 + 2)]
    torch.testing.assert_close(learner.atoms, torch.linspace(0.0, 1.0, 60))
    for opt, lr in ((learner.actor_opt, 1e-5), (learner.critic_opt, 0.0024)):
        (group,) = opt.param_groups
        assert group["lr"] == lr and tuple(group["betas"]) == (0.88, 0.92)


def test_paper_schedule_values():
    """exp(-S / 500) for the demonstration losses; the ramp min((S / 500)^2, 1) of L_AC."""
    c = paper()
    assert demo_weight(0, c.lambda_e) == 1.0
    assert demo_weight(500, c.lambda_e) == pytest.approx(torch.e**-1)
    assert ac_weight(0, c.lambda_ac, c.ac_ramp) == 0.0
    assert ac_weight(250, c.lambda_ac, c.ac_ramp) == pytest.approx(0.25)
    assert ac_weight(500, c.lambda_ac, c.ac_ramp) == ac_weight(6000, c.lambda_ac, c.ac_ramp) == 1.0


def test_variants_are_the_documented_switches():
    assert set(VARIANTS) == {
        "edriad", "bc_only", "baseline", "no_bc", "no_classification", "no_progress",
        "no_negative_demos", "no_pretraining", "plain_td",
    }  # fmt: skip
    assert with_variant(paper(), "edriad") == paper()
    # the paper's baseline: no pretraining, no supervised losses, no negative demos, no heads
    baseline = dataclasses.asdict(with_variant(paper(), "baseline"))
    switched = {k for k, v in baseline.items() if v != PAPER[k]}
    assert switched == {
        "use_pretraining", "use_bc", "use_classification", "use_progress", "use_negative_demos",
    }  # fmt: skip
    single = {
        "no_bc": "use_bc", "no_classification": "use_classification",
        "no_progress": "use_progress", "no_negative_demos": "use_negative_demos",
        "no_pretraining": "use_pretraining", "plain_td": "distributional",
    }  # fmt: skip
    for name, field in single.items():
        config = dataclasses.asdict(with_variant(paper(), name))
        assert {k for k, v in config.items() if v != PAPER[k]} == {field}
        assert config[field] is False
    assert with_variant(paper(), "bc_only").bc_only is True
