"""The headless apprentice's features and blend (agents.teaching.apprentice): what it may learn from."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import hcs_gym
from agents.scripted import HumanLikeDriver
from agents.teaching.apprentice import APPRENTICE_PARAMS, FOLLOW_WEIGHT, Apprentice, Prediction
from hcs_gym.layout import COMMAND_SLICE


def _observations(n_steps: int) -> np.ndarray:
    """A short drive's observations (a constant command, seeded road)."""
    env = gym.make(hcs_gym.ENV_ID)
    observation, _ = env.reset(seed=3)
    observations = [observation]
    for _ in range(n_steps - 1):
        observation, *_ = env.step(np.array([0.01, 800.0], dtype=np.float32))
        observations.append(observation)
    env.close()
    return np.array(observations)


def test_the_prediction_does_not_read_the_command_it_applied() -> None:
    # the command held in an observation is the one applied, half or more the advice while it is shown:
    # a prediction reading it would learn to repeat the last command instead of the teacher's law
    observations = _observations(40)
    changed = observations.copy()
    changed[1:, COMMAND_SLICE] = np.random.default_rng(0).normal([0.0, 0.0], [0.1, 3000.0], (39, 2))
    own = HumanLikeDriver(APPRENTICE_PARAMS, seed=7)
    n = Prediction(own, np.zeros((0, 2))).n_features
    theta = np.random.default_rng(1).normal(0.0, 0.1, (n, 2))
    predictions = []
    for batch in (observations, changed):
        prediction, state, values = Prediction(own, theta), None, []
        for k, observation in enumerate(batch):
            *_, predicted, state = prediction.step(observation[None], state, np.array([k == 0]))
            values.append(predicted[0])
        predictions.append(np.array(values))
    np.testing.assert_array_equal(predictions[0], predictions[1])


def test_while_the_advice_is_shown_the_apprentice_acts_mostly_on_it() -> None:
    class Shown:
        current_advice = np.array([0.02, 1000.0])
        advice_on = True

    observations = _observations(30)
    follower, state = Apprentice(Shown(), learn=False), None
    for k, observation in enumerate(observations[:-1]):
        _, state = follower.predict(observation, state, np.array([k == 0]))
    advised, _ = follower.predict(observations[-1], state)
    Shown.advice_on = False
    alone, _ = follower.predict(observations[-1], state)
    assert FOLLOW_WEIGHT == 0.7
    np.testing.assert_allclose(advised, 0.3 * alone + 0.7 * Shown.current_advice, rtol=1e-5, atol=1e-6)
