"""The natively batched HCSDriving-v0 (hcs_gym.vector_env): car i == a single env, bit for bit."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import hcs_gym
from hcs_gym.road import s_curve
from hcs_gym.simulation import SERIAL_MAX_CARS
from hcs_gym.vector_env import HCSDrivingVectorEnv

N = 4
STEPS = 700


def make_vec(n: int = N, **kwargs: object) -> gym.vector.VectorEnv:
    return gym.make_vec(hcs_gym.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def random_actions(n: int, steps: int, seed: int = 0) -> np.ndarray:
    """Mild random driving: most episodes end off the road within a few hundred steps."""
    rng = np.random.default_rng(seed)
    return rng.uniform([-0.04, -2500.0], [0.04, 3500.0], (steps, n, 2)).astype(np.float32)


def single_env_run(seed: int, actions: np.ndarray, same_step: bool) -> list[tuple]:
    """What a single env does under a vector env's autoreset rule, step by step."""
    env = gym.make(hcs_gym.ENV_ID)
    obs, info = env.reset(seed=seed)
    records = [(obs, 0.0, False, False, info, None)]
    pending = False
    for action in actions:
        if pending and not same_step:
            obs, info = env.reset()
            records.append((obs, 0.0, False, False, info, None))
            pending = False
            continue
        obs, reward, terminated, truncated, info = env.step(action)
        final = None
        if (terminated or truncated) and same_step:
            final = (obs, info)
            obs, info = env.reset()
        records.append((obs, reward, terminated, truncated, info, final))
        pending = terminated or truncated
    return records


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(
    ("n", "checked"), [(N, range(N)), (SERIAL_MAX_CARS + 16, (0, 41, SERIAL_MAX_CARS + 15))]
)
def test_each_car_follows_the_single_env_with_its_seed_through_autoresets(
    mode: AutoresetMode, n: int, checked: range | tuple[int, ...]
) -> None:
    """Bit for bit, on the serial driver (few cars) and the threaded one (more than SERIAL_MAX_CARS)."""
    venv = make_vec(n, autoreset_mode=mode)
    assert isinstance(venv, HCSDrivingVectorEnv) and venv.metadata["autoreset_mode"] == mode
    actions = random_actions(n, STEPS)
    obs, infos = venv.reset(seed=100)
    vector = [(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), infos)]
    for k in range(STEPS):
        vector.append(venv.step(actions[k]))
    ends = 0
    same_step = mode == AutoresetMode.SAME_STEP
    for i in checked:
        single = single_env_run(100 + i, actions[:, i], same_step)
        for k, (obs_s, reward_s, term_s, trunc_s, info_s, final_s) in enumerate(single):
            obs_v, reward_v, term_v, trunc_v, info_v = vector[k]
            assert np.array_equal(obs_v[i], obs_s), (i, k)
            assert reward_v[i] == reward_s and term_v[i] == term_s and trunc_v[i] == trunc_s, (i, k)
            assert np.array_equal(info_v["pose"][i], info_s["pose"]) and info_v["_pose"][i]
            for key in ("arc_length_m", "lateral_offset_m", "speed_mps", "energy_J", "action_clipped"):
                assert info_v[key][i] == info_s[key], (key, i, k)
            if final_s is not None:
                ends += 1
                assert info_v["_final_obs"][i] and np.array_equal(info_v["final_obs"][i], final_s[0])
                assert info_v["final_info"]["end_reason"][i] == final_s[1]["end_reason"]
                assert info_v["final_info"]["arc_length_m"][i] == final_s[1]["arc_length_m"]
            elif "end_reason" in info_s:
                ends += 1
                assert info_v["_end_reason"][i] and info_v["end_reason"][i] == info_s["end_reason"]
    assert ends >= len(checked), "the cars went through autoresets"


def test_spaces_and_batched_info_layout() -> None:
    venv = make_vec(3)
    assert venv.num_envs == 3
    assert venv.observation_space.shape == (3, 35) and venv.action_space.shape == (3, 2)
    assert venv.single_observation_space == gym.make(hcs_gym.ENV_ID).observation_space
    obs, infos = venv.reset(seed=0)
    assert obs.dtype == np.float32 and obs in venv.observation_space
    assert infos["pose"].shape == (3, 3) and infos["_pose"].all() and infos["action_clipped"].dtype == bool
    obs2, reward, terminated, truncated, infos2 = venv.step(np.zeros((3, 2)))
    assert reward.shape == (3,) and terminated.dtype == bool and truncated.dtype == bool
    assert obs2 is not obs and "end_reason" not in infos2


def test_reset_mask_and_options() -> None:
    venv = make_vec(3)
    venv.reset(seed=[7, 8, 9])
    for _ in range(20):
        obs, *_ = venv.step(np.tile([0.0, 500.0], (3, 1)))
    curve = s_curve(40.0)
    mask = np.array([False, True, False])
    reset_obs, infos = venv.reset(options={"reset_mask": mask, "road": curve, "speed_mps": 9.0})
    assert np.array_equal(reset_obs[~mask], obs[~mask]), "unmasked cars keep their state"
    assert reset_obs[1, 1] == 9.0 and infos["_pose"].tolist() == [False, True, False]
    assert venv.unwrapped.road(1) is curve and venv.unwrapped.road(0) != curve
    single = gym.make(hcs_gym.ENV_ID)
    single.reset(seed=8)
    assert np.array_equal(single.reset(options={"road": curve, "speed_mps": 9.0})[0], reset_obs[1])
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.zeros(3, bool)})
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=[1, 2])


def test_bad_actions_raise_and_change_nothing() -> None:
    venv = make_vec(3)
    venv.reset(seed=0)
    before = venv.unwrapped.car_states
    bad = np.zeros((3, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="car 2"):
        venv.step(bad)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 2)))
    assert np.array_equal(venv.unwrapped.car_states, before)


def test_no_nan_over_100k_random_action_car_steps() -> None:
    """1000 cars x 100 steps of uniformly random actions, autoresets included."""
    venv = make_vec(1000)
    rng = np.random.default_rng(5)
    venv.reset(seed=0)
    ends = 0
    for _ in range(100):
        actions = rng.uniform(venv.action_space.low, venv.action_space.high).astype(np.float32)
        obs, reward, terminated, truncated, infos = venv.step(actions)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert np.all(np.isfinite(infos["pose"])) and np.all(np.abs(infos["lat_accel_mps2"]) <= 1.05 * 9.81)
        assert obs in venv.observation_space
        ends += int(np.count_nonzero(terminated | truncated))
    assert ends > 0


def test_fixed_default_road_and_metadata() -> None:
    curve = s_curve(50.0)
    venv = make_vec(2, road=curve, speed_mps=15.0)
    obs, _ = venv.reset(seed=0)
    assert np.array_equal(obs[0], obs[1]) and obs[0, 1] == 15.0
    meta = venv.unwrapped.episode_metadata(1)
    assert meta["road_seed"] is None and meta["reset_seed"] == 1 and meta["start_speed_mps"] == 15.0
    with pytest.raises(ValueError, match="car index"):
        venv.unwrapped.road(5)
    with pytest.raises(ValueError, match="autoreset_mode"):
        make_vec(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="render"):
        make_vec(2, render_mode="human")


def test_worker_threads_start_without_leaving_the_environment_changed() -> None:
    code = (
        "import os, numba, gymnasium as gym, hcs_gym\n"
        "venv = gym.make_vec('HCSDriving-v0', num_envs=100, vectorization_mode='vector_entry_point')\n"
        "print(numba.threading_layer(), 'OMP_WAIT_POLICY' in os.environ)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    layer, changed = out.stdout.split()
    assert layer in ("omp", "tbb", "workqueue") and changed == "False"
