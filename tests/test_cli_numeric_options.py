"""Every numeric option of every hcs-gym command is bounded; a value out of range is refused before any
work with one line naming the option, the range and the value (agents.commands._options)."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import types
from pathlib import Path

import pytest

from agents import cli, commands
from agents.commands import _options

BIG = str(10**30)


class WorkStartedError(Exception):
    """Raised by a command's run or work: the bad value was not refused first."""


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every command's ``run`` raises WorkStartedError (neither ValueError nor OSError: not reported)."""
    for info in pkgutil.iter_modules(commands.__path__):
        if not info.name.startswith("_"):
            module = importlib.import_module(f"{commands.__name__}.{info.name}")
            monkeypatch.setattr(module, "run", _forbidden)


def _forbidden(*args: object, **kwargs: object) -> None:
    raise WorkStartedError


def sub_parsers() -> dict[str, argparse.ArgumentParser]:
    """The sub-command parsers of ``hcs-gym``, by name."""
    (action,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


TRAIN = ["train", "--recordings", "r", "--out", "m.npz"]
TRAIN_BC = ["train-bc", "--recordings", "r", "--out", "m.npz"]
TRAIN_RL = ["train-rl", "--algo", "ppo", "--out", "o"]
RECORD = ["record", "--driver", "stan", "--out", "o"]
SIMILARITY = ["similarity", "--recordings", "r", "--out", "o"]

CASES = [
    (TRAIN, ["--hidden", BIG], "--hidden: must be an integer in [0, 1000]"),
    (TRAIN, ["--candidates", BIG], "--candidates: must be an integer in [1, 1000]"),
    (TRAIN, ["--patience", BIG], "--patience: must be an integer in [0, 1000]"),
    (TRAIN, ["--dagger-rounds", BIG], "--dagger-rounds: must be an integer in [0, 100]"),
    (TRAIN, ["--steer-deadband", "1e300"], "--steer-deadband: must be at most 0.2 rad (the steering limit)"),
    (TRAIN, ["--steer-deadband", "nan"], "--steer-deadband: must be a finite number, got nan"),
    (TRAIN, ["--seed", "-1"], "--seed: must be an integer in [0, 2**63), got -1"),
    (TRAIN, ["--seed", BIG], "--seed: must be an integer in [0, 2**63), got 1000000000000000000000"),
    (TRAIN, ["--tau", BIG], "--tau: must be an integer in [1, 15000] steps"),
    (TRAIN, ["--delay", BIG], "--delay: must be an integer in [0, 15000] steps"),
    (TRAIN, ["--n-r", "16"], "--n-r: must be an integer in [1, 15], got 16"),
    (TRAIN_BC, ["--match-hidden-units", BIG], "--match-hidden-units: must be an integer in [1, 1000]"),
    (TRAIN_BC, ["--hidden-layers", "8", BIG], "--hidden-layers: must be an integer in [1, 10000]"),
    (TRAIN_BC, ["--depth", BIG], "--depth: must be an integer in [1, 100]"),
    (TRAIN_BC, ["--epochs", BIG], "--epochs: must be an integer in [1, 100000]"),
    (TRAIN_BC, ["--patience", "0"], "--patience: must be an integer in [1, 100000], got 0"),
    (TRAIN_RL, ["--timesteps", BIG], "--timesteps: must be an integer in [1, 1000000000]"),
    (TRAIN_RL, ["--timesteps", "8", "--n-envs", BIG], "--n-envs: must be an integer in [1, 1000]"),
    (TRAIN_RL, ["--timesteps", "8", "--eval-roads", BIG], "--eval-roads: must be an integer in [0, 10000]"),
    (
        TRAIN_RL,
        ["--timesteps", "8", "--eval-every", BIG],
        "--eval-every: must be an integer in [1, 1000000000]",
    ),
    (TRAIN_RL, ["--timesteps", "8", "--checkpoint-every", "0"], "--checkpoint-every: must be an integer in"),
    (
        TRAIN_RL,
        ["--timesteps", "8", "--action-repeat", BIG],
        "--action-repeat: must be an integer in [1, 15000]",
    ),
    (["replay", "d", "--episode", "-1"], [], "--episode: must be an integer >= 0, got -1"),
    (RECORD, ["--noise-seed", "-1"], "--noise-seed: must be an integer in [0, 2**63)"),
    (RECORD, ["--noise-seed", BIG], "--noise-seed: must be an integer in [0, 2**63)"),
    (RECORD, ["--perturb", "1e300", "800"], "--perturb: must be a finite number in [0, 8000]"),
    (RECORD, ["--perturb-hold", "0"], "--perturb-hold: must be an integer in [1, 15000] steps, got 0"),
    (RECORD, ["--perturb-hold", BIG], "--perturb-hold: must be an integer in [1, 15000] steps"),
    (RECORD, ["--perturb-fraction", "nan"], "--perturb-fraction: must be a finite number in [0, 1], got nan"),
    (RECORD, ["--perturb-seed", "-1"], "--perturb-seed: must be an integer in [0, 2**63)"),
    (RECORD, ["--episodes", BIG], "--episodes: must be an integer in [1, 10000]"),
    (RECORD, ["--road-length", "1e300"], "--road-length: must be a finite number in (0, 100000] m"),
    (SIMILARITY, ["--roads", BIG], "--roads: must be an integer in [1, 10000]"),
    (SIMILARITY, ["--road-seed", "-1"], "--road-seed: must be an integer in [0, 2**63)"),
    (SIMILARITY, ["--window", "0"], "--window: must be a finite number in [0.04, 300] s"),
    (SIMILARITY, ["--window", "nan"], "--window: must be a finite number in [0.04, 300] s"),
    (SIMILARITY, ["--codebook-size", BIG], "--codebook-size: must be an integer in [1, 65536]"),
    (["compare", "--out", "o", "--roads", BIG], [], "--roads: must be an integer in [1, 10000]"),
    (["compare", "--out", "o", "--timesteps", BIG], [], "--timesteps: must be an integer in [1, 1000000000]"),
    (["compare", "--out", "o", "--seeds", "0", "-1"], [], "--seeds: must be an integer in [0, 2**63)"),
    (["demo", "--hidden", BIG], [], "--hidden: must be an integer in [0, 1000]"),
    (["demo", "--train-seed", "-1"], [], "--train-seed: must be an integer in [0, 2**63)"),
    (["demo", "--radii", "40", "1e300"], [], "--radii: must be a finite number in (0, 100000] m"),
    (["demo", "--speeds", "nan"], [], "--speeds: must be a finite number in [0, 56.6"),
    (["demo", "--trace-seconds", "1e300"], [], "--trace-seconds: must be a finite number in (0, 300] s"),
    (["model-me", "--name", "ann", "--unseen", BIG], [], "--unseen: must be an integer in [0, 10000]"),
    (["import-log", "--format", "udacity", "l", "--out", "o", "--max-gap-s", "-1"], [], "--max-gap-s:"),
    (["import-log", "--format", "csv", "l", "--out", "o", "--full-lock-rad", "9"], [], "--full-lock-rad:"),
]


@pytest.mark.parametrize(
    ("argv", "extra", "message"), CASES, ids=[" ".join(c[0][:1] + c[1][:2]) for c in CASES]
)
def test_out_of_range_option_is_refused_before_work_naming_it(
    argv: list[str], extra: list[str], message: str, no_work: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main([*argv, *extra]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"hcs-gym {argv[0]}: error: argument ") and message in line


def test_text_that_is_no_number_stays_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*TRAIN, "--hidden", "ten"])
    assert exit_info.value.code == 2
    assert "argument --hidden: expected an integer, got 'ten'" in capsys.readouterr().err


def test_every_numeric_option_has_a_bounded_type_and_its_default_is_in_range() -> None:
    for name, parser in sub_parsers().items():
        for action in parser._actions:
            assert action.type not in (int, float), f"hcs-gym {name} {action.option_strings}: unbounded"
            if action.type is None or action.type is Path or action.default in (None, "auto"):
                continue
            if action.type is str or isinstance(action.type, type):
                continue
            defaults = action.default if isinstance(action.default, list) else [action.default]
            for value in defaults:
                action.type(str(value))  # raises if a default is out of its own range


def test_the_bounds_repeat_the_projects_limits() -> None:
    from hcs_gym import layout, limits
    from hcs_gym.checks import SEED_LIMIT

    assert _options.SEED_MAX + 1 == SEED_LIMIT
    assert _options.EPISODE_STEPS == limits.EPISODE_STEPS
    assert _options.EPISODE_S == layout.DEFAULT_TIME_LIMIT_S and _options.DT_S == layout.DT_S
    assert _options.MAX_LENGTH_M == limits.MAX_ROAD_LENGTH_M
    assert _options.STEER_LIMIT_RAD == layout.STEER_LIMIT_RAD
    assert max(-layout.FORCE_MIN_N, layout.FORCE_MAX_N) == _options.FORCE_LIMIT_N
    assert _options.N_PREVIEW == layout.N_PREVIEW


def test_replay_names_an_episode_the_dataset_does_not_hold(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import hcs_gym.recording
    import hcs_gym.recording.manifest

    monkeypatch.setattr(
        hcs_gym.recording.manifest, "read_manifest", lambda path: types.SimpleNamespace(n_episodes=2)
    )
    monkeypatch.setattr(hcs_gym.recording, "load", _forbidden)
    for episode in ("99", BIG):
        assert cli.main(["replay", "d", "--episode", "0", "--episode", episode]) == 2
        assert (
            capsys.readouterr().err
            == f"hcs-gym replay: error: --episode {episode}: the dataset has 2 episodes (0..1)\n"
        )


def test_a_steering_pulse_beyond_the_steering_limit_is_refused_before_recording(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("hcs_gym.recording.record", _forbidden)
    out = tmp_path / "stan-v0"
    assert cli.main(["record", "--driver", "stan", "--out", str(out), "--perturb", "0.5", "800"]) == 2
    assert "argument --perturb: STEER_RAD must be in [0, 0.2] rad (the steering limit), got 0.5" in (
        capsys.readouterr().err
    )
    assert not out.exists()
