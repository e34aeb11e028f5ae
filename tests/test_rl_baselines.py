"""RL baselines: the SB3 VecEnv adapter against DummyVecEnv, training, saved policies, bad input."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import RescaleAction
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.vec_env import VecCheckNan, VecNormalize

import hcs_gym
from agents.cli import main as cli_main
from agents.rl import DEFAULTS, NormalizationState, RLPolicy, load_rl_policy, train_rl
from agents.rl.policy_file import POLICY_FILE, POLICY_FORMAT, POLICY_FORMAT_VERSION
from agents.rl.sb3_zip import SB3_POLICY_FORMAT, SB3_POLICY_FORMAT_VERSION, SB3_POLICY_RECORD
from agents.rl.vec_env import HCSVecEnv, make_reference_vec_env
from hcs_gym.evaluation import evaluate
from hcs_gym.files import read_model_file
from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N, STEER_LIMIT_RAD
from hcs_gym.road import random_road
from hcs_gym.vector_env import HCSDrivingVectorEnv

SHORT_ROADS = {"random_road": {"length_m": 250.0}}
LIMIT = {"time_limit_s": 12.0}  # untrained policies crawl: keep their episodes short
TINY_PPO = {"n_envs": 8, "n_steps": 128, "batch_size": 256, "n_epochs": 2, "net_arch": (16, 16)}


def _assert_same_step(ours: tuple, reference: tuple, step: int) -> None:
    """Observations, rewards, dones and every info value equal, with equal types."""
    for name, a, b in zip(("obs", "rewards", "dones"), ours[:3], reference[:3], strict=True):
        assert a.dtype == b.dtype, (step, name)
        np.testing.assert_array_equal(a, b, err_msg=f"step {step}: {name}")
    for car, (a, b) in enumerate(zip(ours[3], reference[3], strict=True)):
        assert a.keys() == b.keys(), (step, car)
        for key in a:
            if isinstance(b[key], np.ndarray):
                assert a[key].dtype == b[key].dtype, (step, car, key)
                np.testing.assert_array_equal(a[key], b[key], err_msg=f"step {step}, car {car}: {key}")
            else:
                assert type(a[key]) is type(b[key]) and a[key] == b[key], (step, car, key)


@pytest.mark.parametrize(
    "env_kwargs",
    [
        {"action_repeat": 3, **SHORT_ROADS},
        {"action_repeat": 1, "time_limit_s": 1.5, **SHORT_ROADS},  # truncations: TimeLimit.truncated
    ],
)
def test_adapter_equals_dummy_vec_env_over_rescaled_single_envs(env_kwargs: dict) -> None:
    n = 3
    ours, reference = HCSVecEnv(n, **env_kwargs), make_reference_vec_env(n, **env_kwargs)
    assert ours.action_space == reference.action_space
    assert ours.observation_space == reference.observation_space
    ours.seed(11), reference.seed(11)
    np.testing.assert_array_equal(ours.reset(), reference.reset())
    rng = np.random.default_rng(3)
    ends = {"terminal": 0, "time_limit": 0}
    for step in range(400):
        actions = np.column_stack([rng.normal(0.0, 0.15, n), rng.uniform(-0.2, 1.0, n)]).astype(np.float32)
        if step % 97 == 0:
            actions[0] = (5.0, -3.0)  # out of range: the env clips, in both
        result = ours.step(actions)
        _assert_same_step(result, reference.step(actions), step)
        for info in result[3]:
            if "terminal_observation" in info:
                ends["terminal"] += 1
                ends["time_limit"] += info["TimeLimit.truncated"]
        if step == 200:  # an explicit reset in the middle, with new seeds
            ours.seed(5), reference.seed(5)
            np.testing.assert_array_equal(ours.reset(), reference.reset())
    assert ends["terminal"] > 0
    assert (ends["time_limit"] > 0) == ("time_limit_s" in env_kwargs)
    assert repr(ours.reset_infos) == repr(reference.reset_infos)


def test_adapter_reset_options_per_car_and_attributes() -> None:
    roads = [random_road(5, length_m=300.0), random_road(6, length_m=300.0), random_road(5, length_m=300.0)]
    ours, reference = HCSVecEnv(3), make_reference_vec_env(3)
    for env in (ours, reference):
        env.set_options([{"road": road, "speed_mps": 12.0} for road in roads])
        env.seed(0)
    np.testing.assert_array_equal(ours.reset(), reference.reset())
    assert ours.get_attr("road") == reference.get_attr("road") == roads
    assert ours.get_attr("render_mode") == [None] * 3
    assert ours.get_attr("action_space", indices=1) == [ours.action_space]
    assert ours.env_method("get_wrapper_attr", "road", indices=[2]) == [roads[2]]
    metadata = ours.get_attr("episode_metadata", indices=0)[0]
    assert metadata["road"] == roads[0].spec and metadata["start_speed_mps"] == 12.0
    np.testing.assert_array_equal(ours.get_attr("car_state"), reference.get_attr("car_state"))
    assert ours.env_is_wrapped(RescaleAction) == reference.env_is_wrapped(RescaleAction) == [True] * 3
    with pytest.raises(AttributeError, match="cannot set 'speed_mps'"):
        ours.set_attr("speed_mps", 3.0)
    with pytest.raises(AttributeError):
        ours.get_attr("no_such_attribute")


def test_adapter_passes_sb3_checks() -> None:
    """SB3's checker accepts the single env the adapter stands for; VecCheckNan sees no NaN/inf."""
    check_env(RescaleAction(gym.make(hcs_gym.ENV_ID), np.float32(-1.0), np.float32(1.0)), warn=True)
    env = VecCheckNan(HCSVecEnv(4, **SHORT_ROADS), raise_exception=True)
    env.seed(0)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(300):
        env.step(rng.uniform(-1.0, 1.0, (4, 2)).astype(np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3, 2), dtype=np.float32))


def test_normalization_matches_vec_normalize_and_round_trips(tmp_path: Path) -> None:
    venv = VecNormalize(HCSVecEnv(4, **SHORT_ROADS), gamma=0.99)
    venv.seed(1)
    venv.reset()
    rng = np.random.default_rng(1)
    for _ in range(50):
        venv.step(rng.uniform(-0.3, 0.6, (4, 2)).astype(np.float32))
    state = NormalizationState.of(venv, "running")
    raw = venv.get_original_obs()
    np.testing.assert_array_equal(state.normalize_obs(raw), venv.normalize_obs(raw))
    (tmp_path / "n").mkdir()
    loaded = NormalizationState.load(tmp_path / "n", json.loads(json.dumps(state.save(tmp_path / "n"))))
    np.testing.assert_array_equal(loaded.normalize_obs(raw), venv.normalize_obs(raw))
    fixed = NormalizationState.initial("fixed", reward_scale=0.1, gamma=0.99)
    wrapped = fixed.wrap(HCSVecEnv(2))
    obs = wrapped.reset()
    np.testing.assert_array_equal(obs, fixed.normalize_obs(wrapped.get_original_obs()))
    assert np.abs(obs).max() < 1.0  # at the start: straight ahead at 20 m/s on the median
    _, reward, _, _ = wrapped.step(np.zeros((2, 2), dtype=np.float32))
    np.testing.assert_allclose(reward, 0.1 * wrapped.get_original_reward(), rtol=1e-6)


def test_ppo_through_the_adapter_gives_a_loadable_policy_of_raw_observations(tmp_path: Path) -> None:
    """A few thousand PPO steps through the adapter, two short held-out roads checked on the way."""
    roads = [random_road(900_000, length_m=300.0), random_road(900_001, length_m=300.0)]
    result = train_rl(
        "ppo", 3072, 0, tmp_path, action_repeat=5, eval_roads=roads, eval_every=1536,
        checkpoint_every=2048, progress=False, hyperparameters=TINY_PPO, env_kwargs=LIMIT,
    )  # fmt: skip
    assert result.samples == 3072
    assert [p.samples for p in result.curve] == [1536, 3072]
    assert (tmp_path / "evaluations.csv").is_file() and (tmp_path / "evaluations.png").is_file()
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == ["0000002048"]
    record, _ = read_model_file(tmp_path / POLICY_FILE, POLICY_FORMAT, POLICY_FORMAT_VERSION)
    assert record["format_version"] == 1 and record["algo"] == "ppo" and record["action_repeat"] == 5
    assert record["env_config"]["time_limit_s"] == LIMIT["time_limit_s"]
    settings = record["training"]["settings"]  # the overrides, over the tuned defaults
    assert settings["n_envs"] == 8 and settings["net_arch"] == [16, 16]
    assert (
        settings["algo_kwargs"]["n_steps"] == 128
        and settings["algo_kwargs"]["gamma"] == DEFAULTS["ppo"].gamma
    )
    assert load_rl_policy(tmp_path / "checkpoints" / "0000002048" / POLICY_FILE).metadata["algo"] == "ppo"
    policy = load_rl_policy(tmp_path)
    _check_predict_on_raw_observations(policy, result.policy)
    _check_50hz_drive_equals_the_action_repeat_env(policy)
    _check_evaluation(policy)


def _check_predict_on_raw_observations(policy: RLPolicy, in_memory: RLPolicy) -> None:
    rng = np.random.default_rng(2)
    env = HCSDrivingVectorEnv(6, **SHORT_ROADS)
    obs, _ = env.reset(seed=4)
    for _ in range(20):
        obs, *_ = env.step(rng.uniform([-0.05, -500.0], [0.05, 2000.0], (6, 2)))
    batch_action, state = policy.predict(obs)
    single_action, _ = policy.predict(obs[2])
    assert batch_action.shape == (6, 2) and batch_action.dtype == np.float32 and single_action.shape == (2,)
    np.testing.assert_allclose(single_action, batch_action[2], rtol=1e-5)  # BLAS: batch 1 vs 6
    np.testing.assert_array_equal(batch_action, in_memory.predict(obs)[0])
    assert np.all(np.abs(batch_action[:, 0]) <= STEER_LIMIT_RAD)
    assert np.all((batch_action[:, 1] >= FORCE_MIN_N) & (batch_action[:, 1] <= FORCE_MAX_N))
    # the decision is held for action_repeat = 5 calls; episode_start starts a new one
    other = np.roll(obs, 1, axis=0)
    held, state = policy.predict(other, state)
    np.testing.assert_array_equal(held, batch_action)
    restart = np.zeros(6, dtype=bool)
    restart[0] = True
    fresh, _ = policy.predict(other, state, episode_start=restart)
    np.testing.assert_array_equal(fresh[0], policy.predict(other[0])[0])
    np.testing.assert_array_equal(fresh[1:], batch_action[1:])
    assert pickle.loads(pickle.dumps(policy)).predict(obs)[0].tolist() == batch_action.tolist()


def _check_50hz_drive_equals_the_action_repeat_env(policy: RLPolicy) -> None:
    """Holding decisions in ``state`` on the plain env = the model acting on the training env."""
    road = random_road(42, length_m=300.0)
    training_env = HCSVecEnv(1, action_repeat=5)  # what the model acted on while it learned
    training_env.set_options({"road": road})
    observation = training_env.reset()
    decisions = [observation[0]]
    for _ in range(60):
        action, _ = policy.model.predict(policy.normalization.normalize_obs(observation), deterministic=True)
        observation, _, done, infos = training_env.step(action)
        decisions.append(infos[0]["terminal_observation"] if done[0] else observation[0])
        if done[0]:
            break
    env = gym.make(hcs_gym.ENV_ID)
    obs, _ = env.reset(options={"road": road})
    seen, state = [obs], None
    for step in range(5 * (len(decisions) - 1)):
        action, state = policy.predict(obs, state, episode_start=np.array([step == 0]))
        obs, _, terminated, truncated, _ = env.step(action)
        if step % 5 == 4 or terminated or truncated:
            seen.append(obs)
        if terminated or truncated:
            break
    np.testing.assert_array_equal(np.array(seen), np.array(decisions))


def _check_evaluation(policy: RLPolicy) -> None:
    roads = [random_road(7, length_m=300.0), random_road(8, length_m=300.0)]
    table = evaluate(policy, roads, seeds=(0, 1), n_jobs=1, progress=False, env_kwargs=LIMIT)
    assert len(table) == 4 and set(table["end_reason"]) <= {"road_end", "off_road", "spin_out", "time_limit"}
    again = evaluate(policy, roads, seeds=(0, 1), n_jobs=1, progress=False, env_kwargs=LIMIT)
    assert table.equals(again)


def test_cli_trains_a_loadable_policy(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "cli"
    args = ["train-rl", "--algo", "ppo", "--timesteps", "2048", "--seed", "1", "--out", str(out)]
    assert cli_main([*args, "--n-envs", "8", "--eval-roads", "0", "--quiet"]) == 0
    assert "2048 samples" in capsys.readouterr().out
    assert load_rl_policy(out).predict(np.zeros(35, dtype=np.float32))[0].shape == (2,)
    assert cli_main([*args, "--n-envs", "8"]) == 2  # out already holds a policy: nothing is lost
    assert "already holds a trained policy" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"algo": "dqn"}, "unknown RL algorithm 'dqn'"),
        ({"timesteps": 0}, "timesteps must be an integer >= 1"),
        ({"timesteps": -5}, "timesteps must be an integer >= 1"),
        ({"n_envs": 0}, "n_envs must be an integer >= 1"),
        ({"action_repeat": 0}, "action_repeat must be an integer >= 1"),
        ({"normalize_obs": "minmax"}, "normalize_obs must be one of"),
        (
            {"hyperparameters": {"n_stepz": 8}},
            r"unknown or train_rl-managed hyper-parameter\(s\) \['n_stepz'\]",
        ),
        ({"env_kwargs": {"time_limit_s": -1.0}}, "time_limit_s must be finite and > 0"),
        ({"env_kwargs": {"action_repeat": 2}}, r"env_kwargs may not set \['action_repeat'\]"),
        ({"hyperparameters": {"lateral_penalty_mps": -1.0}}, "lateral_penalty_mps must be >= 0"),
        ({"eval_roads": -1}, "eval_roads must be >= 0"),
    ],
)
def test_bad_training_input_fails_before_anything_is_written(
    tmp_path: Path, kwargs: dict, message: str
) -> None:
    call = {"algo": "ppo", "timesteps": 1000, "seed": 0, "out_dir": tmp_path / "run", **kwargs}
    with pytest.raises(ValueError, match=message):
        train_rl(**call, progress=False)
    assert not (tmp_path / "run").exists()


def test_models_of_other_spaces_and_damaged_files_are_refused(tmp_path: Path) -> None:
    pendulum = PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, device="cpu")
    state = NormalizationState.initial("none", 1.0, 0.99)
    with pytest.raises(ValueError, match=r"observation space .* does not match HCSDriving-v0"):
        RLPolicy(pendulum, state, 1)
    policy_dir = tmp_path / "pendulum"
    policy_dir.mkdir()
    pendulum.save(policy_dir / "model.zip")
    record = {
        "format": SB3_POLICY_FORMAT,
        "format_version": SB3_POLICY_FORMAT_VERSION,
        "algo": "ppo",
        "action_repeat": 1,
        "normalization": state.save(policy_dir),
        "model_file": "model.zip",
    }
    (policy_dir / SB3_POLICY_RECORD).write_text(json.dumps(record))
    with pytest.raises(ValueError, match=r"model\.zip: the model's observation space"):
        load_rl_policy(policy_dir, trust_pickle=True)
    (policy_dir / SB3_POLICY_RECORD).write_text(json.dumps({**record, "format_version": 99}))
    with pytest.raises(ValueError, match="format version 99 is not supported"):
        load_rl_policy(policy_dir, trust_pickle=True)
    (policy_dir / SB3_POLICY_RECORD).write_text("{not json")
    with pytest.raises(ValueError, match=r"policy\.json: cannot read"):
        load_rl_policy(policy_dir, trust_pickle=True)
    with pytest.raises(ValueError, match="missing: no such saved RL policy file"):
        load_rl_policy(tmp_path / "missing")
