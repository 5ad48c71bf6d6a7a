"""Physical soundness of the clip task: a controller that knows the housing pose snaps the clip
in, the same controller with the clip rolled seats one prong only, the prongs flex and snap
back, the admittance layer bounds contact forces, the safety rules fire, the housing moves as
the peg socket does, and random episodes stay stable and never push the clip through."""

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
from insertion_envs.clip_env import HOUSING
from insertion_envs.controllers import PrivilegedInserter

VARIANTS = ["ClipInsertFixed-v0", "ClipInsertLessRandom-v0", "ClipInsertRandom-v0"]
#: A clip needs a firmer push than a peg: the descent's target runs 5 mm ahead of the tip
#: (the peg's 2 mm pushes the barbs over the lips too slowly for an 8 s episode).
CLIP_LEAD = 0.005
#: Rolled this much (rad) about the housing's x axis, one prong is ~4 mm lower than the other;
#: stopping the descent with the point between the tips 4 mm in seats only the lower one.
ONE_PRONG_ROLL, ONE_PRONG_DEPTH = 0.15, 0.004


def run_inserter(env_id, seed, socket_pose=None, **inserter_kwargs):
    env = gym.make(env_id, use_camera=False)
    env.reset(seed=seed, options=None if socket_pose is None else {"socket_pose": socket_pose})
    inserter = PrivilegedInserter(env.unwrapped, insert_lead=CLIP_LEAD, **inserter_kwargs)
    history = []
    while True:
        obs, reward, terminated, truncated, info = env.step(inserter())
        history.append((obs, info))
        if terminated or truncated:
            return reward, info, history, env.unwrapped


@pytest.mark.parametrize("env_id", VARIANTS)
def test_privileged_controller_snaps_the_clip_in(env_id):
    for seed in range(3):
        reward, info, history, _ = run_inserter(env_id, seed)
        assert info["terminated_by"] == "success", (seed, info)
        assert info["is_success"] and info["inserted"] and reward == 1.0
        assert info["prongs_seated"] == (True, True)
        # Both barbs went over their lips: the prongs bent inwards, then sprang back.
        for side in ("left", "right"):
            peak = max(i[f"prong_{side}_flex"] for _, i in history)
            assert peak > 0.03, (seed, side, peak)
            assert info[f"prong_{side}_flex"] < 0.5 * peak
            assert info[f"prong_{side}_depth"] > HOUSING.lip_thickness


def test_yaw_is_the_clip_turned_against_the_housing():
    env = gym.make("ClipInsertRandom-v0", use_camera=False).unwrapped
    yaws = {}
    for pan in (0.0, 0.1, -0.15):
        env.reset(seed=0, options={"socket_pose": {"pan": pan, "tilt": 0.0}})
        yaws[pan] = env.yaw()  # the arm starts in the same pose whatever the housing does
    assert abs(yaws[0.0]) < 0.01
    assert yaws[0.1] - yaws[0.0] == pytest.approx(-0.1, abs=2e-3)
    assert yaws[-0.15] - yaws[0.0] == pytest.approx(0.15, abs=2e-3)
    # seated, it is square to the holes whatever the pan
    for pan in (0.15, -0.15):
        pose = {"pan": pan, "tilt": 0.0}
        _, info, _, seated = run_inserter("ClipInsertRandom-v0", seed=1, socket_pose=pose)
        assert info["is_success"] and abs(seated.yaw()) < 0.05, (pan, seated.yaw())


@pytest.mark.parametrize("env_id", VARIANTS)
def test_rolled_clip_seats_one_prong_only(env_id):
    for seed, sign in enumerate((1.0, -1.0)):
        reward, info, history, _ = run_inserter(
            env_id, seed, aim_roll=sign * ONE_PRONG_ROLL, depth=ONE_PRONG_DEPTH
        )
        assert not info["is_success"] and not info["inserted"] and reward == 0.0, (seed, info)
        assert info["terminated_by"] is None  # held there until the time limit
        lower = "right" if sign > 0 else "left"
        expected = (lower == "left", lower == "right")
        assert info["prongs_seated"] == expected, (seed, info)
        assert info[f"prong_{lower}_seated"]
        assert all(not i["is_success"] for _, i in history)


@pytest.mark.parametrize("shove", [0.002, -0.0015])
def test_clip_shoved_along_the_prong_line_on_the_floor_stays_seated(shove):
    """The floor ramps keep both barbs under their lips when a seated clip is shoved sideways.
    Without them the soft prongs let it float 0.5-0.7 mm and a barb comes off its lip (seen
    with these seeds), a state the wrist camera cannot tell from an insertion."""
    env = gym.make("ClipInsertRandom-v0", use_camera=False, terminate_on_success=False)
    for seed in (3013, 3025):
        env.reset(seed=seed)
        inserter = PrivilegedInserter(env.unwrapped, depth=0.013, insert_lead=0.01, max_speed=0.03)
        for step in range(60):
            if step == 30:  # on the floor by now: shove it along the prong line, pressing on
                inserter.aim_offset[1] = shove
            _, _, terminated, _, info = env.step(inserter())
            assert not terminated, info["terminated_by"]
        assert info["prong_left_depth"] > HOUSING.depth - 0.001, info
        assert info["prongs_seated"] == (True, True), (seed, info)


def test_prong_flexion_never_shows_in_the_state():
    """While the prongs bend, the state's joint entries are exactly the seven arm joints."""
    env = gym.make("ClipInsertFixed-v0", use_camera=False)
    env.reset(seed=0)
    unwrapped = env.unwrapped
    inserter = PrivilegedInserter(unwrapped, insert_lead=CLIP_LEAD)
    peak = 0.0
    for _ in range(40):
        obs, _, terminated, _, info = env.step(inserter())
        np.testing.assert_array_equal(obs["state"][:7], unwrapped.data.qpos[unwrapped.arm_qpos_adr])
        np.testing.assert_array_equal(obs["state"][7:14], unwrapped.data.qvel[unwrapped.arm_dofs])
        peak = max(peak, info["prong_left_flex"], info["prong_right_flex"])
        if terminated:
            break
    assert peak > 0.03


def test_admittance_bounds_contact_force_when_pushing_into_the_housing():
    # 8 mm along the prong line: the prongs land on the face beside their holes, and the clip,
    # pushed at full speed, has the housing's whole width to slide on (from 1 cm along x it
    # slid past the housing's edge: a beside_socket stop).
    compliant, compliant_torque = push_peaks("ClipInsertFixed-v0", 0.05, beside=(0.0, 0.008))
    stiff, stiff_torque = push_peaks("ClipInsertFixed-v0", 0.0, beside=(0.0, 0.008))
    assert compliant[0] > 1.0, "the clip never touched the housing"
    assert compliant[4:].max() < 10.0
    # the joint torques settle under |v_a| / sigma (admittance.py), 2 N m at full speed
    # (measured: at most 0.88 N m from step 4 on), and pass it many times over without it
    bound = MAX_JOINT_VELOCITY / 0.05
    assert compliant_torque[4:].max() < bound and stiff_torque[4:].min() > 10.0 * bound
    # Without the admittance layer the servo winds up: the force grows to tens of newtons and
    # stays there (the compliant push settles at a newton or two).
    assert np.all(np.diff(stiff[:4]) > 5.0)
    assert stiff[4:].min() > 10.0 * compliant[4:].max()


def test_full_speed_away_from_the_housing_ends_by_the_workspace_rule():
    terminated, reward, info = move_away_at_full_speed("ClipInsertRandom-v0")
    assert terminated and info["terminated_by"] == "workspace" and reward == 0.0


def test_rotating_the_wrist_ends_by_the_orientation_rule():
    terminated, info = tilt_wrist_at_full_speed("ClipInsertFixed-v0")
    assert terminated and info["terminated_by"] == "orientation"


def total_range(env_id, n=100):
    """Largest distance (m) between two housing positions over ``n`` seeded resets."""
    env = gym.make(env_id, use_camera=False)
    points = np.array([env.reset(seed=s)[1]["socket_pose"]["position"] for s in range(n)])
    return float(np.linalg.norm(points[:, None] - points[None], axis=-1).max())


def test_housing_moves_two_to_four_cm_in_random_less_in_less_random_not_in_fixed():
    random, less = total_range("ClipInsertRandom-v0"), total_range("ClipInsertLessRandom-v0")
    assert 0.02 <= random <= 0.04
    assert 0.0 < less < random
    assert total_range("ClipInsertFixed-v0") == 0.0


def test_socket_pose_option_and_ranges():
    env = gym.make("ClipInsertRandom-v0", use_camera=False)
    _, info = env.reset(seed=0, options={"socket_pose": {"pan": 0.1, "tilt": -0.02}})
    assert info["socket_pose"]["pan"] == 0.1 and info["socket_pose"]["tilt"] == -0.02
    poses = [env.reset(seed=s)[1]["socket_pose"] for s in range(50)]
    pans, tilts = np.array([p["pan"] for p in poses]), np.array([p["tilt"] for p in poses])
    assert np.all(np.abs(pans) <= 0.2) and np.all(np.abs(tilts) <= 0.05)
    assert pans.std() > 0.05


# Stability -----------------------------------------------------------------------------------

#: Deepest allowed penetration of any contact (m): stiff contacts sink ~0.05 mm.
MAX_PENETRATION = 0.001


def housing_breach(env) -> str | None:
    """Why the clip is through the housing, or None: a contact sunk deeper than
    ``MAX_PENETRATION``, or a prong's tip or barb inside the housing's block (below its face,
    within its footprint) but outside the holes, or below a hole's floor."""
    model, data = env.model, env.data
    for i in range(data.ncon):
        if data.contact[i].dist < -MAX_PENETRATION:
            names = model.geom(data.contact[i].geom1).name, model.geom(data.contact[i].geom2).name
            return f"contact {names} sunk {-data.contact[i].dist * 1000:.2f} mm"
    opening, frame = env.socket_frame()
    tol = MAX_PENETRATION
    for side in ("left", "right"):
        for site in (f"prong_{side}_tip", f"prong_{side}_catch"):
            x, y, z = frame.T @ (data.site_xpos[model.site(site).id] - opening)
            # Beside the block (or on its side face, which contacts may touch within ``tol``).
            beside = abs(x) > HOUSING.half_width - tol or abs(y) > HOUSING.half_length - tol
            if -z <= tol or beside:  # above the face, or beside the block
                continue
            # In a hole (either: random actions may put a prong into the other one).
            across = [sign * y - HOUSING.half_spacing for sign in (1.0, -1.0)]
            in_hole = abs(x) <= HOUSING.half_x + tol and any(
                -HOUSING.inner_wall - tol <= a <= HOUSING.pocket + tol for a in across
            )
            if not in_hole:
                return f"{site} {-z * 1000:.2f} mm into the housing outside the holes"
            if -z > HOUSING.depth + tol:
                return f"{site} {-z * 1000:.2f} mm deep: through the floor"
    return None


def stability_episodes(episodes: int) -> dict[str, int]:
    """Random-action episodes on every variant. Every other episode adds the random actions to
    the privileged inserter's (so the clip meets the housing often). Fails on a NaN, an
    unstable step, a MuJoCo warning or a breach of the housing; returns counts."""
    counts = {"episodes": 0, "steps": 0, "touching_steps": 0, "successes": 0}
    rng = np.random.default_rng(12345)
    envs = [gym.make(env_id, use_camera=False) for env_id in VARIANTS]
    for episode in range(episodes):
        env = envs[episode % len(envs)]
        unwrapped = env.unwrapped
        env.reset(seed=episode)
        guided = episode % 2 == 1
        inserter = PrivilegedInserter(unwrapped, insert_lead=CLIP_LEAD)
        while True:
            noise = rng.uniform(-0.1, 0.1, size=7)
            action = np.clip(inserter() + noise, -0.1, 0.1) if guided else noise
            obs, _, terminated, truncated, info = env.step(action)
            data = unwrapped.data
            where = f"episode {episode} ({env.spec.id}, guided={guided})"
            assert np.all(np.isfinite(obs["state"])), where
            assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)), where
            assert info["terminated_by"] != "unstable", where
            warned = [i for i in range(mujoco.mjtWarning.mjNWARNING) if data.warning[i].number]
            assert not warned, (where, warned)
            breach = housing_breach(unwrapped)
            assert breach is None, (where, breach)
            counts["steps"] += 1
            counts["touching_steps"] += info["max_contact_force"] > 0.0
            if terminated or truncated:
                counts["successes"] += info["is_success"]
                break
        counts["episodes"] += 1
    return counts


def test_random_episodes_are_stable_and_never_push_through_the_housing():
    counts = stability_episodes(20)
    assert counts["episodes"] == 20
    assert counts["touching_steps"] > 20, counts  # the guided half does meet the housing


@pytest.mark.slow
def test_thousand_random_episodes_are_stable_and_never_push_through_the_housing():
    counts = stability_episodes(1000)
    print(counts)
    assert counts["episodes"] == 1000
    assert counts["touching_steps"] > 1000, counts


def test_lowering_the_clip_past_the_housing_ends_by_the_beside_socket_rule():
    # Aimed 6 mm outside the housing (half width 20 mm across the holes), pushed down.
    reward, info, _, _ = run_inserter("ClipInsertRandom-v0", 0, aim_offset=(0.026, 0.0))
    assert info["terminated_by"] == "beside_socket" and reward == 0.0, info
    assert not info["is_success"] and info["insertion_depth"] > 0.003
