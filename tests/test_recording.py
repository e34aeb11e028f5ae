"""Recording HCSDriving-v0 episodes: record → load round trip, metadata, replay, perturbations, bad input."""

from __future__ import annotations

import hashlib
import json

import gymnasium as gym
import h5py
import minari
import numpy as np
import pytest

import hcs_gym
from agents.scripted import LaneKeepingDriver
from hcs_gym.layout import COMMAND_SLICE, DT_S, STATE_SLICE
from hcs_gym.recording import (
    SCHEMA_VERSION,
    DatasetError,
    DriverInfo,
    EpisodeMetadata,
    EpisodeRun,
    Perturbation,
    load,
    record,
    record_unless_complete,
    replay,
)
from hcs_gym.recording.recorder import commit, open_dataset, random_road_options
from hcs_gym.road import Road

ROAD_M = 300.0  # short roads: every property here holds on any road
DRIVER = DriverInfo("lane-keeper", "scripted", {"cruise_speed_mps": 22.0})


def _run(env: gym.Env, seed: int) -> EpisodeRun:
    run = EpisodeRun(env, LaneKeepingDriver(), random_road_options(seed, ROAD_M), reset_seed=seed)
    while not run.step():
        pass
    return run


def test_record_then_load_gives_identical_arrays(tmp_path):
    env = gym.make(hcs_gym.ENV_ID)
    runs = [_run(env, seed) for seed in (3, 4)]
    with open_dataset(tmp_path / "lk-v0", env) as writer:
        for run in runs:
            commit(writer, run, DRIVER)
    episodes = load(tmp_path / "lk-v0")
    assert [e.index for e in episodes] == [0, 1]
    for run, episode in zip(runs, episodes, strict=True):
        assert np.array_equal(episode.observations, np.array(run.observations))
        assert np.array_equal(episode.commands, np.array(run.actions))
        assert np.array_equal(episode.poses, np.array([info["pose"] for info in run.infos]))
        assert np.array_equal(episode.rewards, np.array(run.rewards))
        assert np.array_equal(episode.infos["lat_accel_mps2"], [info["lat_accel_mps2"] for info in run.infos])
        # the named arrays of hcs_gym.recording.load
        T = run.n_steps
        assert episode.states.shape == (T, 3) and episode.commands.shape == (T, 2)
        assert episode.observations.shape == (T + 1, 35) and episode.poses.shape == (T + 1, 3)
        assert np.array_equal(episode.states, episode.observations[:-1, STATE_SLICE])
        assert np.array_equal(
            episode.commands, episode.observations[1:, COMMAND_SLICE]
        )  # u_k produced x_{k+1}
        assert np.array_equal(episode.trajectory, np.column_stack([episode.states, episode.commands]))
        assert episode.intended_commands is None
        assert not episode.commands.flags.writeable


def test_metadata_describes_the_episode_fully(tmp_path):
    env = gym.make(hcs_gym.ENV_ID)
    run = _run(env, seed=11)
    road = env.unwrapped.road
    with open_dataset(tmp_path / "lk", env) as writer:
        commit(writer, run, DRIVER)
    (episode,) = load(tmp_path / "lk")
    meta = episode.metadata
    assert meta.schema_version == SCHEMA_VERSION
    assert (meta.driver, meta.driver_kind, meta.driver_params) == (
        "lane-keeper",
        "scripted",
        {"cruise_speed_mps": 22.0},
    )
    assert Road.from_spec(meta.road_spec) == road and meta.road_spec["source"]["seed"] == 11
    assert meta.initial_state == {"state": [0.0, 20.0, 0.0], "pose": [0.0, 0.0, 0.0]}
    assert meta.vehicle_params == env.unwrapped.config.vehicle.to_dict()
    assert meta.dt_s == DT_S and meta.reset_seed == 11 and meta.reset_options == {"speed_mps": 20.0}
    assert (meta.env_id, meta.env_version) == ("HCSDriving-v0", 0)
    assert meta.package_version == hcs_gym.__version__ and meta.timestamp.endswith("+00:00")
    assert meta.n_steps == run.n_steps and meta.end_reason == run.end_reason == "road_end"
    assert meta.perturbation is None
    # plain Minari sees the same episode and the metadata document
    dataset = minari.MinariDataset(tmp_path / "lk" / "data")
    (theirs,) = list(dataset.iterate_episodes())
    assert np.array_equal(theirs.actions, episode.commands)
    stored = next(iter(dataset.storage.get_episode_metadata([0])))
    assert EpisodeMetadata.from_json(stored["hcs_gym_metadata"], "minari") == meta
    assert dataset.recover_environment().spec.id == "HCSDriving-v0"


def test_record_replays_exactly_with_and_without_perturbations(tmp_path):
    for name, perturbation in (("clean", None), ("perturbed", Perturbation(0.01, 400.0, 20, 0.5, seed=5))):
        record(
            LaneKeepingDriver(),
            DRIVER,
            tmp_path / name,
            n_episodes=2,
            road_seed=20,
            road_length_m=ROAD_M,
            perturbation=perturbation,
            progress=False,
        )
        reports = replay(tmp_path / name)
        assert [r.index for r in reports] == [0, 1]
        assert all(r.exact and r.max_state_diff == 0.0 for r in reports), reports


def test_a_complete_dataset_is_reused_and_a_short_or_damaged_one_recorded_again(tmp_path):
    def again(n_episodes: int):
        return record_unless_complete(
            LaneKeepingDriver(),
            DRIVER,
            tmp_path / "d",
            n_episodes=n_episodes,
            road_seed=40,
            road_length_m=ROAD_M,
            progress=False,
        )

    path = again(1)
    written = (path / "data" / "episodes" / "episode_00000.hdf5").stat().st_mtime_ns
    assert (
        again(1) == path and (path / "data" / "episodes" / "episode_00000.hdf5").stat().st_mtime_ns == written
    )
    assert len(load(again(2))) == 2  # too few episodes: recorded afresh with two
    (path / "data" / "episodes" / "episode_00001.hdf5").write_bytes(b"damaged")
    assert len(load(again(2))) == 2  # damaged: recorded again, not an error


def test_perturbations_are_applied_and_the_intended_command_is_kept(tmp_path):
    perturbation = Perturbation(
        steer_std_rad=0.01, force_std_n=500.0, hold_steps=10, active_fraction=0.5, seed=9
    )
    record(
        LaneKeepingDriver(),
        DRIVER,
        tmp_path / "p",
        n_episodes=2,
        road_seed=30,
        road_length_m=ROAD_M,
        perturbation=perturbation,
        progress=False,
    )
    env = gym.make(hcs_gym.ENV_ID)
    low, high = env.action_space.low, env.action_space.high
    for episode in load(tmp_path / "p"):
        stream = perturbation.stream(episode.index)
        offsets = np.array([stream.offset(k) for k in range(episode.n_steps)], dtype=np.float32)
        expected = np.clip(episode.intended_commands + offsets, low, high)
        assert np.array_equal(episode.commands, expected)
        # the intended command is the driver's own answer to the perturbed observation
        own, _ = LaneKeepingDriver().predict(episode.observations[:-1])
        assert np.array_equal(episode.intended_commands, own)
        windows = offsets[:: perturbation.hold_steps, 0]
        assert 0 < np.count_nonzero(windows) < len(windows)  # some windows perturbed, some not
        assert episode.metadata.perturbation == perturbation.spec(episode.index)


def test_perturbation_streams_are_seeded_and_held():
    perturbation = Perturbation(
        steer_std_rad=0.02, force_std_n=300.0, hold_steps=7, active_fraction=1.0, seed=1
    )
    a = np.array([perturbation.stream(4).offset(k) for k in range(70)])
    b = np.array([perturbation.stream(4).offset(k) for k in range(70)])
    assert np.array_equal(a, b) and not np.array_equal(
        a, [perturbation.stream(5).offset(k) for k in range(70)]
    )
    assert np.all(a.reshape(10, 7, 2) == a[::7][:, None, :])  # constant within each window
    with pytest.raises(ValueError, match="hold_steps"):
        Perturbation(hold_steps=0)


def test_existing_dataset_is_refused_and_append_adds(tmp_path):
    kwargs = dict(road_seed=40, road_length_m=ROAD_M, progress=False)
    record(LaneKeepingDriver(), DRIVER, tmp_path / "d", n_episodes=1, **kwargs)
    with pytest.raises(DatasetError, match="already exists"):
        record(LaneKeepingDriver(), DRIVER, tmp_path / "d", n_episodes=1, **kwargs)
    first = (tmp_path / "d/data/episodes/episode_00000.hdf5").read_bytes()
    record(LaneKeepingDriver(), DRIVER, tmp_path / "d", n_episodes=1, mode="append", **kwargs)
    assert (tmp_path / "d/data/episodes/episode_00000.hdf5").read_bytes() == first
    assert len(load(tmp_path / "d")) == 2


def _rewrite_episode_metadata(path, change) -> None:
    """Edit episode 0's metadata document and re-seal its checksum, so only the metadata is wrong."""
    episode_file = path / "data/episodes/episode_00000.hdf5"
    with h5py.File(episode_file, "a") as file:
        document = json.loads(file.attrs["hcs_gym_metadata"])
        change(document)
        file.attrs["hcs_gym_metadata"] = json.dumps(document)
    manifest_file = path / "data/metadata.json"
    manifest = json.loads(manifest_file.read_text())
    manifest["hcs_gym"]["episodes"][0]["sha256"] = hashlib.sha256(episode_file.read_bytes()).hexdigest()
    manifest_file.write_text(json.dumps(manifest))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(schema_version=SCHEMA_VERSION + 1), "newer than this hcs-gym"),
        (lambda d: d.pop("road_spec"), r"missing \['road_spec'\]"),
        (lambda d: d.update(driver_kind="robot"), "driver_kind 'robot'"),
    ],
)
def test_bad_episode_metadata_names_the_file(tmp_path, change, message):
    record(
        LaneKeepingDriver(),
        DRIVER,
        tmp_path / "d",
        n_episodes=1,
        road_seed=1,
        road_length_m=ROAD_M,
        progress=False,
    )
    _rewrite_episode_metadata(tmp_path / "d", change)
    with pytest.raises(DatasetError, match=f"episode_00000.hdf5.*{message}"):
        load(tmp_path / "d")


def test_commands_that_disagree_with_the_observations_are_rejected(tmp_path):
    record(
        LaneKeepingDriver(),
        DRIVER,
        tmp_path / "d",
        n_episodes=1,
        road_seed=2,
        road_length_m=ROAD_M,
        progress=False,
    )
    episode_file = tmp_path / "d/data/episodes/episode_00000.hdf5"
    with h5py.File(episode_file, "a") as file:
        file["actions"][5] = file["actions"][5] + np.float32(0.001)
    _rewrite_episode_metadata(tmp_path / "d", lambda d: None)
    with pytest.raises(DatasetError, match="commands disagree"):
        load(tmp_path / "d")


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_episodes"):
        record(LaneKeepingDriver(), DRIVER, "unused", n_episodes=0, road_seed=0)
    with pytest.raises(DatasetError, match="not a dataset"):
        load("no/such/recording")


def test_cli_record_and_replay(tmp_path, capsys):
    from agents.cli import main

    out = str(tmp_path / "nora-v0")
    args = ["record", "--driver", "nora", "--episodes", "2", "--road-length", "150", "--out", out, "--quiet"]
    assert main([*args, "--perturb", "0.01", "300", "--perturb-hold", "10"]) == 0
    assert "2 episode(s)" in capsys.readouterr().out
    assert main(args) == 2
    assert "already exists" in capsys.readouterr().err
    assert main([*args, "--append"]) == 0
    capsys.readouterr()
    episodes = load(out)
    assert [e.intended_commands is not None for e in episodes] == [True, True, False, False]
    assert main(["replay", out, "--episode", "0", "--episode", "3"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert [row[:2] for row in rows if row[0].isdigit()] == [["0", "nora"], ["3", "nora"]]
    assert rows[-1][:3] == ["replay", "is", "exact"]


def test_cli_rejects_unknown_presets_and_bad_names(tmp_path, capsys):
    from agents.cli import main

    assert main(["record", "--driver", "bob", "--out", str(tmp_path / "b")]) == 2
    assert "unknown driver 'bob'; named drivers: stan, oliver, nora, tom, tim, two_point" in (
        capsys.readouterr().err
    )
    assert main(["drive", "--driver", "no name", "--out", str(tmp_path / "c")]) == 2
    assert "driver name" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing")]) == 2
    assert "not a dataset" in capsys.readouterr().err
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
