"""Demonstration loading (in memory, Minari), observation normalisation and replay."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from edriad_agent import ObservationNormalizer, ReplayBuffer, load_minari_demos
from edriad_agent.demos import episode_from_minari

from .point_env import GOAL, make_env


def _fake_episode(t=4, dict_obs=False, infos=None, reward_last=1.0):
    obs = np.arange((t + 1) * 2, dtype=np.float32).reshape(t + 1, 2)
    if dict_obs:
        obs = {"state": obs, "image": np.zeros((t + 1, 4, 4, 3), np.uint8)}
    rewards = np.zeros(t)
    rewards[-1] = reward_last
    return SimpleNamespace(
        id=7, observations=obs, actions=np.zeros((t, 2)), rewards=rewards,
        terminations=np.eye(t)[-1].astype(bool), truncations=np.zeros(t, bool), infos=infos or {},
    )  # fmt: skip


def test_minari_dict_observations_need_observation_fn():
    with pytest.raises(ValueError, match=r"dict observations with keys \['image', 'state'\]"):
        episode_from_minari(_fake_episode(dict_obs=True))
    ep = episode_from_minari(_fake_episode(dict_obs=True), lambda o: o["state"] * 2)
    assert ep.observations.shape == (5, 2) and ep.observations[1, 0] == 4


def test_minari_episode_and_demo_errors_name_the_problem():
    episode = _fake_episode(4)
    episode.actions = np.zeros((5, 2))  # one per observation, not per step
    with pytest.raises(ValueError, match="4 rewards but 5 actions"):
        episode_from_minari(episode)
    infos = {"positive": np.ones(5, bool), "progress": np.array([0, 0.2, np.nan, 0.8, 1.0])}
    with pytest.raises(ValueError, match=r"progress must lie in \[0, 1\]"):
        episode_from_minari(_fake_episode(4, infos=infos))


def test_minari_infos_positive_and_progress():
    t = 4
    infos = {"positive": np.zeros(t + 1, bool), "progress": np.linspace(0, 1, t + 1)}
    ep = episode_from_minari(_fake_episode(t, infos=infos))  # reward > 0 but labelled negative
    assert not ep.positive
    infos = {"positive": np.ones(t + 1, bool), "progress": np.linspace(0, 1, t + 1)}
    ep = episode_from_minari(_fake_episode(t, infos=infos, reward_last=0.0))
    assert ep.positive
    np.testing.assert_allclose(ep.chi(), np.linspace(0, 1, t + 1)[1:])
    # without labels: positive iff any reward > 0
    assert episode_from_minari(_fake_episode(t)).positive
    assert not episode_from_minari(_fake_episode(t, reward_last=0.0)).positive


def test_minari_round_trip(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    from minari.data_collector import EpisodeBuffer

    env = make_env()
    buffers = []
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        observations, actions, rewards, terms, truncs = [obs], [], [], [], []
        done = False
        while not done:
            a = np.clip((GOAL - obs) * 5, -1, 1).astype(np.float32)
            obs, r, term, trunc, _ = env.step(a)
            observations.append(obs)
            actions.append(a)
            rewards.append(r)
            terms.append(term)
            truncs.append(trunc)
            done = term or trunc
        buffers.append(
            EpisodeBuffer(
                id=seed, seed=seed, observations=np.array(observations),
                actions=np.array(actions), rewards=rewards, terminations=terms,
                truncations=truncs, infos={},
            )
        )  # fmt: skip
    minari.create_dataset_from_buffers(
        "edriadtest/point-v0", buffers, env=env, eval_env=env, algorithm_name="scripted",
        author="edriad tests", author_email="tests@example.invalid", description="point demos",
        code_permalink="https://example.invalid/edriad",
    )  # fmt: skip
    demos = load_minari_demos("edriadtest/point-v0")
    assert len(demos) == 3 and all(d.positive for d in demos)
    assert demos[0].observations.shape[1] == 2
    by_path = load_minari_demos(tmp_path / "edriadtest" / "point-v0")
    np.testing.assert_array_equal(by_path[0].actions, demos[0].actions)
    # a truncated data file is named, not a bare assert or h5py error
    (data,) = (tmp_path / "edriadtest" / "point-v0" / "data").glob("*.hdf5")
    data.write_bytes(data.read_bytes()[:200])
    with pytest.raises(ValueError, match="point-v0.* is not a readable Minari dataset"):
        load_minari_demos(tmp_path / "edriadtest" / "point-v0")


def test_normalizer_groups_offsets_and_scales():
    rng = np.random.default_rng(0)
    obs = np.concatenate(
        [rng.normal(5.0, 2.0, (1000, 2)), rng.normal(0.0, 10.0, (1000, 1))], axis=1
    )
    norm = ObservationNormalizer.from_observations(obs, groups=(2, 1), offset_groups=(True, False))
    np.testing.assert_allclose(norm.offset[:2], obs[:, :2].mean(0), rtol=1e-5)
    assert norm.offset[2] == 0.0
    assert norm.scale[0] == norm.scale[1]  # one scale per group
    assert norm.scale[0] == pytest.approx(2.0, rel=0.1)
    assert norm.scale[2] == pytest.approx(10.0, rel=0.1)
    x = norm(obs)
    assert abs(x[:, :2].mean()) < 0.05 and x[:, 2].std() == pytest.approx(1.0, rel=0.1)
    with pytest.raises(ValueError, match="sum to 4"):
        ObservationNormalizer.from_observations(obs, groups=(2, 2))
    again = ObservationNormalizer.from_state_dict(norm.state_dict())
    np.testing.assert_array_equal(again(obs), x)
    default = ObservationNormalizer.from_observations(obs)
    np.testing.assert_allclose(default(obs).std(0), 1.0, rtol=1e-4)


def test_normalizer_clips_when_asked_and_keeps_it_in_its_state():
    obs = np.array([[0.0, 1.0], [2.0, -1.0], [1.0, 0.0]])
    norm = ObservationNormalizer.from_observations(obs, clip=0.5)
    x = norm(np.array([[100.0, -100.0], [1.0, 0.0]]))
    np.testing.assert_array_equal(x[0], [0.5, -0.5])  # far outside the demos: clipped
    np.testing.assert_allclose(x[1], ObservationNormalizer.from_observations(obs)([1.0, 0.0]))
    again = ObservationNormalizer.from_state_dict(norm.state_dict())
    assert again.clip == 0.5 and ObservationNormalizer.identity(2, 3.0)([9.0, -1.0])[0] == 3.0
    with pytest.raises(ValueError, match="clip must be positive"):
        ObservationNormalizer(np.zeros(2), np.ones(2), clip=0.0)


def test_replay_grows_samples_uniformly_and_round_trips():
    rb = ReplayBuffer(3, 2, initial_capacity=2)
    for i in range(100):
        rb.add(np.full(3, i), np.full(2, 0.5), float(i % 2), np.full(3, i + 1), i % 10 == 0)
    assert len(rb) == 100  # never discards
    batch = rb.sample(5000, np.random.default_rng(0))
    assert batch.obs.shape == (5000, 3) and batch.action.shape == (5000, 2)
    np.testing.assert_array_equal(batch.next_obs[:, 0].numpy(), batch.obs[:, 0].numpy() + 1)
    np.testing.assert_array_equal(batch.reward.numpy(), batch.obs[:, 0].numpy() % 2)
    counts = np.bincount(batch.obs[:, 0].numpy().astype(int), minlength=100)
    assert counts.min() > 20 and counts.max() < 85
    assert batch.expert.sum() == 0
    again = ReplayBuffer.from_state_dict(rb.state_dict())
    np.testing.assert_array_equal(again.field("obs"), rb.field("obs"))
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(3, 2).sample(1, np.random.default_rng(0))
