"""hcs_gym.files: model files as one npz with a versioned JSON header and named arrays, no pickle."""

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hcs_gym.files import (
    ModelFileError,
    read_model_file,
    under_prefix,
    with_prefix,
    write_model_file,
)

NAME, VERSION = "hcs-gym/test-model", 3


class ToyFileError(ModelFileError):
    """The caller's own error class."""


def _arrays() -> dict[str, np.ndarray]:
    return {
        "weights": np.arange(6, dtype=np.float64).reshape(2, 3),
        "sizes": np.array([1, 2], dtype=np.int64),
        "flags": np.array([True, False]),
        "names": np.array(["sine", "gaussian"]),
    }


def _read(path: Path, **kwargs: object) -> tuple[dict, dict]:
    return read_model_file(path, NAME, VERSION, ToyFileError, "toy model", **kwargs)


def _write_raw(path: Path, header: object, **arrays: np.ndarray) -> Path:
    np.savez(path, header=np.array(json.dumps(header)), **arrays)
    return path


def test_round_trip_keeps_header_and_arrays(tmp_path: Path) -> None:
    path = write_model_file(tmp_path / "m.npz", NAME, VERSION, {"n_units": 2, "history": [0.5]}, _arrays())
    assert path == tmp_path / "m.npz"
    header, arrays = _read(path, required=("weights", "sizes"))
    assert header == {"n_units": 2, "history": [0.5], "format": NAME, "format_version": VERSION}
    assert sorted(arrays) == sorted(_arrays())
    for name, array in _arrays().items():
        assert np.array_equal(arrays[name], array) and arrays[name].dtype == array.dtype
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_prefixes_nest_one_model_inside_another() -> None:
    nested = with_prefix("cascade", _arrays())
    assert sorted(nested) == sorted(f"cascade/{name}" for name in _arrays())
    assert sorted(under_prefix("cascade", {**nested, "other": np.zeros(1)})) == sorted(_arrays())


def test_a_failed_write_keeps_the_existing_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_model_file(tmp_path / "m.npz", NAME, VERSION, {}, _arrays())
    before = path.read_bytes()

    def fail_midway(handle: Any, **arrays: Any) -> None:
        handle.write(b"PK half an archive")
        raise OSError("disk full")

    with monkeypatch.context() as patch:
        patch.setattr(np, "savez_compressed", fail_midway)
        with pytest.raises(OSError, match="disk full"):
            write_model_file(path, NAME, VERSION, {}, _arrays())
    with pytest.raises(ValueError, match=r"m\.npz: bad is not an array of numbers or text"):
        write_model_file(path, NAME, VERSION, {}, {**_arrays(), "bad": np.array([object()], dtype=object)})
    with pytest.raises(TypeError):  # the header is not JSON
        write_model_file(path, NAME, VERSION, {"x": object()}, _arrays())
    with pytest.raises(ValueError, match="may not be called 'header'"):
        write_model_file(path, NAME, VERSION, {}, {"header": np.zeros(1)})
    assert path.read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    with pytest.raises(ToyFileError, match="cannot write there"):
        write_model_file(tmp_path / "absent" / "m.npz", NAME, VERSION, {}, _arrays(), ToyFileError)


def test_missing_damaged_and_pickled_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ToyFileError, match=r"absent\.npz: no such toy model file"):
        _read(tmp_path / "absent.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip file")
    with pytest.raises(ToyFileError, match=r"garbage\.npz: not a readable toy model file") as refused:
        _read(tmp_path / "garbage.npz")
    # a text file is named for what it is, never "pickled data" with advice to load it unsafely
    assert "not an npz archive: it starts with b'not a '" in str(refused.value)
    assert "pickle" not in str(refused.value)
    np.save(tmp_path / "one.npy", np.zeros(3))
    with pytest.raises(ToyFileError, match=r"one\.npy: not a readable toy model file \(one array"):
        _read(tmp_path / "one.npy")
    header = {"format": NAME, "format_version": VERSION}
    pickled = _write_raw(tmp_path / "pickled.npz", header, payload=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ToyFileError, match=r"pickled\.npz: not a readable toy model file.*allow_pickle"):
        _read(pickled)
    np.savez(tmp_path / "bad-json.npz", header=np.array("{not json"))
    with pytest.raises(ToyFileError, match=r"bad-json\.npz: not a readable toy model file"):
        _read(tmp_path / "bad-json.npz")
    np.savez(tmp_path / "headless.npz", weights=np.zeros(2))
    with pytest.raises(ToyFileError, match=r"headless\.npz: not a toy model file \(missing its 'header'"):
        _read(tmp_path / "headless.npz")
    assert issubclass(ToyFileError, ValueError)


def test_foreign_formats_versions_and_incomplete_files_are_refused(tmp_path: Path) -> None:
    foreign = _write_raw(tmp_path / "foreign.npz", {"format": "hcs-gym/other", "format_version": VERSION})
    with pytest.raises(ToyFileError, match=r"foreign\.npz: not a toy model file \(format 'hcs-gym/other'"):
        _read(foreign)
    newer = _write_raw(tmp_path / "newer.npz", {"format": NAME, "format_version": 99})
    with pytest.raises(
        ToyFileError, match=rf"newer\.npz: toy model format version 99.*reads format version {VERSION}"
    ):
        _read(newer)
    listed = _write_raw(tmp_path / "listed.npz", [NAME, VERSION])
    with pytest.raises(ToyFileError, match=r"listed\.npz: not a toy model file \(its header is a JSON list"):
        _read(listed)
    path = write_model_file(tmp_path / "m.npz", NAME, VERSION, {}, {"weights": np.zeros(2)})
    with pytest.raises(ToyFileError, match=r"m\.npz: damaged toy model file, missing \['sizes'\]"):
        _read(path, required=("weights", "sizes"))
