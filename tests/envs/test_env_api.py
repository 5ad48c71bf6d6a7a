"""Gymnasium API conformance of every registered insertion env: checkers, determinism,
pickling, no MuJoCo warnings, bad input. Task-specific checks are in test_<task>_env_api.py."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from push_helpers import push_steps

import insertion_envs
from insertion_envs.controllers import PrivilegedInserter
from insertion_envs.scene import SOCKET_OPENING

ENV_IDS = list(insertion_envs.ENV_IDS)
#: One id per task, for the checks that the socket randomisation cannot change.
FIXED_IDS = [i for i in ENV_IDS if "Fixed" in i]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    # The state is unbounded by design (velocities and torques have no hard limit), as in
    # Gymnasium's own MuJoCo envs; every other checker warning is a failure.
    messages = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert messages == []
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_stable_baselines3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        # SB3 recommends a symmetric [-1, 1] action space; the paper's bounds are +-0.1 rad/s.
        warnings.filterwarnings("ignore", message=".*symmetric and normalized.*")
        sb3_check_env(env, warn=True)
    env.close()


def _rollout(env, seed, steps=6):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trajectory = [obs]
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-0.1, 0.1, size=7))
        trajectory.append(obs)
    return trajectory


def _assert_same(a, b):
    for oa, ob in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa["state"], ob["state"])
        np.testing.assert_array_equal(oa["image"], ob["image"])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_reset_is_deterministic(env_id):
    env_a, env_b = gym.make(env_id), gym.make(env_id)
    _assert_same(_rollout(env_a, seed=3), _rollout(env_b, seed=3))
    obs_other, _ = env_a.reset(seed=4)
    obs_again, _ = env_b.reset(seed=3)
    assert not np.array_equal(obs_other["state"], obs_again["state"])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_pickles_and_keeps_its_arguments(env_id):
    env = gym.make(env_id, compliance=0.03, use_camera=False, max_tilt=0.3)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped.compliance == 0.03 and clone.unwrapped.max_tilt == 0.3
    assert "image" not in clone.observation_space.spaces
    first, second = _rollout_state(env), _rollout_state(clone)
    np.testing.assert_array_equal(first, second)


def _rollout_state(env):
    obs, _ = env.reset(seed=11)
    for _ in range(3):
        obs, *_ = env.step(np.full(7, 0.05))
    return obs["state"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_episode_raises_no_mujoco_warning(env_id):
    env = gym.make(env_id, use_camera=False)
    rng = np.random.default_rng(0)
    for seed in range(3):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(rng.uniform(-0.1, 0.1, size=7))
            done = terminated or truncated
            data = env.unwrapped.data
            assert all(data.warning[i].number == 0 for i in range(mujoco.mjtWarning.mjNWARNING))
            assert info["terminated_by"] != "unstable"


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_observation_layout(env_id):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert obs["state"].shape == (24,) and obs["image"].shape == (128, 128, 3)
    assert obs["image"].dtype == np.uint8
    unwrapped = env.unwrapped
    np.testing.assert_allclose(obs["state"][:7], unwrapped.data.qpos[unwrapped.arm_qpos_adr])
    np.testing.assert_allclose(obs["state"][7:14], unwrapped.data.qvel[unwrapped.arm_dofs])
    np.testing.assert_allclose(obs["state"][21:], unwrapped.data.site_xpos[unwrapped._ee_site])
    # the joint torques against contact, net of gravity: the env's own reading of them, zero at
    # reset, where nothing touches the arm although gravity pulls its links (tens of N m)
    torque = obs["state"][14:21]
    np.testing.assert_array_equal(torque, unwrapped.joint_torque())
    np.testing.assert_allclose(torque, 0.0, atol=1e-9)
    assert np.abs(unwrapped.data.qfrc_bias[unwrapped.arm_dofs]).max() > 10.0
    assert obs["image"].std() > 5, "the wrist camera image is blank"
    assert set(info) >= {"is_success", "inserted", "terminated_by", "socket_pose"}
    assert info["terminated_by"] is None and not info["is_success"]


def test_state_torques_are_what_the_joints_exert_against_contact():
    """Pressed sliding onto the housing's face (quasi-static, measured), the state's torques
    are the arm servo's effort net of gravity (actuator plus gravity compensation minus the
    bias forces): what a joint torque sensor reads against the contact."""
    env = gym.make("ClipInsertFixed-v0", use_camera=False).unwrapped
    env.reset(seed=0)
    dofs, data = env.arm_dofs, env.data
    for step, (obs, info) in enumerate(push_steps(env, beside=(0.0, 0.008))):
        torque = obs["state"][14:21]
        np.testing.assert_array_equal(torque, env.joint_torque())
        assert np.abs(torque).max() <= info["max_joint_torque"]  # the step's peak
        if step >= 6:  # the push has settled (measured: effort within 0.5 % of the torques)
            assert info["max_contact_force"] > 0.5 and np.abs(torque).max() > 0.3
            effort = data.qfrc_actuator[dofs] + data.qfrc_passive[dofs] - data.qfrc_bias[dofs]
            np.testing.assert_allclose(effort, torque, atol=0.02 * np.abs(torque).max())


def test_with_terminate_on_success_false_every_step_held_in_is_paid():
    """After the insertion the episode goes on; each step the plug stays in is paid 1.0."""
    env = gym.make("PegInsertFixed-v0", use_camera=False, terminate_on_success=False)
    env.reset(seed=0)
    inserter = PrivilegedInserter(env.unwrapped)  # it holds the plug at its target depth
    rewards, inserted, truncated = [], [], False
    while not truncated:
        _, reward, terminated, truncated, info = env.step(inserter())
        assert not terminated and info["terminated_by"] is None, info
        rewards.append(reward)
        inserted.append(info["inserted"])
    first = inserted.index(True)
    held = len(rewards) - first
    assert held >= 5  # measured: in at step 25 of 40
    assert all(inserted[first:]) and rewards[first:] == [1.0] * held
    assert rewards[:first] == [0.0] * first
    # the default env ends the same episode at the insertion, paid once
    env = gym.make("PegInsertFixed-v0", use_camera=False)
    env.reset(seed=0)
    inserter = PrivilegedInserter(env.unwrapped)
    for _ in range(first + 1):
        _, reward, terminated, _, info = env.step(inserter())
    assert terminated and info["terminated_by"] == "success" and reward == 1.0


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_step_before_reset_raises(env_id):
    env = gym.make(env_id, use_camera=False).unwrapped
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(7))


@pytest.mark.parametrize(
    "action, message",
    [
        (np.zeros(6), "shape"),
        (np.zeros((7, 1)), "shape"),
        (np.array([0, 0, np.nan, 0, 0, 0, 0]), "NaN"),
        (np.array([0, 0, 0, np.inf, 0, 0, 0]), "inf"),
    ],
)
@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_bad_actions_raise_value_error(env_id, action, message):
    env = gym.make(env_id, use_camera=False).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_out_of_range_actions_are_clipped(env_id):
    env_a = gym.make(env_id, use_camera=False)
    env_b = gym.make(env_id, use_camera=False)
    env_a.reset(seed=1)
    env_b.reset(seed=1)
    big = np.array([5.0, -5.0, 0.3, -0.2, 1.0, -1.0, 0.0])
    obs_a, *_ = env_a.step(big)
    obs_b, *_ = env_b.step(np.clip(big, -0.1, 0.1))
    np.testing.assert_array_equal(obs_a["state"], obs_b["state"])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"render_mode": "ascii"}, "render_mode"),
        ({"pan_range": (0.2, -0.2)}, "pan_range"),
        ({"tilt_range": (0.05, -0.05)}, "tilt_range"),
        ({"compliance": -1.0}, "compliance"),
        ({"render_width": 0}, "render_width"),
        ({"render_height": 240.5}, "render_height"),
        ({"image_size": -128}, "image_size"),
        ({"timestep": 0.0}, "timestep"),
        ({"timestep": 0.02}, "timestep"),  # longer than a tick: the arm would never move
        ({"timestep": 0.003}, "timestep"),  # 3 ms: a 9 ms tick
        ({"workspace_half_extent": (0.3, 0.3)}, "workspace_half_extent"),
    ],
)
@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_bad_constructor_arguments(env_id, kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize(
    "pose", [{"pan": 0.1}, {"pan": "left", "tilt": 0.0}, (0.1, 0.0), {"pan": np.nan, "tilt": 0.0}]
)
def test_a_socket_pose_option_that_is_not_pan_and_tilt_is_named(pose):
    env = gym.make("PegInsertFixed-v0", use_camera=False)
    with pytest.raises(ValueError, match=r"options\['socket_pose'\] must be"):
        env.reset(seed=0, options={"socket_pose": pose})
    _, info = env.reset(seed=0, options={"socket_pose": {"pan": 0.1, "tilt": -0.02}})
    assert env.unwrapped.socket_pose == {"pan": 0.1, "tilt": -0.02}
    # the socket is there: the pan-tilt unit's geometry (scene.PanTilt) turned by pan about
    # the vertical, then tilt about the turned y axis, around the tilt axis
    opening, frame = expected_socket_frame(env.unwrapped.pan_tilt, pan=0.1, tilt=-0.02)
    site = env.unwrapped.data.site("socket_opening")  # the socket body's pose, by MuJoCo
    for position in (info["socket_pose"]["position"], site.xpos):
        np.testing.assert_allclose(position, opening, atol=1e-12)
    np.testing.assert_allclose(site.xmat.reshape(3, 3), frame, atol=1e-12)
    np.testing.assert_allclose(env.unwrapped.socket_frame()[1], frame, atol=1e-12)
    env.close()


def expected_socket_frame(pan_tilt, pan: float, tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """The socket opening and frame for ``pan`` and ``tilt``, from the unit's documented
    geometry: the opening ``lever`` in front of the tilt axis (towards the robot, -x) and
    ``height`` above it, turned by pan about the vertical and by tilt about y."""
    c, s = np.cos(pan), np.sin(pan)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    c, s = np.cos(tilt), np.sin(tilt)
    tip = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    frame = turn @ tip
    axis = SOCKET_OPENING + np.array([pan_tilt.lever, 0.0, -pan_tilt.height])
    return axis + frame @ np.array([-pan_tilt.lever, 0.0, pan_tilt.height]), frame


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_set_socket_pose_mid_episode_moves_the_socket(env_id):
    """README: ``env.unwrapped.set_socket_pose(pan, tilt)`` moves the socket mid-episode:
    ``socket_frame()`` follows at once, the next step's ``info["socket_pose"]`` reports it, the
    arm is not moved by it, and the socket stays there on the steps after."""
    env = gym.make(env_id, use_camera=False)
    base = env.unwrapped
    env.reset(seed=0)
    for _ in range(2):
        _, _, terminated, truncated, info = env.step(np.zeros(7))
    assert not (terminated or truncated)
    assert (info["socket_pose"]["pan"], info["socket_pose"]["tilt"]) == (0.0, 0.0)  # Fixed
    before = info["socket_pose"]["position"].copy()
    tip_before = base.plug_tip()[0]
    base.set_socket_pose(0.15, -0.04)
    opening, frame = expected_socket_frame(base.pan_tilt, pan=0.15, tilt=-0.04)
    np.testing.assert_allclose(base.socket_frame()[0], opening, atol=1e-12)
    np.testing.assert_allclose(base.socket_frame()[1], frame, atol=1e-12)
    np.testing.assert_allclose(base.data.site("socket_opening").xpos, opening, atol=1e-12)
    np.testing.assert_array_equal(base.plug_tip()[0], tip_before)
    assert base.socket_pose == {"pan": 0.15, "tilt": -0.04}
    assert np.linalg.norm(opening - before) > 1e-3  # the move is one a test can see
    for _ in range(2):
        _, _, terminated, truncated, info = env.step(np.zeros(7))
        assert not (terminated or truncated)
        assert (info["socket_pose"]["pan"], info["socket_pose"]["tilt"]) == (0.15, -0.04)
        np.testing.assert_allclose(info["socket_pose"]["position"], opening, atol=1e-12)
        np.testing.assert_allclose(base.socket_frame()[1], frame, atol=1e-12)
    env.close()


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_rgb_array_render(env_id):
    env = gym.make(env_id, render_mode="rgb_array", use_camera=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert frame.std() > 5
    env.close()


def test_rgb_array_render_larger_than_the_default_frame_is_drawn_whole():
    env = gym.make("PegInsertFixed-v0", render_mode="rgb_array", use_camera=False,
                   render_width=1280, render_height=720)  # fmt: skip
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (720, 1280, 3)
    assert frame[:, 1000:].std() > 5 and frame[600:].std() > 5  # beyond 640x480 too


def test_headless_rendering_needs_no_settings_even_after_importing_mujoco_first():
    """Without a display and without MUJOCO_GL, the wrist camera and render() still work,
    although mujoco (which picks its GL backend on import) was imported first."""
    import os
    import subprocess
    import sys

    code = (
        "import mujoco, gymnasium as gym, insertion_envs\n"
        "env = gym.make('PegInsertFixed-v0', render_mode='rgb_array')\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert obs['image'].std() > 5 and env.render().std() > 5\n"
    )
    environ = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    result = subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True)
    assert result.returncode == 0, result.stderr.decode()[-2000:]


def _frames(env, steps: int = 3) -> list[np.ndarray]:
    """The wrist camera's and the scene camera's frames of a few steps."""
    obs, _ = env.reset(seed=1)
    frames = [obs["image"], env.render()]
    for _ in range(steps):
        frames += [env.step(np.full(7, 0.05))[0]["image"], env.render()]
    return frames


@pytest.mark.parametrize("drop", ["close", "garbage"])
def test_closing_one_env_leaves_another_envs_cameras_intact(drop):
    """A training env keeps its frames while an evaluation env beside it is closed, or dropped
    without close(): each renderer frees its buffers in its own GL context."""
    import gc

    kwargs = {"render_mode": "rgb_array", "render_width": 160, "render_height": 120}
    alone = gym.make("ClipInsertFixed-v0", **kwargs)
    expected = _frames(alone)
    alone.close()
    evaluation = gym.make("ClipInsertFixed-v0", **kwargs)
    evaluation.reset(seed=0)
    evaluation.render()
    training = gym.make("ClipInsertFixed-v0", **kwargs)
    training.reset(seed=1)  # its renderer exists, and is current, when the other one goes
    if drop == "close":
        evaluation.close()
    else:
        del evaluation
        gc.collect()
    frames = _frames(training)
    training.close()
    for k, (got, want) in enumerate(zip(frames, expected, strict=True)):
        np.testing.assert_array_equal(got, want, err_msg=f"frame {k}")
