"""What the clip envs add to the shared API (tested for every id in test_env_api.py): the same
spaces and arguments as the peg envs, the prong states in ``info``, hidden prong flexion."""

from __future__ import annotations

import gymnasium as gym
import pytest

import insertion_envs

CLIP_IDS = [i for i in insertion_envs.ENV_IDS if i.startswith("ClipInsert")]
PRONG_KEYS = {
    "prongs_seated",
    "prong_left_seated",
    "prong_right_seated",
    "prong_left_depth",
    "prong_right_depth",
    "prong_left_flex",
    "prong_right_flex",
}


def test_three_clip_variants_are_registered():
    assert CLIP_IDS == ["ClipInsertFixed-v0", "ClipInsertLessRandom-v0", "ClipInsertRandom-v0"]
    env = gym.make("ClipInsertRandom-v0")
    assert isinstance(env.unwrapped, insertion_envs.ClipInsertEnv)
    assert env.spec.max_episode_steps == 40


def test_same_spaces_as_the_peg_envs():
    clip, peg = gym.make("ClipInsertRandom-v0"), gym.make("PegInsertRandom-v0")
    assert clip.action_space == peg.action_space
    assert clip.observation_space == peg.observation_space
    clip_off = gym.make("ClipInsertRandom-v0", use_camera=False, image_size=64)
    peg_off = gym.make("PegInsertRandom-v0", use_camera=False, image_size=64)
    assert clip_off.observation_space == peg_off.observation_space


def test_info_reports_each_prong():
    # The observation layout is checked for every task in test_env_api.py.
    _, info = gym.make("ClipInsertFixed-v0", use_camera=False).reset(seed=0)
    assert set(info) >= {"is_success", "inserted", "terminated_by", "socket_pose"} | PRONG_KEYS
    assert set(info) >= {"insertion_depth", "radial_offset", "max_contact_force"}
    assert info["prongs_seated"] == (False, False) and not info["inserted"]
    assert info["prong_left_flex"] == 0.0 and info["prong_right_flex"] == 0.0
    assert info["insertion_depth"] == pytest.approx(-0.05, abs=0.01)  # 5 cm above, joint noise


def test_prong_hinges_are_passive_and_not_in_the_state():
    """The clip adds two hinge joints (the prongs) to the model, with no actuator; the state
    reads only the seven arm joints, so the prongs' flexion is hidden from the agent."""
    unwrapped = gym.make("ClipInsertFixed-v0", use_camera=False).unwrapped
    model = unwrapped.model
    assert model.njnt == 9 and model.nu == 7
    prong_adr = {model.jnt_qposadr[model.joint(f"prong_{s}_flex").id] for s in ("left", "right")}
    assert prong_adr.isdisjoint(set(unwrapped.arm_qpos_adr))
    assert all(model.actuator_trnid[i, 0] not in prong_adr for i in range(model.nu))
