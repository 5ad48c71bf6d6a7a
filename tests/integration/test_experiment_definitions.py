"""The paper's experiments in examples/experiments.py: every variant names a registered env
and a known agent variant, so none fails at its first trial."""

from __future__ import annotations

from pathlib import Path

import edriad_agent
import insertion_envs
from edriad_agent.experiments import load_experiments

EXPERIMENTS = Path(__file__).resolve().parents[2] / "examples" / "experiments.py"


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
            edriad_agent.paper().replace(**params.get("agent_overrides", {}))
