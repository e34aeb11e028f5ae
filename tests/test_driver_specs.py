"""Drivers by name or MODULE:ATTRIBUTE (agents.drivers): resolution, errors, and record's --driver."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from agents.drivers import driver_label, driver_names, make_driver
from agents.scripted import PRESETS
from agents.test_drivers import TEST_DRIVERS
from agents.tuning_drivers import TUNING_DRIVERS
from hcs_gym.recording import load

MODULE = '''
from agents.scripted import LaneKeepingDriver


class SeededKeeper(LaneKeepingDriver):
    """A lane keeper that takes a seed, as a driver written outside the project would."""

    def __init__(self, seed=0):
        super().__init__()
        self.seed = seed


def unseeded():
    return LaneKeepingDriver()


NOT_CALLABLE = 3


def not_a_policy():
    return object()
'''


@pytest.fixture
def outside_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    (tmp_path / "outside_drivers.py").write_text(textwrap.dedent(MODULE))
    monkeypatch.syspath_prepend(str(tmp_path))
    return "outside_drivers"


def test_every_named_driver_is_made_with_its_seed() -> None:
    assert driver_names() == [*PRESETS, *TEST_DRIVERS, *TUNING_DRIVERS]
    observation = np.zeros(35, np.float32)
    observation[1] = 20.0
    observation[5:20] = np.arange(1, 16) * 100.0 / 15.0
    for name in driver_names():
        driver = make_driver(name, seed=7)
        assert driver.seed == 7 and driver_label(name) == name
        action, _ = driver.predict(observation)
        assert np.asarray(action).shape == (2,)


def test_a_module_attribute_names_a_class_or_factory(outside_module: str) -> None:
    seeded = make_driver(f"{outside_module}:SeededKeeper", seed=5)
    assert type(seeded).__name__ == "SeededKeeper" and seeded.seed == 5
    assert callable(make_driver(f"{outside_module}:unseeded", seed=5).predict)
    assert driver_label(f"{outside_module}:SeededKeeper") == "SeededKeeper"


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nobody", "unknown driver 'nobody'; named drivers: stan"),
        ("no_such_module_xyz:Driver", "cannot import module 'no_such_module_xyz'"),
        ("{module}:Missing", "has no attribute 'Missing'"),
        ("{module}:NOT_CALLABLE", "int is not a class or factory"),
        ("{module}:not_a_policy", "made a object, which has no predict method"),
        (":Driver", "give a driver's name or MODULE:ATTRIBUTE"),
        ("", "non-empty name"),
    ],
)
def test_a_bad_driver_is_named_with_what_is_wrong(outside_module: str, spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        make_driver(spec.format(module=outside_module))


def test_record_drives_a_driver_written_outside_the_project(
    outside_module: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "keeper-v0"
    argv = ["record", "--driver", f"{outside_module}:SeededKeeper", "--episodes", "1", "--noise-seed", "3"]
    assert main([*argv, "--road-length", "150", "--out", str(out), "--quiet"]) == 0
    (episode,) = load(out)
    assert episode.metadata.driver == "SeededKeeper" and episode.metadata.noise_seed == 3
    assert main(["record", "--driver", "nobody", "--out", str(tmp_path / "x")]) == 2
    assert "unknown driver 'nobody'" in capsys.readouterr().err and not (tmp_path / "x").exists()
