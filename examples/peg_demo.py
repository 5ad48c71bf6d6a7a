"""The main job (`make demo`): scripted demos -> two reward classifiers -> EDRIAD on
PegInsertRandom-v0 with the visual reward -> ground-truth evaluation -> a short report.

The agent uses the paper's hyperparameters with a shortened schedule so that the whole job fits
in half an hour on a 2-core CPU: 2500 environment steps (the paper: 6000), and 20 updates after
each step (the paper: 40) except where its updates run in bfloat16 on AMX. It has this task's
exploration noise (the paper gives none; see pipeline.INSERTION_NOISE_STD) and, not in the
paper, a LayerNorm critic (with the paper's critic the agent collapses after ~1000 steps) and
classifiers that also learn the plug's offset from the hole (``--reward-offset-weight 1``, as
both headline runs; without it the visual reward paid for the plug on the socket's face in a
run on an AVX512-BF16 CPU), and it deploys a moving average of the actor's weights over the last
~250 env steps rather than the final actor (``--policy-average-steps``; the final actors of its
runs on that CPU swung between 0.40 and 0.98 greedy), and it pays the visual reward once it has
held 3 steps (``--reward-hold-steps``; the paper pays the first: on the demos of 715af49's
``stop_short`` seed 0's classifiers fired 0.1-0.8 mm short of the 15 mm insertion and ended those
episodes unpaid by the ground truth): docs/RESULTS.md, "The main job". Its
updates run in bfloat16 where the CPU multiplies bfloat16 in hardware (``--precision auto``),
else in float32.

    .venv/bin/python examples/peg_demo.py [--out runs/<timestamp>] [--env-steps N]
        [--updates-per-step N] [--no-critic-layer-norm] [--precision auto|float32|bfloat16]
        [--reward-offset-weight W] [--reward-hold-steps N] [--policy-average-steps N]
        [--explore-with-average]
    .venv/bin/python examples/peg_demo.py --env ClipInsertRandom-v0 --reward-steps 2000 \
        --reward-offset-orientation

(the second: the clip with its headline run's reward settings, none of them in the paper, the
held reward included; docs/RESULTS.md, "The eighth clip run").

An interrupted run continues when given the same --out (and settings: demos or classifiers
there made with others are refused, not reused).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import (  # noqa: E402
    INSERTION_NOISE_STD,
    PipelineConfig,
    RunPaths,
    log,
    reward_stage,
    run_pipeline,
)
from report import insertion_gif, learning_curve, write_report  # noqa: E402

import edriad_agent  # noqa: E402
from edriad_agent.runtime import amx, update_precision  # noqa: E402

#: Updates per env step of the paper preset except where they run in bfloat16 on AMX. An update
#: of its LayerNorm critic's agent took 8.9 ms there, 13.7 ms in bfloat16 on an AVX512-BF16 CPU
#: and 21.6-22.2 ms in float32 (benchmarks/learner_speed.py). On a 2-core AVX2 CPU the agent's
#: 2500 steps took 17.2 min with 20; with the paper's 40 they took 25-31 min on the AVX512-BF16
#: CPU, the job past half an hour (docs/RESULTS.md, "The main job").
REDUCED_UPDATES_PER_STEP = 20

#: Horizon (env steps) of the weight average the main job deploys: about the age of the mean of
#: a final actor and its own of ~500 steps before, which inserted 0.72, 0.96, 0.98 greedy where
#: three runs' final actors inserted 0.40, 0.98, 0.74; the same runs deploying this average,
#: 0.92, 0.96, 1.00 (docs/RESULTS.md, "The main job").
POLICY_AVERAGE_ENV_STEPS = 250

#: Steps the visual reward must hold before it is paid and ends the episode (the paper: 1). On
#: 715af49's demos, seed 0, paid on the first it ended 8 training and 7 of the 50 greedy episodes
#: with the plug 14.2-14.9 mm in, short of the ground truth's 15 mm (greedy 0.40 -> 0.64); held 3
#: steps, the same demos and classifiers went 0.38 -> 0.98, and seeds 1 and 2 0.38 -> 0.96 and
#: 0.34 -> 0.98. Seeds 1 and 2's classifiers paid almost none short: unheld they went 0.36 ->
#: 0.94 and 0.36 -> 1.00; the hold costs little where they are right (docs/RESULTS.md, "The main
#: job"). Both headlines hold it 3 steps too.
REWARD_HOLD_STEPS = 3


def default_updates_per_step(preset_name: str, precision: str, on_amx: bool) -> int:
    """The main job's updates per env step: the preset's, halved to fit the half hour where the
    paper's networks are updated more slowly than in bfloat16 on AMX."""
    preset = edriad_agent.PRESETS[preset_name]()
    if preset_name == "paper" and not (precision == "bfloat16" and on_amx):
        return REDUCED_UPDATES_PER_STEP
    return preset.updates_per_step


def argument_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="run folder (default: runs/<time>)")
    parser.add_argument("--env", default="PegInsertRandom-v0")
    parser.add_argument("--env-steps", type=int, default=2500, help="agent env steps (paper: 6000)")
    parser.add_argument(
        "--updates-per-step", type=int, default=None,
        help="learning updates after each env step (default: the paper preset's 40 in "
        f"bfloat16 on AMX, else {REDUCED_UPDATES_PER_STEP}; another preset's own)",
    )  # fmt: skip
    parser.add_argument("--positive", type=int, default=25)
    parser.add_argument("--negative", type=int, default=25)
    parser.add_argument("--reward-steps", type=int, default=1000)
    parser.add_argument(
        "--reward-offset-weight", type=float, default=1.0,
        help="not in the paper: the classifiers also learn the plug's offset from the hole, as "
        "in both headline runs (0: the paper's classifiers)",
    )  # fmt: skip
    parser.add_argument(
        "--reward-offset-orientation", action="store_true",
        help="not in the paper: the offset's labels also hold the plug's lean and the clip's yaw "
        "against the socket (needs --reward-offset-weight)",
    )  # fmt: skip
    parser.add_argument(
        "--reward-hold-steps", type=int, default=REWARD_HOLD_STEPS,
        help="not in the paper, which pays the first (1): the visual reward is paid once it has "
        "held this many steps",
    )  # fmt: skip
    parser.add_argument("--eval-episodes", type=int, default=50, help="greedy, per policy")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--noise-std", type=float, default=INSERTION_NOISE_STD,
        help="exploration noise, fraction of the action half-range (not given by the paper)",
    )  # fmt: skip
    parser.add_argument(
        "--preset", choices=sorted(edriad_agent.PRESETS), default="paper",
        help="agent hyperparameters: the paper's, or small networks for a quick check",
    )  # fmt: skip
    parser.add_argument(
        "--critic-layer-norm", action=argparse.BooleanOptionalAction, default=True,
        help="not in the paper: a LayerNorm critic (docs/RESULTS.md: it stops the collapse); "
        "--no-critic-layer-norm for the paper's critic",
    )  # fmt: skip
    parser.add_argument(
        "--policy-average-steps", type=int, default=POLICY_AVERAGE_ENV_STEPS,
        help="not in the paper: the deployed policy is a moving average of the actor's weights "
        "over this many env steps (0: the final actor itself)",
    )  # fmt: skip
    parser.add_argument(
        "--explore-with-average", action="store_true",
        help="not in the paper: act in training with that average (plus noise), not the actor",
    )  # fmt: skip
    parser.add_argument(
        "--precision", choices=("auto", "float32", "bfloat16"), default="auto",
        help="of the learning updates; auto: bfloat16 where the CPU has AMX or AVX512-BF16",
    )  # fmt: skip
    return parser


def pipeline_config(args: argparse.Namespace) -> PipelineConfig:
    """The run's settings from the command line (a bad combination is refused here, before
    anything is collected or trained)."""
    precision = update_precision(args.precision)  # the report says which it ran in
    preset = edriad_agent.PRESETS[args.preset]()
    updates_per_step = args.updates_per_step
    if updates_per_step is None:
        updates_per_step = default_updates_per_step(args.preset, precision, amx())
    agent = dataclasses.replace(
        preset, total_env_steps=args.env_steps, updates_per_step=updates_per_step,
        noise_std=args.noise_std, critic_layer_norm=args.critic_layer_norm, precision=precision,
        policy_average_env_steps=args.policy_average_steps,
        explore_with_average=args.explore_with_average,
    )  # fmt: skip
    return PipelineConfig(
        env_id=args.env, positive=args.positive, negative=args.negative,
        reward_steps=args.reward_steps, reward_offset_weight=args.reward_offset_weight,
        reward_offset_orientation=args.reward_offset_orientation,
        reward_hold_steps=args.reward_hold_steps, eval_episodes=args.eval_episodes,
        seed=args.seed, agent=agent,
    )  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argument_parser()
    args = parser.parse_args(argv)
    try:
        config = pipeline_config(args)
    except ValueError as error:
        parser.error(str(error))
    run = args.out or Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    agent = config.agent
    start = time.perf_counter()
    log(
        f"run folder: {run}; agent: {agent.total_env_steps} env steps, "
        f"{agent.updates_per_step} {agent.precision} updates after each"
    )
    paths = RunPaths(run)
    evaluation = run_pipeline(paths, config)
    ensemble = reward_stage(paths, config)  # trained by the pipeline: loads it
    learning_curve(paths, evaluation)
    gif = insertion_gif(paths, config, ensemble)
    report = write_report(paths, evaluation, gif, time.perf_counter() - start)
    log(
        f"success rate {evaluation['pretrained_success_rate']:.2f} (pretrained) -> "
        f"{evaluation['success_rate']:.2f} (final); report: {report}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
