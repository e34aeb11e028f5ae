"""The split-half protocol on people's command logs, and the control laws that simulate people."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import hcs_gym  # noqa: F401  (registers HCSDriving-v0)
from agents.control_laws import (
    POPULATIONS,
    KeyboardDriver,
    KeyboardParams,
    PredictiveDriver,
    PredictiveParams,
    PreviewDriver,
    PreviewParams,
    drive_log,
    population,
)
from hcs_gym.similarity_study.people import (
    CommandLog,
    PeopleResult,
    people_similarity,
    resample_hold,
    split_at_gaps,
    split_halves,
)


def jittered_log(person: str, signal, seconds: float, seed: int) -> CommandLog:
    """A log of ``signal(t)`` (two channels) sampled 8-14 Hz apart, with one 2 s gap in the middle."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(1 / 14, 1 / 8, size=int(seconds * 14)))
    times = times[(times < seconds) & ((times < seconds / 2) | (times > seconds / 2 + 2.0))]
    return CommandLog(person, times, signal(times, rng))


def test_gaps_hold_and_halves() -> None:
    times = np.array([0.0, 0.1, 0.25, 2.0, 2.1])
    assert split_at_gaps(times) == [slice(0, 3), slice(3, 5)]
    held = resample_hold(times[:3], np.array([[1.0], [2.0], [3.0]]), 10.0)
    assert held[:, 0].tolist() == [1.0, 2.0, 2.0]  # t = 0, 0.1, 0.2: the last sample at or before
    first, second = split_halves([np.zeros((30, 2)), np.ones((40, 2))], min_samples=10)
    assert [len(p) for p in first] == [30] and [len(p) for p in second] == [35]
    with pytest.raises(ValueError, match="a half has no piece"):
        split_halves([np.zeros((20, 2))], min_samples=16)


def test_bad_logs_are_named() -> None:
    with pytest.raises(ValueError, match=r"'ann'.*increasing"):
        CommandLog("ann", np.array([0.0, 0.0]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"'ann'.*one row"):
        CommandLog("ann", np.array([0.0, 1.0]), np.zeros((3, 2)))
    log = CommandLog("ann", np.arange(100) / 10, np.zeros((100, 2)))
    with pytest.raises(ValueError, match="two or more different people"):
        people_similarity([log, log])


def test_clearly_distinct_people_all_win() -> None:
    def sine(t, rng):
        return np.column_stack([np.sin(2.0 * t), 0.1 * rng.normal(size=t.size)])

    def square(t, rng):
        return np.column_stack([np.sign(np.sin(0.7 * t)), np.sign(np.sin(0.3 * t))])

    def walk(t, rng):
        return np.column_stack([np.cumsum(rng.normal(size=t.size)) * 0.05, rng.normal(size=t.size)])

    logs = [
        jittered_log(name, f, 120.0, k)
        for k, (name, f) in enumerate([("a", sine), ("b", square), ("c", walk)])
    ]
    result = people_similarity(logs, random_state=0)
    assert result.people == ("a", "b", "c") and result.sigma.shape == (6, 6)
    assert result.wins.all() and result.correct.all()
    assert result.n_symbols in (16, 32, 64)


def test_wins_and_correct_read_the_matrix() -> None:
    sigma = np.array(
        [
            [1.0, 0.5, 0.6, 0.1],
            [0.5, 1.0, 0.2, 0.1],
            [0.6, 0.2, 1.0, 0.9],
            [0.1, 0.1, 0.9, 1.0],
        ]
    )
    result = PeopleResult(("p", "q"), sigma, 16)
    assert result.wins.tolist() == [False, True]  # p's halves 0.5 < sigma(p first, q first) 0.6
    assert result.correct.tolist() == [False, True, True, True]


@pytest.mark.parametrize(
    "law",
    [
        PreviewDriver(PreviewParams(), 1),
        PredictiveDriver(PredictiveParams(), 1),
        KeyboardDriver(KeyboardParams(), 1),
    ],
    ids=["preview", "predictive", "keyboard"],
)
def test_control_laws_complete_a_short_road(law) -> None:
    env = gym.make("HCSDriving-v0")
    obs, _ = env.reset(seed=0, options={"road": {"generator": "random_road", "seed": 3, "length_m": 400.0}})
    state, start = None, True
    for _ in range(3000):
        action, state = law.predict(obs, state, np.array([start]), True)
        obs, _, terminated, truncated, info = env.step(action)
        start = False
        if terminated or truncated:
            break
    assert info["end_reason"] == "road_end"
    with pytest.raises(ValueError, match="one car"):
        law.predict(np.zeros((2, 35)))


def test_a_simulated_log_is_irregular_with_gaps() -> None:
    assert {role for role, _ in POPULATIONS.values()} == {"tuning", "held-out"}
    log = drive_log(population("mixed")[0], seed=1, duration_s=(20.0, 20.0), road_length_m=300.0)
    steps = np.diff(log.times_s)
    inside = steps[steps < 1.0]
    assert inside.min() >= 1 / 14 - 1e-9 and inside.max() <= 1 / 8 + 1e-9
    assert np.any(steps > 1.0) and log.commands.shape[1] == 2
    assert np.abs(log.commands[:, 0]).max() <= 0.2
    with pytest.raises(ValueError, match="unknown population"):
        population("nobody")
