"""Bad arguments to the library's entry points are refused with a message naming the thing, the value
and what is wrong, before any work starts; an overwrite keeps the user's own files."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hcs_gym  # noqa: F401  (registers HCSDriving-v0)
from agents.imitation.policy import DecisionSchedule
from agents.rl import policy_file
from hcs_gym.recording import DatasetError, DatasetWriter, load, replay
from hcs_gym.recording.storage import EpisodeArrays
from hcs_gym.representation import InputRepresentation
from hcs_gym.road.geometry import Road
from hcs_gym.similarity.measure import StochasticSimilarity
from hcs_gym.similarity.monitor import LearningMonitor
from hcs_gym.similarity.wrapper import check_min_steps
from hcs_gym.vector_env import HCSDrivingVectorEnv

OBS_SPACE = gym.spaces.Box(-10.0, 10.0, (4,), np.float32)
ACT_SPACE = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def _episode(rng: np.random.Generator, n_steps: int) -> EpisodeArrays:
    return EpisodeArrays(
        observations=rng.standard_normal((n_steps + 1, 4)).astype(np.float32),
        actions=rng.uniform(-1, 1, (n_steps, 2)).astype(np.float32),
        rewards=rng.standard_normal(n_steps),
        terminations=np.arange(n_steps) == n_steps - 1,
        truncations=np.zeros(n_steps, bool),
        infos={"pose": rng.standard_normal((n_steps + 1, 3))},
    )


def _dataset(path: Path, n_episodes: int, mode: str = "create") -> Path:
    rng = np.random.default_rng(0)
    with DatasetWriter(path, observation_space=OBS_SPACE, action_space=ACT_SPACE, mode=mode) as writer:
        for k in range(n_episodes):
            writer.append(_episode(rng, 3), json.dumps({"k": k}), seed=k)
    return path


@pytest.mark.parametrize("index", [99, 2, -1, "a", 1.0, True])
def test_load_names_the_dataset_the_index_and_the_valid_range(tmp_path, index):
    path = _dataset(tmp_path / "toy-v0", 2)
    with pytest.raises(DatasetError, match=rf"toy-v0/data: episode index {index!r} .*\(valid: 0\.\.1\)"):
        load(path, [index])


def test_replay_of_a_dataset_without_episodes_is_refused(tmp_path):
    path = _dataset(tmp_path / "empty-v0", 0)
    with pytest.raises(ValueError, match="empty-v0 has no episodes"):
        replay(path)
    with pytest.raises(DatasetError, match=r"episode index 0 .*valid: none: it has no episodes"):
        load(path, [0])


def test_overwrite_keeps_the_users_own_files(tmp_path):
    path = _dataset(tmp_path / "toy-v0", 2)
    (path / "NOTES.txt").write_text("road 7 was icy")
    _dataset(path, 1, mode="overwrite")
    assert (path / "NOTES.txt").read_text() == "road 7 was icy"
    assert len(list((path / "data/episodes").iterdir())) == 1
    assert not list(tmp_path.glob(".*"))  # no staging or trash directory left behind


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"n_states": 10**9}, r"n_states must be at most 1000 .*got 1000000000"),
        ({"n_states": 2.0}, r"n_states must be an integer >= 1, got 2\.0"),
        ({"max_iter": 0}, r"max_iter must be an integer >= 1, got 0"),
        ({"n_restarts": 0}, r"n_restarts must be an integer >= 1, got 0"),
        ({"random_state": -1}, r"random_state must be an integer in \[0, 2\*\*63\), got -1"),
        ({"codebook_size": 2**20}, r"codebook_size must be a power of two .*2\^16.*got 1048576"),
        ({"codebook_size": 16.0}, r"codebook_size must be .*got 16\.0"),
        ({"transforms": ["bogus"] * 5}, r"transforms: unknown"),
    ],
)
def test_similarity_arguments_are_checked_before_fitting(kwargs, message):
    with pytest.raises(ValueError, match=message):
        StochasticSimilarity(**kwargs).fit(np.random.default_rng(0).standard_normal((400, 5)))


@pytest.fixture(scope="module")
def fitted() -> StochasticSimilarity:
    reference = np.random.default_rng(1).standard_normal((400, 5))
    return StochasticSimilarity(codebook_size=4, n_states=2, n_restarts=1, max_iter=5, random_state=0).fit(
        reference
    )


def test_scored_trajectory_messages_say_what_it_is(fitted):
    with pytest.raises(ValueError, match=r"trajectories\[0\] \(the scored trajectory\) \(1 samples\)"):
        fitted.score(np.zeros((1, 5)))
    bad = np.zeros((40, 5))
    bad[10, 2] = np.nan
    with pytest.raises(ValueError, match=r"trajectories\[0\] \(the scored trajectory\) holds NaN"):
        fitted.score(bad)


@pytest.mark.parametrize("window", [0, -1, 1e300, float("nan"), "8"])
def test_monitor_window_is_a_positive_int(fitted, window):
    with pytest.raises(ValueError, match="window_symbols must be an integer >= 1"):
        LearningMonitor(fitted, window_symbols=window)


def test_road_spec_segment_value_that_is_not_a_number():
    spec = Road([200.0], [0.0], 8.0).spec
    with pytest.raises(ValueError, match=r"road spec segment 0 'length_m': 'abc' is not a number"):
        Road.from_spec({**spec, "segments": [["abc", 0.0]]})
    with pytest.raises(ValueError, match=r"road spec segment 1 'curvature_per_m': None is not a number"):
        Road.from_spec({**spec, "segments": [[10.0, 0.0], [10.0, None]]})
    with pytest.raises(ValueError, match=r"road spec segments must be \[\[length_m, curvature_per_m\]"):
        Road.from_spec({**spec, "segments": "abc"})
    assert Road.from_spec({**spec, "segments": [[200, 0]]}) == Road([200.0], [0.0], 8.0)


def test_agent_observation_of_strings_names_the_observation():
    schedule = DecisionSchedule(InputRepresentation(n_s=1, n_c=1))
    with pytest.raises(ValueError, match=r"observation must be numbers, got 'abc'"):
        schedule.predict(lambda inputs: inputs, "abc")  # type: ignore[arg-type]


def test_seeds_beyond_the_road_hash_and_huge_time_limits_are_refused():
    env = gym.make("HCSDriving-v0")
    with pytest.raises(
        ValueError, match=r"seed must be an integer in \[0, 2\*\*63\), got 1208925819614629174706176"
    ):
        env.reset(seed=2**80)
    env.reset(seed=2**63 - 1)
    env.close()
    vector = HCSDrivingVectorEnv(2)
    with pytest.raises(ValueError, match=r"seed \+ 1 .*must be an integer in \[0, 2\*\*63\)"):
        vector.reset(seed=2**63 - 1)
    with pytest.raises(ValueError, match=r"seed\[1\] must be an integer in \[0, 2\*\*63\)"):
        vector.reset(seed=[0, 2**63])
    vector.close()
    with pytest.raises(ValueError, match=r"time_limit_s must be .*at most 86,400 s .*got 1e\+300"):
        gym.make("HCSDriving-v0", time_limit_s=1e300)


def test_rl_policy_file_action_repeat_is_bounded_by_an_episode(monkeypatch, tmp_path):
    header = {"algo": "PPO", "action_repeat": 10**9}
    monkeypatch.setattr(policy_file, "read_model_file", lambda *args, **kwargs: (header, {}))
    with pytest.raises(ValueError, match=r"policy\.npz: action_repeat must be at most 15000 steps"):
        policy_file.read_policy_file(tmp_path / "policy.npz")


@pytest.mark.parametrize("min_steps", [15, 16.0, float("nan"), "20"])
def test_wrapper_min_steps_is_an_int_of_at_least_one_frame(fitted, min_steps):
    with pytest.raises(
        ValueError, match=r"min_steps must be an integer >= one frame \(16 samples: one symbol\)"
    ):
        check_min_steps(fitted, min_steps)
    assert check_min_steps(fitted, 16) == 16
