"""The HMMSimilarity Gymnasium wrapper, the batch scorer and the eq. (39) learning monitor."""

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import hcs_gym  # noqa: F401  (registers HCSDriving-v0)
from hcs_gym.layout import COMMAND_SLICE, PREVIEW_X_SLICE, PREVIEW_Y_SLICE, STATE_SLICE
from hcs_gym.similarity import HMMSimilarity, LearningMonitor, StochasticSimilarity, score_rollouts
from hcs_gym.similarity.monitor import window_probabilities
from hcs_gym.similarity.synthetic import AGGRESSIVE, CALM, synthetic_trajectory
from hcs_gym.similarity.wrapper import INFO_KEY, REASON_KEY

LIMITS = np.array([[-0.2, -8000.0], [0.2, 4000.0]], dtype=np.float32)


class ReplayEnv(gym.Env):
    """A 35-dim env with the documented observation layout: replays a trajectory's states and echoes
    the clipped float32 command it was given at obs[3:5], like HCSDriving-v0."""

    observation_space = spaces.Box(-np.inf, np.inf, (35,), np.float32)
    action_space = spaces.Box(LIMITS[0], LIMITS[1], dtype=np.float32)

    def __init__(self, states: np.ndarray, n_steps: int) -> None:
        self.states, self.n_steps = states, n_steps
        self.k = 0

    def _observation(self, command: np.ndarray) -> np.ndarray:
        observation = np.zeros(35, dtype=np.float32)
        observation[STATE_SLICE] = self.states[self.k]
        observation[COMMAND_SLICE] = command
        observation[PREVIEW_X_SLICE] = np.linspace(6.7, 100, 15)
        observation[PREVIEW_Y_SLICE] = 0.1 * self.k
        return observation

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.k = 0
        return self._observation(np.zeros(2, dtype=np.float32)), {}

    def step(self, action):
        command = np.clip(np.asarray(action, dtype=np.float32), LIMITS[0], LIMITS[1])
        self.k += 1
        done = self.k >= self.n_steps
        info = {"end_reason": "road_end"} if done else {}
        return self._observation(command), 1.0, done, False, info


@pytest.fixture(scope="module")
def reference() -> StochasticSimilarity:
    return StochasticSimilarity(codebook_size=16, random_state=0).fit(
        [synthetic_trajectory(4_000, CALM, seed) for seed in (1, 2)]
    )


def run_episode(env: gym.Env, actions: np.ndarray) -> tuple[list[dict[str, Any]], int]:
    env.reset(seed=0)
    infos = []
    for k, action in enumerate(actions):
        *_, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated:
            return infos, k + 1
    raise AssertionError("the episode did not end")


def test_final_info_holds_sigma_of_the_applied_commands(reference):
    drive = synthetic_trajectory(3_001, AGGRESSIVE, 5)
    actions = drive[:, 3:] * [1.5, 1.0]  # some steering beyond the limits: the env clips it
    env = HMMSimilarity(ReplayEnv(drive[:, :3], n_steps=3_000), reference)
    infos, n_steps = run_episode(env, actions)
    assert n_steps == 3_000
    assert all(INFO_KEY not in info for info in infos[:-1])
    expected = np.column_stack(
        [
            drive[:3_000, :3].astype(np.float32),
            np.clip(actions[:3_000].astype(np.float32), LIMITS[0], LIMITS[1]),
        ]
    ).astype(np.float64)
    np.testing.assert_array_equal(env.trajectory, expected)
    assert infos[-1][INFO_KEY] == reference.score(expected)
    assert REASON_KEY not in infos[-1] and infos[-1]["end_reason"] == "road_end"
    calm = synthetic_trajectory(3_001, CALM, 6)
    calm_env = HMMSimilarity(ReplayEnv(calm[:, :3], n_steps=3_000), reference)
    assert run_episode(calm_env, calm[:, 3:])[0][-1][INFO_KEY] > infos[-1][INFO_KEY]


def test_short_and_broken_episodes_get_nan_and_a_reason(reference):
    drive = synthetic_trajectory(400, CALM, 7)
    short = HMMSimilarity(ReplayEnv(drive[:, :3], n_steps=50), reference)
    info = run_episode(short, drive[:, 3:])[0][-1]
    assert np.isnan(info[INFO_KEY]) and "shorter than the minimum of 72 steps" in info[REASON_KEY]
    states = drive[:, :3].copy()
    states[123, 1] = np.nan
    broken = HMMSimilarity(ReplayEnv(states, n_steps=300), reference)
    info = run_episode(broken, drive[:, 3:])[0][-1]
    assert np.isnan(info[INFO_KEY]) and "NaN/inf" in info[REASON_KEY]
    info = run_episode(broken, drive[:, 3:])[0][-1]  # the wrapper keeps working after a bad episode
    assert np.isnan(info[INFO_KEY])


def test_wrapper_checks_its_reference(reference, tmp_path):
    drive = synthetic_trajectory(400, CALM, 8)
    with pytest.raises(ValueError, match="3 dimensions per step, the reference has 5"):
        HMMSimilarity(ReplayEnv(drive[:, :3], 300), reference, command_slice=slice(3, 3))
    with pytest.raises(ValueError, match="min_steps"):
        HMMSimilarity(ReplayEnv(drive[:, :3], 300), reference, min_steps=3)
    with pytest.raises(ValueError, match="already fitted"):
        HMMSimilarity(ReplayEnv(drive[:, :3], 300), reference, n_states=4)
    saved = reference.save(tmp_path / "reference.npz")
    loaded = HMMSimilarity(ReplayEnv(drive[:, :3], 300), saved)
    fitted_here = HMMSimilarity(ReplayEnv(drive[:, :3], 300), [drive], codebook_size=8, random_state=0)
    assert loaded.similarity.reference_log_likelihood_ == reference.reference_log_likelihood_
    assert fitted_here.similarity.n_symbols == 8
    with pytest.raises(gym.error.ResetNeeded):
        HMMSimilarity(ReplayEnv(drive[:, :3], 300), reference).step(np.zeros(2))


def test_batch_scorer(reference):
    rollouts = [
        synthetic_trajectory(2_000, CALM, 20),
        synthetic_trajectory(30, CALM, 21),
        synthetic_trajectory(2_000, AGGRESSIVE, 22),
    ]
    scores = score_rollouts(reference, rollouts, progress=False)
    assert scores.sigma[0] == reference.score(rollouts[0])
    assert np.isnan(scores.sigma[1]) and "shorter" in scores.reasons[1]
    assert scores.reasons[0] is None and scores.sigma[2] < scores.sigma[0]


def test_on_hcs_driving_v0():
    def pursue(observation: np.ndarray) -> np.ndarray:
        """Steer at the 3rd preview point, hold about 15 m/s."""
        x, y = observation[PREVIEW_X_SLICE][2], observation[PREVIEW_Y_SLICE][2]
        steer = 2.5 * 2.0 * y / (x**2 + y**2)
        return np.array([steer, 800.0 * (15.0 - observation[1])], dtype=np.float32)

    def drive(env: gym.Env, seed: int) -> tuple[list[np.ndarray], dict[str, Any]]:
        observation, _ = env.reset(seed=seed)
        observations = [observation]
        while True:
            observation, _, terminated, truncated, info = env.step(pursue(observation))
            observations.append(observation)
            if terminated or truncated:
                return observations, info

    make = lambda: gym.make("HCSDriving-v0", time_limit_s=12.0)  # noqa: E731
    observations, _ = drive(make(), 1)
    obs = np.array(observations, dtype=np.float64)
    reference = StochasticSimilarity(codebook_size=16, n_states=4, random_state=0).fit(
        np.column_stack([obs[:-1, STATE_SLICE], obs[1:, COMMAND_SLICE]])
    )
    env = HMMSimilarity(make(), reference)
    observations, info = drive(env, 2)
    obs = np.array(observations, dtype=np.float64)
    np.testing.assert_array_equal(
        env.trajectory, np.column_stack([obs[:-1, STATE_SLICE], obs[1:, COMMAND_SLICE]])
    )
    assert len(observations) == 601 and info["end_reason"] == "time_limit"  # 12 s of driving
    assert np.isfinite(info[INFO_KEY]) and info[INFO_KEY] > 0.0
    assert info[INFO_KEY] == reference.score(env.trajectory)


def test_learning_monitor_matches_the_offline_windows(reference, tmp_path):
    apprentice = synthetic_trajectory(3_000, CALM, 30)
    monitor = LearningMonitor(reference, window_symbols=20)
    online = monitor.extend(apprentice)
    offline = window_probabilities(reference, reference.symboliser_.transform(apprentice), 20)
    np.testing.assert_allclose(online, offline, rtol=1e-12)
    assert monitor.times_s[0] == pytest.approx((16 + 8 * 19) * 0.02)
    assert np.all(np.diff(monitor.times_s) == pytest.approx(8 * 0.02))
    assert np.all((online > 0) & (online < 1))
    other = LearningMonitor(reference, window_symbols=20)
    assert np.mean(other.extend(synthetic_trajectory(3_000, AGGRESSIVE, 31))) < np.mean(online)
    assert monitor.save_png(tmp_path / "monitor.png").stat().st_size > 5_000
    monitor.reset()
    assert monitor.values == [] and monitor.update(apprentice[0]) is None
    with pytest.raises(ValueError, match="window_symbols"):
        LearningMonitor(reference, window_symbols=0)
