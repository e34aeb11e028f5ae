"""BCAgent: imitation error against a constant policy, sizing by eq. (1), timing, save/load, bad input."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.cascade.mlp import mlp_n_params
from agents.cli import main
from agents.imitation.bc import (
    BCAgent,
    BCModelFileError,
    blocked_validation_mask,
    cascade_weights,
    matched_hidden_layers,
)
from agents.imitation.dagger import dagger, expert_for
from agents.imitation.demonstrations import load_episodes, steer_deadband, training_set
from agents.imitation.hcs import HCSAgent
from agents.imitation.policy import COMMAND_HIGH, COMMAND_LOW
from agents.scripted import PRESETS, preset
from hcs_gym.recording import DriverInfo, Perturbation, record
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.representation import InputRepresentation

RECORDINGS = shipped_recordings_dir()
STAN_TRAIN, STAN_TEST = RECORDINGS / "stan-train-v0", RECORDINGS / "stan-test-v0"
REPRESENTATION = InputRepresentation(2, 2, tau=1, delay=8)  # stan's (agents.compare.recipes)


@pytest.fixture(scope="module")
def stan_bc() -> BCAgent:
    return BCAgent(REPRESENTATION, max_epochs=40, random_state=0).fit(STAN_TRAIN)


def test_bc_beats_a_constant_policy_in_held_out_imitation_error(stan_bc: BCAgent) -> None:
    _, y_train = training_set(REPRESENTATION, load_episodes(STAN_TRAIN))
    _, y_test = training_set(REPRESENTATION, load_episodes(STAN_TEST))
    constant_rms = np.sqrt(np.mean((y_test - y_train.mean(axis=0)) ** 2, axis=0))  # best constant of training
    held_out_rms = stan_bc.open_loop_rms(STAN_TEST)
    assert np.all(held_out_rms < 0.3 * constant_rms), (held_out_rms, constant_rms)
    summary = stan_bc.training_
    assert summary["validation"] == "blocks" and 0 < summary["n_validation_samples"] < summary["n_samples"]
    assert 1 <= summary["best_epoch"] <= summary["n_epochs"] <= 40


def test_size_matches_the_cascade_network_by_eq_1() -> None:
    # eq. (1) by hand: n_i = 40 inputs + bias, n_h = 10, n_o = 2
    assert cascade_weights(40, 10) == 41 * 2 + 10 * (41 + 2) + 9 * 10 // 2 == 557
    assert matched_hidden_layers(40, 557) == (10, 10)  # 40-10-10-2: 410 + 110 + 22 = 542
    assert mlp_n_params(40, (10, 10), 2) == 542
    assert matched_hidden_layers(40, 557, depth=1) == (13,)  # 41 * 13 + 14 * 2 = 561
    # the article's Table 2: a 1-input cascade of 10 units has 77 weights; 1-25-1 has 76
    assert cascade_weights(1, 10, 1) == 77 and matched_hidden_layers(1, 77, 1, n_outputs=1) == (25,)
    agent = BCAgent(REPRESENTATION)
    assert agent.target_hidden_layers == (10, 10)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 60), st.integers(1, 3000), st.integers(1, 3))
def test_matched_width_is_the_closest_count(n_inputs: int, target: int, depth: int) -> None:
    (width, *rest) = matched_hidden_layers(n_inputs, target, depth)
    assert rest == [width] * (depth - 1)

    def gap(w: int) -> int:
        return abs(mlp_n_params(n_inputs, (w,) * depth, 2) - target)

    assert gap(width) <= gap(width + 1)
    assert width == 1 or gap(width) <= gap(width - 1)


def test_predict_applies_decisions_with_the_representations_timing() -> None:
    """Decisions at k = 0, tau, 2 tau, ... from the offline features of o_k land at step
    k + tau + delay - 1 and are held tau steps; before that the reset command is held."""
    rep = InputRepresentation(2, 2, n_r=5, tau=2, delay=3)
    episode = load_episodes(STAN_TEST)[0]
    agent = BCAgent(rep, max_epochs=2, random_state=0).fit(STAN_TRAIN)
    observations = np.asarray(episode.observations[:200], dtype=np.float32)
    expected_decisions = np.clip(
        agent.predict_commands(rep.features(observations)), COMMAND_LOW, COMMAND_HIGH
    )
    state, actions = None, []
    for k, obs in enumerate(observations):
        action, state = agent.predict(obs, state, np.array([k == 0]))
        actions.append(action)
    actions = np.array(actions)
    offset = rep.target_offset  # 4
    assert np.array_equal(actions[:offset], observations[:offset, 3:5])
    for k in range(offset, len(observations)):
        decision_step = ((k - offset) // rep.tau) * rep.tau
        assert np.array_equal(actions[k], expected_decisions[decision_step].astype(np.float32)), k


def test_batched_cars_drive_as_alone_and_restart_at_episode_start(stan_bc: BCAgent) -> None:
    episodes = load_episodes(STAN_TEST)
    obs = np.stack([np.asarray(e.observations[:60]) for e in episodes], axis=1)  # (60, 3, 35)
    alone = []
    for car in range(3):
        state, out = None, []
        for k in range(60):
            action, state = stan_bc.predict(obs[k, car], state)
            out.append(action)
        alone.append(np.array(out))
    state, batched = None, []
    for k in range(60):
        start = np.array([k == 0, k == 0, k == 30])  # car 2 restarts at k = 30
        action, state = stan_bc.predict(obs[k], state, start)
        batched.append(action)
    batched = np.array(batched)
    assert batched.shape == (60, 3, 2) and batched.dtype == np.float32
    assert np.array_equal(batched[:, 0], alone[0]) and np.array_equal(batched[:, 1], alone[1])
    restarted = []
    state = None
    for k in range(30, 60):
        action, state = stan_bc.predict(obs[k, 2], state)
        restarted.append(action)
    assert np.array_equal(batched[30:, 2], np.array(restarted))


def test_save_load_round_trip_predicts_identically(stan_bc: BCAgent, tmp_path: Path) -> None:
    path = stan_bc.save(tmp_path / "stan-bc.npz")
    loaded = BCAgent.load(path)
    assert loaded.describe() == stan_bc.describe() and loaded.training_ == stan_bc.training_
    observations = np.asarray(load_episodes(STAN_TEST)[1].observations[:300], dtype=np.float32)
    states: list = [None, None]
    for obs in observations:
        a, states[0] = stan_bc.predict(obs, states[0])
        b, states[1] = loaded.predict(obs, states[1])
        assert np.array_equal(a, b)
    with zipfile.ZipFile(path) as archive:  # plain arrays: nothing pickled
        names = archive.namelist()
    assert "header.npy" in names and "network.0.weight.npy" in names
    header = json.loads(str(np.load(path, allow_pickle=False)["header"]))
    assert header["format"] == "hcs-gym/bc-agent" and header["format_version"] == 1


def test_training_is_seeded() -> None:
    def weights(seed: int) -> list[np.ndarray]:
        agent = BCAgent(REPRESENTATION, max_epochs=2, random_state=seed).fit(STAN_TEST)
        return [p.detach().numpy().copy() for p in agent.network_.parameters()]

    torch.manual_seed(123)
    before = torch.rand(1)
    first, again, other = weights(0), weights(0), weights(1)
    torch.manual_seed(123)
    assert torch.equal(before, torch.rand(1))  # PyTorch's global generator is not disturbed
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not np.array_equal(first[0], other[0])


def test_blocked_validation_split_holds_out_whole_blocks() -> None:
    counts = [1000, 620, 350]
    mask = blocked_validation_mask(counts, 0.2, 100, np.random.default_rng(0))
    assert mask.shape == (sum(counts),)
    n_blocks = 10 + 7 + 4
    starts = np.cumsum([0, *counts[:-1]])
    blocks = [
        mask[start + b * 100 : start + min((b + 1) * 100, count)]
        for start, count in zip(starts, counts, strict=True)
        for b in range(-(-count // 100))
    ]
    assert len(blocks) == n_blocks
    assert all(block.all() or not block.any() for block in blocks)  # never a part of a block
    assert sum(block.all() for block in blocks) == round(0.2 * n_blocks)
    with pytest.raises(ValueError, match="at least 2"):
        blocked_validation_mask([50], 0.2, 100, np.random.default_rng(0))


def test_dagger_relabels_for_a_bc_agent_too(tmp_path: Path) -> None:
    driver = preset("stan", seed=1)
    path = record(
        driver,
        DriverInfo.of(driver, "stan", "scripted"),
        tmp_path / "stan-short",
        n_episodes=1,
        road_seed=100,
        road_length_m=300.0,
        perturbation=Perturbation(),
        progress=False,
    )
    episodes = load_episodes(path)
    agent = BCAgent(REPRESENTATION, max_epochs=3, validation_fraction=0.0, random_state=0)
    agent, history = dagger(agent, expert_for(episodes), episodes, rounds=1)
    assert agent.training_["dagger_rounds"] == 1 and len(history) == 1
    assert agent.training_["n_episodes"] == 1 + sum(
        r.commands.shape[0] >= REPRESENTATION.history_steps + REPRESENTATION.target_offset + 1
        for r in history[0]
    )
    assert agent.training_["validation"] == "none" and agent.training_["n_epochs"] == 3


def test_matching_sizes_after_a_trained_hcs_model() -> None:
    hcs = HCSAgent(
        REPRESENTATION, max_hidden_units=2, n_candidates=2, random_state=0, steer_deadband_rad="auto"
    )
    hcs.fit(STAN_TEST)
    bc = BCAgent.matching(hcs, max_epochs=1).fit(STAN_TEST)
    target = hcs.regressor_.n_weights_
    assert bc.hidden_layers_ == matched_hidden_layers(REPRESENTATION.n_inputs, target)
    assert bc.steer_deadband_rad == "auto" and bc.steer_deadband_rad_ == hcs.steer_deadband_rad_ == 0.0
    assert abs(bc.n_params - target) <= abs(mlp_n_params(40, (bc.hidden_layers_[0] + 1,) * 2, 2) - target)


def test_cli_trains_a_loadable_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bc.npz"
    code = main(
        [
            "train-bc",
            "--recordings",
            str(STAN_TEST),
            "--delay",
            "8",
            "--epochs",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0 and "MLP 40-10-10-2 tanh (542 parameters)" in capsys.readouterr().out
    assert BCAgent.load(out).training_["n_epochs"] == 2
    code = main(["train-bc", "--recordings", str(tmp_path / "missing"), "--out", str(tmp_path / "x.npz")])
    assert code == 2 and "missing" in capsys.readouterr().err and not (tmp_path / "x.npz").exists()


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"max_epochs": 0}, "max_epochs must be an integer >= 1"),
        ({"hidden_layers": (10, 0)}, "hidden_layers must be sizes >= 1"),
        ({"activation": "sine"}, "activation must be one of"),
        ({"learning_rate": -1.0}, "learning_rate must be finite and > 0"),
        ({"validation_fraction": 1.0}, r"validation_fraction must be in \[0, 1\)"),
    ],
)
def test_bad_parameters_are_refused(params: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        BCAgent(REPRESENTATION, **params)


def test_bad_use_and_bad_files_are_refused(stan_bc: BCAgent, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not fitted"):
        BCAgent(REPRESENTATION).predict(np.zeros(35, np.float32))
    with pytest.raises(ValueError, match=r"observation must have shape \(35,\)"):
        stan_bc.predict(np.zeros(34, np.float32))
    with pytest.raises(ValueError, match="state is for 1 cars, the observation for 2"):
        _, state = stan_bc.predict(np.zeros(35, np.float32))
        stan_bc.predict(np.zeros((2, 35), np.float32), state)
    path = stan_bc.save(tmp_path / "model.npz")
    with pytest.raises(BCModelFileError, match="no such BC model file"):
        BCAgent.load(tmp_path / "absent.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip")
    with pytest.raises(BCModelFileError, match=r"garbage\.npz: not a readable BC model file"):
        BCAgent.load(tmp_path / "garbage.npz")
    hcs_file = (
        HCSAgent(REPRESENTATION, max_hidden_units=1, n_candidates=1).fit(STAN_TEST).save(tmp_path / "h.npz")
    )
    with pytest.raises(BCModelFileError, match=r"h\.npz: not a BC model file \(format 'hcs-gym/hcs-agent'"):
        BCAgent.load(hcs_file)
    data = dict(np.load(path, allow_pickle=False))
    header = json.loads(str(data["header"]))
    np.savez(tmp_path / "v2.npz", **{**data, "header": np.array(json.dumps({**header, "format_version": 2}))})
    with pytest.raises(BCModelFileError, match=r"v2\.npz: BC model format version 2"):
        BCAgent.load(tmp_path / "v2.npz")
    np.savez(tmp_path / "cut.npz", **{k: v for k, v in data.items() if k != "network.2.weight"})
    with pytest.raises(BCModelFileError, match=r"cut\.npz: the stored network .* does not fit its header"):
        BCAgent.load(tmp_path / "cut.npz")
    too_short = load_episodes(STAN_TEST)[0]
    with pytest.raises(ValueError, match="too few"):
        BCAgent(InputRepresentation(2, 2, tau=1, delay=10_000)).fit(too_short)


def test_steering_deadband_holds_small_corrections_and_is_saved(tmp_path: Path) -> None:
    """``"auto"`` reads oliver's deadband (0.012 rad) off his recordings; a steering change up to it is
    not made (the previous steering is kept), a larger one is, the force is untouched; files keep it."""
    oliver = RECORDINGS / "oliver-test-v0"
    representation = InputRepresentation(2, 2, tau=1, delay=PRESETS["oliver"].delay_steps)
    agent = BCAgent(representation, max_epochs=2, steer_deadband_rad="auto", random_state=0).fit(oliver)
    deadband = agent.steer_deadband_rad_
    assert deadband == steer_deadband(oliver) and 0.0115 < deadband < 0.0125
    assert agent.training_["steer_deadband_rad"] == deadband and "steering deadband" in agent.describe()
    loaded = BCAgent.load(agent.save(tmp_path / "oliver-bc.npz"))
    plain = BCAgent.load(tmp_path / "oliver-bc.npz")
    plain.steer_deadband_rad_ = 0.0  # the same network without the rule
    observations = np.asarray(load_episodes(oliver)[0].observations[:400], dtype=np.float32)
    states: list = [None, None, None]
    held = 0
    for k, obs in enumerate(observations):
        start = np.array([k == 0])
        ruled, states[0] = agent.predict(obs, states[0], start)
        again, states[1] = loaded.predict(obs, states[1], start)
        free, states[2] = plain.predict(obs, states[2], start)
        assert np.array_equal(ruled, again) and ruled[1] == free[1]
        small = abs(free[0] - obs[3]) <= deadband
        assert ruled[0] == (obs[3] if small else free[0])
        held += bool(small and free[0] != obs[3])
    assert held > 0  # the rule did hold some corrections back
    with pytest.raises(ValueError, match="steer_deadband_rad must be 'auto' or a finite value >= 0"):
        BCAgent(REPRESENTATION, steer_deadband_rad=-0.1)
