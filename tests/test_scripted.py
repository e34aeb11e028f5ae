"""Human-like scripted drivers (agents.scripted): presets complete roads, parameters act, SB3 semantics."""

from __future__ import annotations

import dataclasses
import itertools

import gymnasium as gym
import numpy as np
import pytest
from scipy.stats import ks_2samp

import hcs_gym
from agents.scripted import PRESETS, DriverParams, HumanLikeDriver, LaneKeepingDriver, preset
from hcs_gym.recording import Episode, EpisodeRun, Perturbation, load
from hcs_gym.recording.recorder import random_road_options
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.vector_env import HCSDrivingVectorEnv

RECORDINGS = shipped_recordings_dir()
UNSEEN_SEEDS = 7000  # reset seeds 7000..7004: roads neither the benchmark nor the recordings use


def _first_episodes(
    driver: object, n_cars: int, seed: int, **env_kwargs
) -> tuple[np.ndarray, list[np.ndarray]]:
    """End reasons and per-car command sequences of each car's first episode in the vector env."""
    env = HCSDrivingVectorEnv(n_cars, **env_kwargs)
    observation, _ = env.reset(seed=seed)
    state, live = None, np.ones(n_cars, dtype=bool)
    reasons = np.empty(n_cars, dtype=object)
    commands: list[list[np.ndarray]] = [[] for _ in range(n_cars)]
    while live.any():
        action, state = driver.predict(observation, state)
        for i in np.flatnonzero(live):
            commands[i].append(action[i])
        observation, _, terminated, truncated, info = env.step(action)
        ended = live & (terminated | truncated)
        if ended.any():
            reasons[ended] = info["end_reason"][ended]
            live &= ~ended
    return reasons, [np.array(c) for c in commands]


@pytest.mark.parametrize("name", list(PRESETS))
def test_each_preset_completes_five_unseen_2km_roads(name):
    reasons, _ = _first_episodes(preset(name), 5, UNSEEN_SEEDS)
    assert list(reasons) == ["road_end"] * 5


def test_a_batch_drives_exactly_like_single_cars():
    driver = preset("oliver", seed=4)
    _, batched = _first_episodes(driver, 3, 11, random_road={"length_m": 300.0})
    env = gym.make(hcs_gym.ENV_ID, random_road={"length_m": 300.0})
    for i in range(3):
        observation, _ = env.reset(seed=11 + i)  # car i of the vector env is the single env of seed + i
        state, single, done = None, [], False
        while not done:
            action, state = driver.predict(observation, state)
            single.append(action)
            observation, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        assert np.array_equal(np.array(single), batched[i])


def test_episode_start_resets_only_that_car():
    driver = preset("stan", seed=1)
    env = HCSDrivingVectorEnv(2, random_road={"length_m": 300.0})
    observation, _ = env.reset(seed=3)
    _, state = driver.predict(observation)
    for _ in range(30):
        _, state = driver.predict(observation, state)
    _, restarted = driver.predict(observation, state, episode_start=np.array([True, False]))
    _, fresh = driver.predict(observation)
    _, continued = driver.predict(observation, state)
    assert restarted.steps.tolist() == [1, 32]
    for new, reference, going_on in zip(restarted, fresh, continued, strict=True):
        assert np.array_equal(new[0], reference[0]) and np.array_equal(new[1], going_on[1])


def test_motor_noise_is_seeded():
    def drive(seed: int) -> np.ndarray:
        _, commands = _first_episodes(preset("tom", seed=seed), 1, 5, random_road={"length_m": 200.0})
        return commands[0]

    assert np.array_equal(drive(1), drive(1)) and not np.array_equal(drive(1), drive(2))


def test_sb3_evaluate_policy_runs_a_preset():
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv([lambda: Monitor(gym.make(hcs_gym.ENV_ID, random_road={"length_m": 200.0}))] * 2)
    env.seed(0)
    rewards, _ = evaluate_policy(preset("nora"), env, n_eval_episodes=4, return_episode_rewards=True)
    assert len(rewards) == 4 and min(rewards) > 150.0  # completed: about the road's length in progress


def test_true_parameters_are_readable_and_frozen():
    driver = preset("oliver")
    assert driver.params is PRESETS["oliver"] and driver.params.order == 10 and not driver.params.smooth
    with pytest.raises(dataclasses.FrozenInstanceError):
        driver.params.delay_steps = 0  # type: ignore[misc]
    assert PRESETS["stan"].smooth and PRESETS["tom"].smooth and not PRESETS["tim"].smooth


def test_bad_input():
    with pytest.raises(ValueError, match=r"unknown driver preset 'bob'.*stan.*oliver"):
        preset("bob")
    with pytest.raises(ValueError, match="tau_steps"):
        DriverParams(tau_steps=0)
    with pytest.raises(ValueError, match="pedal"):
        DriverParams(pedal="pulse")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"shape \(35,\)"):
        preset("stan").predict(np.zeros(34))
    driver = preset("stan")
    _, state = driver.predict(np.zeros((2, 35), np.float32))
    with pytest.raises(ValueError, match="2 cars"):
        driver.predict(np.zeros((3, 35), np.float32), state)


def test_lane_keeping_driver_still_completes_a_road():
    reasons, _ = _first_episodes(LaneKeepingDriver(), 2, UNSEEN_SEEDS)
    assert list(reasons) == ["road_end", "road_end"]


# --- the parameters act, visibly in the shipped recordings ---------------------------------------
def _shipped(name: str, split: str = "train") -> list[Episode]:
    episodes = load(RECORDINGS / f"{name}-{split}-v0")
    assert episodes and all(
        e.metadata.driver_params == dataclasses.asdict(PRESETS[name]) for e in episodes
    ), f"recordings/{name}-{split}-v0 is stale: run `make recordings`"
    return episodes


def _change_steps(commands: np.ndarray) -> np.ndarray:
    """Steps k at which the command differs from the previous one."""
    return np.flatnonzero(np.any(commands[1:] != commands[:-1], axis=1)) + 1


@pytest.mark.parametrize("name", list(PRESETS))
def test_delay_and_granularity_are_visible_in_the_recorded_commands(name):
    """The first reaction comes ``delay`` steps after the road appears (reset: command 0 until then),
    and every later change of command falls on the driver's decision grid, tau steps apart."""
    params = PRESETS[name]
    for episode in _shipped(name):
        changes = _change_steps(episode.commands)
        assert np.all(episode.commands[: changes[0]] == 0.0)
        assert changes[0] == params.delay_steps
        assert np.gcd.reduce(changes - changes[0]) == params.tau_steps
        holds = np.diff(changes)
        assert np.min(holds) == params.tau_steps and np.median(holds) == params.tau_steps


@pytest.mark.parametrize("name", [name for name, p in PRESETS.items() if p.tau_steps <= 2])
def test_delay_is_the_lag_of_the_first_reaction_to_a_perturbation(name):
    """Closed loop: a disturbance applied at step m reaches the observations at m + 1; the driver's
    intended steering cannot react before m + 1 + delay and does react then. The cross-correlation
    between each new perturbation value and the steering change ``lag`` steps later is zero for
    lag <= delay and clearly negative (counter-steering) from lag = delay + 1 on. (With coarse
    granularity or a dead band the first reaction drowns in motor noise, so only fine-grained
    drivers are checked this way; every preset's delay is checked on its recordings above.)"""
    params, hold = PRESETS[name], 23  # a hold coprime with tau: every alignment of decisions occurs
    perturbation = Perturbation(steer_std_rad=0.02, force_std_n=0.0, hold_steps=hold, active_fraction=1.0)
    env = gym.make(hcs_gym.ENV_ID)
    products: list[np.ndarray] = []
    for key in range(2):
        run = EpisodeRun(
            env,
            preset(name),
            random_road_options(300 + key, 1500.0),
            perturbation=perturbation,
            perturbation_key=key,
        )
        while not run.step():
            pass
        intended = np.array(run.intended)[:, 0].astype(np.float64)
        new_values = (np.array(run.actions)[:, 0] - intended)[hold::hold][:-2]
        change = np.diff(intended, prepend=intended[0])
        starts = np.arange(hold, hold * (len(new_values) + 1), hold)
        products.append(new_values[:, None] * change[starts[:, None] + np.arange(hold)])
    pooled = np.concatenate(products)
    t = pooled.mean(axis=0) / (pooled.std(axis=0) / np.sqrt(len(pooled)) + 1e-300)
    lag = params.delay_steps
    assert np.all(np.abs(t[: lag + 1]) < 3.0), t  # no reaction before the delay has passed (t-statistics)
    assert t[lag + 1] < -4.0, t  # counter-steering right after it


def test_matched_pair_has_nearly_the_same_aggregate_statistics():
    """tom and tim share speed law, preview and noise but not delay, granularity or smoothness: their
    speed, steering and force distributions are within a Kolmogorov-Smirnov distance of 0.1, while
    every other pair of presets is told apart by at least one of them (distance > 0.5)."""

    def pooled(name: str) -> dict[str, np.ndarray]:
        episodes = _shipped(name)
        return {
            "speed": np.concatenate([e.infos["speed_mps"] for e in episodes]),
            "steer": np.concatenate([e.commands[:, 0] for e in episodes]),
            "force": np.concatenate([e.commands[:, 1] for e in episodes]),
        }

    samples = {name: pooled(name) for name in PRESETS}
    for a, b in itertools.combinations(PRESETS, 2):
        distance = max(ks_2samp(samples[a][key], samples[b][key]).statistic for key in samples[a])
        assert distance < 0.1 if {a, b} == {"tom", "tim"} else distance > 0.5, (a, b, distance)
    tom, tim = PRESETS["tom"], PRESETS["tim"]
    assert tom.delay_steps != tim.delay_steps and tom.tau_steps != tim.tau_steps
    assert tom.steer_deadband_rad == 0.0 < tim.steer_deadband_rad


def test_presets_are_distinct():
    """No two presets share the (delay, granularity, order, style) of their dynamics."""
    signatures = {(p.delay_steps, p.tau_steps, p.order, p.smooth, p.pedal) for p in PRESETS.values()}
    assert len(PRESETS) >= 5 and len(signatures) == len(PRESETS)


def test_a_driver_is_a_human_like_driver():
    assert isinstance(preset("stan"), HumanLikeDriver)
