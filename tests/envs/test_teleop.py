"""Teleoperation core: URDF vs MuJoCo kinematics, the twist map, tracking, human input logic."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import insertion_envs  # noqa: F401
from insertion_envs.base_env import MAX_JOINT_VELOCITY
from insertion_envs.demos.cli import main as cli_main
from insertion_envs.demos.keyboard import GLFW_CODES, KeyboardDevice, key_name, key_twist
from insertion_envs.demos.spacemouse import ButtonEdges, axes_to_twist
from insertion_envs.demos.teleop import (
    LIMIT_MARGIN,
    CartesianTeleop,
    MujocoKinematics,
    twist_to_joint_velocities,
)
from insertion_envs.demos.urdf_export import SHIPPED_URDF, peg_scene_model, urdf_from_mujoco
from insertion_envs.demos.urdf_kinematics import UrdfKinematics
from insertion_envs.kinematics import orientation_error

#: Documented tracking error of the teleop map in free space (README, "Demonstrations"): after
#: the first step (servo lag) the tip velocity is within 5 % of the commanded one.
TRACKING_TOLERANCE = 0.05


@pytest.fixture(scope="module")
def env():
    env = gym.make("PegInsertFixed-v0", use_camera=False)
    yield env
    env.close()


def _random_configurations(limits, n=8, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(limits[:, 0], limits[:, 1], size=(n, 7))


@pytest.mark.parametrize("urdf", ["shipped", "regenerated"])
def test_urdf_and_mujoco_give_the_same_kinematics(env, tmp_path, urdf):
    mujoco_kin = MujocoKinematics.from_env(env.unwrapped)
    path = SHIPPED_URDF
    if urdf == "regenerated":
        path = tmp_path / "arm.urdf"
        path.write_text(urdf_from_mujoco(peg_scene_model()))
    urdf_kin = UrdfKinematics(path)
    np.testing.assert_allclose(urdf_kin.joint_limits, mujoco_kin.joint_limits)
    for q in _random_configurations(mujoco_kin.joint_limits):
        p_m, r_m = mujoco_kin.forward(q)
        p_u, r_u = urdf_kin.forward(q)
        np.testing.assert_allclose(p_u, p_m, atol=1e-9)
        np.testing.assert_allclose(r_u, r_m, atol=1e-9)
        np.testing.assert_allclose(urdf_kin.jacobian(q), mujoco_kin.jacobian(q), atol=1e-9)


def test_twist_map_respects_bounds_and_keeps_direction():
    rng = np.random.default_rng(1)
    jac = rng.normal(size=(6, 7))
    twist = np.array([1.0, -0.5, 0.2, 0.0, 0.3, 0.0])  # far too fast
    qdot = twist_to_joint_velocities(jac, twist)
    assert np.abs(qdot).max() == pytest.approx(MAX_JOINT_VELOCITY)
    unscaled = twist_to_joint_velocities(jac, twist, max_joint_velocity=np.inf)
    np.testing.assert_allclose(qdot / np.linalg.norm(qdot), unscaled / np.linalg.norm(unscaled))
    with pytest.raises(ValueError, match="shape"):
        twist_to_joint_velocities(jac, np.zeros(3))


def test_twist_map_does_not_drive_into_a_joint_limit():
    rng = np.random.default_rng(2)
    jac = rng.normal(size=(6, 7))
    limits = np.tile([-1.0, 1.0], (7, 1))
    twist = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    free = twist_to_joint_velocities(jac, twist)
    joint = int(np.argmax(np.abs(free)))
    q = np.zeros(7)
    q[joint] = np.sign(free[joint]) * (1.0 - LIMIT_MARGIN / 2)  # at the limit it moves towards
    qdot = twist_to_joint_velocities(jac, twist, q, limits)
    assert qdot[joint] == 0.0
    assert np.linalg.norm(qdot) > 0


@pytest.mark.parametrize(
    "twist",
    [
        [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, -0.01, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.01, 0.0, 0.0, 0.0],
        [0.005, 0.005, -0.005, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.1],
        [0.0, 0.0, 0.0, 0.05, 0.0, 0.0],
    ],
)
def test_teleop_tracks_a_commanded_cartesian_velocity(env, twist):
    twist = np.array(twist)
    u = env.unwrapped
    env.reset(seed=0)
    teleop = CartesianTeleop.for_env(u)
    for step in range(5):
        p0, r0 = u.plug_tip()
        env.step(teleop(twist))
        p1, r1 = u.plug_tip()
        measured = np.concatenate([(p1 - p0), orientation_error(r0, r1)]) / u.dt
        if step == 0:
            continue  # the servo's lag from rest
        for part in (slice(0, 3), slice(3, 6)):
            scale = np.linalg.norm(twist[part])
            error = np.linalg.norm(measured[part] - twist[part])
            # A zero part (pure rotation, pure translation) must stay near zero: 1 mm/s, 0.01 rad/s.
            bound = TRACKING_TOLERANCE * scale if scale > 0 else (1e-3 if part.start == 0 else 1e-2)
            assert error <= bound, (step, part, measured, twist)


def test_keyboard_keys_become_twists_and_commands():
    assert key_name(ord("W")) == "W" and key_name(GLFW_CODES["SPACE"]) == "SPACE"
    assert key_name(0) is None
    np.testing.assert_allclose(key_twist("W", 0.01), [0.01, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(key_twist("O", 0.01, 0.2), [0, 0, 0, 0, 0, -0.2])
    np.testing.assert_allclose(key_twist("Z"), np.zeros(6))
    device = KeyboardDevice(linear_speed=0.01, hold_steps=2)
    for code in (ord("W"), ord("R"), GLFW_CODES["SPACE"]):
        device.key_callback(code)
    twist, commands = device.poll()
    np.testing.assert_allclose(twist, [0.01, 0, 0.01, 0, 0, 0])
    assert commands == ["start"]
    twist, commands = device.poll()  # a press holds for hold_steps steps
    np.testing.assert_allclose(twist, [0.01, 0, 0.01, 0, 0, 0])
    assert commands == []
    twist, _ = device.poll()
    np.testing.assert_allclose(twist, np.zeros(6))


def test_keyboard_speed_keys_scale_both_speeds_within_range():
    device = KeyboardDevice(linear_speed=0.01, angular_speed=0.1)
    device.key_callback(GLFW_CODES["MINUS"])
    device.key_callback(GLFW_CODES["MINUS"])
    assert device.linear_speed == pytest.approx(0.0025)
    assert device.angular_speed == pytest.approx(0.025)
    assert device.status() == "speed 2.5 mm/s"
    device.key_callback(ord("W"))
    np.testing.assert_allclose(device.poll()[0], [0.0025, 0, 0, 0, 0, 0])
    for _ in range(10):
        device.key_callback(GLFW_CODES["MINUS"])
    assert device.linear_speed == pytest.approx(0.001)  # clamped at the slowest
    for _ in range(10):
        device.key_callback(GLFW_CODES["EQUAL"])
    assert device.linear_speed == pytest.approx(0.04)  # and at the fastest
    assert device.angular_speed == pytest.approx(0.4)


def test_spacemouse_axes_and_buttons():
    np.testing.assert_allclose(axes_to_twist(np.full(6, 0.05)), np.zeros(6))  # dead band
    twist = axes_to_twist([1, -1, 0, 0, 0, 2], linear_speed=0.02, angular_speed=0.1)
    np.testing.assert_allclose(twist, [0.02, -0.02, 0, 0, 0, 0.1])
    edges = ButtonEdges()
    assert edges.update(True, False) == ["start"]
    assert edges.update(True, False) == []  # held, not pressed again
    assert edges.update(False, False) == []
    assert edges.update(True, False) == ["stop"]
    edges.update(False, False)
    edges.update(True, False)
    assert edges.update(False, True) == ["discard"]


def test_spacemouse_without_the_extra_names_it():
    try:
        import pyspacemouse  # noqa: F401
    except ImportError:
        from insertion_envs.demos.spacemouse import SpaceMouseDevice, SpaceMouseUnavailable

        with pytest.raises(SpaceMouseUnavailable, match=r"insertion_envs\[spacemouse\]"):
            SpaceMouseDevice()
    else:
        pytest.skip("pyspacemouse is installed here")


# ``insertion-envs teleop`` without a display: the viewer cannot open, so the tests below check
# the wiring up to it (argument errors, the device, the output folder) and how it fails there.
# MuJoCo ends the process when GLFW cannot start, so whatever may reach the viewer runs in a
# subprocess.
CLI = Path(sys.executable).parent / "insertion-envs"


def _headless_teleop(*args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run(
        [str(CLI), "teleop", "--env", "PegInsertFixed-v0", *args],
        env={**env, "MUJOCO_GL": "egl"}, capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def test_teleop_cli_refuses_an_unknown_device(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["teleop", "--device", "joystick"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'joystick'" in capsys.readouterr().err


def test_teleop_cli_with_spacemouse_without_the_extra_names_it_and_writes_nothing(tmp_path, capsys):
    try:
        import pyspacemouse  # noqa: F401
    except ImportError:
        out = tmp_path / "mine"
        assert cli_main(["teleop", "--device", "spacemouse", "--out", str(out)]) == 1
        assert "insertion_envs[spacemouse]" in capsys.readouterr().err
        assert not out.exists()  # the device is opened before any dataset is started
    else:
        pytest.skip("pyspacemouse is installed here")


def test_teleop_cli_refuses_an_output_folder_that_holds_anything(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "keep.txt").write_text("a real dataset, perhaps")
    done = _headless_teleop("--out", str(out))
    assert done.returncode == 1, done.stdout + done.stderr
    assert f"error: dataset folder {out} exists and is not empty" in done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_teleop_cli_without_a_display_fails_and_says_so():
    done = _headless_teleop("--max-episode-steps", "5")
    # measured here: MuJoCo's viewer prints this and the process exits with status 1
    assert done.returncode != 0
    assert "could not initialize GLFW" in done.stdout + done.stderr


def test_teleop_cli_without_a_display_leaves_the_output_folder_usable(tmp_path):
    out = tmp_path / "mine"
    assert _headless_teleop("--out", str(out)).returncode != 0
    assert not out.exists()  # nothing is begun before the viewer opens
    again = _headless_teleop("--out", str(out))  # e.g. once a display is there
    assert "exists and is not empty" not in again.stderr, sorted(map(str, out.rglob("*")))
