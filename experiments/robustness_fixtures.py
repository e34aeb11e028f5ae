"""The files ``robustness.py`` feeds its cases, built once, and the ways it damages them.

:func:`build_fixtures` records a tiny dataset (preset ``stan`` on two 300 m roads, and one episode
with ``action_repeat=2``: another sample rate), fits a tiny HCS model (one hidden unit), a tiny BC
model, a cascade network and a similarity measure on it, and trains a PPO policy for 64 samples.
Every damaging helper works on a copy it is handed, never on the fixtures themselves: a dataset's
episode is rewritten with its SHA-256 fixed in the manifest (so the loader's later checks are
reached), a model file is rewritten with an edited header or arrays but without
:mod:`hcs_gym.files`' checks, an SB3 zip gets a pickle payload that creates a marker file.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import pickle
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

EPISODE_0 = Path("data/episodes/episode_00000.hdf5")
"""The first episode's file inside a dataset directory (:mod:`hcs_gym.recording.storage`)."""
METADATA = Path("data/metadata.json")
ROAD_LENGTH_M = 300.0


@dataclass(frozen=True)
class Fixtures:
    """Paths of the files built once (:func:`build_fixtures`) and the scratch directory of the cases."""

    root: Path
    dataset: Path
    dataset_ar2: Path
    empty_dataset: Path
    hcs: Path
    bc: Path
    cascade: Path
    measure: Path
    ppo: Path
    a_file: Path

    def scratch(self, name: str) -> Path:
        """A fresh, empty directory for one case."""
        path = self.root / "cases" / name
        shutil.rmtree(path, ignore_errors=True)
        path.mkdir(parents=True)
        return path


def build_fixtures(root: Path) -> Fixtures:
    """Record, fit and train the fixtures under ``root`` (emptied first); about 40 s."""
    from agents.cascade import CascadeRegressor
    from agents.imitation.bc import BCAgent
    from agents.imitation.hcs import HCSAgent
    from agents.rl import train_rl
    from agents.scripted import preset
    from hcs_gym.recording import DatasetWriter, DriverInfo, load, record
    from hcs_gym.representation import InputRepresentation
    from hcs_gym.similarity import StochasticSimilarity

    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    driver = preset("stan", seed=0)
    info = DriverInfo.of(driver, "stan", "scripted")
    options = {"road_seed": 0, "road_length_m": ROAD_LENGTH_M, "progress": False}
    dataset = record(driver, info, root / "stan-v0", n_episodes=2, **options)
    dataset_ar2 = record(
        driver, info, root / "stan-ar2-v0", n_episodes=1, env_kwargs={"action_repeat": 2}, **options
    )
    import gymnasium as gym

    import hcs_gym

    env = gym.make(hcs_gym.ENV_ID)
    DatasetWriter(
        root / "empty-v0", observation_space=env.observation_space, action_space=env.action_space
    ).close()
    env.close()
    episodes = load(dataset)
    representation = InputRepresentation(1, 1, 3, 1, 0)
    hcs = HCSAgent(representation, max_hidden_units=1, n_candidates=2, patience=None).fit(episodes)
    hcs.save(root / "hcs.npz")
    BCAgent(representation, hidden_layers=[2], max_epochs=2).fit(episodes).save(root / "bc.npz")
    cascade: CascadeRegressor = hcs.regressor_
    cascade.save(root / "cascade.npz")
    StochasticSimilarity(codebook_size=4, n_states=2, n_restarts=1, max_iter=5, random_state=0).fit(
        episodes
    ).save(root / "measure.npz")
    hyper = {"n_steps": 32, "batch_size": 32, "net_arch": (4,)}
    train_rl(
        "ppo",
        64,
        0,
        root / "ppo",
        n_envs=1,
        eval_roads=0,
        progress=False,
        hyperparameters=hyper,
        save_sb3_zip=True,
    )
    a_file = root / "a-file.txt"
    a_file.write_text("a user's file, not a directory\n")
    return Fixtures(
        root,
        dataset,
        dataset_ar2,
        root / "empty-v0",
        root / "hcs.npz",
        root / "bc.npz",
        root / "cascade.npz",
        root / "measure.npz",
        root / "ppo",
        a_file,
    )


# -- generic damage ----------------------------------------------------------------------------------


def copied(source: Path, target: Path) -> Path:
    """``source`` (a file or directory) copied to ``target``; returns ``target``."""
    if source.is_dir():
        shutil.copytree(source, target)
    else:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, target)
    return target


def truncate(path: Path, keep: float = 0.5) -> Path:
    """Keep the first ``keep`` of the file's bytes."""
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    return path


def garbage(path: Path, n_bytes: int = 4096) -> Path:
    """Replace the file's content by seeded random bytes."""
    path.write_bytes(np.random.default_rng(0).bytes(n_bytes))
    return path


# -- datasets ----------------------------------------------------------------------------------------


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def edit_json(path: Path, edit: Callable[[Any], Any]) -> Path:
    """Rewrite a JSON file with ``edit(document)``'s result."""
    path.write_text(json.dumps(edit(json.loads(path.read_text()))))
    return path


def edit_manifest_entry(dataset: Path, index: int, **fields: Any) -> Path:
    """Set fields of the manifest entry of episode ``index`` in ``dataset``'s metadata.json."""

    def edit(document: dict[str, Any]) -> dict[str, Any]:
        document["hcs_gym"]["episodes"][index].update(fields)
        return document

    return edit_json(dataset / METADATA, edit)


def _fix_sha(dataset: Path, index: int, episode_file: Path) -> None:
    edit_manifest_entry(dataset, index, sha256=sha256(episode_file))


def rewrite_episode(
    dataset: Path,
    index: int = 0,
    metadata: Callable[[dict[str, Any]], Any] | None = None,
    arrays: Callable[[h5py.File], None] | None = None,
    raw: bytes | None = None,
) -> Path:
    """Edit episode ``index``'s file in place - its metadata document (``metadata(doc)`` returns the
    new document, any JSON value), its arrays (``arrays(h5file)`` edits the open file) or its whole
    content (``raw``) - and fix its SHA-256 in the manifest so that the loader reads on."""
    episode_file = dataset / "data" / "episodes" / f"episode_{index:05d}.hdf5"
    if raw is not None:
        episode_file.write_bytes(raw)
    else:
        with h5py.File(episode_file, "r+") as file:
            if metadata is not None:
                document = json.loads(file.attrs["hcs_gym_metadata"])
                file.attrs["hcs_gym_metadata"] = json.dumps(metadata(document))
            if arrays is not None:
                arrays(file)
    _fix_sha(dataset, index, episode_file)
    return dataset


def set_key(key: str, value: Any) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """An edit of a JSON object setting ``key`` to ``value``."""

    def edit(document: dict[str, Any]) -> dict[str, Any]:
        document[key] = value
        return document

    return edit


def set_value(name: str, row: int, value: float) -> Callable[[h5py.File], None]:
    """An edit of an episode file putting ``value`` into row ``row`` of array ``name``."""

    def edit(file: h5py.File) -> None:
        data = file[name][()]
        data[row] = value
        del file[name]
        file.create_dataset(name, data=data)

    return edit


def claim_rows(name: str, rows: int) -> Callable[[h5py.File], None]:
    """An edit replacing array ``name`` by a chunked, unwritten one claiming ``rows`` rows (a few
    bytes on disk, gigabytes if read)."""

    def edit(file: h5py.File) -> None:
        shape = (rows, *file[name].shape[1:])
        del file[name]
        file.create_dataset(name, shape=shape, dtype="f8", chunks=(1024, *shape[1:]), compression="gzip")

    return edit


# -- model files -------------------------------------------------------------------------------------


def rewrite_model(
    path: Path,
    header: Callable[[Any], Any] | None = None,
    arrays: Callable[[dict[str, np.ndarray]], dict[str, Any]] | None = None,
    drop_header: bool = False,
) -> Path:
    """Rewrite an :mod:`hcs_gym.files` model file with an edited header (any JSON value) and/or
    arrays, with numpy's own writer (object arrays allowed: what an attacker could write)."""
    with np.load(path, allow_pickle=False) as data:
        document = json.loads(str(data["header"]))
        stored = {name: np.array(data[name]) for name in data.files if name != "header"}
    document = header(document) if header is not None else document
    stored = arrays(stored) if arrays is not None else stored
    entries = dict(stored) if drop_header else {"header": np.array(json.dumps(document)), **stored}
    with open(path, "wb") as handle:
        np.savez(handle, **entries)
    return path


def header_path(*keys: str, value: Any) -> Callable[[Any], Any]:
    """An edit of a header setting the nested key ``keys`` to ``value``."""

    def edit(document: Any) -> Any:
        target = document
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
        return document

    return edit


def array_edit(name: str, make: Callable[[np.ndarray], Any]) -> Callable[[dict[str, np.ndarray]], dict]:
    """An edit of a model file's arrays replacing ``name`` by ``make(old)``."""

    def edit(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
        return {**arrays, name: make(arrays[name])}

    return edit


def with_nan(array: np.ndarray) -> np.ndarray:
    """A copy of ``array`` with its first value NaN, in its own float dtype (float64 for integers)."""
    copy = np.array(array, dtype=array.dtype if array.dtype.kind == "f" else np.float64)
    copy.flat[0] = np.nan
    return copy


# -- pickle payloads ---------------------------------------------------------------------------------


class _Payload:
    """Unpickling it runs code: it creates the marker file (a harmless stand-in for any code)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (exec, (f"open({str(self.marker)!r}, 'w').write('payload ran')",))


def payload_bytes(marker: Path) -> bytes:
    """A pickle whose loading creates ``marker``."""
    return pickle.dumps(_Payload(marker))


def _rewrite_zip(path: Path, member: str, content: Callable[[bytes], bytes]) -> None:
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members[member] = content(members[member])
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


def sb3_zip_directory(policy_dir: Path) -> Path:
    """Turn a copy of the fixture's policy directory into the SB3-zip layout of earlier hcs-gym versions
    (``policy.json`` + ``model.zip``, from the ``sb3_model.zip`` that ``save_sb3_zip`` wrote)."""
    (policy_dir / "sb3_model.zip").rename(policy_dir / "model.zip")
    (policy_dir / "policy.npz").unlink()
    record = {"format": "hcs-gym-rl-policy", "format_version": 1, "algo": "ppo", "action_repeat": 1}
    (policy_dir / "policy.json").write_text(json.dumps({**record, "model_file": "model.zip"}))
    return policy_dir


def first_weight_edit(make: Callable[[np.ndarray], Any]) -> Callable[[dict[str, np.ndarray]], dict]:
    """An edit of an RL policy file's arrays replacing its first network weight by ``make(old)``."""

    def edit(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
        name = next(n for n in sorted(arrays) if n.startswith("network/") and arrays[n].ndim == 2)
        return {**arrays, name: make(arrays[name])}

    return edit


def sb3_data_payload(policy_dir: Path, marker: Path, key: str = "policy_class") -> Path:
    """Put a pickle payload into the serialized field ``key`` of the SB3 zip's ``data`` JSON."""

    def content(data: bytes) -> bytes:
        document = json.loads(data)
        document[key] = {
            ":type:": "<class 'type'>",
            ":serialized:": base64.b64encode(payload_bytes(marker)).decode(),
        }
        return json.dumps(document).encode()

    _rewrite_zip(policy_dir / "model.zip", "data", content)
    return policy_dir


def sb3_weights_payload(policy_dir: Path, marker: Path) -> Path:
    """Replace the SB3 zip's ``policy.pth`` by a torch file whose unpickling creates ``marker``."""
    import torch

    buffer = io.BytesIO()
    torch.save({"payload": _Payload(marker)}, buffer)
    _rewrite_zip(policy_dir / "model.zip", "policy.pth", lambda _: buffer.getvalue())
    return policy_dir
