"""Scripted negative demonstrators: they never insert, and each shows its failure mode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import insertion_envs  # noqa: F401
from insertion_envs.base_env import BELOW_FACE_MARGIN, START_HEIGHT
from insertion_envs.clip_env import CLIP, HOUSING
from insertion_envs.demos.collect import run_episode
from insertion_envs.demos.negatives import strategies_for
from insertion_envs.demos.scripted import PoseNoise
from insertion_envs.peg_env import HOLE
from insertion_envs.registration import ENV_IDS


def _check_negatives(env_id: str, episodes: int) -> None:
    env = gym.make(env_id, use_camera=False)
    for name, cls in strategies_for(env_id).items():
        demo = cls(env.unwrapped, np.random.default_rng(3))
        for i in range(episodes):
            run = run_episode(env, demo, None, seed=2000 + i)
            assert not run["ever_inserted"], (name, i)
    env.close()


@pytest.mark.parametrize("env_id", ["PegInsertRandom-v0", "ClipInsertRandom-v0"])
def test_negative_demonstrators_never_insert(env_id):
    _check_negatives(env_id, episodes=2)


@pytest.mark.parametrize("env_id", ["PegInsertRandom-v0", "ClipInsertFixed-v0"])
def test_pull_away_shows_the_socket_from_above_the_start(env_id):
    env = gym.make(env_id, use_camera=False)
    demo = strategies_for(env_id)["pull_away"](env.unwrapped, np.random.default_rng(4))
    env.reset(seed=2100)
    demo.reset()
    heights, terminated, truncated = [], False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(demo())
        heights.append(float(env.unwrapped.tip_in_socket_frame()[2]))
    assert truncated and info["terminated_by"] is None  # no safety stop on the way
    assert 0.005 < min(heights) < 0.035  # came down towards the socket first
    assert heights[-1] > START_HEIGHT + 0.01  # then held above where episodes start
    env.close()


def _held_to_the_time_limit(env, demo, seed: int) -> dict:
    """One episode of a negative demonstrator that never inserts and holds on to the time
    limit, no safety stop ending it; the last step's info."""
    obs, info = env.reset(seed=seed)
    demo.reset()
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(demo(obs))
        assert not info["inserted"]
    assert truncated and info["terminated_by"] is None
    return info


def test_clip_strategies():
    strategies = strategies_for("ClipInsertFixed-v0")
    assert {"one_prong", "rolled_jab_left", "misaligned_prongs", "miss_probe", "tilt_jam"} <= set(
        strategies
    )
    env = gym.make("ClipInsertFixed-v0", use_camera=False)
    demo = strategies["one_prong"](env.unwrapped, np.random.default_rng(3))
    one = 0
    for i in range(4):
        info = _held_to_the_time_limit(env, demo, seed=2000 + i)
        one += sum(info["prongs_seated"]) == 1
    assert one >= 3  # measured: exactly one prong seated in 18 of 20 episodes
    env.close()


def _episode(env, demo, seed: int) -> tuple[list[dict], bool]:
    """One episode of a negative demonstrator: every step's info, with the demonstrator's
    ``phase`` and the ``tip`` (socket frame) after it, and whether it was truncated (else a
    safety stop ended it); it never inserts."""
    obs, _ = env.reset(seed=seed)
    demo.reset()
    infos, terminated, truncated = [], False, False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(demo(obs))
        assert not info["inserted"]
        infos.append({**info, "phase": demo.phase, "tip": env.unwrapped.tip_in_socket_frame()})
    return infos, truncated


def _tip_path(env, demo, seed: int, phase: str) -> np.ndarray:
    """One episode of a negative demonstrator: the tip (socket frame) on the steps of
    ``phase``; it never inserts and no safety stop ends it."""
    infos, _ = _episode(env, demo, seed)
    assert infos[-1]["terminated_by"] is None
    return np.array([info["tip"] for info in infos if info["phase"] == phase])


def _strategy(env_id: str, name: str):
    """An env without camera and one of its task's negative demonstrators on it."""
    env = gym.make(env_id, use_camera=False)
    return env, strategies_for(env_id)[name](env.unwrapped, np.random.default_rng(5))


def test_slide_on_face_sweeps_the_face_on_the_cameras_side():
    env, demo = _strategy("ClipInsertRandom-v0", "slide_on_face")
    for i in range(2):
        path = _tip_path(env, demo, 3000 + i, "slide")
        # on the face (pressed onto it, not in a hole) for most of the slide ...
        assert np.mean(np.abs(path[:, 2]) < 0.0015) > 0.8
        # ... and to and fro over the +x half of the face, round the holes
        angles = np.arctan2(path[:, 1], path[:, 0])
        assert angles.max() > 0.7 and angles.min() < -0.7
        assert np.mean(np.abs(angles) < np.radians(90)) > 0.8
        # ... in and out over most of 5-12 mm off in one episode, also right on the +x side
        radii = np.hypot(path[:, 0], path[:, 1])
        assert radii.max() - radii.min() > 0.004 and radii.max() < 0.0135
        assert np.sum(np.abs(angles) < np.radians(20)) >= 3
    env.close()


def test_edge_hover_weaves_across_each_edge_in_turn():
    env, demo = _strategy("ClipInsertRandom-v0", "edge_hover")
    edges = {0: HOUSING.half_width, 1: HOUSING.half_length - CLIP.half_spacing}
    for i, (axis, sign) in enumerate([(0, 1.0), (0, -1.0), (1, 1.0)]):
        path = _tip_path(env, demo, 3100 + i, "weave")
        across, heights = sign * path[:, axis] - edges[axis], path[:, 2]
        # in over the housing and out beyond its edge, several times ...
        assert across.min() < -0.003 and across.max() > 0.003
        assert np.sum(np.diff(np.sign(across)) != 0) >= 3
        # ... coming down from well above the face to it
        assert heights.max() > 0.004 and heights.min() < 0.001
    env.close()


def test_peg_slide_on_face_circles_the_hole_on_the_face():
    env, demo = _strategy("PegInsertRandom-v0", "slide_on_face")
    for i in range(2):
        path = _tip_path(env, demo, 3200 + i, "slide")
        # on the face (not in the hole) near the radius drawn, for most of the slide (the
        # believed centre is up to 2 mm off, and the tip cuts the circle's chords) ...
        radius = np.linalg.norm(path[:, :2], axis=1)
        assert np.mean(np.abs(path[:, 2]) < 0.0015) > 0.8
        assert np.mean(np.abs(radius - demo.radius) < 0.004) > 0.8 and radius.min() > 0.0035
        # ... and round the hole, over more than a quarter of a turn
        bearings = np.unwrap(np.arctan2(path[:, 1], path[:, 0]))
        assert np.ptp(bearings) > np.pi / 2
    env.close()


def test_peg_edge_hover_weaves_across_the_blocks_edges_the_cameras_side_every_other_time():
    env, demo = _strategy("PegInsertRandom-v0", "edge_hover")
    alongs = []
    for i, (axis, sign) in enumerate([(0, 1.0), (1, 1.0), (0, 1.0), (1, -1.0)]):
        path = _tip_path(env, demo, 3300 + i, "weave")
        across, heights = sign * path[:, axis] - HOLE.half_width, path[:, 2]
        alongs.append(np.abs(path[:, 1 - axis]).max())
        # in over the block and out beyond its edge, several times ...
        # (the believed centre is up to 2 mm off and the weave lags its 6 mm target)
        assert across.min() < -0.002 and across.max() > 0.002
        assert np.sum(np.diff(np.sign(across)) != 0) >= 3
        # ... coming down from well above the face to it
        assert heights.max() > 0.004 and heights.min() < 0.001
    assert max(alongs) > 0.015  # towards a corner, not only round the edge's middle
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_negative_demonstrators_never_insert_many(env_id):
    _check_negatives(env_id, episodes=10)


@pytest.mark.parametrize(
    "name, lower", [("rolled_jab_right", "right"), ("rolled_jab_left", "left")]
)
def test_rolled_jab_goes_to_the_floor_without_seating_both_prongs(name, lower):
    env, demo = _strategy("ClipInsertRandom-v0", name)
    higher = {"right": "left", "left": "right"}[lower]
    for i in range(2):
        info = _held_to_the_time_limit(env, demo, seed=3200 + i)
        # the lower prong on the floor, the point between the tips over 6 mm in (an insertion
        # ~10), with a prong short of its catch
        assert info[f"prong_{lower}_depth"] > HOUSING.depth - 0.0015
        assert info["insertion_depth"] > 0.006 and sum(info["prongs_seated"]) <= 1
        assert info[f"prong_{lower}_depth"] > info[f"prong_{higher}_depth"] + 0.002
        # the env's roll measures the drawn one (0.17-0.22 rad, the lower prong's way)
        assert env.unwrapped.roll() == pytest.approx(demo.roll, abs=0.03)
    env.close()


@pytest.mark.parametrize("env_id", ["PegInsertRandom-v0", "ClipInsertRandom-v0"])
def test_hover_never_touches_the_socket(env_id):
    env, demo = _strategy(env_id, "hover")
    for i in range(3):
        infos, truncated = _episode(env, demo, 3400 + i)
        assert truncated and infos[-1]["terminated_by"] is None
        # no contact force on the held part on any step, and the tip above the face throughout
        assert max(info["max_contact_force"] for info in infos) == 0.0
        assert max(info["insertion_depth"] for info in infos) < 0.0
        # come down from the start (50 mm) to hover 3-15 mm above the opening it believes in
        # (measured: the last 20 steps within 0.15 mm of that height)
        assert 0.003 <= demo.height <= 0.015
        opening, frame = env.unwrapped.socket_frame()
        hover = demo.height + (demo.centre - opening) @ frame[:, 2]
        heights = [-info["insertion_depth"] for info in infos[-20:]]
        assert heights == pytest.approx([hover] * 20, abs=5e-4)
    env.close()


@pytest.mark.parametrize("env_id", ["PegInsertRandom-v0", "PegInsertFixed-v0"])
def test_peg_stop_short_finds_the_hole_and_stops_at_its_drawn_depth(env_id):
    env, demo = _strategy(env_id, "stop_short")
    low, high = demo.depth_range
    depths = []
    for i in range(6):
        infos, truncated = _episode(env, demo, 3400 + i)
        assert truncated and low <= demo.stop_depth <= high
        last = infos[-1]
        if last["radial_offset"] < HOLE.radius and last["insertion_depth"] > 0.001:
            depths.append((last["insertion_depth"], demo.stop_depth))
    # it searches as the positive demonstrator does (measured on seeds 3400-3419: held at the
    # drawn depth in 13 of 20 on either socket, within 1.4 mm; aiming straight down it went in
    # 10 and 6 times); these 6: all 6 on either socket, within 0.03 mm
    assert len(depths) >= 4, depths
    for depth, drawn in depths:
        assert depth == pytest.approx(drawn, abs=1.5e-3)
    env.close()


def test_clip_stop_short_ends_with_the_prongs_in_and_none_seated():
    env, demo = _strategy("ClipInsertRandom-v0", "stop_short")
    went_in = 0
    for i in range(6):
        infos, truncated = _episode(env, demo, 3400 + i)
        last = infos[-1]
        assert truncated and not (last["prong_left_seated"] or last["prong_right_seated"])
        went_in += last["insertion_depth"] > 0.0002
    assert went_in >= 4  # measured: 5 of these 6; 17 of 20 on seeds 3400-3419 (another draw)
    env.close()


def test_peg_past_the_edge_ends_below_the_face_beside_the_block():
    env, demo = _strategy("PegInsertRandom-v0", "past_the_edge")
    lateral_error = PoseNoise().position_max  # how far off the believed socket may be
    for i in range(3):
        infos, _ = _episode(env, demo, 3400 + i)
        # stopped by the safety rule for a tip below the face outside the block (measured:
        # 6 of 6 from these seeds; the README's 3 of 4 were other episodes)
        assert infos[-1]["terminated_by"] == "beside_socket"
        tip = env.unwrapped.tip_in_socket_frame()
        beyond = np.abs(tip[:2]).max() - HOLE.half_width  # outside the block's square face
        assert 0.0 < beyond < demo.beyond_range[1] + lateral_error
        assert tip[2] < -BELOW_FACE_MARGIN
    env.close()
