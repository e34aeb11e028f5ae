"""Every hcs-gym command checks that its outputs can be written before it starts work."""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest

from agents.cli import main
from agents.commands import _outputs
from hcs_gym.recording import load
from hcs_gym.recording.storage import read_manifest

ROAD = ["--road-length", "150"]

# command -> (argv before the output path, the output option, "file" or "dir", the work it must not start)
LOAD_DEMONSTRATIONS = "agents.imitation.demonstrations.load_episodes"
COMMANDS: dict[str, tuple[list[str], str, str, tuple[str, ...]]] = {
    "train": (["train", "--recordings", "r"], "--out", "file", (LOAD_DEMONSTRATIONS,)),
    "train-bc": (["train-bc", "--recordings", "r"], "--out", "file", (LOAD_DEMONSTRATIONS,)),
    "train-rl": (["train-rl", "--algo", "ppo", "--timesteps", "8"], "--out", "dir", ("agents.rl.train_rl",)),
    "compare": (["compare", "--budget", "tiny"], "--out", "dir", ("agents.compare.compare",)),
    "record": (["record", "--driver", "stan", *ROAD], "--out", "dir", ("hcs_gym.recording.record",)),
    "rollout": (
        ["rollout", "model.npz", *ROAD],
        "--record",
        "dir",
        ("agents.imitation.hcs.HCSAgent.load", "hcs_gym.recording.record"),
    ),
    "optimize": (["optimize", "model.npz"], "--out", "file", ("agents.imitation.hcs.HCSAgent.load",)),
    "similarity": (
        ["similarity", "--recordings", "r"],
        "--out",
        "dir",
        ("hcs_gym.similarity_study.load_driver_runs",),
    ),
    "demo": (
        ["demo"],
        "--out",
        "dir",
        ("hcs_gym.similarity_study.load_driver_runs", "agents.commands.demo.train_models"),
    ),
    "drive": (
        ["drive", "--driver", "bob", *ROAD],
        "--out",
        "dir",
        ("hcs_gym.recording.session.drive_session",),
    ),
}


class WorkStartedError(Exception):
    """Raised by a command's work function: the command got past its output checks."""


@pytest.fixture
def forbid_work(monkeypatch: pytest.MonkeyPatch) -> Callable[[str], None]:
    """Make the work of a command raise WorkStartedError (neither ValueError nor OSError: not reported)."""

    def forbid(command: str) -> None:
        for target in COMMANDS[command][3]:

            def work(*args: object, target: str = target, **kwargs: object) -> None:
                raise WorkStartedError(target)

            monkeypatch.setattr(target, work)

    return forbid


def run_command(command: str, out: Path) -> int:
    argv, option, _, _ = COMMANDS[command]
    return main([*argv, option, str(out)])


def assert_refused(command: str, out: Path, problem: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Exit 2 with one line ``hcs-gym CMD: error: OPTION PATH: ...problem...``."""
    assert run_command(command, out) == 2
    lines = capsys.readouterr().err.splitlines()
    option = COMMANDS[command][1]
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"hcs-gym {command}: error: {option} {out}: "), lines
    assert problem in lines[0], lines


@pytest.mark.parametrize("command", COMMANDS)
def test_a_writable_output_lets_the_work_start(
    command: str, tmp_path: Path, forbid_work: Callable[[str], None]
) -> None:
    forbid_work(command)
    out = tmp_path / "new" / ("out.npz" if COMMANDS[command][2] == "file" else "out")
    with pytest.raises(WorkStartedError):
        run_command(command, out)
    assert list(tmp_path.iterdir()) == [], "the checks leave nothing behind"


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_under_a_regular_file_is_refused_before_any_work(
    command: str, tmp_path: Path, forbid_work: Callable[[str], None], capsys: pytest.CaptureFixture[str]
) -> None:
    forbid_work(command)
    (tmp_path / "file.txt").write_text("not a directory")
    assert_refused(
        command, tmp_path / "file.txt" / "out", f"{tmp_path / 'file.txt'} is not a directory", capsys
    )


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_of_the_wrong_kind_is_refused_before_any_work(
    command: str, tmp_path: Path, forbid_work: Callable[[str], None], capsys: pytest.CaptureFixture[str]
) -> None:
    forbid_work(command)
    out = tmp_path / "out"
    if COMMANDS[command][2] == "file":
        out.mkdir()
        assert_refused(command, out, "is a directory, expected a file", capsys)
    else:
        out.write_text("a file")
        assert_refused(command, out, "is a file, expected a directory", capsys)
        assert out.read_text() == "a file"


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_without_write_permission_is_refused_before_any_work(
    command: str,
    tmp_path: Path,
    forbid_work: Callable[[str], None],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    forbid_work(command)
    locked = tmp_path / "locked"
    locked.mkdir()
    access = os.access
    monkeypatch.setattr(
        os, "access", lambda path, mode, **kw: Path(path) != locked and access(path, mode, **kw)
    )
    assert_refused(command, locked / "runs" / "out", f"{locked} is not writable", capsys)


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_on_a_read_only_mount_is_refused_before_any_work(
    command: str,
    tmp_path: Path,
    forbid_work: Callable[[str], None],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """os.access may say yes where a write fails (a read-only mount): a temporary file is the proof."""
    forbid_work(command)
    real = tempfile.NamedTemporaryFile

    def read_only(*args: object, dir: str | Path | None = None, **kwargs: object) -> object:
        if dir is not None and Path(dir) == tmp_path:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS))
        return real(*args, dir=dir, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr(tempfile, "NamedTemporaryFile", read_only)
    assert_refused(command, tmp_path / "out", f"{tmp_path} is not writable (Read-only file system)", capsys)


def test_a_non_empty_directory_that_is_not_a_dataset_is_refused_before_any_work(
    tmp_path: Path, forbid_work: Callable[[str], None], capsys: pytest.CaptureFixture[str]
) -> None:
    forbid_work("record")
    (tmp_path / "notes.txt").write_text("mine")
    for mode in ([], ["--append"], ["--overwrite"]):
        assert main([*COMMANDS["record"][0], "--out", str(tmp_path), *mode]) == 2
        assert "exists and is not a dataset" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_check_writable_file_accepts_a_new_file_in_a_directory_still_to_be_made(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b" / "model.npz"
    assert _outputs.check_writable_file(out, "--out") == out
    assert _outputs.check_writable_file(tmp_path / "existing.npz", "--out")
    assert list(tmp_path.iterdir()) == []


def record_args(out: Path, *extra: str) -> list[str]:
    return ["record", "--driver", "stan", *ROAD, "--out", str(out), "--quiet", *extra]


@pytest.mark.parametrize(
    ("bad", "named"),
    [
        (["--road-length", "10"], "--road-length"),
        (["--road-seed", "-1"], "--road-seed"),
        (["--episodes", "0"], "--episodes"),
    ],
)
def test_record_with_an_invalid_option_creates_no_dataset_and_a_rerun_succeeds(
    bad: list[str], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "stan-v0"
    assert main(record_args(out, *bad)) == 2
    assert named in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [], "no dataset (nor a staging directory) is left"
    assert main(record_args(out)) == 0
    assert read_manifest(out).n_episodes == 1


def test_record_with_an_invalid_option_leaves_an_existing_dataset_alone(tmp_path: Path) -> None:
    out = tmp_path / "stan-v0"
    assert main(record_args(out)) == 0
    before = load(out)
    assert main([*record_args(out, "--overwrite"), "--road-length", "10"]) == 2
    assert read_manifest(out).n_episodes == 1
    assert load(out)[0].n_steps == before[0].n_steps


def fail_first_step(monkeypatch: pytest.MonkeyPatch) -> None:
    def step(self: object) -> bool:
        raise ValueError("the policy failed")

    monkeypatch.setattr("hcs_gym.recording.recorder.EpisodeRun.step", step)


def test_record_removes_the_empty_dataset_it_created_when_the_first_episode_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "stan-v0"
    with monkeypatch.context() as patch:
        fail_first_step(patch)
        assert main(record_args(out)) == 2
    assert "the policy failed" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    assert main(record_args(out)) == 0


def test_record_never_removes_a_dataset_that_existed_before(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "stan-v0"
    assert main(record_args(out)) == 0
    fail_first_step(monkeypatch)
    assert main(record_args(out, "--append")) == 2
    assert read_manifest(out).n_episodes == 1
    assert main(record_args(out, "--overwrite")) == 2
    assert _outputs.is_dataset(out), "this run replaced it: what is left is not removed"
