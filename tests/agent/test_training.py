"""Training loop: learning from demos, resume, variants, metrics and bad input."""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np
import pytest
import torch

from edriad_agent import (
    VARIANTS,
    DemoEpisode,
    Trainer,
    TrainResult,
    evaluate,
    fast,
    load_policy,
    train,
    with_variant,
)
from edriad_agent.checkpoint import load_checkpoint
from edriad_agent.learning import METRIC_NAMES
from edriad_agent.metrics import EPISODE_FIELDS, read_csv
from edriad_agent.networks import Critic

from .point_env import ENV_ID, make_env, register, scripted_demos


def cfg(**changes):
    return fast().replace(progress_bar=False, **changes)


@pytest.mark.parametrize("precision", ["float32", pytest.param("bfloat16", marks=pytest.mark.slow)])
def test_demos_beat_no_demos_on_sparse_task(precision):
    """With 8 positive + 4 negative scripted demos the agent solves the sparse point task within
    1000 env steps; the same agent without demos does not."""
    config = cfg(total_env_steps=1000, precision=precision)
    with_demos = Trainer(make_env(), config, scripted_demos())
    res = with_demos.train()
    without = Trainer(make_env(), config, None).train()
    assert res.success_rate >= 0.8, res.success_rate
    assert without.success_rate <= 0.3, without.success_rate
    assert res.success_rate - without.success_rate >= 0.5
    assert evaluate(with_demos.policy, make_env(), episodes=10).success_rate >= 0.7


def test_clipped_double_q_still_learns_from_demos_and_resumes(tmp_path):
    """The clipped double Q option solves the sparse point task from demos as the paper's
    agent does, and its second critic survives a checkpoint (resume equals no interruption)."""
    config = cfg(total_env_steps=1000, clipped_double_q=True)
    trainer = Trainer(make_env(), config, scripted_demos())
    assert trainer.train().success_rate >= 0.8
    short = config.replace(total_env_steps=120, checkpoint_every_episodes=2, pretrain_updates=20)
    full = Trainer(make_env(), short, scripted_demos(3, 1), tmp_path / "full")
    full.train()

    def kill_after_3(trainer, row):
        if trainer.episodes == 3:
            raise Killed

    killed = Trainer(make_env(), short, scripted_demos(3, 1), tmp_path / "killed")
    with pytest.raises(Killed):
        killed.train(on_episode_end=kill_after_3)
    resumed = Trainer(make_env(), short, None, tmp_path / "killed", resume=True)
    resumed.train()
    for a, b in zip(full.learner.critic2.parameters(), resumed.learner.critic2.parameters(),
                    strict=True):  # fmt: skip
        torch.testing.assert_close(a, b, atol=0, rtol=0)


def _weights(trainer: Trainer) -> list[torch.Tensor]:
    return [p.detach().clone() for p in trainer.learner.actor.parameters()] + [
        p.detach().clone() for p in trainer.learner.critic.parameters()
    ]


class Killed(Exception):
    pass


def test_resume_matches_uninterrupted_run(tmp_path):
    """A run killed after a checkpoint and resumed ends as the uninterrupted run: weights,
    metrics, policies along the way, the deployed weight average included."""
    config = cfg(total_env_steps=150, checkpoint_every_episodes=2, pretrain_updates=20,
                 policy_every_env_steps=50, policy_average_env_steps=30)  # fmt: skip
    demos = scripted_demos(3, 1)
    full = Trainer(make_env(), config, demos, tmp_path / "full")
    full.train()

    def kill_after_3(trainer, row):
        if trainer.episodes == 3:  # checkpoint was written after episode 2
            raise Killed

    killed = Trainer(make_env(), config, demos, tmp_path / "killed")
    with pytest.raises(Killed):
        killed.train(on_episode_end=kill_after_3)
    assert load_checkpoint(tmp_path / "killed")["episodes"] == 2
    resumed = Trainer(make_env(), config, None, tmp_path / "killed", resume=True)
    resumed.train()
    for a, b in zip(_weights(full), _weights(resumed), strict=True):
        torch.testing.assert_close(a, b, atol=0, rtol=0)
    for a, b in zip(full.learner.deployed_actor.parameters(),
                    resumed.learner.deployed_actor.parameters(), strict=True):  # fmt: skip
        torch.testing.assert_close(a, b, atol=0, rtol=0)
    rows_full = read_csv(tmp_path / "full" / "metrics.csv")
    rows_resumed = read_csv(tmp_path / "killed" / "metrics.csv")
    assert rows_full == rows_resumed
    assert list(rows_full[0]) == list(EPISODE_FIELDS)
    # the policies along the way: one past every 50 steps, the same in both runs
    names = sorted(p.name for p in (tmp_path / "full" / "policies").glob("*.pt"))
    assert len(names) == 3 and names[-1] == "policy_000150.pt"
    assert names == sorted(p.name for p in (tmp_path / "killed" / "policies").glob("*.pt"))
    for name in names:
        a = load_checkpoint(tmp_path / "full" / "policies" / name)["learner"]["actor"]
        b = load_checkpoint(tmp_path / "killed" / "policies" / name)["learner"]["actor"]
        for k in a:
            torch.testing.assert_close(a[k], b[k], atol=0, rtol=0)
    last = load_policy(tmp_path / "full" / "policies" / names[-1], make_env())
    obs = make_env().reset(seed=3)[0]
    np.testing.assert_array_equal(last(obs), load_policy(tmp_path / "full", make_env())(obs))


def test_restart_after_a_kill_before_the_first_checkpoint(tmp_path):
    """A run killed before it checkpointed starts again from scratch (no resume): its metrics
    are then the uninterrupted run's, not the killed run's episodes followed by them."""
    config = cfg(total_env_steps=80, checkpoint_every_episodes=100, pretrain_updates=5)
    demos = scripted_demos(2, 1)
    Trainer(make_env(), config, demos, tmp_path / "full").train()

    def kill_after_1(trainer, row):
        raise Killed

    with pytest.raises(Killed):
        Trainer(make_env(), config, demos, tmp_path / "killed").train(on_episode_end=kill_after_1)
    assert not (tmp_path / "killed" / "checkpoint.pt").exists()
    assert len(read_csv(tmp_path / "killed" / "metrics.csv")) == 1
    Trainer(make_env(), config, demos, tmp_path / "killed").train()
    full = read_csv(tmp_path / "full" / "metrics.csv")
    assert read_csv(tmp_path / "killed" / "metrics.csv") == full


def test_checkpoint_from_other_config_refused_and_untouched(tmp_path):
    config = cfg(total_env_steps=40, pretrain_updates=5)
    Trainer(make_env(), config, scripted_demos(2, 0), tmp_path).train()
    before = (tmp_path / "checkpoint.pt").read_bytes()
    csv_before = (tmp_path / "metrics.csv").read_bytes()
    with pytest.raises(ValueError, match="another config.*critic_lr"):
        Trainer(make_env(), config.replace(critic_lr=0.5), None, tmp_path, resume=True)
    with pytest.raises(FileExistsError, match="nothing was overwritten"):
        Trainer(make_env(), config, scripted_demos(2, 0), tmp_path)
    assert (tmp_path / "checkpoint.pt").read_bytes() == before
    assert (tmp_path / "metrics.csv").read_bytes() == csv_before
    # a longer run length is allowed on resume
    res = Trainer(make_env(), config.replace(total_env_steps=70), None, tmp_path, resume=True)
    assert res.train().env_steps == 70


def test_corrupt_or_truncated_checkpoint_is_named_and_kept(tmp_path):
    config = cfg(total_env_steps=20, pretrain_updates=5)
    Trainer(make_env(), config, scripted_demos(2, 0), tmp_path).train()
    path = tmp_path / "checkpoint.pt"
    whole = path.read_bytes()
    for broken in (whole[: len(whole) // 2], b"not a checkpoint"):
        path.write_bytes(broken)
        with pytest.raises(ValueError, match="checkpoint.pt is not a readable checkpoint"):
            Trainer(make_env(), config, None, tmp_path, resume=True)
        with pytest.raises(ValueError, match="not a readable checkpoint"):
            load_policy(path, make_env())
        assert path.read_bytes() == broken  # left as it was found


def test_a_policy_refuses_observations_it_was_not_trained_on(tmp_path):
    Trainer(make_env(), cfg(total_env_steps=20, pretrain_updates=5), None, tmp_path).train()
    policy = load_policy(tmp_path, make_env())
    with pytest.raises(ValueError, match="3 values .* takes 2"):
        policy(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="1 values"):
        policy(np.zeros(1, np.float32))  # would broadcast, silently
    with pytest.raises(TypeError, match="dict observation"):
        policy({"state": np.zeros(2, np.float32)})
    with pytest.raises(ValueError, match="obs/act dims"):
        load_policy(tmp_path, gym.make("MountainCarContinuous-v0"))
    dict_env = gym.wrappers.TransformObservation(
        make_env(), lambda o: {"state": o}, gym.spaces.Dict({"state": make_env().observation_space})
    )
    with pytest.raises(TypeError, match="Box observation space"):
        load_policy(tmp_path, dict_env)
    if "EdriadTestPointGoalTwin-v0" not in gym.registry:
        gym.register("EdriadTestPointGoalTwin-v0", entry_point=type(make_env().unwrapped))
    with pytest.warns(UserWarning, match="trained on EdriadTestPointGoal-v0"):
        load_policy(tmp_path, "EdriadTestPointGoalTwin-v0")  # the same dims, another task
    with pytest.raises(ValueError, match="episodes must be a positive integer"):
        evaluate(policy, make_env(), episodes=0)


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_variant_runs(variant):
    config = with_variant(cfg(total_env_steps=40, pretrain_updates=10), variant)
    trainer = Trainer(make_env(), config, scripted_demos(2, 2))
    if not config.use_negative_demos:
        assert trainer.num_demo_transitions == sum(d.length for d in scripted_demos(2, 0))
    trainer.pretrain()
    assert trainer.learner.num_updates == (10 if config.use_pretraining else 0)
    critic0 = [p.clone() for p in trainer.learner.critic.parameters()]
    result = trainer.train()
    assert result.env_steps == 40
    row = result.rows[-1]
    assert all(np.isfinite(v) for v in row.values())
    if variant == "bc_only":
        assert all(
            (a == b).all()
            for a, b in zip(critic0, trainer.learner.critic.parameters(), strict=True)
        )
    # every episode's losses: a switched-off term is exactly 0, a switched-on one is not
    off = set() if config.use_bc or config.bc_only else {"losses/bc"}
    if config.bc_only:  # no critic: no TD, heads, L_AC, or Q
        off |= {"losses/critic_td", "losses/classification", "losses/progress",
                "losses/actor_critic", "losses/critic_total", "values/q_mean"}  # fmt: skip
    off |= set() if config.use_classification else {"losses/classification"}
    off |= set() if config.use_progress else {"losses/progress"}
    nonnegative = {"losses/critic_td", "losses/classification", "losses/progress", "losses/bc",
                   "losses/critic_total"}  # fmt: skip
    for row in result.rows:
        for name in METRIC_NAMES:
            if name in off:
                assert row[name] == 0, (name, row[name])
            elif name in nonnegative:
                assert row[name] > 0, (name, row[name])
            elif name != "losses/actor_total":  # L_AC = -Q (Q in [0, 1] when distributional)
                assert row[name] != 0, (name, row[name])
        if config.bc_only:  # the actor's loss is L_BC alone, at constant weight 1
            assert row["losses/actor_total"] == row["losses/bc"]


def test_metrics_csv_and_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    config = cfg(total_env_steps=60, pretrain_updates=5, tensorboard=True)
    Trainer(make_env(), config, scripted_demos(2, 1), tmp_path).train()
    rows = read_csv(tmp_path / "metrics.csv")
    last = rows[-1]
    s = config.total_env_steps
    assert last["env_steps"] == s
    assert 0 <= last["charts/success_rate"] <= 1
    assert sum(r["charts/episode_length"] for r in rows) == s
    # pretraining, then updates_per_step updates per env step after each episode
    for r in rows:
        assert r["updates"] == config.pretrain_updates + config.updates_per_step * r["env_steps"]
    # the loss schedule at S = env steps: exp(-S / lambda_e) and min((S / lambda_AC)^2, 1)
    assert last["schedule/demo_weight"] == pytest.approx(np.exp(-s / config.lambda_e))
    assert config.ac_ramp == "quadratic"
    assert last["schedule/ac_weight"] == pytest.approx(min((s / config.lambda_ac) ** 2, 1.0))
    events = list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))
    assert len(events) == 1
    acc = EventAccumulator(str(events[0]))
    acc.Reload()
    assert set(EPISODE_FIELDS[3:]) <= set(acc.Tags()["scalars"])
    logged = acc.Scalars("charts/success_rate")
    assert [e.step for e in logged] == [int(r["env_steps"]) for r in rows]
    np.testing.assert_allclose(
        [e.value for e in logged], [r["charts/success_rate"] for r in rows], rtol=1e-6
    )


def test_success_tracker_window():
    from edriad_agent.metrics import SuccessTracker

    t = SuccessTracker(500)
    t.end_episode(100, True)
    t.end_episode(400, False)
    assert t.success_rate == 0.5
    t.end_episode(650, False)  # the episode ending at step 100 left the window
    assert t.success_rate == 0.0
    for r in (0, 1, 1, 0):
        t.add_step(r)
    assert t.reward_per_step == 0.5
    # an episode the run's step budget cut short has no outcome unless it already succeeded
    t.end_episode(700, False, finished=False)
    assert len(t.episodes) == 2 and t.success_rate == 0.0
    t.end_episode(720, True, finished=False)
    assert len(t.episodes) == 3 and t.success_rate == pytest.approx(1 / 3)


def test_episode_cut_by_the_step_budget_is_not_a_failure(tmp_path):
    """The point task times out at 30 steps; a 40-step budget cuts the second episode after
    10: it is logged as unfinished and left out of the success rate."""
    config = cfg(total_env_steps=40, pretrain_updates=0, noise="none", updates_per_step=0)
    trainer = Trainer(make_env(), config, scripted_demos(1, 1), tmp_path)
    with torch.no_grad():  # an actor that stands still never reaches the goal
        for p in trainer.learner.actor.layers[-1].parameters():
            p.zero_()
    trainer.train()
    rows = read_csv(tmp_path / "metrics.csv")
    assert [r["charts/episode_length"] for r in rows] == [30, 10]
    assert [r["charts/episode_finished"] for r in rows] == [1.0, 0.0]
    assert [r["charts/episode_success"] for r in rows] == [0.0, 0.0]
    assert trainer.tracker.episodes == deque([(30, False)])  # the timed-out one only


# --- bad input --------------------------------------------------------------------------------


class _DictObsEnv(gym.Env):
    observation_space = gym.spaces.Dict({"state": gym.spaces.Box(-1, 1, (2,))})
    action_space = gym.spaces.Box(-1, 1, (2,))


class _DiscreteActEnv(gym.Env):
    observation_space = gym.spaces.Box(-1, 1, (2,))
    action_space = gym.spaces.Discrete(3)


class _NanEnv(gym.Wrapper):
    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        return np.full_like(obs, np.nan), r, term, trunc, info


def test_rejects_dict_and_discrete_spaces():
    with pytest.raises(TypeError, match="Box observation space.*Dict"):
        Trainer(_DictObsEnv(), cfg())
    with pytest.raises(TypeError, match="Box action space.*Discrete"):
        Trainer(_DiscreteActEnv(), cfg())


def test_rejects_mismatched_demos():
    demo = scripted_demos(1, 0)[0]
    bad = DemoEpisode(
        np.zeros((demo.length + 1, 3)), demo.actions, demo.rewards, demo.terminations,
        demo.truncations, True,
    )  # fmt: skip
    with pytest.raises(ValueError, match="observation dim 3 != env's 2"):
        Trainer(make_env(), cfg(), [bad])
    with pytest.raises(ValueError, match=r"shape \(T\+1, obs_dim\)"):
        DemoEpisode(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3), np.zeros(3), np.zeros(3), True)
    with pytest.raises(ValueError, match="NaN"):
        DemoEpisode(np.full((2, 2), np.nan), np.zeros((1, 2)), [0], [0], [0], True)


def test_rejects_nan_observation_from_env(tmp_path):
    trainer = Trainer(_NanEnv(make_env()), cfg(pretrain_updates=0), None, tmp_path)
    with pytest.raises(ValueError, match="NaN"):
        trainer.train()
    assert not (tmp_path / "checkpoint.pt").exists()


def test_demo_progress_contract():
    demo = scripted_demos(1, 1)
    pos, neg = demo
    t = pos.length
    np.testing.assert_allclose(pos.chi(), np.arange(1, t + 1) / t)
    assert pos.chi()[-1] == 1.0
    np.testing.assert_array_equal(neg.chi(), np.zeros(neg.length))
    trainer = Trainer(make_env(), cfg(), demo)
    rb = trainer.replay
    assert rb.field("expert").sum() == len(rb) == pos.length + neg.length
    assert rb.field("positive").sum() == pos.length
    np.testing.assert_allclose(rb.field("progress")[:t], pos.chi())


@pytest.mark.parametrize("bootstrap", [True, False])
def test_truncated_steps_bootstrap_unless_switched_off(bootstrap):
    """The point task's negative demos and timed-out episodes end by truncation: stored as
    non-terminal (Gymnasium semantics) unless ``bootstrap_truncated=False``."""
    demos = scripted_demos(1, 2)
    config = cfg(
        total_env_steps=30, pretrain_updates=0, bootstrap_truncated=bootstrap, noise="none"
    )
    trainer = Trainer(make_env(), config, demos)
    n_demo = trainer.num_demo_transitions
    truncated_demo_steps = sum(int(d.truncations.sum()) for d in demos)
    terminal_demo_steps = sum(int(d.terminations.sum()) for d in demos)
    assert truncated_demo_steps == 2 and terminal_demo_steps == 1
    terminal = trainer.replay.field("terminated")
    expected = terminal_demo_steps + (0 if bootstrap else truncated_demo_steps)
    assert terminal[:n_demo].sum() == expected
    # an agent that stands still times out on the point task: its last step is truncated
    with torch.no_grad():
        for p in trainer.learner.actor.layers[-1].parameters():
            p.zero_()
    row = trainer.run_episode()
    assert row["charts/episode_length"] == 30 and row["charts/episode_success"] == 0
    terminal = trainer.replay.field("terminated")
    assert len(terminal) == n_demo + 30
    assert terminal[n_demo:].sum() == terminal[-1] == (0 if bootstrap else 1)


def test_obs_clip_bounds_what_actor_and_critic_see(tmp_path):
    """With ``obs_clip`` the learner's inputs and the acting policy's agree, and an observation
    far outside the demonstrations moves neither network further than the clip allows."""
    config = fast().replace(total_env_steps=20, pretrain_updates=5, progress_bar=False,
                            obs_clip=2.0)  # fmt: skip
    trainer = Trainer(make_env(), config, scripted_demos(2, 1), tmp_path)
    trainer.train()
    learner, policy = trainer.learner, trainer.policy
    far = np.full(trainer.obs_dim, 1e6, np.float32)
    at_clip = trainer.normalizer.offset + 2.0 * trainer.normalizer.scale
    normalised = learner.normalize(torch.from_numpy(np.stack([far, at_clip])))
    assert torch.allclose(normalised[0], normalised[1]) and normalised.abs().max() == 2.0
    np.testing.assert_allclose(policy.agent_action(far), policy.agent_action(at_clip))
    reloaded = load_checkpoint(tmp_path)
    assert reloaded["normalizer"]["clip"] == 2.0
    saved_policy = load_policy(tmp_path, make_env())
    np.testing.assert_allclose(saved_policy.agent_action(far), policy.agent_action(far))
    with pytest.raises(ValueError, match="obs_clip"):
        fast().replace(obs_clip=-1.0)


def test_episode_row_compares_q_with_the_return():
    config = cfg(total_env_steps=60, pretrain_updates=50)
    trainer = Trainer(make_env(), config, scripted_demos(4, 0))
    trainer.pretrain()
    row = trainer.run_episode()
    assert 0.0 <= row["values/q_episode_start"] <= 1.0
    gamma = config.discount
    expected = gamma ** (row["charts/episode_length"] - 1) * row["charts/episode_return"]
    assert row["charts/discounted_return"] == pytest.approx(expected)  # reward only at the end
    assert 0.0 < row["values/critic_active_units"] <= 1.0


def test_critic_active_units_counts_firing_relus():
    critic = Critic(3, 1, hidden=(4, 2), num_atoms=5)
    with torch.no_grad():
        for layer in critic.layers:
            layer.weight.zero_()
        critic.layers[0].bias.copy_(torch.tensor([1.0, -1.0, 1.0, -1.0]))  # half fire
        critic.layers[1].bias.copy_(torch.tensor([-1.0, -1.0]))  # none fire
    assert critic.active_units(torch.zeros(6, 3), torch.zeros(6, 1)) == [0.5, 0.0]


def test_self_imitation_relabels_rewarded_episodes_only():
    """With ``self_imitation`` the agent's rewarded episodes become positive demonstrations in
    the replay (expert, positive, chi = (t + 1) / T); unrewarded ones stay agent data."""
    config = cfg(total_env_steps=300, self_imitation=True, pretrain_updates=50)
    trainer = Trainer(make_env(), config, scripted_demos())
    n_demo = trainer.num_demo_transitions
    rewarded = unrewarded = 0
    while trainer.env_steps < 300:
        start = len(trainer.replay)
        row = trainer.run_episode()
        rows = slice(start, len(trainer.replay))
        expert, positive = (
            trainer.replay.field("expert")[rows],
            trainer.replay.field("positive")[rows],
        )
        if row["charts/episode_return"] > 0:
            rewarded += 1
            assert expert.all() and positive.all()
            t = row["charts/episode_length"]
            progress = trainer.replay.field("progress")[rows]
            np.testing.assert_allclose(progress, np.arange(1, t + 1) / t, rtol=1e-6)
        else:
            unrewarded += 1
            assert not expert.any() and not positive.any()
    assert rewarded > 0 and unrewarded > 0  # both kinds happened, so both branches were checked
    assert trainer.replay.field("expert")[:n_demo].all()  # the demos are untouched


def test_perturbed_policy_adds_the_noise_in_agent_units_and_stays_in_the_box():
    env = make_env()
    policy = Trainer(env, fast().replace(progress_bar=False), scripted_demos(2, 1)).policy
    obs, _ = env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    np.testing.assert_allclose(policy.perturbed(obs, zero), policy(obs))
    low, high = env.action_space.low, env.action_space.high
    np.testing.assert_allclose(policy.perturbed(obs, zero + 10.0), high)
    np.testing.assert_allclose(policy.perturbed(obs, zero - 10.0), low)
    assert policy.perturbed(obs, zero).dtype == env.action_space.dtype


def test_module_level_train_is_a_trainer_run(tmp_path):
    """``train(env, config, demos, out_dir, resume)`` takes a registered id, runs what
    ``Trainer(...).train()`` runs and returns its ``TrainResult``; ``resume`` continues it."""
    register()
    config = cfg(total_env_steps=40, pretrain_updates=3, updates_per_step=1, batch_size=16)
    demos = scripted_demos(2, 1)
    out = tmp_path / "run"
    result = train(ENV_ID, config, demos, out)
    assert isinstance(result, TrainResult)
    assert result.env_steps == 40 and result.updates == 3 + 40  # pretraining, then 1 per step
    assert result.episodes == len(result.rows) == len(read_csv(out / "metrics.csv"))
    assert sum(row["charts/episode_length"] for row in result.rows) == 40
    assert result.success_rate == result.rows[-1]["charts/success_rate"]
    assert result.checkpoint == out / "checkpoint.pt" and result.checkpoint.exists()
    assert load_checkpoint(out)["env_id"] == ENV_ID
    # the same run as the class's, seed for seed; without out_dir no checkpoint
    same = Trainer(make_env(), config, demos).train()
    assert same.rows == result.rows and same.checkpoint is None
    assert train(ENV_ID, config, demos).checkpoint is None
    with pytest.raises(FileExistsError, match="resume"):
        train(ENV_ID, config, demos, out)
    more = train(ENV_ID, config.replace(total_env_steps=70), None, out, resume=True)
    assert more.env_steps == 70 and more.updates == 3 + 70 and more.episodes > result.episodes
