"""The paper's experiments on the insertion tasks, for ``edriad experiment``.

    edriad experiment peg_random --file examples/experiments.py --seeds 4
    edriad plot runs/experiments/peg_random
    edriad tune peg_random --file examples/experiments.py --seeds 8 --num-samples 20

Each trial is the whole pipeline (``pipeline.py``): demos -> reward classifiers -> agent ->
ground-truth evaluation. Demos and reward models are made once per env (and per demo seed) and
shared by the experiment's trials; each trial's agent and metrics.csv are its own.
"""

from __future__ import annotations

import fcntl
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import (  # noqa: E402
    INSERTION_NOISE_STD,
    PipelineConfig,
    RunPaths,
    demos_stage,
    read_metrics,
    reward_stage,
    run_pipeline,
)

import edriad_agent  # noqa: E402
from edriad_agent.experiments import Experiment  # noqa: E402


@contextmanager
def exclusive(lock_file: Path):
    """One trial at a time makes a shared artifact; the others wait, then reuse it."""
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_file, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def shared_name(config: PipelineConfig) -> str:
    """The experiment's shared folder of a trial's demos and classifiers: one per env and way
    of making them (``PegInsertRandom-v0-vision``; demos or classifiers made otherwise than
    the default get their own, e.g. ``...-vision-offset1``)."""
    kind = "vision" if config.vision else "state"
    if (config.positive, config.negative) != (PipelineConfig.positive, PipelineConfig.negative):
        kind += f"-demos{config.positive}+{config.negative}"
    if config.demos_tilt_blind:
        kind += "-tiltblind"
    if config.vision and config.reward_offset_weight:
        kind += f"-offset{config.reward_offset_weight:g}"
        if config.reward_offset_orientation:
            kind += "-orientation"
    if config.vision and config.reward_steps != PipelineConfig.reward_steps:
        kind += f"-steps{config.reward_steps}"
    return f"{config.env_id}-{kind}"


def insertion_trial(params: dict[str, Any], trial_dir: Path, report) -> dict[str, Any]:
    """One pipeline run. ``params``: ``env_id``, ``seed``, and optionally ``vision``,
    ``agent_variant`` (a name of ``edriad_agent.VARIANTS``), ``preset``, ``env_steps``,
    ``pretrain_updates``, ``positive``, ``negative``, ``demos_tilt_blind``, ``reward_steps``,
    ``reward_offset_weight``, ``reward_offset_orientation``, ``reward_hold_steps``,
    ``eval_episodes``, and ``agent_overrides`` (config field -> value; ``edriad tune`` passes
    its proposals here). The result is the evaluation plus ``total_reward``, the reward summed
    over training."""
    config = PipelineConfig(
        env_id=params["env_id"],
        vision=params.get("vision", True),
        positive=params.get("positive", 25),
        negative=params.get("negative", 25),
        demos_tilt_blind=params.get("demos_tilt_blind", False),
        reward_steps=params.get("reward_steps", 1000),
        reward_offset_weight=params.get("reward_offset_weight", 0.0),
        reward_offset_orientation=params.get("reward_offset_orientation", False),
        reward_hold_steps=params.get("reward_hold_steps", 1),
        eval_episodes=params.get("eval_episodes", 50),
        seed=params["seed"],
        # Demos and reward models: one per env for the whole experiment (demo seed 0), as the
        # paper taught each task once and trained its agents from that teaching.
        demo_seed=0,
        agent=trial_agent_config(params),
    )
    shared = trial_dir.parent.parent / "shared" / shared_name(config)
    paths = RunPaths(trial_dir, shared=shared)
    with exclusive(shared / ".lock"):  # the first trial of an env makes them, the others wait
        demos_stage(paths, config)
        if config.vision:
            reward_stage(paths, config)

    def on_episode_end(trainer, row):
        report({"env_steps": row["env_steps"], "success_rate": row["charts/success_rate"],
                "reward_per_step": row["charts/reward_per_step"]})  # fmt: skip

    evaluation = run_pipeline(paths, config, on_episode_end)
    returns = read_metrics(paths.agent / "metrics.csv")["charts/episode_return"]
    return {**evaluation, "total_reward": float(returns.sum())}


def trial_agent_config(params: dict[str, Any]) -> edriad_agent.EDRIADConfig:
    """A trial's agent: the preset, then the named variant's switches, then the protocol (steps,
    the insertion tasks' exploration noise, pretraining updates), then ``agent_overrides``."""
    preset = edriad_agent.PRESETS[params.get("preset", "paper")]()
    agent = edriad_agent.with_variant(preset, params.get("agent_variant", "edriad"))
    overrides = {
        "total_env_steps": params.get("env_steps", 6000),
        "noise_std": INSERTION_NOISE_STD,
        "progress_bar": False,
    }
    if "pretrain_updates" in params:
        overrides["pretrain_updates"] = params["pretrain_updates"]
    overrides.update(params.get("agent_overrides", {}))
    return agent.replace(**overrides)


def _grid(**variants: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return variants


def _peg_against_paper(steps: int = 4000, **changes: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The paper's agent on the random peg and, beside it, each named set of config changes.
    4000 steps: the schedule depends on S only, so these are the protocol's first 4000."""
    variants = {"edriad": {"env_id": "PegInsertRandom-v0", "env_steps": steps}}
    for name, overrides in changes.items():
        variants[name] = {**variants["edriad"], "agent_overrides": overrides}
    return variants


#: Not the paper's: a 10x slower actor (with 10x the pretraining updates, so that it starts where
#: the paper's does) and a floor under the demonstration losses' weight; the one change found so
#: far that did not collapse (docs/RESULTS.md, ``peg_demo_floor``).
SLOW_ACTOR_FLOOR = {"actor_lr": 1e-6, "pretrain_updates": 10_000, "demo_weight_floor": 0.2}

#: Not in the paper: the LayerNorm critic that stops the collapse, with bfloat16 updates where
#: the CPU has bfloat16 in hardware (faster with AMX; docs/RESULTS.md compares its learning with
#: float32's; every bfloat16 run there had AMX), else float32 (emulated bfloat16 is 18x slower).
LAYER_NORM_BF16 = {"critic_layer_norm": True, "precision": "auto"}
#: The seventh clip run's setting: classifiers trained 2000 steps, the reward paid once it has
#: held 3 steps (not in the paper), the LayerNorm critic; its variants change one thing more.
CLIP_HELD_REWARD = {
    "env_id": "ClipInsertRandom-v0",
    "reward_steps": 2000,
    "reward_hold_steps": 3,
    "agent_overrides": {"critic_layer_norm": True},
}
#: The clip headline's setting (the eighth clip run): the held reward on classifiers that also
#: learn the clip's offset from the holes and its orientation against the housing.
CLIP_HEADLINE = {**CLIP_HELD_REWARD, "reward_offset_weight": 1.0, "reward_offset_orientation": True}

#: The 4000 first steps of the protocol on the fixed peg socket, joint state only, rewarded by
#: the ground truth: no perception between the agent and the task.
_FIXED_STATE = {"env_id": "PegInsertFixed-v0", "vision": False, "env_steps": 4000}

#: Question 5: the random clip for 5x the protocol's steps.
_CLIP_LONG = {"env_id": "ClipInsertRandom-v0", "env_steps": 30_000}


def _visual_features_grid(changes: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """Question 1's arms: each task and socket randomisation, with and without vision."""
    grid = {}
    for task in ("PegInsert", "ClipInsert"):
        for variant in ("Fixed", "LessRandom", "Random"):
            for kind in ("vision", "state"):
                arm = {"env_id": f"{task}{variant}-v0", "vision": kind == "vision"}
                if changes:
                    arm["agent_overrides"] = changes
                grid[f"{task}{variant}-{kind}"] = arm
    return grid


def _pretraining_grid(changes: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """Question 4's arms: 0, 100, 1000 and 10000 pretraining updates for EDRIAD and for the
    paper's baseline of that question, which pretrains (with the TD loss alone) but has no
    supervised losses, no negative demos, no critic heads and no gradual increase of the
    critic's gradient into the actor (``ac_ramp="constant"``)."""
    grid = {}
    for agent in ("edriad", "baseline"):
        for n in (0, 100, 1000, 10000):
            overrides = dict(changes or {})
            if agent == "baseline":
                overrides.update(use_pretraining=n > 0, ac_ramp="constant")
            grid[f"{agent}-pretrain{n}"] = {
                "env_id": "PegInsertRandom-v0",
                "agent_variant": agent,
                "pretrain_updates": n,
                "agent_overrides": overrides,
            }
    return grid


EXPERIMENTS = {
    "peg_random": Experiment(
        insertion_trial,
        _grid(edriad={"env_id": "PegInsertRandom-v0"}),
        "Headline: EDRIAD on the random peg socket, visual reward (paper: 97 %).",
    ),
    "peg_random_hole_offset": Experiment(
        insertion_trial,
        _grid(
            critic_layer_norm_bfloat16_offset={
                "env_id": "PegInsertRandom-v0",
                "reward_offset_weight": 1.0,
                "agent_overrides": LAYER_NORM_BF16,
            },
            critic_layer_norm_bfloat16_offset_orientation={
                "env_id": "PegInsertRandom-v0",
                "reward_offset_weight": 1.0,
                "reward_offset_orientation": True,
                "agent_overrides": LAYER_NORM_BF16,
            },
            critic_layer_norm_bfloat16_offset_tilt_blind={
                "env_id": "PegInsertRandom-v0",
                "reward_offset_weight": 1.0,
                "demos_tilt_blind": True,
                "agent_overrides": LAYER_NORM_BF16,
            },
            critic_layer_norm_bfloat16_offset_hold3={
                "env_id": "PegInsertRandom-v0",
                "reward_offset_weight": 1.0,
                "reward_hold_steps": 3,
                "agent_overrides": LAYER_NORM_BF16,
            },
            critic_layer_norm_bfloat16_offset_tilt_blind_hold3={
                "env_id": "PegInsertRandom-v0",
                "reward_offset_weight": 1.0,
                "demos_tilt_blind": True,
                "reward_hold_steps": 3,
                "agent_overrides": LAYER_NORM_BF16,
            },
        ),
        "The headline protocol on the LayerNorm critic (bfloat16 updates) with classifiers "
        "trained to keep the plug's offset from the hole in their features (not in the paper): "
        "the plug stopped on the face on the wrist camera's side, where the paper's features "
        "do not tell the offset; and with the plug's orientation against the socket in those "
        "labels too (the features did not tell the socket's tilt, and the last misses were the "
        "plug stuck part-way in, leaning past the clearance); or taught by a demonstrator that "
        "cannot see the tilt either and turns the plug with the twist it feels in the bore "
        "(and with the reward paid once it has held 3 steps: the turned plug goes in slowly, "
        "and a reward paid at its first image came a fraction of a millimetre short of 15 mm); "
        "the held reward alone, on the default demos, tells the two changes apart.",
    ),
    "peg_random_slow_actor": Experiment(
        insertion_trial,
        _grid(
            slow_actor_floor_0_2={
                "env_id": "PegInsertRandom-v0",
                "agent_overrides": SLOW_ACTOR_FLOOR,
            }
        ),
        "The headline protocol (6000 steps) with the slower actor and the demo-weight floor.",
    ),
    "peg_random_layer_norm": Experiment(
        insertion_trial,
        _peg_against_paper(
            steps=6000,
            critic_layer_norm={"critic_layer_norm": True},
            critic_layer_norm_bfloat16={"critic_layer_norm": True, "precision": "auto"},
            slow_actor_critic_layer_norm={**SLOW_ACTOR_FLOOR, "critic_layer_norm": True},
        ),
        "The headline protocol (6000 steps) with a LayerNorm critic (not in the paper), alone, "
        "with bfloat16 updates and under the slower actor, beside the paper's agent (on the fixed "
        "socket: peg_fixed_state).",
    ),
    "clip_random": Experiment(
        insertion_trial,
        _grid(
            edriad={"env_id": "ClipInsertRandom-v0"},
            critic_layer_norm={
                "env_id": "ClipInsertRandom-v0",
                "agent_overrides": {"critic_layer_norm": True},
            },
            critic_layer_norm_offset={
                "env_id": "ClipInsertRandom-v0",
                "reward_offset_weight": 1.0,
                "agent_overrides": {"critic_layer_norm": True},
            },
            critic_layer_norm_reward2000={
                "env_id": "ClipInsertRandom-v0",
                "reward_steps": 2000,
                "agent_overrides": {"critic_layer_norm": True},
            },
            critic_layer_norm_reward2000_hold3=CLIP_HELD_REWARD,
            critic_layer_norm_reward2000_hold3_floor0_2={
                **CLIP_HELD_REWARD,
                "agent_overrides": {"critic_layer_norm": True, "demo_weight_floor": 0.2},
            },
            critic_layer_norm_reward2000_hold3_offset={
                **CLIP_HELD_REWARD,
                "reward_offset_weight": 1.0,
            },
            critic_layer_norm_reward2000_hold3_offset_orientation=CLIP_HEADLINE,
            critic_layer_norm_reward2000_hold3_offset_orientation_tilt_blind={
                **CLIP_HEADLINE,
                "demos_tilt_blind": True,
            },
        ),
        "Headline: EDRIAD on the random clip housing, visual reward (paper: 77 %), with a "
        "LayerNorm critic (not in the paper; on the peg it stops the collapse), and with it on "
        "classifiers that keep the clip's offset from the holes in their features (not in the "
        "paper; the LayerNorm agent's clip came down 0.5-1 mm off along the prong line, where "
        "one barb does not catch), and on classifiers trained 2000 steps instead of 1000 (on "
        "the ramped housing's demos those of 1000 steps rewarded the clip on the housing's face), "
        "and with the reward paid only once it has held 3 steps (not in the paper; the "
        "classifiers reward the clip a step before its second prong seats), and with that a "
        "floor of 0.2 under the demonstration losses' weight (not in the paper; the trained "
        "policies turned the clip half as far as the demonstrations before they landed), or "
        "with the offset loss again (its features near the face carried little of the clip's "
        "offset from the holes, and the held reward's misses on turned housings were the clip "
        "3-8 mm off them), with or without the clip's orientation against the housing in its "
        "labels too (the features told the housing's pan to 0.046 rad, about all the holes "
        "allow); and that headline setting taught by the demonstrator that cannot see the "
        "tilt (not in the paper; on the peg it came with the reward held 3 steps).",
    ),
    "visual_features": Experiment(
        insertion_trial,
        _visual_features_grid(),
        "Question 1: visual features vs none on fixed, less random and random sockets.",
    ),
    "visual_features_layer_norm": Experiment(
        insertion_trial,
        _visual_features_grid(LAYER_NORM_BF16),
        "Question 1 on the agent that does not collapse (LayerNorm critic, bfloat16 updates): "
        "visual features vs none on fixed, less random and random sockets.",
    ),
    "clip_bc": Experiment(
        insertion_trial,
        _grid(
            **{
                f"{agent}-{variant}": {"env_id": f"ClipInsert{variant}-v0", "agent_variant": agent}
                for agent in ("edriad", "bc_only")
                for variant in ("Fixed", "Random")
            }
        ),  # fmt: skip
        "Question 2: EDRIAD vs behaviour cloning on the clip, fixed and random housing.",
    ),
    "clip_bc_layer_norm": Experiment(
        insertion_trial,
        _grid(
            **{
                f"edriad-{variant}": {
                    "env_id": f"ClipInsert{variant}-v0",
                    "agent_overrides": LAYER_NORM_BF16,
                }
                for variant in ("Fixed", "Random")
            }
        ),  # fmt: skip
        "Question 2's EDRIAD on the agent that does not collapse (LayerNorm critic, bfloat16 "
        "updates), fixed and random clip housing; its BC is clip_bc's bc_only arms.",
    ),
    "peg_ablations": Experiment(
        insertion_trial,
        _grid(
            **{
                name: {"env_id": "PegInsertRandom-v0", "agent_variant": name}
                for name in edriad_agent.VARIANTS
            }
        ),  # fmt: skip
        "Question 3: each auxiliary loss removed, and all of them (the paper's baseline).",
    ),
    "peg_ablations_layer_norm": Experiment(
        insertion_trial,
        _grid(
            **{
                name: {
                    "env_id": "PegInsertRandom-v0",
                    "agent_variant": variant,
                    "agent_overrides": {**LAYER_NORM_BF16, **changes},
                }
                for name, (variant, changes) in {
                    "edriad": ("edriad", {}),
                    "no_progress": ("no_progress", {}),
                    "no_classification": ("no_classification", {}),
                    "no_heads": ("edriad", {"use_classification": False, "use_progress": False}),
                    "no_negative_demos": ("no_negative_demos", {}),
                    "no_bc": ("no_bc", {}),
                    "all_off": ("baseline", {}),
                }.items()
            }
        ),  # fmt: skip
        "Question 3 on the agent that does not collapse (LayerNorm critic, bfloat16 updates): "
        "each auxiliary loss removed, both critic heads, and all of them (the paper's baseline).",
    ),
    "pretraining": Experiment(
        insertion_trial,
        _pretraining_grid(),
        "Question 4: pretraining updates with and without the stabilising losses.",
    ),
    "pretraining_layer_norm": Experiment(
        insertion_trial,
        _pretraining_grid(LAYER_NORM_BF16),
        "Question 4 on the agent that does not collapse (LayerNorm critic, bfloat16 updates): "
        "pretraining updates with and without the stabilising losses.",
    ),
    "peg_time_limit": Experiment(
        insertion_trial,
        _peg_against_paper(time_limit_terminal={"bootstrap_truncated": False}),
        "Diagnosis of the collapse after the demonstration losses decay (by ~2000 steps in the "
        "headline run): the time limit bootstraps (Gymnasium) or ends the return (worth 0).",
    ),
    "peg_overestimation": Experiment(
        insertion_trial,
        _peg_against_paper(clipped_double_q={"clipped_double_q": True}),
        "Diagnosis of the collapse: the critic's Q(s0, a0) climbs to 0.5-0.6 while the returns "
        "stay near 0.05; TD3's clipped double Q (not in the paper) against the paper's critic.",
    ),
    "peg_actor_drift": Experiment(
        insertion_trial,
        _peg_against_paper(actor_lr_1e6={"actor_lr": 1e-6}, ac_ramp_3000={"lambda_ac": 3000.0}),
        "Diagnosis of the collapse: the actor, still close to the positive demos, moves far on "
        "the states the agent visits; a 10x slower actor, or the actor-critic ramp 6x slower.",
    ),
    "peg_demo_floor": Experiment(
        insertion_trial,
        _peg_against_paper(
            floor_0_5={"demo_weight_floor": 0.5},
            slow_actor_floor_0_2=SLOW_ACTOR_FLOOR,
            self_imitation_floor_0_2={"self_imitation": True, "demo_weight_floor": 0.2},
        ),
        "Against the collapse: the demonstration losses' weight kept from decaying below a "
        "floor (not in the paper), at the paper's actor learning rate and at a 10x slower actor "
        "with 10x the pretraining updates (so that it starts where the paper's does), and with "
        "the agent's own rewarded episodes imitated as positive demos.",
    ),
    "peg_fixed_state": Experiment(
        insertion_trial,
        _grid(
            edriad=_FIXED_STATE,
            slow_actor_floor_0_2={**_FIXED_STATE, "agent_overrides": SLOW_ACTOR_FLOOR},
            obs_clip_5={**_FIXED_STATE, "agent_overrides": {"obs_clip": 5.0}},
            critic_lr_3e_4={**_FIXED_STATE, "agent_overrides": {"critic_lr": 3e-4}},
            obs_clip_5_critic_lr_3e_4={
                **_FIXED_STATE,
                "agent_overrides": {"obs_clip": 5.0, "critic_lr": 3e-4},
            },
            critic_layer_norm={**_FIXED_STATE, "agent_overrides": {"critic_layer_norm": True}},
            slow_actor_critic_layer_norm={
                **_FIXED_STATE,
                "agent_overrides": {**SLOW_ACTOR_FLOOR, "critic_layer_norm": True},
            },
        ),
        "The collapse without perception: the fixed socket, joint state only, ground-truth "
        "reward (the paper's agent collapses there too by ~1000 steps, its critic's ReLU units "
        "dying), the slower actor, inputs clipped at 5 demo scales, a 8x smaller critic "
        "learning rate, and both; a critic with LayerNorm (RLPD's remedy for extrapolating to "
        "unseen actions), alone and under the slower actor.",
    ),
    "clip_long": Experiment(
        insertion_trial,
        _grid(
            edriad=_CLIP_LONG,
            critic_layer_norm_bfloat16={**_CLIP_LONG, "agent_overrides": LAYER_NORM_BF16},
            critic_layer_norm_reward2000_hold3_offset_orientation={**CLIP_HEADLINE, **_CLIP_LONG},
        ),
        "The long clip run: 30000 steps (paper: keeps improving, 98 %), with the paper's agent, "
        "with the LayerNorm critic (bfloat16 updates) that does not collapse, and in the clip "
        "headline's setting (the schedule depends on the env steps alone, so its first 6000 "
        "steps are the headline's protocol, and a headline trial's checkpoint can go on).",
    ),
}
