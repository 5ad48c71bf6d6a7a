"""Scripted demonstrators, recording to Minari, loading, the human session and the CLI."""

from __future__ import annotations

import json

import gymnasium as gym
import h5py
import numpy as np
import pytest

import insertion_envs  # noqa: F401
from insertion_envs.demos.cli import main as cli_main
from insertion_envs.demos.collect import collect_demos, run_episode
from insertion_envs.demos.human import RecordingSession
from insertion_envs.demos.negatives import strategies_for
from insertion_envs.demos.recording import (
    INFO_KEYS,
    DemoDatasetError,
    DemoRecorder,
    episode_labels,
    load_demos,
)
from insertion_envs.demos.scripted import TILT_BLIND_TURN_COMPLIANCE, ScriptedInserter
from insertion_envs.registration import ENV_IDS

#: Documented (README, ``benchmarks/demo_collection.py``, 60 episodes per variant) success rate
#: of the scripted positive demonstrator: 62-63 % on the peg variants, 92-93 % on the clip's
#: (2026-12-21). Per task: (fast episodes, fast minimum successes, slow minimum rate over
#: ``SLOW_EPISODES``); the tests allow for sampling noise. The episodes are seeded, so a run is
#: deterministic; the margins are for changes of the physics or the demonstrator (measured
#: 2026-12-21: 3, 4 and 4 of the 6 fast episodes on the fixed, less random and random peg; 6, 5
#: and 5 on the clip's).
DOCUMENTED_RATES = {"PegInsert": (6, 3, 0.55), "ClipInsert": (6, 4, 0.75)}
SLOW_EPISODES = 40


def _rates(env_id: str) -> tuple[int, int, float]:
    return next(v for task, v in DOCUMENTED_RATES.items() if env_id.startswith(task))


@pytest.fixture(autouse=True)
def _minari_home(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))


def _positive_runs(env_id: str, episodes: int) -> list[dict]:
    env = gym.make(env_id, use_camera=False)
    demo = ScriptedInserter(env.unwrapped, np.random.default_rng(7))
    runs = [run_episode(env, demo, None, seed=1000 + i) for i in range(episodes)]
    env.close()
    return runs


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_positive_demonstrator_succeeds(env_id):
    episodes, min_successes, _ = _rates(env_id)
    runs = _positive_runs(env_id, episodes)
    assert sum(r["success"] for r in runs) >= min_successes
    for run in runs:  # success is the ground truth's: inserted on the step the episode ended
        assert run["success"] == (run["first_inserted"] == run["steps"])


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_positive_demonstrator_rate(env_id):
    runs = _positive_runs(env_id, SLOW_EPISODES)
    assert np.mean([r["success"] for r in runs]) >= _rates(env_id)[2]


def test_clip_demonstrator_turns_with_the_housing():
    env = gym.make("ClipInsertRandom-v0", use_camera=False)
    env.reset(seed=5, options={"socket_pose": {"pan": 0.18, "tilt": 0.0}})
    demo = ScriptedInserter(env.unwrapped, np.random.default_rng(0))
    demo.reset()
    _, frame = env.unwrapped.socket_frame()
    # The flange's x along the housing's x (to the belief's yaw error), not the start's.
    assert demo.orientation[:, 0] @ frame[:, 0] > np.cos(0.05)
    peg = gym.make("PegInsertFixed-v0", use_camera=False)
    assert demo.insert_lead > ScriptedInserter(peg.unwrapped).insert_lead  # a firmer push
    peg.close()
    env.close()


def _tilt_blind_episode(env, seed: int, tilt: float, **kwargs) -> tuple[bool, float]:
    """(inserted, final lean in rad) of a demonstrator that takes the socket as level."""
    demo = ScriptedInserter(env.unwrapped, np.random.default_rng(seed), sees_tilt=False, **kwargs)
    obs, _ = env.reset(seed=seed, options={"socket_pose": {"pan": 0.1, "tilt": tilt}})
    demo.reset()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(demo(obs))
        done = terminated or truncated
    return bool(info["is_success"]), float(np.hypot(*env.unwrapped.plug_axis_in_socket_frame()[:2]))


def test_a_tilt_blind_demonstrator_inserts_only_if_it_turns_with_the_twist_it_feels():
    env = gym.make("PegInsertRandom-v0", use_camera=False)
    for seed, tilt in ((0, 0.05), (1, 0.05), (0, -0.05)):
        # held as it came down, square to the world, the plug jams part-way in, leaning
        inserted, lean = _tilt_blind_episode(env, seed, tilt)
        assert not inserted and lean > 0.035
        inserted, turned_lean = _tilt_blind_episode(
            env, seed, tilt, turn_compliance=TILT_BLIND_TURN_COMPLIANCE
        )
        assert inserted and turned_lean < lean
    env.close()


def test_a_tilt_blind_demonstrator_believes_the_socket_level():
    env = gym.make("PegInsertRandom-v0", use_camera=False)
    env.reset(seed=0, options={"socket_pose": {"pan": 0.1, "tilt": 0.05}})
    blind = ScriptedInserter(env.unwrapped, np.random.default_rng(0), sees_tilt=False)
    sighted = ScriptedInserter(env.unwrapped, np.random.default_rng(0))
    blind.reset(), sighted.reset()
    down = np.array([0.0, 0.0, -1.0])  # the plug's axis is the flange's z
    assert blind.orientation[:, 2] @ down > np.cos(0.02)  # within the belief's axis error
    assert sighted.orientation[:, 2] @ down < np.cos(0.03)
    with pytest.raises(ValueError, match="turn_compliance"):
        ScriptedInserter(env.unwrapped, turn_compliance=-1.0)
    env.close()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A small dataset with images, and the raw episodes it was written from."""
    out = tmp_path_factory.mktemp("demos") / "peg"
    env = gym.make("PegInsertFixed-v0")
    recorder = DemoRecorder(env, out, "test/peg-v0")
    rng = np.random.default_rng(0)
    raw, seed = [], 0
    stop_short = strategies_for("PegInsert")["stop_short"]
    plan = ((ScriptedInserter(env.unwrapped, rng), True), (stop_short(env.unwrapped, rng), False))
    for demo, want in plan:
        while True:
            obs, info = env.reset(seed=seed)
            seed += 1
            demo.reset()
            recorder.begin(obs, info)
            images, inserted = [obs["image"]], [info["inserted"]]
            while True:
                action = demo(obs)
                obs, reward, term, trunc, info = env.step(action)
                recorder.step(action, obs, reward, term, trunc, info)
                images.append(obs["image"])
                inserted.append(info["inserted"])
                if term or trunc:
                    break
            if recorder.finish(want, strategy=demo.name) is not None:
                raw.append({"images": np.stack(images), "inserted": np.array(inserted)})
                break
    recorder.close()
    env.close()
    return out, raw


def test_dataset_round_trips_with_images_labels_and_progress(recorded):
    out, raw = recorded
    demos = load_demos(out)
    assert demos.total_episodes == 2
    np.testing.assert_array_equal(episode_labels(demos), [True, False])
    for episode, expected in zip(demos.iterate_episodes(), raw, strict=True):
        steps = len(episode)
        assert episode.observations["state"].shape == (steps + 1, 24)
        assert episode.observations["image"].shape == (steps + 1, 128, 128, 3)
        assert episode.observations["image"].dtype == np.uint8
        np.testing.assert_array_equal(episode.observations["image"], expected["images"])  # lossless
        assert episode.actions.shape == (steps, 7)
        for key in INFO_KEYS:
            assert key in episode.infos
        infos = episode.infos
        np.testing.assert_array_equal(infos["inserted"], expected["inserted"])
        assert len(infos["socket_pose"]["pan"]) == len(infos["socket_pose"]["tilt"]) == steps + 1
        positive = bool(infos["positive"][0])
        assert np.all(infos["positive"] == positive)
        if positive:
            assert infos["inserted"][-1] and not infos["inserted"][0]
            np.testing.assert_allclose(infos["progress"], np.arange(steps + 1) / steps)
        else:
            assert not infos["inserted"].any()
            np.testing.assert_array_equal(infos["progress"], 0.0)


def test_hole_offsets_label_the_frames_near_the_face(recorded):
    """Both demos' frames near the socket's face get the tip's offset across the hole's axis
    (the positive's last such frame is in the hole: 0 up to the plug's play); the others NaN."""
    from insertion_envs.demos import hole_offsets
    from insertion_envs.demos.offset_labels import NEAR_FACE, replayed_tips

    out, _ = recorded
    demos = load_demos(out)
    offsets = hole_offsets("PegInsertFixed-v0", demos)
    env = gym.make("PegInsertFixed-v0", use_camera=False).unwrapped
    env.reset(seed=0)
    start = 0
    for ep in demos.iterate_episodes():
        pose = ep.infos["socket_pose"]
        tip = replayed_tips(env, ep.observations["state"][:, :7], pose["pan"], pose["tilt"])
        rows = offsets[start : start + len(tip)]
        start += len(tip)
        near = (tip[:, 2] > NEAR_FACE[0]) & (tip[:, 2] < NEAR_FACE[1])
        assert near.any() and not near.all()  # from 5 cm above down to the face
        assert np.isnan(rows[~near]).all()
        np.testing.assert_array_equal(rows[near], tip[near, :2])
        if ep.infos["positive"][0]:  # its last frame near the face: entering the hole
            assert np.abs(rows[np.flatnonzero(near)[-1]]).max() < 0.0005
    env.close()
    assert start == len(offsets)


def test_orientation_labels_add_the_plugs_lean_on_every_frame(recorded):
    from insertion_envs.demos import hole_offsets
    from insertion_envs.demos.offset_labels import ANGLE_LEVER, replayed_poses

    out, _ = recorded
    demos = load_demos(out)
    plain = hole_offsets("PegInsertFixed-v0", demos)
    labels = hole_offsets("PegInsertFixed-v0", demos, orientation=True)
    assert labels.shape == (len(plain), 4)
    np.testing.assert_array_equal(labels[:, :2], plain)  # NaN where plain is NaN
    assert np.isfinite(labels[:, 2:]).all()
    env = gym.make("PegInsertFixed-v0", use_camera=False).unwrapped
    env.reset(seed=0)
    ep = next(iter(demos.iterate_episodes()))
    pose = ep.infos["socket_pose"]
    _, turns = replayed_poses(env, ep.observations["state"][:, :7], pose["pan"], pose["tilt"])
    np.testing.assert_allclose(labels[: len(turns), 2:], ANGLE_LEVER * turns)
    assert np.abs(turns).max() < 0.05  # the round plug on the level socket: a small lean
    env.close()
    # the clip's labels add its yaw: an unturned clip over a housing panned 0.1 rad
    clip = gym.make("ClipInsertRandom-v0", use_camera=False).unwrapped
    clip.reset(seed=0, options={"socket_pose": {"pan": 0.1, "tilt": 0.0}})
    qpos = clip.data.qpos[clip.arm_qpos_adr][None].copy()
    _, turns = replayed_poses(clip, qpos, np.array([0.1]), np.array([0.0]))
    assert turns.shape == (1, 3) and turns[0, 2] == pytest.approx(-0.1, abs=0.02)
    clip.close()


def test_replayed_tips_are_the_live_tip():
    """Recomputed from the recorded joints and socket pose, the tip is where it was."""
    import mujoco

    from insertion_envs.demos.offset_labels import replayed_tips

    env = gym.make("PegInsertRandom-v0", use_camera=False)
    base = env.unwrapped
    for seed in (3, 4):
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        qpos, pans, tilts, live = [], [], [], []
        for _ in range(6):
            # after a step the sites are those of the last substep's start: bring them to the
            # recorded joint positions
            mujoco.mj_kinematics(base.model, base.data)
            opening, frame = base.socket_frame()
            live.append(frame.T @ (base.plug_tip()[0] - opening))
            np.testing.assert_array_equal(base.tip_in_socket_frame(), live[-1])
            qpos.append(obs["state"][:7])
            pans.append(info["socket_pose"]["pan"])
            tilts.append(info["socket_pose"]["tilt"])
            obs, _, _, _, info = env.step(rng.uniform(-0.1, 0.1, 7))
        other = gym.make("PegInsertRandom-v0", use_camera=False).unwrapped
        other.reset(seed=99)  # another socket pose: the recorded one must be taken
        tips = replayed_tips(other, np.array(qpos), np.array(pans), np.array(tilts))
        other.close()
        np.testing.assert_allclose(tips, np.array(live), atol=1e-9)
    env.close()


def test_images_are_stored_compressed(recorded):
    out, _ = recorded
    with h5py.File(out / "data" / "main_data.hdf5", "r") as file:
        images = file["episode_0/observations/image"]
        assert images.compression == "gzip"
        assert images.id.get_storage_size() < 0.5 * images.size  # well under raw bytes


def test_truncated_dataset_is_reported(recorded, tmp_path):
    out, _ = recorded
    copy = tmp_path / "copy"
    (copy / "data").mkdir(parents=True)
    for name in ("metadata.json", "main_data.hdf5"):
        (copy / "data" / name).write_bytes((out / "data" / name).read_bytes())
    main = copy / "data" / "main_data.hdf5"
    main.write_bytes(main.read_bytes()[: main.stat().st_size // 2])
    with pytest.raises(DemoDatasetError, match="truncated or corrupt"):
        load_demos(copy)


def test_corrupt_or_missing_datasets_are_reported(recorded, tmp_path):
    with pytest.raises(DemoDatasetError, match="no demonstration dataset"):
        load_demos(tmp_path / "nothing-here")
    broken = tmp_path / "broken" / "data"
    broken.mkdir(parents=True)
    (broken / "metadata.json").write_text("{not json")
    with pytest.raises(DemoDatasetError, match="corrupt dataset metadata"):
        load_demos(broken.parent)
    out, _ = recorded
    (broken / "metadata.json").write_text((out / "data" / "metadata.json").read_text())
    (broken / "main_data.hdf5").write_bytes(b"\0" * 4096)
    with pytest.raises(DemoDatasetError, match="HDF5"):
        load_demos(broken.parent)


def test_recording_session_state_machine(tmp_path):
    env = gym.make("PegInsertFixed-v0", use_camera=False)
    recorder = DemoRecorder(env, tmp_path / "human", "test/human-v0")
    session = RecordingSession(env, recorder)
    assert session.state == "idle"
    session.step(np.zeros(6))  # ignored while idle
    assert session.steps == 0
    session.start()
    for _ in range(3):
        session.step(np.array([0.0, 0.0, -0.01, 0.0, 0.0, 0.0]))
    assert "[recording] step 3" in session.feedback() and "not inserted" in session.feedback()
    session.discard()
    assert session.state == "idle" and session.discarded == 1
    session.start()
    session.step(np.zeros(6))
    assert session.stop() is False  # not inserted: saved as a negative
    assert session.saved == {"positive": 0, "negative": 1}
    assert "saved as negative" in session.feedback()
    session.command("start")
    for _ in range(40):  # the time limit ends (and saves) the episode by itself
        session.step(np.zeros(6))
    assert session.state == "idle" and session.saved["negative"] == 2
    demos = recorder.close()
    assert demos.total_episodes == 2
    assert bool(demos[1].truncations[-1]) and len(demos[1]) == 40
    env.close()


def test_collect_and_show_cli(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["collect", "--env", "PegInsertFixed-v0", "--positive", "1", "--negative", "1"]
    assert cli_main([*args, "--out", str(out)]) == 0
    assert "wrote 2 episodes" in capsys.readouterr().out
    metadata = json.loads((out / "data" / "metadata.json").read_text())
    assert metadata["collection"]["positive"] == 1
    gif = tmp_path / "ep.gif"
    assert cli_main(["show", str(out), "--episode", "0", "--out", str(gif)]) == 0
    assert gif.stat().st_size > 0
    assert cli_main(["show", str(tmp_path / "missing")]) == 1
    assert cli_main([*args, "--out", str(out)]) == 1  # refuses to overwrite
    assert metadata["collection"]["inserter"] == {}


def test_collect_cli_records_a_tilt_blind_demonstrator(tmp_path):
    out = tmp_path / "blind"
    args = ["collect", "--env", "PegInsertFixed-v0", "--positive", "1", "--negative", "1",
            "--no-images", "--tilt-blind", "--turn-compliance", "0.3"]  # fmt: skip
    args += ["--out", str(out)]
    assert cli_main(args) == 0
    metadata = json.loads((out / "data" / "metadata.json").read_text())
    assert metadata["collection"]["inserter"] == {"sees_tilt": False, "turn_compliance": 0.3}


def test_collect_demos_takes_only_the_negative_strategies_named(tmp_path):
    demos = collect_demos("PegInsertFixed-v0", 0, 3, out=tmp_path / "neg", use_camera=False,
                          progress=False, negative_strategies=["hover", "stop_short"])  # fmt: skip
    taken = [m["strategy"] for m in demos.storage.get_episode_metadata(range(3))]
    assert taken == ["hover", "stop_short", "hover"]
    collection = demos.storage.metadata["collection"]
    assert collection["negative_strategies"] == ["hover", "stop_short"]


@pytest.mark.parametrize("names", [["hover", "no_such"], [], ["rolled_jab_left"]])
def test_collect_demos_refuses_unknown_negative_strategies_before_writing(tmp_path, names):
    with pytest.raises(ValueError, match="choose from"):
        collect_demos("PegInsertFixed-v0", 0, 2, out=tmp_path / "neg", use_camera=False,
                      progress=False, negative_strategies=names)  # fmt: skip
    assert not (tmp_path / "neg").exists()


def test_collect_cli_names_an_unknown_negative_strategy(tmp_path, capsys):
    args = ["collect", "--env", "PegInsertFixed-v0", "--positive", "0", "--negative", "1",
            "--no-images", "--negative-strategies", "hovr"]  # fmt: skip
    args += ["--out", str(tmp_path / "x")]
    assert cli_main(args) == 1
    assert "unknown ['hovr']" in capsys.readouterr().err


def test_collect_demos_by_id_loads_with_minari():
    import minari

    demos = collect_demos("PegInsertFixed-v0", 1, 1, dataset_id="test/byid-v0", use_camera=False,
                          progress=False)  # fmt: skip
    assert demos.total_episodes == 2
    assert minari.load_dataset("test/byid-v0").total_episodes == 2
    assert load_demos("test/byid-v0").total_episodes == 2
