"""Recordings are data, never code; damaged files are named; nothing saved is lost; one damaged
episode leaves the others usable (hcs_gym.recording.schema / manifest / storage / loader)."""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import inspect
import json
import os
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from agents.cli import main as cli_main
from agents.commands import check as check_command
from agents.scripted import LaneKeepingDriver
from hcs_gym.env import COMMAND_SLICE, HCSDrivingEnv
from hcs_gym.recording import (
    SCHEMA_VERSION,
    DatasetError,
    DatasetWriter,
    DriverInfo,
    EpisodeMetadata,
    Perturbation,
    check_dataset,
    check_env_spec,
    load,
    record,
    replay,
    replay_episode,
)
from hcs_gym.recording.manifest import MAX_EPISODE_STEPS
from hcs_gym.recording.schema import ENV_KWARG_TYPES
from hcs_gym.recording.storage import EpisodeArrays

DRIVER = DriverInfo("lane-keeper", "scripted", {})
EVIL = "evil_hcs_module"
"""A module that, if ever imported, leaves a marker file: proof that a recording ran code."""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """Three short perturbed episodes (every array the recorder writes, intended commands included)."""
    path = tmp_path_factory.mktemp("rec") / "lk-v0"
    record(
        LaneKeepingDriver(),
        DRIVER,
        path,
        n_episodes=3,
        road_seed=7,
        road_length_m=120.0,
        perturbation=Perturbation(0.005, 200.0, 10, 0.5, seed=1),
        progress=False,
    )
    return path


@pytest.fixture
def dataset(recorded, tmp_path) -> Path:
    """A private copy of the recorded dataset, to damage."""
    return Path(shutil.copytree(recorded, tmp_path / "lk-v0"))


@pytest.fixture
def evil(tmp_path, monkeypatch) -> Path:
    """The marker file that importing :data:`EVIL` would create."""
    marker = tmp_path / "imported"
    (tmp_path / f"{EVIL}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return marker


def _episode_file(path: Path, k: int) -> Path:
    return path / f"data/episodes/episode_{k:05d}.hdf5"


def _edit_manifest(path: Path, change) -> None:
    manifest_file = path / "data/metadata.json"
    document = json.loads(manifest_file.read_text())
    changed = change(document)
    document = changed if isinstance(changed, list) else document  # a test's list instead of the object
    manifest_file.write_text(json.dumps(document))


def _reseal(path: Path, k: int) -> None:
    """Record episode k's current bytes in the manifest, so only what was changed inside is wrong."""
    digest = hashlib.sha256(_episode_file(path, k).read_bytes()).hexdigest()
    _edit_manifest(path, lambda d: d["hcs_gym"]["episodes"][k].update(sha256=digest))


def _edit_h5(path: Path, k: int, change) -> None:
    with h5py.File(_episode_file(path, k), "a") as file:
        change(file)
    _reseal(path, k)


def _edit_metadata(path: Path, k: int, change) -> None:
    def edit(file: h5py.File) -> None:
        document = json.loads(file.attrs["hcs_gym_metadata"])
        changed = change(document)
        document = changed if isinstance(changed, list) else document
        file.attrs["hcs_gym_metadata"] = json.dumps(document)

    _edit_h5(path, k, edit)


def _replace_array(name: str, array: np.ndarray):
    def change(file: h5py.File) -> None:
        del file[name]
        file[name] = array

    return change


# -- 1. only hcs-gym's env, only arguments it takes ---------------------------------------------------
def test_a_foreign_env_id_is_refused_before_any_module_is_imported(dataset, evil):
    (episode,) = load(dataset, [0])
    forged = dataclasses.replace(
        episode, metadata=dataclasses.replace(episode.metadata, env_id=f"{EVIL}:Foo-v0")
    )
    with pytest.raises(
        ValueError, match=rf"episode_00000.hdf5: env_id '{EVIL}:Foo-v0' is not an env hcs-gym"
    ):
        replay_episode(forged)
    _edit_metadata(dataset, 0, lambda d: d.update(env_id=f"{EVIL}:Foo-v0"))
    with pytest.raises(DatasetError, match=rf"episode_00000.hdf5: env_id '{EVIL}:Foo-v0'"):
        load(dataset)
    with pytest.raises(DatasetError, match="env_id"):
        replay(dataset)
    assert not evil.exists()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda kw: kw.update(entry_point="os:system"), r"\['entry_point'\] are not arguments"),
        (lambda kw: kw.update(render_mode="human"), r"\['render_mode'\] are not arguments"),
        (lambda kw: kw.update(speed_mps="fast"), r"env_kwargs\['speed_mps'\] must be a number.*str"),
        (lambda kw: kw.update(action_repeat=1.5), r"env_kwargs\['action_repeat'\] must be an integer"),
        (lambda kw: kw.update(action_repeat=True), r"env_kwargs\['action_repeat'\] must be an integer"),
        (lambda kw: kw.update(time_limit_s=float("nan")), r"env_kwargs\['time_limit_s'\] must be a number"),
        (lambda kw: kw.update(time_limit_s=-1.0), r"time_limit_s must be finite and > 0"),
        (lambda kw: kw.update(vehicle=[1, 2]), r"env_kwargs\['vehicle'\] must be an object"),
        (lambda kw: kw["vehicle"].update(warp_drive=1), r"env_kwargs\['vehicle'\].*warp_drive"),
        (lambda kw: kw["random_road"].update(length_m=10.0), r"env_kwargs\['random_road'\].*length_m"),
        (lambda kw: kw.update(road="racetrack-v1"), r"env_kwargs\['road'\] must be an object or null"),
        (
            lambda kw: kw.update(road={"generator": "from_highway_env", "source": f"{EVIL}:Foo-v0"}),
            r"env_kwargs\['road'\] must be a road spec",
        ),
    ],
)
def test_env_kwargs_are_checked_against_the_envs_arguments(dataset, evil, change, message):
    _edit_metadata(dataset, 1, lambda d: change(d["env_kwargs"]))
    with pytest.raises(DatasetError, match=rf"lk-v0/data/episodes/episode_00001.hdf5: .*{message}"):
        load(dataset)
    assert not evil.exists()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(road_spec={"generator": "s_curve"}), r"road_spec must be a road spec"),
        (lambda d: d["road_spec"].update(segments=[[1.0]]), r"road_spec is not a valid road spec"),
        (lambda d: d["reset_options"].update(road="random"), r"reset_options\['road'\] is not accepted"),
        (lambda d: d.update(env_version=3), r"env_version 3"),
    ],
)
def test_roads_and_reset_options_are_checked_too(dataset, change, message):
    _edit_metadata(dataset, 0, change)
    with pytest.raises(DatasetError, match=rf"episode_00000.hdf5: {message}"):
        load(dataset)


def test_the_checked_arguments_are_exactly_the_envs():
    parameters = set(inspect.signature(HCSDrivingEnv.__init__).parameters) - {"self", "render_mode"}
    assert set(ENV_KWARG_TYPES) == parameters


def _imported_dataset(path: Path, n_steps: int = 30) -> Path:
    """A dataset as an importer of another simulator's logs writes it: no env, no poses."""
    rng = np.random.default_rng(0)
    observations = rng.uniform(-1, 1, (n_steps + 1, 35)).astype(np.float32)
    actions = observations[1:, COMMAND_SLICE].copy()
    arrays = EpisodeArrays(
        observations,
        actions,
        np.zeros(n_steps),
        np.zeros(n_steps, bool),
        np.zeros(n_steps, bool),
        {"speed_mps": rng.uniform(0, 30, n_steps + 1)},
    )
    metadata = EpisodeMetadata(
        driver="log-driver",
        driver_kind="human",
        driver_params={},
        noise_seed=None,
        road_spec=None,
        reset_options={},
        reset_seed=None,
        initial_state={},
        vehicle_params=None,
        dt_s=0.02,
        env_id=None,
        env_version=None,
        env_kwargs={},
        package_version="0.0.0",
        timestamp="2025-01-01T00:00:00+00:00",
        n_steps=n_steps,
        end_reason=None,
        perturbation=None,
        source="imported:csv",
    )
    env = HCSDrivingEnv()
    with DatasetWriter(
        path, observation_space=env.observation_space, action_space=env.action_space
    ) as writer:
        writer.append(arrays, metadata.to_json())
    return path


def test_an_imported_dataset_loads_without_invented_channels_and_is_not_replayed(tmp_path):
    path = _imported_dataset(tmp_path / "imported-v0")
    (episode,) = load(path)
    assert episode.metadata.imported and episode.metadata.env_id is None
    assert episode.poses is None and episode.intended_commands is None
    assert set(episode.infos) == {"speed_mps"} and episode.n_steps == 30
    with pytest.raises(
        ValueError, match=r"imported-v0.*was imported from a log .*: it has no env to replay on"
    ):
        replay(path)


def test_source_and_env_id_are_checked(dataset):
    meta = load(dataset, [0])[0].metadata
    assert meta.source == "hcs-gym" and meta.schema_version == SCHEMA_VERSION == 4
    with pytest.raises(ValueError, match="only an imported dataset has no env"):
        dataclasses.replace(meta, env_id=None)
    with pytest.raises(ValueError, match="source must be 'hcs-gym' or 'imported:<format>'"):
        dataclasses.replace(meta, source="elsewhere")


def test_version_1_documents_still_load_as_recorded_in_hcs_gym(dataset):
    def to_version_1(document: dict) -> None:
        del document["source"]
        document["schema_version"] = 1

    _edit_metadata(dataset, 0, to_version_1)
    meta = load(dataset, [0])[0].metadata
    assert (meta.schema_version, meta.source) == (1, "hcs-gym")
    _edit_metadata(dataset, 1, lambda d: d.pop("source"))  # version 2 needs it
    with pytest.raises(DatasetError, match=r"episode_00001.hdf5: .*missing \['source'\]"):
        load(dataset, [1])


def test_the_shipped_version_1_recordings_still_load():
    (episode,) = load(Path(__file__).parent.parent / "recordings" / "tim-test-v0", [0])
    assert episode.metadata.schema_version == 1 and episode.metadata.source == "hcs-gym"


# -- 2. manifest entries name files inside the dataset only ---------------------------------------------
@pytest.mark.parametrize("entry", ["../../../etc/hostname", "/etc/hostname", "episodes/../../x.hdf5", "", 5])
def test_manifest_entries_outside_the_dataset_are_refused(dataset, monkeypatch, entry):
    _edit_manifest(dataset, lambda d: d["hcs_gym"]["episodes"][1].update(file=entry))
    opened = []
    original = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: opened.append(self) or original(self))
    with pytest.raises(DatasetError, match=rf"lk-v0/data/metadata.json: manifest entry file {entry!r}"):
        load(dataset)
    assert opened == []


def test_a_manifest_entry_linking_out_of_the_dataset_is_refused(dataset, tmp_path):
    outside = tmp_path / "outside.hdf5"
    outside.write_bytes(_episode_file(dataset, 2).read_bytes())
    os.symlink(outside, dataset / "data/episodes/link.hdf5")
    _edit_manifest(dataset, lambda d: d["hcs_gym"]["episodes"][2].update(file="episodes/link.hdf5"))
    with pytest.raises(
        DatasetError, match=r"metadata.json: manifest entry file 'episodes/link.hdf5' leads out"
    ):
        load(dataset)


def test_an_index_that_links_other_files_than_the_manifest_is_refused(dataset):
    with h5py.File(dataset / "data/main_data.hdf5", "a") as index:
        del index["episode_1"]
        index["episode_1"] = h5py.ExternalLink("../../../etc/hostname", "/")
    with pytest.raises(DatasetError, match=r"main_data.hdf5: entry episode_1 does not link"):
        load(dataset)


# -- 3. an appending writer loses nothing --------------------------------------------------------------
def test_append_moves_unlisted_files_aside_never_overwriting(dataset):
    episodes_dir, unlisted = dataset / "data/episodes", dataset / "data/unlisted"
    stray = _episode_file(dataset, 0).read_bytes()
    (episodes_dir / "episode_00003.hdf5").write_bytes(stray)  # would collide with the next name
    (episodes_dir / "my notes.txt").write_text("mine")
    (episodes_dir / ".episode_00003.hdf5.tmp-4242").write_bytes(b"half")
    (dataset / "data/.metadata.json.tmp-4242").write_text("{")
    unlisted.mkdir()
    (unlisted / "episode_00003.hdf5").write_text("moved earlier")
    with pytest.warns(UserWarning) as caught:
        record(LaneKeepingDriver(), DRIVER, dataset, n_episodes=1, road_seed=50, road_length_m=120.0,
               mode="append", progress=False)  # fmt: skip
    messages = " ".join(str(w.message) for w in caught)
    assert "episode_00003.hdf5: not listed" in messages and "my notes.txt: not listed" in messages
    assert sorted(p.name for p in unlisted.iterdir()) == [
        "episode_00003.hdf5",
        "episode_00003.hdf5.1",
        "my notes.txt",
    ]
    assert (unlisted / "episode_00003.hdf5").read_text() == "moved earlier"
    assert (unlisted / "episode_00003.hdf5.1").read_bytes() == stray
    assert (unlisted / "my notes.txt").read_text() == "mine"
    assert not list(dataset.glob("data/**/*.tmp-*"))
    assert [e.index for e in load(dataset)] == [0, 1, 2, 3]


# -- 4. no NaN or inf is ever returned ------------------------------------------------------------------
def _nan_at(name: str, row: int, column: int = 0):
    def change(file: h5py.File) -> None:
        array = file[name][()]
        array[row, column] = np.nan
        del file[name]
        file[name] = array

    return change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_nan_at("observations", 7), r"observations holds a NaN or inf at step 7"),
        (_nan_at("infos/pose", 3, 2), r"poses holds a NaN or inf at step 3"),
        (_nan_at("infos/intended_action", 5, 1), r"intended_commands holds a NaN or inf at step 4"),
        (lambda f: f["rewards"].__setitem__(9, np.inf), r"rewards holds a NaN or inf at step 9"),
        (_nan_at("actions", 4), r"commands holds a NaN or inf at step 4"),
    ],
)
def test_non_finite_values_are_refused_naming_file_array_and_step(dataset, change, message):
    _edit_h5(dataset, 2, change)
    with pytest.raises(DatasetError, match=rf"episode_00002.hdf5: {message}"):
        load(dataset)


# -- 5. one damaged episode: the others stay usable -----------------------------------------------------
def _truncate(path: Path, k: int) -> None:
    _episode_file(path, k).write_bytes(_episode_file(path, k).read_bytes()[:900])


def test_skip_damaged_loads_the_intact_episodes_and_names_the_others(dataset):
    _truncate(dataset, 1)
    with pytest.raises(DatasetError, match=r"episode_00001.hdf5: episode 1 is damaged"):
        load(dataset)
    with pytest.warns(
        UserWarning, match=r"skipped 1 damaged episode.*\n.*episode_00001.hdf5: episode 1 is damaged"
    ):
        episodes = load(dataset, skip_damaged=True)
    assert [e.index for e in episodes] == [0, 2]
    with pytest.raises(DatasetError, match="no intact episode"):
        load(dataset, [1], skip_damaged=True)


def test_check_dataset_reports_every_episodes_state(dataset, tmp_path):
    for k in range(3):
        shutil.copy(_episode_file(dataset, k), tmp_path / f"{k}.hdf5")
    extra = [_episode_file(dataset, 0).read_bytes()] * 3  # episodes 3..5: copies of episode 0
    digest = hashlib.sha256(extra[0]).hexdigest()

    def add(document: dict) -> None:
        entries = document["hcs_gym"]["episodes"]
        for k in range(3, 6):
            entries.append({**entries[0], "file": f"episodes/episode_{k:05d}.hdf5", "sha256": digest})
        document["total_episodes"] = 6
        document["total_steps"] = sum(e["total_steps"] for e in entries)

    _edit_manifest(dataset, add)
    with h5py.File(dataset / "data/main_data.hdf5", "a") as index:
        for k in range(3, 6):
            index[f"episode_{k}"] = h5py.ExternalLink(f"episodes/episode_{k:05d}.hdf5", "/")
    for k in range(3, 6):
        _episode_file(dataset, k).write_bytes(extra[0])
    _episode_file(dataset, 1).unlink()  # missing
    _truncate(dataset, 2)  # checksum mismatch
    _episode_file(dataset, 3).write_bytes(b"not HDF5 at all")  # unreadable HDF5
    _reseal(dataset, 3)
    _edit_h5(dataset, 4, _replace_array("rewards", np.zeros((3, 2))))  # wrong shape
    _edit_h5(dataset, 5, _nan_at("observations", 2))  # NaN
    statuses = check_dataset(dataset)
    assert [s.intact for s in statuses] == [True, False, False, False, False, False]
    problems = [s.problem or "" for s in statuses]
    assert "file is missing" in problems[1] and "SHA-256" in problems[2]
    assert "not a valid episode file" in problems[3] and "rewards has shape (3, 2)" in problems[4]
    assert "observations holds a NaN or inf at step 2" in problems[5]
    assert all(f"episode_{k:05d}.hdf5" in problems[k] for k in range(1, 6))


def test_cli_check_prints_the_table_and_exits_1_when_damaged(dataset, capsys):
    import argparse

    parser = argparse.ArgumentParser()
    check_command.add_arguments(parser)
    assert check_command.run(parser.parse_args([str(dataset)])) == 0
    assert "3 of 3 episode(s) intact" in capsys.readouterr().out
    _truncate(dataset, 0)
    assert check_command.run(parser.parse_args([str(dataset)])) == 1
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert [row[:3] for row in rows[1:4]] == [["0", rows[1][1], "DAMAGED"], ["1", rows[2][1], "intact"],
                                               ["2", rows[3][1], "intact"]]  # fmt: skip
    assert cli_main(["check", str(dataset / "nothing")]) == 2  # reported once, by agents.cli
    assert "hcs-gym check: error:" in (err := capsys.readouterr().err) and "not a dataset" in err


# -- 6. malformed documents: DatasetError naming the file and the key --------------------------------------
@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: [d], r"dataset metadata is a JSON list, not an object"),
        (lambda d: d.update(hcs_gym=[1]), r"no 'hcs_gym' manifest object"),
        (lambda d: d["hcs_gym"].update(episodes={"a": 1}), r"manifest key 'episodes' is not a list"),
        (lambda d: d["hcs_gym"]["episodes"].__setitem__(0, ["file"]), r"manifest episode 0 is a list"),
        (lambda d: d["hcs_gym"]["episodes"][1].pop("sha256"), r"manifest episode 1 lacks \['sha256'\]"),
        (lambda d: d["hcs_gym"]["episodes"][1].update(sha256=7), r"manifest episode 1 sha256 7 is not"),
        (
            lambda d: d["hcs_gym"]["episodes"][1].update(total_steps="12"),
            r"manifest episode 1 total_steps '12' is",
        ),
    ],
)
def test_malformed_dataset_metadata_names_the_file_and_key(dataset, change, message):
    _edit_manifest(dataset, change)
    with pytest.raises(DatasetError, match=rf"lk-v0/data/metadata.json: {message}"):
        load(dataset)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: [d], r"episode metadata is a JSON list, not an object"),
        (lambda d: d.update(driver_params=[]), r"driver_params must be an object, got list"),
        (lambda d: d.update(n_steps="12"), r"n_steps must be an integer, got str"),
        (lambda d: d.update(dt_s=None), r"dt_s must be a number"),
        (lambda d: d.update(env_kwargs=[]), r"env_kwargs must be an object"),
        (lambda d: d.update(reset_seed=1.5), r"reset_seed must be an integer or null"),
        (lambda d: d.update(schema_version="2"), r"no valid schema_version"),
    ],
)
def test_malformed_episode_metadata_names_the_file_and_key(dataset, change, message):
    _edit_metadata(dataset, 0, change)
    with pytest.raises(DatasetError, match=rf"episode_00000.hdf5: .*{message}"):
        load(dataset)


def test_metadata_attribute_that_is_not_text_and_a_bad_env_spec_are_named(dataset):
    _edit_h5(dataset, 0, lambda f: f.attrs.__setitem__("hcs_gym_metadata", np.arange(3)))
    with pytest.raises(DatasetError, match=r"episode_00000.hdf5: attribute 'hcs_gym_metadata' is not a JSON"):
        load(dataset)
    _edit_manifest(dataset, lambda d: d.update(env_spec="[1, 2]"))
    with pytest.raises(DatasetError, match=r"metadata.json: env_spec is not a JSON object"):
        record(LaneKeepingDriver(), DRIVER, dataset, n_episodes=1, road_seed=0, mode="append", progress=False)


# -- 7. sizes are bounded before anything is allocated ----------------------------------------------------
def test_absurd_counts_in_the_manifest_are_refused(dataset):
    def claim(document: dict) -> None:
        document["hcs_gym"]["episodes"][0]["total_steps"] = 10**12
        document["total_steps"] = sum(e["total_steps"] for e in document["hcs_gym"]["episodes"])

    _edit_manifest(dataset, claim)
    with pytest.raises(
        DatasetError, match=rf"episode 0 total_steps 1000000000000 is not .*{MAX_EPISODE_STEPS}"
    ):
        load(dataset)
    _edit_manifest(dataset, lambda d: d["hcs_gym"]["episodes"][0].update(total_steps=5))
    _edit_manifest(dataset, lambda d: d.update(total_episodes=10**12))
    with pytest.raises(DatasetError, match=r"total_episodes/total_steps .*1000000000000.* disagree"):
        load(dataset)


def test_array_shapes_are_checked_against_the_manifest_before_reading(dataset, monkeypatch):
    def huge(file: h5py.File) -> None:  # declared, never written: a tiny file that reads as 140 MB
        del file["observations"]
        file.create_dataset("observations", shape=(10**6, 35), dtype=np.float32, chunks=(1000, 35))

    def wide(file: h5py.File) -> None:
        rows = len(file["actions"]) + 1
        file["infos"].create_dataset("wide", shape=(rows, 10**6), dtype=np.float32, chunks=(1, 1000))

    _edit_h5(dataset, 0, huge)
    _edit_h5(dataset, 1, wide)
    reads = []
    original = h5py.Dataset.__getitem__
    monkeypatch.setattr(
        h5py.Dataset, "__getitem__", lambda self, key: reads.append(self.name) or original(self, key)
    )
    with pytest.raises(
        DatasetError, match=r"episode_00000.hdf5: episode 0: observations has shape \(1000000, 35\)"
    ):
        load(dataset, [0])
    with pytest.raises(DatasetError, match=r"episode_00001.hdf5: episode 1: infos\['wide'\] has shape"):
        load(dataset, [1])
    assert reads == []


def test_episode_length_is_bounded_by_the_recorded_time_limit(dataset):
    _edit_metadata(dataset, 0, lambda d: d["env_kwargs"].update(time_limit_s=1.0))
    with pytest.raises(
        DatasetError, match=r"episode_00000.hdf5: \d+ steps, more than the env's time limit .*50 steps"
    ):
        load(dataset)
    _edit_metadata(dataset, 0, lambda d: d["env_kwargs"].update(time_limit_s=1.0, action_repeat=2))
    with pytest.raises(DatasetError, match=r"time limit allows \(25 steps\)"):
        load(dataset)


def test_check_env_spec_is_the_one_check(dataset):
    meta = load(dataset, [0])[0].metadata
    check_env_spec(meta, "fine")
    with pytest.raises(ValueError, match=r"^mine: env_kwargs\['speed_mps'\]"):
        check_env_spec(dataclasses.replace(meta, env_kwargs={**meta.env_kwargs, "speed_mps": [1]}), "mine")


def test_commands_skip_damaged_episodes_only_when_asked(dataset, capsys):
    """``--skip-damaged`` (replay, train, train-bc, similarity): the intact episodes, the damaged named."""
    _truncate(dataset, 1)
    assert cli_main(["replay", str(dataset)]) == 2
    assert "episode_00001.hdf5" in capsys.readouterr().err
    with pytest.warns(UserWarning, match=r"episode_00001.hdf5: episode 1 is damaged"):
        assert cli_main(["replay", "--skip-damaged", str(dataset)]) == 0
    rows = capsys.readouterr().out.splitlines()[1:]
    replayed = [line.split()[0] for line in rows if line[:7].strip().isdigit()]
    assert replayed == ["0", "2"]
    for command in ("train", "train-bc", "similarity"):
        help_text = cli_main_help(command)
        assert "--skip-damaged" in help_text, command


def cli_main_help(command: str) -> str:
    from agents.cli import build_parser

    parser = build_parser()
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return subparsers.choices[command].format_help()
