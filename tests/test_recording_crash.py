"""Crash safety: recording processes killed (SIGKILL, also mid-write) or interrupted keep every
committed episode readable, and the dataset can be appended to afterwards."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import minari
import numpy as np

from hcs_gym.recording import load, replay
from hcs_gym.recording.storage import DatasetError, read_manifest

ROAD = ["--road-length", "200"]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "agents.cli", *args]


def _committed(path: Path) -> int:
    try:
        return read_manifest(path).n_episodes
    except DatasetError:
        return 0


def _wait_for(process: subprocess.Popen, condition, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert process.poll() is None, process.communicate()
        if time.monotonic() >= deadline:
            process.kill()  # a failed test leaves no recording running
            process.wait()
            raise AssertionError("the recording made no progress")
        time.sleep(0.02)


def _assert_intact(path: Path, at_least: int) -> int:
    episodes = load(path)  # checks every file against the manifest
    assert len(episodes) >= at_least
    assert minari.MinariDataset(path / "data").total_episodes == len(episodes)
    assert all(r.exact for r in replay(path, [len(episodes) - 1]))
    return len(episodes)


def test_sigkill_after_n_episodes_leaves_n_readable_episodes(tmp_path):
    path = tmp_path / "stan-v0"
    process = subprocess.Popen(
        _cli("record", "--driver", "stan", "--episodes", "5000", "--out", str(path), *ROAD, "--quiet"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    _wait_for(process, lambda: _committed(path) >= 3)
    process.kill()  # SIGKILL, wherever the writer is
    process.wait()
    n = _assert_intact(path, at_least=3)
    subprocess.run(
        _cli(
            "record",
            "--driver",
            "stan",
            "--episodes",
            "1",
            "--out",
            str(path),
            "--append",
            "--road-seed",
            "99",
            *ROAD,
            "--quiet",
        ),
        check=True,
        capture_output=True,
    )
    assert _assert_intact(path, at_least=n + 1) == n + 1


_HANG_MID_WRITE = textwrap.dedent("""
    import sys, time
    import h5py
    from agents.scripted import LaneKeepingDriver
    from hcs_gym.recording import DriverInfo, record

    original = h5py.Group.create_dataset
    written = []

    def create_dataset(self, name, *args, **kwargs):
        dataset = original(self, name, *args, **kwargs)
        if name == "actions":
            written.append(name)
            if len(written) == 3:  # third episode: its file is open and half written
                self.file.flush()
                print("mid-write", flush=True)
                time.sleep(600)
        return dataset

    h5py.Group.create_dataset = create_dataset
    record(LaneKeepingDriver(), DriverInfo("lk", "scripted"), sys.argv[1], n_episodes=5, road_seed=0,
           road_length_m=200.0, progress=False)
""")


def test_sigkill_in_the_middle_of_writing_an_episode(tmp_path):
    path = tmp_path / "lk"
    process = subprocess.Popen(
        [sys.executable, "-c", _HANG_MID_WRITE, str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout.readline().strip() == "mid-write", process.communicate()
    leftovers = list((path / "data/episodes").glob(".episode_00002.hdf5.tmp-*"))
    assert len(leftovers) == 1 and leftovers[0].stat().st_size > 0  # the half-written file
    process.kill()
    process.wait()
    assert _assert_intact(path, at_least=2) == 2
    subprocess.run(
        _cli(
            "record", "--driver", "stan", "--episodes", "1", "--out", str(path), "--append", *ROAD, "--quiet"
        ),
        check=True,
        capture_output=True,
    )
    assert _assert_intact(path, at_least=3) == 3
    assert not list((path / "data/episodes").glob(".*"))  # the leftover is gone


def _default_sigint() -> None:
    """Ctrl-C as in a terminal: a test run started in the background (SIGINT ignored, as POSIX
    shells without job control start background jobs) would pass the ignoring on to the child."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_keeps_the_committed_episodes(tmp_path):
    path = tmp_path / "tom"
    process = subprocess.Popen(
        _cli("record", "--driver", "tom", "--episodes", "5000", "--out", str(path), *ROAD, "--quiet"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )
    try:
        _wait_for(process, lambda: _committed(path) >= 2)
        os.kill(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:  # a failed test leaves no recording running
            process.kill()
            process.wait()
    assert process.returncode == 130 and "interrupted" in stderr
    episodes = load(path)
    assert len(episodes) >= 2
    assert np.all([e.metadata.end_reason is not None for e in episodes])
