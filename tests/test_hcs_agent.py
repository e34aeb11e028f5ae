"""HCSAgent: timing as in the targets, batching, driving a road, save/load, CLI, bad input."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import hcs_gym
from agents.cascade.regressor import ARRAYS as CASCADE_ARRAYS
from agents.cli import main
from agents.imitation.dagger import dagger, expert_for, road_starts, shadowed_rollouts
from agents.imitation.demonstrations import steer_deadband
from agents.imitation.hcs import FORMAT_VERSION, HCSAgent, HCSModelFileError
from agents.scripted import PRESETS, preset
from hcs_gym.recording import DriverInfo, Perturbation, load, record
from hcs_gym.recording.recorder import random_road_options
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.representation import InputRepresentation
from hcs_gym.vector_env import HCSDrivingVectorEnv

STAN = PRESETS["stan"]
# stan decides every tau = 2 steps from what it saw delay = 8 steps earlier: the representation whose
# decisions land on its grid has tau = 2 and delay = 8 - 2 + 1 = 7 (target_offset = 8)
STAN_REPRESENTATION = InputRepresentation(
    2, 2, tau=STAN.tau_steps, delay=STAN.delay_steps - STAN.tau_steps + 1
)


@pytest.fixture(scope="module")
def stan_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Perturbed demonstrations of 'stan' on three 1 km roads (the drift remedy of agents.imitation.hcs)."""
    driver = preset("stan", seed=1)
    path = tmp_path_factory.mktemp("rec") / "stan-perturbed"
    record(
        driver,
        DriverInfo.of(driver, "stan", "scripted"),
        path,
        n_episodes=3,
        road_seed=100,
        road_length_m=1000.0,
        perturbation=Perturbation(),
        progress=False,
    )
    return path


@pytest.fixture(scope="module")
def stan_model(stan_recordings: Path) -> HCSAgent:
    return HCSAgent(STAN_REPRESENTATION, max_hidden_units=2, n_candidates=4, random_state=0).fit(
        stan_recordings
    )


def _drive(policy: object, road_seed: int, length_m: float) -> tuple[np.ndarray, np.ndarray, str]:
    """Observations (T + 1, 35), actions (T, 2) and end reason of one episode of ``policy``."""
    env = gym.make(hcs_gym.ENV_ID)
    obs, _ = env.reset(seed=road_seed, options=random_road_options(road_seed, length_m))
    observations, actions, state, done = [obs], [], None, False
    while not done:
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        done = terminated or truncated
    return np.array(observations), np.array(actions), info["end_reason"]


def test_a_model_of_a_scripted_driver_drives_unseen_roads(stan_model):
    for seed in (7, 8):
        _, actions, end = _drive(stan_model, seed, 500.0)
        assert end == "road_end", seed
        assert np.all(np.abs(actions[:, 0]) <= 0.2)


def test_decisions_are_held_for_tau_steps_and_applied_target_offset_later(stan_recordings):
    """The command applied at step k + tau + delay - 1 + i (i < tau) is the network's output for the
    sample of o_k (k = 0, tau, 2 tau, ...), exactly the target that sample was trained on; before the
    first decision lands the agent holds the reset's command (0, 0)."""
    rep = InputRepresentation(2, 3, n_r=5, tau=3, delay=2)
    agent = HCSAgent(rep, max_hidden_units=0, random_state=0).fit(stan_recordings)
    observations, actions, _ = _drive(agent, 9, 150.0)
    offset = rep.target_offset
    decided = np.clip(agent.regressor_.predict(rep.features(observations)), [-0.2, -8000], [0.2, 4000])
    assert np.all(actions[:offset] == 0.0)
    for k in range(0, len(actions) - offset, rep.tau):
        held = actions[k + offset : k + offset + rep.tau]
        assert np.array_equal(held, np.broadcast_to(decided[k].astype(np.float32), held.shape)), k


def test_a_batch_drives_like_single_cars_and_episode_start_resets(stan_model):
    env = HCSDrivingVectorEnv(2, random_road={"length_m": 200.0})
    obs, _ = env.reset(seed=21)
    state, batched = None, [[], []]
    live = np.ones(2, dtype=bool)
    while live.any():
        action, state = stan_model.predict(obs, state)
        for i in np.flatnonzero(live):
            batched[i].append(action[i])
        obs, _, terminated, truncated, _ = env.step(action)
        live &= ~(terminated | truncated)
    single_env = gym.make(hcs_gym.ENV_ID, random_road={"length_m": 200.0})
    for i in range(2):
        obs_i, _ = single_env.reset(seed=21 + i)
        state_i, done, single = None, False, []
        while not done:
            action_i, state_i = stan_model.predict(obs_i, state_i)
            single.append(action_i)
            obs_i, _, terminated, truncated, _ = single_env.step(action_i)
            done = terminated or truncated
        assert np.array_equal(np.array(single), np.array(batched[i]))
    # episode_start restarts one car's memory: it then acts like a fresh agent on that observation
    _, running = stan_model.predict(np.zeros((2, 35), np.float32))
    for _ in range(20):
        _, running = stan_model.predict(obs, running)
    _, restarted = stan_model.predict(obs, running, episode_start=np.array([True, False]))
    assert restarted.history.steps.tolist() == [1, 22]


def test_save_and_load_give_identical_rollouts(stan_model, tmp_path):
    path = stan_model.save(tmp_path / "stan.npz")
    loaded = HCSAgent.load(path)
    assert loaded.representation == stan_model.representation
    assert loaded.training_ == json.loads(json.dumps(stan_model.training_))
    _, before, _ = _drive(stan_model, 11, 300.0)
    _, after, _ = _drive(loaded, 11, 300.0)
    assert np.array_equal(before, after)
    with zipfile.ZipFile(path) as archive:  # the file holds only numeric arrays and JSON text
        expected = ["header.npy", *(f"cascade/{name}.npy" for name in CASCADE_ARRAYS)]
        assert sorted(archive.namelist()) == sorted(expected)


def test_open_loop_rms_is_reported_per_output(stan_model, stan_recordings):
    rms = stan_model.open_loop_rms(stan_recordings)
    assert rms.shape == (2,) and 0 < rms[0] < 0.01 and 0 < rms[1] < 2000
    assert np.allclose(rms, stan_model.training_["train_rms"])


def test_sb3_evaluate_policy_runs_the_agent(stan_model):
    env = DummyVecEnv([lambda: Monitor(gym.make(hcs_gym.ENV_ID, random_road={"length_m": 200.0}))] * 2)
    env.seed(3)
    rewards, _ = evaluate_policy(stan_model, env, n_eval_episodes=4, return_episode_rewards=True)
    assert len(rewards) == 4 and min(rewards) > 150.0


def test_dagger_relabels_model_visited_states_with_the_shadow_driver(stan_recordings):
    episodes = load(stan_recordings)
    expert = expert_for(episodes)
    assert expert.params == STAN and expert.seed == 1
    agent = HCSAgent(STAN_REPRESENTATION, max_hidden_units=0, random_state=0)
    agent.fit(episodes)
    rollouts = shadowed_rollouts(agent, expert, road_starts(episodes[:1]))
    (rollout,) = rollouts
    # the shadow saw the car's real observations and decided with its own memory: replaying its
    # predict over those observations gives the same intended commands
    state, replayed = None, []
    for obs in rollout.observations[:-1]:
        command, state = expert.predict(obs, state)
        replayed.append(command)
    assert np.array_equal(np.array(replayed), rollout.intended_commands)
    assert np.array_equal(rollout.observations[1:, 3:5], rollout.commands)
    trained, history = dagger(
        HCSAgent(STAN_REPRESENTATION, max_hidden_units=0), expert, episodes[:1], rounds=1
    )
    assert trained.training_["dagger_rounds"] == 1 and len(history) == 1
    assert trained.training_["n_samples"] > agent.representation.training_pairs(episodes[0])[0].shape[0]


def test_train_and_rollout_commands(stan_recordings, tmp_path, capsys):
    model = tmp_path / "stan.npz"
    args = ["--recordings", str(stan_recordings), "--n-s", "2", "--n-c", "2", "--tau", "2", "--delay", "7"]
    assert main(["train", *args, "--hidden", "1", "--candidates", "2", "--quiet", "--out", str(model)]) == 0
    assert "training e_RMS" in capsys.readouterr().out
    rollouts = tmp_path / "stan-model"
    assert (
        main(["rollout", str(model), "--road-seed", "5", "--road-length", "200", "--record", str(rollouts)])
        == 0
    )
    assert "road_end" in capsys.readouterr().out
    (episode,) = load(rollouts)
    assert episode.metadata.driver_kind == "model" and episode.metadata.driver == "stan"
    assert episode.metadata.driver_params["representation"] == STAN_REPRESENTATION.to_dict()
    assert main(["rollout", str(tmp_path / "missing.npz")]) == 2
    assert "missing.npz: no such HCS model file" in capsys.readouterr().err


# --- bad input -----------------------------------------------------------------------------------
def _rewrite(source: Path, target: Path, header_change: dict) -> Path:
    with np.load(source, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    header = json.loads(str(arrays.pop("header")))
    header.update(header_change)
    np.savez(target, header=np.array(json.dumps(header)), **arrays)
    return target


def test_model_files_of_another_version_or_damaged_are_errors_naming_them(stan_model, tmp_path):
    good = stan_model.save(tmp_path / "good.npz")
    newer = _rewrite(good, tmp_path / "newer.npz", {"format_version": 99})
    newer_message = rf"newer\.npz: HCS model format version 99.*reads format version {FORMAT_VERSION}"
    with pytest.raises(HCSModelFileError, match=newer_message):
        HCSAgent.load(newer)
    other = _rewrite(good, tmp_path / "other.npz", {"format": "something-else"})
    with pytest.raises(HCSModelFileError, match=r"other\.npz: not an? HCS model file"):
        HCSAgent.load(other)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(HCSModelFileError, match=r"truncated\.npz: not a readable HCS model file"):
        HCSAgent.load(truncated)
    cascade_only = tmp_path / "cascade.npz"
    stan_model.regressor_.save(cascade_only)
    with pytest.raises(HCSModelFileError, match=r"cascade\.npz: not an? HCS model file"):
        HCSAgent.load(cascade_only)
    wrong_size = _rewrite(
        good, tmp_path / "wrong.npz", {"representation": {**STAN_REPRESENTATION.to_dict(), "n_r": 5}}
    )
    with pytest.raises(HCSModelFileError, match=r"wrong\.npz: the network has 40 inputs.*needs 20 inputs"):
        HCSAgent.load(wrong_size)
    assert isinstance(HCSModelFileError("x"), ValueError)


def test_the_network_is_stored_as_arrays_under_its_prefix(stan_model, tmp_path):
    good = stan_model.save(tmp_path / "good.npz")
    with np.load(good, allow_pickle=False) as data:
        names = set(data.files)
        header = json.loads(str(data["header"]))
    assert {"cascade/hidden_weights", "cascade/output_weights", "cascade/input_mean"} <= names
    assert header["cascade"]["n_features_in"] == STAN_REPRESENTATION.n_inputs
    with np.load(good, allow_pickle=False) as data:
        cut = {name: data[name] for name in data.files if name != "cascade/output_weights"}
    np.savez(tmp_path / "cut.npz", **cut)
    with pytest.raises(HCSModelFileError, match=r"cut\.npz: damaged network inside the HCS model"):
        HCSAgent.load(tmp_path / "cut.npz")


def test_a_failed_save_keeps_the_existing_file(stan_model, tmp_path):
    path = stan_model.save(tmp_path / "model.npz")
    content = path.read_bytes()
    with pytest.raises(ValueError, match="not fitted"):
        HCSAgent(STAN_REPRESENTATION).save(path)
    assert path.read_bytes() == content


def test_recordings_of_another_step_are_rejected_before_training(stan_recordings):
    episodes = load(stan_recordings)
    slow = [dataclasses.replace(e, metadata=dataclasses.replace(e.metadata, dt_s=0.04)) for e in episodes]
    agent = HCSAgent(STAN_REPRESENTATION)
    with pytest.raises(ValueError, match=r"stan-perturbed.*episode 0: recorded with a step of 0.04 s"):
        agent.fit(slow)
    assert not hasattr(agent, "regressor_")


def test_bad_arguments(stan_model):
    with pytest.raises(ValueError, match="not fitted"):
        HCSAgent(STAN_REPRESENTATION).predict(np.zeros(35))
    with pytest.raises(ValueError, match=r"shape \(35,\)"):
        stan_model.predict(np.zeros(34))
    with pytest.raises(ValueError, match="NaN"):
        stan_model.predict(np.full(35, np.nan))
    _, state = stan_model.predict(np.zeros((2, 35)))
    with pytest.raises(ValueError, match="state is for 2 cars, the observation for 3"):
        stan_model.predict(np.zeros((3, 35)), state)
    with pytest.raises(ValueError, match="InputRepresentation"):
        HCSAgent({"n_s": 2})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no episodes"):
        HCSAgent(STAN_REPRESENTATION).fit([])


def test_steer_deadband_is_read_off_the_shipped_recordings():
    recordings = shipped_recordings_dir()
    for name, params in PRESETS.items():
        read = steer_deadband([recordings / f"{name}-train-v0", recordings / f"{name}-perturbed-v0"])
        if params.steer_deadband_rad == 0.0:
            assert read == 0.0, name
        else:  # the smallest corrections made lie just above the true deadband
            assert params.steer_deadband_rad <= read <= 1.02 * params.steer_deadband_rad, name


def test_the_deadband_keeps_the_previous_steering_for_small_corrections(stan_model, tmp_path):
    """Fed the same observations, an agent with a deadband steers as the plain one unless that
    differs from the observation's previous steering by at most the deadband, then it keeps the
    previous one; P_f is untouched; a batch of two cars gives the same; it survives save/load."""
    observations, plain, _ = _drive(stan_model, 7, 300.0)
    previous = observations[:-1, 3]
    change = np.abs(plain[:, 0] - previous)
    deadband = float(np.median(change[change > 0]))  # half of the corrections are suppressed
    agent = HCSAgent.load(stan_model.save(tmp_path / "m.npz"))
    agent.steer_deadband_rad_ = deadband
    reloaded = HCSAgent.load(agent.save(tmp_path / "banded.npz"))
    assert reloaded.steer_deadband_rad_ == deadband
    assert "steering deadband" in reloaded.describe()
    banded, pair = [], []
    single, batch = None, None
    for obs in observations[:-1]:
        action, single = reloaded.predict(obs, single)
        banded.append(action)
        actions, batch = reloaded.predict(np.stack([obs, obs]), batch)
        pair.append(actions)
    banded = np.array(banded)
    small = change <= deadband
    assert 0 < small.sum() < len(small)
    np.testing.assert_array_equal(banded[:, 0], np.where(small, previous, plain[:, 0]))
    np.testing.assert_array_equal(banded[:, 1], plain[:, 1])
    np.testing.assert_array_equal(np.array(pair)[:, 1], banded)


def test_auto_deadband_is_fitted_from_the_training_episodes(stan_recordings):
    agent = HCSAgent(STAN_REPRESENTATION, max_hidden_units=0, steer_deadband_rad="auto").fit(stan_recordings)
    assert agent.steer_deadband_rad_ == steer_deadband(stan_recordings) == 0.0  # stan steers continuously
    with pytest.raises(ValueError, match="steer_deadband_rad"):
        HCSAgent(STAN_REPRESENTATION, steer_deadband_rad=-0.1)
    with pytest.raises(ValueError, match="steer_deadband_rad"):
        HCSAgent(STAN_REPRESENTATION, steer_deadband_rad="big")


def test_train_command_sets_the_deadband(stan_recordings, tmp_path, capsys):
    args = ["--recordings", str(stan_recordings), "--hidden", "0", "--quiet", "--tau", "2", "--delay", "7"]
    for setting, read in (("auto", 0.0), ("0.003", 0.003)):
        model = tmp_path / f"{setting}.npz"
        assert main(["train", *args, "--steer-deadband", setting, "--out", str(model)]) == 0
        agent = HCSAgent.load(model)
        assert agent.steer_deadband_rad == (setting if setting == "auto" else read)
        assert agent.steer_deadband_rad_ == read
    with pytest.raises(SystemExit):
        main(["train", *args, "--steer-deadband", "big", "--out", str(tmp_path / "x.npz")])
    assert main(["train", *args, "--steer-deadband", "-1", "--out", str(tmp_path / "x.npz")]) == 2
    assert "steer_deadband_rad" in capsys.readouterr().err
