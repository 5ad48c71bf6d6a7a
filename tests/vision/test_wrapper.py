"""VisualRewardWrapper on the fake square-socket env: spaces, reward rule, termination, info."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from reward_vision import VisualRewardVectorWrapper, VisualRewardWrapper
from reward_vision.synthetic import SquareSocketEnv

from .helpers import constant_ensemble


class CountingEnsemble:
    """Wraps an ensemble and counts forward passes."""

    def __init__(self, ens):
        self.ens, self.calls, self.batch_sizes = ens, 0, []

    def __getattr__(self, name):
        return getattr(self.ens, name)

    def predict(self, images):
        self.calls += 1
        self.batch_sizes.append(len(images))
        return self.ens.predict(images)


@pytest.mark.parametrize("state_dim", [4, 6, 24])
def test_spaces(state_dim):
    env = VisualRewardWrapper(SquareSocketEnv(state_dim=state_dim), constant_ensemble(0.0, 0.0))
    assert env.observation_space == gym.spaces.Box(-np.inf, np.inf, (state_dim + 8,), np.float32)
    obs, info = env.reset(seed=0)
    assert obs.shape == (state_dim + 8,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert set(info) >= {"is_success", "inserted", "socket_pose"}


@pytest.mark.filterwarnings("ignore:.*(different from the unwrapped|infinity).*:UserWarning")
def test_check_env_passes():
    check_env(
        VisualRewardWrapper(SquareSocketEnv(), constant_ensemble(0.0, 0.0)), skip_render_check=True
    )


def test_observation_is_state_then_model_0_features():
    ens = constant_ensemble(0.0, 0.0)
    inner = SquareSocketEnv()
    env = VisualRewardWrapper(inner, ens)
    obs, _ = env.reset(seed=1)
    raw, _ = SquareSocketEnv().reset(seed=1)
    np.testing.assert_array_equal(obs[:6], raw["state"])
    np.testing.assert_allclose(obs[6:], ens.features(raw["image"][None])[0], rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(obs[6:], env.last_prediction.features[0])


@pytest.mark.parametrize(("logits", "reward"), [((3, 3), 1.0), ((3, 1), 0.0), ((1, 3), 0.0)])
def test_reward_rule_and_termination(logits, reward):
    env = VisualRewardWrapper(SquareSocketEnv(), constant_ensemble(*logits))
    env.reset(seed=0)
    _, r, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
    assert r == reward
    assert terminated == (reward == 1.0) and not truncated


def test_no_termination_option_and_env_reward_dropped():
    env = VisualRewardWrapper(
        SquareSocketEnv(), constant_ensemble(3, 3), terminate_on_success=False
    )
    env.reset(seed=0)
    _, r, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert r == 1.0 and not terminated
    env = VisualRewardWrapper(SquareSocketEnv(insert_radius=1e9), constant_ensemble(-3, -3))
    env.reset(seed=0)
    _, r, terminated, _, info = env.step(np.zeros(2, np.float32))
    assert info["is_success"] and r == 0.0  # ground truth says inserted, vision decides
    assert terminated  # the env's own termination is kept


class SafetyStop(gym.Wrapper):
    """Ends every episode at its first step, as an insertion env's safety stop does."""

    def step(self, action):
        obs, reward, _, truncated, info = self.env.step(action)
        return obs, reward, True, truncated, info


def test_safety_stop_is_never_rewarded_when_the_env_ends_only_on_failure():
    looks_inserted = constant_ensemble(3, 3)
    env = VisualRewardWrapper(SafetyStop(SquareSocketEnv()), looks_inserted)
    env.reset(seed=0)
    _, r, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert r == 1.0 and terminated  # default: the image decides
    env = VisualRewardWrapper(
        SafetyStop(SquareSocketEnv()), looks_inserted, env_terminates_on_failure=True
    )
    env.reset(seed=0)
    _, r, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert r == 0.0 and terminated
    env = VisualRewardWrapper(SquareSocketEnv(), looks_inserted, env_terminates_on_failure=True)
    env.reset(seed=0)
    _, r, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert r == 1.0 and terminated  # no stop by the env: rewarded, ended by the visual reward


def test_info_passes_through_untouched():
    class Recording(gym.Wrapper):
        def step(self, action):
            out = self.env.step(action)
            self.last_info = out[-1]
            return out

    inner = Recording(SquareSocketEnv())
    env = VisualRewardWrapper(inner, constant_ensemble(3, 3))
    env.reset(seed=0)
    *_, info = env.step(np.zeros(2, np.float32))
    assert info is inner.last_info
    assert set(info) == {"is_success", "inserted", "socket_pose"}


def test_one_forward_per_step():
    ens = CountingEnsemble(constant_ensemble(0, 0))
    env = VisualRewardWrapper(SquareSocketEnv(), ens)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    assert ens.calls == 4 and ens.batch_sizes == [1] * 4


def test_vector_wrapper_batches():
    ens = CountingEnsemble(constant_ensemble(3, 3))
    venv = gym.vector.SyncVectorEnv([lambda: SquareSocketEnv() for _ in range(3)])
    env = VisualRewardVectorWrapper(venv, ens)
    assert env.single_observation_space.shape == (14,)
    assert env.observation_space.shape == (3, 14)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 14) and obs.dtype == np.float32
    obs, r, term, trunc, info = env.step(np.zeros((3, 2), np.float32))
    assert r.tolist() == [1.0] * 3 and obs.shape == (3, 14)
    assert ens.batch_sizes == [3, 3]
    assert "inserted" in info
    with pytest.raises(ValueError, match="cannot end one sub-env"):
        VisualRewardVectorWrapper(venv, ens, terminate_on_success=True)


def test_rejects_wrong_spaces():
    class BoxEnv(gym.Env):
        observation_space = gym.spaces.Box(0, 1, (3,))
        action_space = gym.spaces.Box(-1, 1, (1,))

    with pytest.raises(ValueError, match="Dict observation space"):
        VisualRewardWrapper(BoxEnv(), constant_ensemble(0, 0))
    with pytest.raises(ValueError, match=r"Box\(0, 255, \(128, 128, 3\), uint8\)"):
        VisualRewardWrapper(SquareSocketEnv(image_size=64), constant_ensemble(0, 0))


class ScriptedEnsemble:
    """Looks inserted or not, step by step, as ``looks`` says (reset's image included)."""

    def __init__(self, looks: list[bool]):
        self.looks, self.calls = looks, 0
        self.yes, self.no = constant_ensemble(3, 3), constant_ensemble(-3, -3)

    def __getattr__(self, name):
        return getattr(self.yes, name)

    def predict(self, images):
        looks = self.looks[min(self.calls, len(self.looks) - 1)]
        self.calls += 1
        return (self.yes if looks else self.no).predict(images)


def _rewards(env: VisualRewardWrapper, steps: int) -> list[tuple[float, bool]]:
    env.reset(seed=0)
    out = []
    for _ in range(steps):
        _, r, terminated, _, _ = env.step(np.zeros(2, np.float32))
        out.append((r, terminated))
        if terminated:
            break
    return out


def test_reward_held_for_hold_steps_before_it_is_paid():
    # reset, then: yes, no, yes, yes, yes, ...
    looks = [False, True, False, True, True, True, True]
    env = VisualRewardWrapper(SquareSocketEnv(), ScriptedEnsemble(looks), hold_steps=3)
    assert _rewards(env, 6) == [(0.0, False)] * 4 + [(1.0, True)]
    # the paper's rule pays, and ends on, the first rewarded image
    env = VisualRewardWrapper(SquareSocketEnv(), ScriptedEnsemble(looks))
    assert _rewards(env, 6) == [(1.0, True)]
    env = VisualRewardWrapper(
        SquareSocketEnv(), ScriptedEnsemble(looks), hold_steps=2, terminate_on_success=False
    )
    assert _rewards(env, 6) == [(0.0, False)] * 3 + [(1.0, False)] * 3


def test_hold_starts_again_with_each_episode():
    env = VisualRewardWrapper(
        SquareSocketEnv(), ScriptedEnsemble([True]), hold_steps=2, terminate_on_success=False
    )
    assert _rewards(env, 2) == [(0.0, False), (1.0, False)]
    assert _rewards(env, 2) == [(0.0, False), (1.0, False)]  # the reset image does not count


@pytest.mark.parametrize("hold", [0, -1, 1.5, True, "2"])
def test_rejects_a_bad_hold(hold):
    with pytest.raises(ValueError, match="hold_steps must be a whole number"):
        VisualRewardWrapper(SquareSocketEnv(), constant_ensemble(0, 0), hold_steps=hold)
