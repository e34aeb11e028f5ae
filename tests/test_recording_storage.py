"""Crash-safe Minari storage (hcs_gym.recording.storage): round trips, modes, damage detection."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hcs_gym.recording.storage import (
    EPISODE_METADATA_ATTR,
    DatasetError,
    DatasetWriter,
    EpisodeArrays,
    dataset_id_for,
    read_episode,
    read_manifest,
)

OBS_SPACE = gym.spaces.Box(-10.0, 10.0, (4,), np.float32)
ACT_SPACE = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def _episode(rng: np.random.Generator, n_steps: int) -> EpisodeArrays:
    return EpisodeArrays(
        observations=rng.standard_normal((n_steps + 1, 4)).astype(np.float32),
        actions=rng.uniform(-1, 1, (n_steps, 2)).astype(np.float32),
        rewards=rng.standard_normal(n_steps),
        terminations=np.arange(n_steps) == n_steps - 1,
        truncations=np.zeros(n_steps, bool),
        infos={"pose": rng.standard_normal((n_steps + 1, 3)), "flag": rng.random(n_steps + 1) < 0.5},
    )


def _writer(path: Path, mode: str = "create") -> DatasetWriter:
    return DatasetWriter(path, observation_space=OBS_SPACE, action_space=ACT_SPACE, mode=mode)


def _write(path: Path, episodes: list[EpisodeArrays], mode: str = "create") -> None:
    with _writer(path, mode) as writer:
        for k, episode in enumerate(episodes):
            writer.append(episode, json.dumps({"k": k}), seed=k)


def _assert_same(a: EpisodeArrays, b: EpisodeArrays) -> None:
    for name in ("observations", "actions", "rewards", "terminations", "truncations"):
        got, want = getattr(a, name), getattr(b, name)
        assert got.dtype == want.dtype and np.array_equal(got, want), name
    assert a.infos.keys() == b.infos.keys()
    for key in a.infos:
        assert a.infos[key].dtype == b.infos[key].dtype and np.array_equal(a.infos[key], b.infos[key])


@settings(max_examples=15, deadline=None)
@given(lengths=st.lists(st.integers(1, 60), min_size=1, max_size=4), seed=st.integers(0, 2**32 - 1))
def test_round_trip_identical_arrays_and_minari_reads_them(tmp_path_factory, lengths, seed):
    rng = np.random.default_rng(seed)
    path = tmp_path_factory.mktemp("ds") / "toy-v0"
    episodes = [_episode(rng, n) for n in lengths]
    _write(path, episodes)
    manifest = read_manifest(path)
    assert manifest.n_episodes == len(episodes)
    for k, episode in enumerate(episodes):
        stored, attrs = read_episode(manifest, k)
        _assert_same(stored, episode)
        assert json.loads(attrs[EPISODE_METADATA_ATTR]) == {"k": k} and attrs["seed"] == k
    dataset = minari.MinariDataset(path / "data")  # plain Minari, through the external links
    assert dataset.total_episodes == len(episodes) and dataset.total_steps == sum(lengths)
    assert dataset.spec.dataset_id == "toy-v0"
    for episode, theirs in zip(episodes, dataset.iterate_episodes(), strict=True):
        assert np.array_equal(theirs.observations, episode.observations)
        assert np.array_equal(theirs.actions, episode.actions)
        assert np.array_equal(theirs.infos["pose"], episode.infos["pose"])


def test_minari_load_dataset_finds_it_through_minari_datasets_path(tmp_path, monkeypatch):
    _write(tmp_path / "toy-v3", [_episode(np.random.default_rng(0), 5)])
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    assert minari.load_dataset("toy-v3").total_steps == 5


def test_dataset_id_follows_minari_naming():
    assert dataset_id_for(Path("recordings/stan-train-v0")) == "stan-train-v0"
    assert dataset_id_for(Path("recordings/alice")) == "alice-v0"
    assert dataset_id_for(Path("my data.v2")) == "my_data_v2-v0"


def test_existing_dataset_refused_unless_append_or_overwrite(tmp_path):
    rng = np.random.default_rng(1)
    path = tmp_path / "toy"
    first = [_episode(rng, 7), _episode(rng, 3)]
    _write(path, first)
    with pytest.raises(DatasetError, match=r"already exists.*--append.*--overwrite"):
        _writer(path)
    digests = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (path / "data/episodes").iterdir()}
    more = [_episode(rng, 4)]
    _write(path, more, mode="append")
    after = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (path / "data/episodes").iterdir()}
    assert {name: after[name] for name in digests} == digests  # append never rewrites earlier episodes
    manifest = read_manifest(path)
    assert manifest.n_episodes == 3
    _assert_same(read_episode(manifest, 2)[0], more[0])
    _write(path, [_episode(rng, 2)], mode="overwrite")
    assert read_manifest(path).episode_steps == (2,)


def test_overwrite_never_deletes_a_directory_that_is_not_a_dataset(tmp_path):
    precious = tmp_path / "thesis"
    precious.mkdir()
    (precious / "chapter1.tex").write_text("years of work")
    for mode in ("create", "append", "overwrite"):
        with pytest.raises(DatasetError, match="not a dataset"):
            _writer(precious, mode)
    assert (precious / "chapter1.tex").read_text() == "years of work"


def test_append_needs_the_same_spaces(tmp_path):
    _write(tmp_path / "toy", [_episode(np.random.default_rng(2), 3)])
    with pytest.raises(DatasetError, match="observation_space"):
        DatasetWriter(
            tmp_path / "toy",
            observation_space=gym.spaces.Box(-1, 1, (5,), np.float32),
            action_space=ACT_SPACE,
            mode="append",
        )


def test_one_writer_at_a_time(tmp_path):
    with _writer(tmp_path / "toy"), pytest.raises(DatasetError, match="another writer"):
        _writer(tmp_path / "toy", "append")


def test_leftovers_of_a_killed_writer_are_invisible_and_set_aside_on_append(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "toy"
    _write(path, [_episode(rng, 5)])
    data = path / "data"
    # what a kill leaves: a half-written temp file and an episode file renamed but never committed
    (data / "episodes" / ".episode_00001.hdf5.tmp-99999").write_bytes(b"\x89HDF\r\n half")
    uncommitted = (data / "episodes" / "episode_00000.hdf5").read_bytes()
    (data / "episodes" / "episode_00001.hdf5").write_bytes(uncommitted)
    assert read_manifest(path).n_episodes == 1
    assert minari.MinariDataset(data).total_episodes == 1
    episode = _episode(rng, 6)
    with pytest.warns(UserWarning, match=r"episode_00001.hdf5: not listed.*moved to .*unlisted"):
        _write(path, [episode], mode="append")
    # the temporary file is deleted; the complete but uncommitted episode is kept, out of the way
    assert [p.name for p in (data / "unlisted").iterdir()] == ["episode_00001.hdf5"]
    assert (data / "unlisted" / "episode_00001.hdf5").read_bytes() == uncommitted
    manifest = read_manifest(path)
    _assert_same(read_episode(manifest, 1)[0], episode)
    assert sorted(p.name for p in (data / "episodes").iterdir()) == [
        "episode_00000.hdf5",
        "episode_00001.hdf5",
    ]


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (
            lambda data: (data / "episodes/episode_00001.hdf5").write_bytes(
                (data / "episodes/episode_00001.hdf5").read_bytes()[:700]
            ),
            "episode_00001.hdf5.*damaged",
        ),
        (lambda data: (data / "episodes/episode_00001.hdf5").unlink(), "episode_00001.hdf5.*missing"),
        (
            lambda data: (data / "metadata.json").write_text('{"total_episodes": 2'),
            "metadata.json.*unreadable",
        ),
        (lambda data: (data / "metadata.json").unlink(), "not a dataset"),
        (lambda data: (data / "main_data.hdf5").unlink(), "main_data.hdf5"),
    ],
)
def test_damaged_files_name_the_file_and_leave_other_datasets_alone(tmp_path, damage, message):
    rng = np.random.default_rng(4)
    _write(tmp_path / "hurt", [_episode(rng, 8), _episode(rng, 9)])
    healthy = [_episode(rng, 4)]
    _write(tmp_path / "fine", healthy)
    damage(tmp_path / "hurt" / "data")
    with pytest.raises(DatasetError, match=message):
        manifest = read_manifest(tmp_path / "hurt")
        for k in range(manifest.n_episodes):
            read_episode(manifest, k)
    _assert_same(read_episode(read_manifest(tmp_path / "fine"), 0)[0], healthy[0])


def test_a_flipped_byte_is_detected(tmp_path):
    _write(tmp_path / "toy", [_episode(np.random.default_rng(5), 50)])
    episode_file = tmp_path / "toy/data/episodes/episode_00000.hdf5"
    content = bytearray(episode_file.read_bytes())
    content[len(content) // 2] ^= 0x01
    episode_file.write_bytes(bytes(content))
    with pytest.raises(DatasetError, match="SHA-256"):
        read_episode(read_manifest(tmp_path / "toy"), 0)


def test_missing_dataset_and_bad_episode_shapes(tmp_path):
    with pytest.raises(DatasetError, match=r"nowhere.*not a dataset"):
        read_manifest(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="T \\+ 1"):
        EpisodeArrays(
            np.zeros((3, 4), np.float32),
            np.zeros((3, 2), np.float32),
            np.zeros(3),
            np.zeros(3, bool),
            np.zeros(3, bool),
        )
