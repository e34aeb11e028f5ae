"""evaluate() / rollout(): scripted drivers complete, failures are results, batches and workers agree."""

from __future__ import annotations

import threading
from typing import Any

import joblib
import numpy as np
import pytest

from agents.scripted import LaneKeepingDriver
from hcs_gym.evaluation import INVALID_ACTION, evaluate, rollout
from hcs_gym.road import random_road

ROADS = [random_road(11, length_m=250.0), random_road(12, length_m=250.0)]


class ConstantPolicy:
    """Always the same command, batched or not."""

    def __init__(self, command: tuple[float, float]) -> None:
        self.command = np.asarray(command, dtype=np.float64)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        return np.broadcast_to(self.command, (*obs.shape[:-1], len(self.command))).copy(), state


class NaNAfter:
    """LaneKeepingDriver for ``steps`` steps of each episode (counted in SB3's state), then NaN."""

    def __init__(self, steps: int) -> None:
        self.steps, self.base = steps, LaneKeepingDriver()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.atleast_2d(observation)
        count = np.zeros(len(obs), dtype=int) if state is None else np.where(episode_start, 0, state)
        action, _ = self.base.predict(obs)
        action[count >= self.steps] = np.nan
        return (action[0] if np.ndim(observation) == 1 else action), count + 1


class SingleOnly:
    """A policy that refuses batches, like a person's keyboard driver."""

    def __init__(self) -> None:
        self.base = LaneKeepingDriver()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        if np.ndim(observation) != 1:
            raise ValueError("one car at a time")
        return self.base.predict(observation, state, episode_start, deterministic)


class NoisyDriver:
    """LaneKeepingDriver plus seeded steering noise, seeded through SB3's set_random_seed."""

    def __init__(self) -> None:
        self.base, self.rng = LaneKeepingDriver(), np.random.default_rng(0)

    def set_random_seed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        action, state = self.base.predict(observation, state)
        action[..., 0] += self.rng.normal(0.0, 0.01, np.shape(action)[:-1])
        return action, state


def test_a_scripted_driver_completes_short_roads() -> None:
    table = evaluate(LaneKeepingDriver(), ROADS, progress=False)
    assert len(table) == 2 and table.completion_rate == 1.0
    assert list(table["end_reason"]) == ["road_end", "road_end"]
    assert (table["distance_m"] >= 250.0).all() and (table["max_abs_offset_m"] < 4.0).all()
    assert list(table["road_name"]) == ["random_road 11", "random_road 12"]


def test_full_left_steering_leaves_the_road_without_raising() -> None:
    table = evaluate(ConstantPolicy((0.2, 500.0)), ROADS, progress=False)
    assert list(table["end_reason"]) == ["off_road", "off_road"] and table.completion_rate == 0.0
    assert (table["distance_m"] < 250.0).all() and (table["max_abs_offset_m"] > 4.0).all()


def test_nan_and_inf_commands_are_recorded_as_invalid_actions() -> None:
    table = evaluate(NaNAfter(25), ROADS, progress=False)
    assert list(table["end_reason"]) == [INVALID_ACTION] * 2 and list(table["steps"]) == [25, 25]
    assert np.isfinite(table["rms_offset_m"]).all()
    at_once = evaluate(ConstantPolicy((np.inf, 0.0)), ROADS[:1], progress=False)
    assert at_once.rows()[0]["end_reason"] == INVALID_ACTION and at_once.rows()[0]["steps"] == 0
    overflow = evaluate(ConstantPolicy((0.0, 1e40)), ROADS[:1], progress=False)  # inf once cast to float32
    assert overflow.rows()[0]["end_reason"] == INVALID_ACTION


def test_policies_refusing_batches_run_one_car_at_a_time_identically() -> None:
    batched = evaluate(LaneKeepingDriver(), ROADS, progress=False)
    single = evaluate(SingleOnly(), ROADS, progress=False)
    assert single.equals(batched)
    with pytest.raises(ValueError, match="one car at a time"):
        evaluate(SingleOnly(), ROADS, batched=True, progress=False)


def test_trajectories_carry_what_the_env_applied() -> None:
    (trajectory,) = rollout(ConstantPolicy((0.5, 9000.0)), ROADS[:1], speed_mps=15.0, progress=False)
    assert trajectory.speed_mps[0] == 15.0 and trajectory.end_reason == "off_road"
    clipped = np.array([0.2, 4000.0], dtype=np.float32)  # the env casts to float32, then clips
    np.testing.assert_array_equal(trajectory.commands, np.tile(clipped, (trajectory.n_steps, 1)))
    assert trajectory.road_spec == ROADS[0].spec


def test_results_do_not_depend_on_workers_or_backend() -> None:
    serial = evaluate(LaneKeepingDriver(), ROADS, seeds=(0, 1), batch_size=2, n_jobs=1, progress=False)
    loky = evaluate(
        policy_factory=LaneKeepingDriver, roads=ROADS, seeds=(0, 1), batch_size=2, n_jobs=2, progress=False
    )
    assert loky.equals(serial)
    with joblib.parallel_config(backend="threading"):
        threads = evaluate(LaneKeepingDriver(), ROADS, seeds=(0, 1), batch_size=1, n_jobs=2, progress=False)
    assert threads.equals(serial)


def test_seeded_stochastic_policies_reproduce_and_show_inconsistency() -> None:
    first = evaluate(NoisyDriver(), ROADS, seeds=(3, 4), progress=False)
    again = evaluate(NoisyDriver(), ROADS, seeds=(3, 4), progress=False)
    assert first.equals(again)
    offsets = first["rms_offset_m"].reshape(2, 2)  # seed-major: rows are seeds, columns roads
    assert not np.array_equal(offsets[0], offsets[1])
    expected = np.mean(np.std(offsets, axis=0, ddof=1) / np.mean(offsets, axis=0))
    assert first.statistic("rms_offset_m", "cv_seeds") == pytest.approx(expected)


def test_unpicklable_policies_get_a_clear_error_for_process_workers() -> None:
    policy = LaneKeepingDriver()
    policy.lock = threading.Lock()  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="policy_factory"):
        evaluate(policy, ROADS, seeds=(0, 1), batch_size=1, n_jobs=2, progress=False)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"roads": []}, "at least one road"),
        ({"roads": ["random"]}, "fixed roads"),
        ({"seeds": (-1,)}, "seeds"),
        ({"seeds": (1, 1)}, "repeat"),
        ({"speed_mps": 99.0}, "speed_mps"),
        ({"env_kwargs": {"road": "random"}}, "env_kwargs"),
        ({"batch_size": 0}, "batch_size"),
        ({"backend": "nonsense", "n_jobs": 2, "seeds": (0, 1), "batch_size": 1}, "Invalid backend"),
    ],
)
def test_bad_arguments_are_rejected(kwargs: dict[str, Any], message: str) -> None:
    arguments = {"roads": ROADS, "progress": False, **kwargs}
    with pytest.raises(ValueError, match=message):
        evaluate(LaneKeepingDriver(), **arguments)


def test_policy_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="exactly one"):
        evaluate(LaneKeepingDriver(), ROADS, policy_factory=LaneKeepingDriver, progress=False)
    with pytest.raises(ValueError, match="predict"):
        evaluate(object(), ROADS, progress=False)
    wrong = ConstantPolicy((0.0, 0.0))
    wrong.command = np.zeros(3)
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        evaluate(wrong, ROADS, batched=True, progress=False)
