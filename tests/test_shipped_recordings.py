"""hcs_gym.recording.shipped: where the shipped recordings are found, and the error when they are not."""

from __future__ import annotations

from pathlib import Path

import pytest

from hcs_gym.recording import shipped
from hcs_gym.recording.shipped import ENV_VAR, shipped_dataset, shipped_recordings_dir


def fake_recordings(directory: Path) -> Path:
    """``directory`` holding one (empty) dataset in the recorder's layout."""
    data = directory / "stan-train-v0" / "data"
    data.mkdir(parents=True)
    (data / "metadata.json").write_text("{}")
    return directory


@pytest.fixture
def nowhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """No recordings anywhere: no environment variable, no checkout's, none in the working directory."""
    monkeypatch.delenv(ENV_VAR, raising=False)
    monkeypatch.setattr(shipped, "CHECKOUT_RECORDINGS", tmp_path / "checkout" / "recordings")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return tmp_path


def test_the_checkout_recordings_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(ENV_VAR, raising=False)
    directory = shipped_recordings_dir()
    assert directory == shipped.CHECKOUT_RECORDINGS
    assert (directory / "stan-train-v0").is_dir()
    assert shipped_dataset("stan", "test") == directory / "stan-test-v0"


def test_the_environment_variable_wins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    elsewhere = fake_recordings(tmp_path / "elsewhere")
    monkeypatch.setenv(ENV_VAR, str(elsewhere))
    assert shipped_recordings_dir() == elsewhere.resolve()
    assert shipped_dataset("tom", "perturbed") == elsewhere.resolve() / "tom-perturbed-v0"


def test_a_directory_without_datasets_is_passed_over(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    empty = tmp_path / "empty"
    (empty / "not-a-dataset").mkdir(parents=True)
    monkeypatch.setenv(ENV_VAR, str(empty))
    assert shipped_recordings_dir() == shipped.CHECKOUT_RECORDINGS


def test_the_working_directory_last(nowhere: Path) -> None:
    local = fake_recordings(Path.cwd() / "recordings")
    assert shipped_recordings_dir() == local.resolve()


def test_missing_everywhere_names_every_place(nowhere: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ENV_VAR, str(nowhere / "from-env"))
    with pytest.raises(FileNotFoundError) as error:
        shipped_recordings_dir()
    message = str(error.value)
    for place in (nowhere / "from-env", nowhere / "checkout" / "recordings", nowhere / "work" / "recordings"):
        assert str(place.resolve()) in message
    assert ENV_VAR in message and "checkout" in message


def test_missing_without_the_variable(nowhere: Path) -> None:
    with pytest.raises(FileNotFoundError, match=ENV_VAR):
        shipped_dataset("stan", "train")


def test_unknown_split() -> None:
    with pytest.raises(ValueError, match="split"):
        shipped_dataset("stan", "validation")
