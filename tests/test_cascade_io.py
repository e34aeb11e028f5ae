"""Saving and loading CascadeRegressor models: npz + JSON header, format version, no pickle."""

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from agents.cascade import FORMAT_VERSION, CascadeRegressor, ModelFileError, NDEKFTrainer, NotFittedError


@pytest.fixture(scope="module")
def fitted() -> tuple[CascadeRegressor, np.ndarray]:
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (250, 3))
    y = np.c_[np.tanh(2 * x[:, 0] - x[:, 2]), x[:, 1] ** 2]
    trainer = NDEKFTrainer(candidate_epochs=5)
    return CascadeRegressor(max_hidden_units=3, trainer=trainer, random_state=1).fit(x, y), x


def test_round_trip_predicts_identically(fitted, tmp_path: Path) -> None:
    model, x = fitted
    path = tmp_path / "model.npz"
    model.save(path)
    loaded = CascadeRegressor.load(path)
    assert np.array_equal(loaded.predict(x), model.predict(x))
    assert loaded.get_params()["trainer"] == model.get_params()["trainer"]
    assert loaded.history_ == model.history_
    assert (loaded.n_epochs_, loaded.n_hidden_units_, loaded.n_weights_) == (
        model.n_epochs_,
        model.n_hidden_units_,
        model.n_weights_,
    )
    assert loaded.network_.hidden_activations == model.network_.hidden_activations
    with np.load(path, allow_pickle=False) as data:  # plain arrays only
        assert json.loads(str(data["header"]))["format_version"] == FORMAT_VERSION


def test_vector_target_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (100, 1))
    model = CascadeRegressor(max_hidden_units=1, random_state=0).fit(x, x[:, 0] ** 2)
    model.save(tmp_path / "m.npz")
    assert CascadeRegressor.load(tmp_path / "m.npz").predict(x).shape == (100,)


def rewrite_header(source: Path, target: Path, **changes: object) -> None:
    with np.load(source, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    header = json.loads(str(arrays["header"]))
    header.update(changes)
    arrays["header"] = np.array(json.dumps(header))
    np.savez(target, **arrays)


def test_other_format_version_names_both_versions_and_the_file(fitted, tmp_path: Path) -> None:
    model, _ = fitted
    model.save(tmp_path / "model.npz")
    rewrite_header(tmp_path / "model.npz", tmp_path / "future.npz", format_version=99)
    with pytest.raises(ModelFileError, match=rf"future\.npz.*version 99.*format version {FORMAT_VERSION}"):
        CascadeRegressor.load(tmp_path / "future.npz")


def test_damaged_or_foreign_files_are_named(fitted, tmp_path: Path) -> None:
    model, _ = fitted
    with pytest.raises(ModelFileError, match=r"missing\.npz: no such cascade model file"):
        CascadeRegressor.load(tmp_path / "missing.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip file")
    with pytest.raises(ModelFileError, match=r"garbage\.npz: not a readable"):
        CascadeRegressor.load(tmp_path / "garbage.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(ModelFileError, match=r"other\.npz: not a cascade model"):
        CascadeRegressor.load(tmp_path / "other.npz")
    model.save(tmp_path / "model.npz")
    with zipfile.ZipFile(tmp_path / "model.npz") as source, zipfile.ZipFile(tmp_path / "cut.npz", "w") as cut:
        for item in source.infolist():
            if item.filename != "output_weights.npy":
                cut.writestr(item, source.read(item.filename))
    with pytest.raises(ModelFileError, match=r"cut\.npz: damaged.*output_weights"):
        CascadeRegressor.load(tmp_path / "cut.npz")
    rewrite_header(tmp_path / "model.npz", tmp_path / "bad_activation.npz", hidden_activations=["relu"] * 3)
    with pytest.raises(ModelFileError, match=r"bad_activation\.npz: damaged"):
        CascadeRegressor.load(tmp_path / "bad_activation.npz")


def test_saving_needs_a_fitted_model_and_keeps_old_files_on_failure(fitted, tmp_path: Path) -> None:
    with pytest.raises(NotFittedError):
        CascadeRegressor().save(tmp_path / "x.npz")
    model, _ = fitted
    path = tmp_path / "keep.npz"
    model.save(path)
    before = path.read_bytes()
    broken = CascadeRegressor.load(path)
    broken.network_.output_weights = None  # saving this fails midway
    with pytest.raises((TypeError, ValueError, AttributeError)):
        broken.save(path)
    assert path.read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
