"""The run report: a learning-curve PNG, a GIF of a learned insertion, and report.md."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pipeline import PipelineConfig, RunPaths, make_env, read_metrics  # noqa: E402


def learning_curve(paths: RunPaths, evaluation: dict[str, Any]) -> Path:
    rows = read_metrics(paths.agent / "metrics.csv")
    steps = rows["env_steps"]
    fig, (ax_success, ax_reward) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax_success.plot(steps, rows["charts/success_rate"], label="training (last 500 steps)")
    ax_success.axhline(evaluation["pretrained_success_rate"], color="C3", ls="--",
                       label="pretrained start (greedy eval)")  # fmt: skip
    ax_success.axhline(evaluation["success_rate"], color="C2", ls="--",
                       label="final policy (greedy eval)")  # fmt: skip
    ax_success.set(xlabel="environment steps", ylabel="success rate", ylim=(-0.02, 1.02),
                   title="success rate")  # fmt: skip
    ax_success.legend(fontsize=8, loc="lower right")
    ax_reward.plot(steps, rows["charts/reward_per_step"], color="C1")
    ax_reward.set(xlabel="environment steps", ylabel="reward per step",
                  title="per-step reward (last 500 steps)")  # fmt: skip
    fig.suptitle(f"EDRIAD on {evaluation['env_id']}")
    fig.tight_layout()
    path = paths.root / "learning_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def insertion_gif(paths: RunPaths, config: PipelineConfig, ensemble, tries: int = 5) -> Path | None:
    """Scene-camera GIF of the final policy; the first successful episode of a few tries."""
    import imageio.v3 as iio

    import edriad_agent

    env = make_env(config, ensemble, render_mode="rgb_array", render_width=320, render_height=240)
    try:
        policy = edriad_agent.load_policy(paths.agent, env)
        for i in range(tries):
            obs, _ = env.reset(seed=20_000 + i)
            frames, done, success = [env.render()], False, False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy(obs))
                frames.append(env.render())
                success = success or info["is_success"]
                done = terminated or truncated
            if success:
                path = paths.root / "insertion.gif"
                iio.imwrite(path, np.stack(frames), duration=200, loop=0)
                return path
        return None
    finally:
        env.close()


def updates_clause(evaluation: dict) -> str:
    """The report's clause on the learning updates ("N learning updates after each (in
    <precision>)"), or nothing for an evaluation written before it recorded them."""
    if "updates_per_step" not in evaluation:
        return ""
    return (
        f", {evaluation['updates_per_step']} learning updates after each "
        f"(in {evaluation['precision']})"
    )


def final_label(evaluation: dict) -> str:
    """The evaluated policy's row: the final actor, or the average it was deployed as."""
    horizon = evaluation.get("policy_average_env_steps", 0)
    if horizon:
        return f"final policy (actor's weights averaged over ~{horizon} env steps)"
    return "final policy"


def write_report(
    paths: RunPaths, evaluation: dict[str, Any], gif: Path | None, seconds: float
) -> Path:
    def fmt(x, unit=""):
        return "n/a (no successful episode)" if x is None else f"{x:.2f}{unit}"

    faster = (
        evaluation["insertion_time_s"] is not None
        and evaluation["demonstrator_time_s"] is not None
        and evaluation["insertion_time_s"] < evaluation["demonstrator_time_s"]
    )
    change = evaluation["success_rate"] - evaluation["pretrained_success_rate"]
    verdict = "raised" if change > 0 else "lowered" if change < 0 else "did not change"
    training = read_metrics(paths.agent / "metrics.csv").get("charts/success_rate", [])
    training_line = (
        f"Training success rate over the last 500 environment steps (with exploration noise; "
        f"the paper's metric): {training[-1]:.2f}."
        if len(training)
        else "No training episode finished."
    )
    lines = [
        f"# EDRIAD run: {evaluation['env_id']}",
        "",
        f"Wall-clock time: {seconds / 60:.1f} min. Environment steps of training: "
        f"{evaluation['env_steps']}{updates_clause(evaluation)}. Demonstrations: "
        f"{evaluation['demonstrations']['positive']} positive, "
        f"{evaluation['demonstrations']['negative']} negative (scripted).",
        "",
        f"Greedy evaluation on ground truth, {evaluation['eval_episodes']} episodes on seeds "
        "not used in training:",
        "",
        "| policy | success rate | mean insertion time |",
        "|---|---|---|",
        f"| pretrained start (before interaction) | {evaluation['pretrained_success_rate']:.2f} | "
        f"{fmt(evaluation['pretrained_insertion_time_s'], ' s')} |",
        f"| {final_label(evaluation)} | {evaluation['success_rate']:.2f} | "
        f"{fmt(evaluation['insertion_time_s'], ' s')} |",
        f"| scripted demonstrator (its successful demos) | - | "
        f"{fmt(evaluation['demonstrator_time_s'], ' s')} |",
        "",
        f"Interaction {verdict} the success rate of the pretrained start "
        f"({evaluation['pretrained_success_rate']:.2f} -> {evaluation['success_rate']:.2f}). "
        f"When it inserts, the learned policy is {'faster' if faster else 'not faster'} than the "
        "demonstrator.",
        "",
        training_line,
        "",
        "![learning curve](learning_curve.png)",
        "",
        "![a learned insertion](insertion.gif)" if gif else "No successful episode for a GIF.",
        "",
        "Files: `evaluation.json` (these numbers), `agent/metrics.csv` (one row per episode), "
        "`agent/` (checkpoint, TensorBoard), `reward_models/`, `demos/`.",
    ]
    path = paths.root / "report.md"
    path.write_text("\n".join(lines) + "\n")
    (paths.root / "evaluation.json").write_text(json.dumps(evaluation, indent=2) + "\n")
    return path
