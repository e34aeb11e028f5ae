"""The HCS agent's pedal output: levels read off the data, hysteresis, pulses, storage, continuous drivers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from agents.commands._options import HCS_PEDAL_OUTPUTS
from agents.imitation.hcs import PEDAL_OUTPUTS, HCSAgent, HCSModelFileError
from agents.imitation.pedal import LEVEL_GAP_N, PedalModes, band_of, pedal_bands
from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N
from hcs_gym.recording import load
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.representation import InputRepresentation

REPRESENTATION = InputRepresentation(1, 1, n_r=3, tau=1, delay=5)


@pytest.fixture(scope="module")
def oliver_episode() -> list:
    """One of oliver's shipped training runs: an on/off pedal (gas, coasting, brake)."""
    return load(shipped_dataset("oliver", "train"))[:1]


@pytest.fixture(scope="module")
def stan_episode() -> list:
    """One of stan's shipped training runs: a proportional pedal."""
    return load(shipped_dataset("stan", "train"))[:1]


def _fit(episodes: list, pedal_output: str) -> HCSAgent:
    return HCSAgent(REPRESENTATION, max_hidden_units=0, pedal_output=pedal_output).fit(episodes)


def _commands(agent: HCSAgent, episode) -> np.ndarray:
    """The agent's commands fed one recorded episode's observations (one car, then a batch of two)."""
    single, pair, out = None, None, []
    for obs in np.asarray(episode.observations)[:500]:
        action, single = agent.predict(obs, single)
        both, pair = agent.predict(np.stack([obs, obs]), pair)
        np.testing.assert_array_equal(both[1], action)
        out.append(action)
    return np.array(out)


def test_bad_pedal_output_names_are_refused_before_fitting():
    assert PEDAL_OUTPUTS[0] == "continuous" and {"modes", "pulses"} <= set(PEDAL_OUTPUTS)
    for bad in ("bang", None, 3):
        with pytest.raises(ValueError, match=r"pedal_output must be one of \['continuous'.*got"):
            HCSAgent(REPRESENTATION, pedal_output=bad)  # type: ignore[arg-type]


def test_levels_are_the_clusters_of_the_forces():
    rng = np.random.default_rng(0)
    smooth = rng.normal(500.0, 1500.0, 5000)
    np.testing.assert_array_equal(pedal_bands(smooth), [[FORCE_MIN_N, FORCE_MAX_N]])
    on_off = np.concatenate([np.zeros(400), 3800 + rng.uniform(0, 200, 300), -6000 + rng.uniform(0, 50, 300)])
    bands = pedal_bands(np.concatenate([on_off, [-3000.0]]))  # a lone force is no level
    assert bands.shape == (3, 2) and bands[1].tolist() == [0.0, 0.0]
    assert np.all(np.diff(bands.ravel()) >= 0) and np.all(bands[1:, 0] - bands[:-1, 1] > LEVEL_GAP_N)


def test_the_classifier_switches_only_past_the_margin():
    """With the probabilities given, the mode stays the previous decision's unless another mode's
    probability exceeds its own by more than the margin; margin 0 follows the most probable mode."""
    bands = np.array([[-6000.0, -6000.0], [0.0, 0.0], [4000.0, 4000.0]])
    k = len(bands)
    model = PedalModes(bands, bands[:, 0], np.zeros((k, 3)), np.zeros(2), np.ones(2), 5.0, "modes", 0.3)
    rng = np.random.default_rng(1)
    logits = rng.normal(0.0, 2.0, (400, k))
    model.weights = np.column_stack([np.zeros((k, 2)), np.zeros(k)])
    probabilities = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    model.probabilities = lambda X, network: probabilities  # type: ignore[method-assign]
    previous_mode = rng.integers(0, k, 400)
    modes = model.modes(np.zeros((400, 1)), np.zeros(400), bands[previous_mode, 0])
    rows = np.arange(400)
    switched = modes != previous_mode
    assert switched.any() and (~switched).any()
    assert np.all(probabilities[rows, modes][switched] > probabilities[rows, previous_mode][switched] + 0.3)
    assert np.all(
        np.max(probabilities[~switched], axis=1) <= probabilities[rows, previous_mode][~switched] + 0.3
    )
    model.margin = 0.0
    np.testing.assert_array_equal(
        model.modes(np.zeros((400, 1)), np.zeros(400), bands[previous_mode, 0]), probabilities.argmax(axis=1)
    )


def test_pulses_hold_levels_whose_average_follows_the_force():
    bands = np.array([[-6000.0, -6000.0], [0.0, 0.0], [4000.0, 4000.0]])
    model = PedalModes(bands, bands[:, 0], np.zeros((3, 3)), np.zeros(2), np.ones(2), 8.0, "pulses")
    for force in (1000.0, 3000.0, -1500.0):
        previous, memory, out = np.zeros(1), np.zeros(1), []
        for _ in range(800):
            previous, memory = model.pulses(np.array([force]), previous, memory)
            out.append(previous[0])
        out = np.array(out)
        assert set(np.unique(out)) <= {-6000.0, 0.0, 4000.0}
        assert abs(out.mean() - force) < 60.0, force
        runs = np.diff(np.flatnonzero(np.diff(out) != 0))
        assert runs.min() >= 2  # no chatter: each level is held for a while


def test_round_trip_and_determinism(oliver_episode, tmp_path):
    for output in PEDAL_OUTPUTS[1:]:
        agent = _fit(oliver_episode, output)
        assert agent.pedal_.n_modes == 3 and output in agent.describe()
        again = _fit(oliver_episode, output)
        _, first = agent.pedal_.to_arrays()
        for name, array in again.pedal_.to_arrays()[1].items():
            np.testing.assert_array_equal(array, first[name])
        loaded = HCSAgent.load(agent.save(tmp_path / f"{output}.npz"))
        assert loaded.pedal_output == output
        commands = _commands(agent, oliver_episode[0])
        np.testing.assert_array_equal(_commands(loaded, oliver_episode[0]), commands)
        bands, force = agent.pedal_.bands, commands[:, 1]
        mode = band_of(bands, force)
        assert np.all((bands[mode, 0] <= force) & (force <= bands[mode, 1])), output  # the driver's bands
        assert len(np.unique(mode)) == 3


def test_a_continuous_pedal_gets_one_mode_and_the_same_commands(stan_episode, tmp_path):
    plain = _commands(_fit(stan_episode, "continuous"), stan_episode[0])
    for output in PEDAL_OUTPUTS[1:]:
        agent = HCSAgent.load(_fit(stan_episode, output).save(tmp_path / f"{output}.npz"))
        assert agent.pedal_.continuous
        np.testing.assert_array_equal(_commands(agent, stan_episode[0]), plain)


def _rewrite(source: Path, target: Path, header_change: dict, drop: tuple[str, ...] = (), **arrays) -> Path:
    with np.load(source, allow_pickle=False) as data:
        stored = {name: data[name] for name in data.files if name not in drop}
    header = json.loads(str(stored.pop("header")))
    header.update(header_change)
    for key in [k for k, v in header_change.items() if v is None]:
        del header[key]
    np.savez(target, header=np.array(json.dumps(header)), **{**stored, **arrays})
    return target


def test_version_2_files_load_continuous_and_damaged_pedal_arrays_are_named(oliver_episode, tmp_path):
    plain = _fit(oliver_episode, "continuous").save(tmp_path / "plain.npz")
    old = _rewrite(plain, tmp_path / "old.npz", {"format_version": 2, "pedal_output": None})
    assert HCSAgent.load(old).pedal_output == "continuous" and HCSAgent.load(old).pedal_ is None
    good = _fit(oliver_episode, "modes").save(tmp_path / "modes.npz")
    with np.load(good) as data:
        weights = data["pedal/weights"]
    bad = weights.copy()
    bad[0, 0] = np.nan
    cases = {
        "nan": ({}, {"pedal/weights": bad}, r"array 'weights' holds nan"),
        "shape": ({}, {"pedal/weights": weights[:, :-1]}, r"array 'weights' has shape"),
        "bands": ({}, {"pedal/bands": np.array([[0.0, 0.0], [-6000.0, -5000.0], [3000.0, 4000.0]])},
                  r"pedal bands .* are not ordered"),
        "missing": ({"pedal": None}, {}, r"damaged HCS model header"),
    }  # fmt: skip
    for name, (header, arrays, message) in cases.items():
        path = _rewrite(good, tmp_path / f"{name}.npz", header, **arrays)
        with pytest.raises(HCSModelFileError, match=rf"{name}\.npz: .*{message}"):
            HCSAgent.load(path)


def test_train_command_sets_the_pedal_output(oliver_episode, tmp_path, capsys):
    assert HCS_PEDAL_OUTPUTS == PEDAL_OUTPUTS  # spelled out for the CLI's light --help
    recordings = shipped_dataset("oliver", "train")
    args = ["train", "--recordings", str(recordings), "--hidden", "0", "--quiet", "--n-s", "1", "--n-c", "1"]
    model = tmp_path / "pulses.npz"
    assert main([*args, "--n-r", "3", "--delay", "5", "--pedal-output", "pulses", "--out", str(model)]) == 0
    assert "pedal output pulses (3 modes)" in capsys.readouterr().out
    assert HCSAgent.load(model).pedal_output == "pulses"
    with pytest.raises(SystemExit):
        main([*args, "--pedal-output", "bang", "--out", str(tmp_path / "x.npz")])
    assert "invalid choice: 'bang'" in capsys.readouterr().err
