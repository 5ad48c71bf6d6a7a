"""Physical soundness of the peg task: a controller that knows the socket pose inserts, the same
controller 2 mm off does not, the admittance layer bounds contact forces, safety rules fire."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from push_helpers import (
    move_away_at_full_speed,
    push_peaks,
    tilt_wrist_at_full_speed,
)

from insertion_envs.base_env import MAX_JOINT_VELOCITY
from insertion_envs.controllers import PrivilegedInserter
from insertion_envs.peg_env import HOLE

VARIANTS = ["PegInsertFixed-v0", "PegInsertLessRandom-v0", "PegInsertRandom-v0"]


def run_inserter(env_id, seed, aim_offset=(0.0, 0.0)):
    env = gym.make(env_id, use_camera=False)
    env.reset(seed=seed)
    inserter = PrivilegedInserter(env.unwrapped, aim_offset=aim_offset)
    while True:
        _, reward, terminated, truncated, info = env.step(inserter())
        if terminated or truncated:
            return reward, info


@pytest.mark.parametrize("env_id", VARIANTS)
def test_privileged_controller_inserts(env_id):
    for seed in range(4):
        reward, info = run_inserter(env_id, seed)
        assert info["terminated_by"] == "success", (seed, info)
        assert info["is_success"] and reward == 1.0
        assert info["insertion_depth"] >= 0.015


@pytest.mark.parametrize("env_id", VARIANTS)
def test_aimed_two_mm_off_the_axis_does_not_insert(env_id):
    for seed, direction in enumerate([(1, 0), (0, 1), (-1, 0), (0, -1)]):
        reward, info = run_inserter(env_id, seed, aim_offset=0.002 * np.array(direction))
        assert not info["is_success"] and reward == 0.0, (seed, info)
        # It rests on the socket face: at the opening's height, not in the bore.
        assert abs(info["insertion_depth"]) < 0.002


def test_admittance_bounds_contact_force_when_pushing_into_the_socket():
    compliant, compliant_torque = push_peaks("PegInsertFixed-v0", compliance=0.05)
    stiff, stiff_torque = push_peaks("PegInsertFixed-v0", compliance=0.0)
    assert compliant[0] > 1.0, "the plug never touched the socket face"
    # With the admittance layer the push settles at a few newtons (sigma * tau = v_a) ...
    assert compliant[4:].max() < 10.0
    # ... and its joint torques under |v_a| / sigma (admittance.py), 2 N m at full speed.
    # Measured: at most 1.71 N m from step 8 on; at steps 4-7 the plug still bounces on the
    # face (no contact at the steps' ends) and the step's peak reached 2.95 N m.
    bound = MAX_JOINT_VELOCITY / 0.05
    assert compliant_torque[8:].max() < bound
    # ... without it the servo winds up: the force grows step after step.
    assert np.all(np.diff(stiff[1:8]) > 10.0)
    assert stiff[7] > 10.0 * compliant[7]
    assert stiff_torque[8:].min() > 10.0 * bound


def test_full_speed_away_from_the_socket_ends_by_the_workspace_rule():
    terminated, reward, info = move_away_at_full_speed("PegInsertRandom-v0")
    assert terminated and info["terminated_by"] == "workspace" and reward == 0.0


def test_rotating_the_wrist_ends_by_the_orientation_rule():
    terminated, info = tilt_wrist_at_full_speed("PegInsertFixed-v0")
    assert terminated and info["terminated_by"] == "orientation"


def opening_positions(env_id, n=100):
    env = gym.make(env_id, use_camera=False)
    return np.array([env.reset(seed=s)[1]["socket_pose"]["position"] for s in range(n)])


def total_range(points):
    """Largest distance between two of the points (m)."""
    diffs = points[:, None, :] - points[None, :, :]
    return float(np.linalg.norm(diffs, axis=-1).max())


def test_socket_opening_moves_two_to_four_cm_in_random_less_in_less_random_not_in_fixed():
    random = total_range(opening_positions("PegInsertRandom-v0"))
    less = total_range(opening_positions("PegInsertLessRandom-v0"))
    fixed = total_range(opening_positions("PegInsertFixed-v0"))
    assert 0.02 <= random <= 0.04
    assert 0.0 < less < random
    assert fixed == 0.0


def test_socket_pose_option_and_ranges():
    env = gym.make("PegInsertRandom-v0", use_camera=False)
    _, info = env.reset(seed=0, options={"socket_pose": {"pan": 0.1, "tilt": -0.02}})
    assert info["socket_pose"]["pan"] == 0.1 and info["socket_pose"]["tilt"] == -0.02
    poses = [env.reset(seed=s)[1]["socket_pose"] for s in range(50)]
    pans, tilts = np.array([p["pan"] for p in poses]), np.array([p["tilt"] for p in poses])
    assert np.all(np.abs(pans) <= 0.2) and np.all(np.abs(tilts) <= 0.05)
    assert pans.std() > 0.05


def _ray_down(env, point) -> float:
    """How far (m) a ray straight down from ``point`` goes before it hits a fixed geom."""
    geom = np.array([-1], dtype=np.int32)
    return mujoco.mj_ray(env.model, env.data, point, np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)


@pytest.mark.parametrize("pan", [0.2, -0.15])
def test_panning_swings_the_socket_about_the_pan_axis(pan):
    """The hole is where the pan-tilt geometry puts it: the pan turns the opening, ``lever``
    in front of the vertical pan axis, by ``pan`` about it (tilt 0: the axis stays vertical)."""
    env = gym.make("PegInsertRandom-v0", use_camera=False).unwrapped
    lever = env.pan_tilt.lever
    _, info = env.reset(seed=0, options={"socket_pose": {"pan": 0.0, "tilt": 0.0}})
    level = info["socket_pose"]["position"].copy()
    _, info = env.reset(seed=0, options={"socket_pose": {"pan": pan, "tilt": 0.0}})
    opening, frame = info["socket_pose"]["position"], env.socket_frame()[1]
    moved = lever * np.array([1.0 - np.cos(pan), -np.sin(pan), 0.0])
    np.testing.assert_allclose(opening - level, moved, atol=1e-12)
    assert np.linalg.norm(opening - level) == pytest.approx(2 * lever * np.sin(abs(pan) / 2))
    np.testing.assert_allclose(frame[:, 0], [np.cos(pan), np.sin(pan), 0.0], atol=1e-12)
    np.testing.assert_allclose(frame[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    # the geoms moved with it: a ray down the new axis goes to the bore's floor, one where
    # the opening was at zero pan (16 mm away at 0.2 rad, 12 at 0.15) stops on the face
    above = np.array([0.0, 0.0, 0.02])
    assert _ray_down(env, opening + above) == pytest.approx(0.02 + HOLE.depth, abs=1e-9)
    assert _ray_down(env, level + above) == pytest.approx(0.02, abs=1e-9)


def test_plug_axis_in_the_socket_frame_leans_with_the_tilt():
    env = gym.make("PegInsertRandom-v0", use_camera=False)
    leans = {}
    for tilt in (-0.05, 0.0, 0.05):
        env.reset(seed=0, options={"socket_pose": {"pan": 0.1, "tilt": tilt}})
        axis = env.unwrapped.plug_axis_in_socket_frame()
        assert np.linalg.norm(axis) == pytest.approx(1.0) and axis[2] < -0.99
        leans[tilt] = axis[:2]
    # the plug starts about vertical: a socket tilted by t leans it by about t across x
    assert abs(leans[0.0]).max() < 0.02
    assert leans[0.05][0] - leans[0.0][0] == pytest.approx(0.05, abs=0.002)
    assert leans[-0.05][0] - leans[0.0][0] == pytest.approx(-0.05, abs=0.002)
    assert leans[0.05][1] == pytest.approx(leans[0.0][1], abs=0.002)


def test_lowering_the_plug_past_the_socket_block_ends_by_the_beside_socket_rule():
    # Aimed 6 mm outside the block's edge (half width 30 mm) and pushed down as if into a hole:
    # the tip passes below the face beside the block, where the wrist image looks inserted.
    for seed in range(2):
        reward, info = run_inserter("PegInsertRandom-v0", seed, aim_offset=(0.036, 0.0))
        assert info["terminated_by"] == "beside_socket" and reward == 0.0, (seed, info)
        assert not info["is_success"] and info["insertion_depth"] > 0.003
