"""A headless apprentice: its own (worse) control law, learning the advice online by recursive least squares.

Specified so that the teaching figures are measured, not built in:

* **its own law** - a :class:`~agents.scripted.HumanLikeDriver` with poorer settings than any preset
  (:data:`APPRENTICE_PARAMS`: a 0.3 s delay, a short preview, too fast and too hard in the turns,
  more motor noise); alone it leaves many roads;
* **what it learns** - a linear correction of its own law, ``u_pred = u_own + S theta^T phi``, on
  its own input features ``phi``: the eq. (11) vector of :data:`APPRENTICE_REPRESENTATION`
  (:class:`~hcs_gym.representation.InputRepresentation`: states and road points, no command history),
  each divided by a fixed physical scale, its own law's command ``u_own / S`` (so the correction can
  replace the law, not only add to it) and a constant 1; ``S`` = (0.1 rad, 4000 N) scales the
  command. The command held in an observation is the one the apprentice applied, which carries the
  advice of the step before while the advice is shown; fitted on it, RLS learns "repeat the last
  command" (the advice's smoothness) instead of the teacher's law, and alone the prediction
  becomes an integrator of its own last command (a full brake held at standstill after a sharp
  bend). So ``phi`` reads no command the apprentice applied. theta starts at 0 (the apprentice
  starts as its own law) and is fitted to the advice by **recursive least squares with forgetting
  factor** ``lambda`` (:data:`FORGETTING`, memory 1 / (1 - lambda) = 1000 steps, 20 s): with
  ``e = (advice - u_own) / S - theta^T phi``, ``g = P phi / (lambda + phi^T P phi)``,
  ``theta += g e^T``, ``P = (P - g phi^T P) / lambda`` (P starts at I / :data:`RLS_DELTA`; the
  division by lambda is skipped while trace(P) exceeds its start, against wind-up). It learns only
  from advice it is shown;
* **how it acts** - while the advice is shown, on the blend ``(1 - beta) u_pred + beta advice``
  (:data:`FOLLOW_WEIGHT` beta = 0.7); while it is off, on ``u_pred`` alone;
* a **follow-only** apprentice (``learn=False``) blends the same way but never updates theta: it only
  follows the advice, and without it drives its own law.

The advice comes from an :class:`AdviceSource` (a :class:`~agents.teaching.coach.Coach`, which
advises on each observation before the apprentice acts on it); without one the apprentice drives
``u_pred``. Single car only (the teaching loop drives one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from agents.scripted import DriverParams, HumanLikeDriver
from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N, PREVIEW_HORIZON_M, STEER_LIMIT_RAD
from hcs_gym.representation import HistoryBuffer, InputRepresentation

APPRENTICE_PARAMS = DriverParams(
    delay_steps=15,
    tau_steps=1,
    order=1,
    lookahead_time_s=0.7,
    min_lookahead_m=6.0,
    preferred_speed_mps=30.0,
    lat_accel_mps2=6.0,
    brake_decel_mps2=4.0,
    steer_noise_rad=0.004,
    force_noise_n=300.0,
)
"""The apprentice's own law: worse than every preset (module docstring)."""
APPRENTICE_REPRESENTATION = InputRepresentation(n_s=2, n_c=0, n_r=15)
"""Two samples of the states, the 15 road points, no command history (module docstring): 36 inputs."""
FORGETTING = 0.999
RLS_DELTA = 0.01
FOLLOW_WEIGHT = 0.7
"""beta: the advice's share of the command while it is shown (docs/teaching.md: how it was chosen)."""
COMMAND_SCALE = np.array([0.1, 4000.0])
"""S: (delta_rad, P_f_N) of one unit of the learned correction."""
_FEATURE_SCALES = {"v_xi": 10.0, "v_eta": 10.0, "theta_dot": 0.5, "delta": 0.1, "P_f": 4000.0}
_LOW = np.array([-STEER_LIMIT_RAD, FORCE_MIN_N])
_HIGH = np.array([STEER_LIMIT_RAD, FORCE_MAX_N])


class AdviceSource(Protocol):
    """What the apprentice reads: the advice for its current observation and whether it is shown."""

    current_advice: np.ndarray
    advice_on: bool


def feature_scales(representation: InputRepresentation) -> np.ndarray:
    """The fixed physical scale of every input (m/s, rad/s, rad, N; preview x over the horizon, y 10 m)."""
    scales = []
    for name in representation.feature_names:
        base = name.split("[")[0].split("(")[0]
        scales.append(_FEATURE_SCALES.get(base, PREVIEW_HORIZON_M / 2 if base == "x" else 10.0))
    return np.array(scales)


@dataclass
class ApprenticeState:
    """The apprentice's per-car memory: its own law's state and its feature history."""

    own: Any
    history: HistoryBuffer


class Prediction:
    """``u_pred = u_own + S theta^T phi`` for a batch of cars (module docstring), theta fixed."""

    def __init__(self, own: HumanLikeDriver, theta: np.ndarray) -> None:
        self.own, self.theta = own, theta
        self.representation = APPRENTICE_REPRESENTATION
        self._scales = feature_scales(self.representation)

    @property
    def n_features(self) -> int:
        """Inputs, own command (2) and the constant."""
        return self.representation.n_inputs + 3

    def step(
        self, batch: np.ndarray, state: ApprenticeState | None, episode_start: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, ApprenticeState]:
        """(own commands (n, 2), features phi (n, n_features), predictions (n, 2), new state) for
        observations (n, 35); ``state`` None or ``episode_start`` restart cars."""
        rep = self.representation
        if state is None:
            state = ApprenticeState(None, rep.new_buffer(len(batch)))
        own, own_state = self.own.predict(batch, state.own, episode_start)
        history = rep.push(state.history, batch, episode_start)
        own = np.asarray(own, dtype=np.float64)
        raw = rep.online_features(history, batch)
        ones = np.ones((len(batch), 1))
        phi = np.concatenate([raw / self._scales, own / COMMAND_SCALE, ones], axis=1)
        return own, phi, own + COMMAND_SCALE * (phi @ self.theta), ApprenticeState(own_state, history)


class FrozenApprentice:
    """The apprentice's prediction alone, theta frozen: an SB3-style policy for batched evaluation
    (:func:`hcs_gym.evaluation.evaluate` drives many roads at once); it neither learns nor sees advice."""

    def __init__(self, prediction: Prediction) -> None:
        self.prediction = prediction

    def predict(
        self,
        observation: np.ndarray,
        state: ApprenticeState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, ApprenticeState]:
        obs = np.asarray(observation, dtype=np.float32)
        batch = obs[None, :] if obs.ndim == 1 else obs
        _, _, predicted, state = self.prediction.step(batch, state, episode_start)
        command = np.clip(predicted, _LOW, _HIGH).astype(np.float32)
        return (command[0] if obs.ndim == 1 else command), state


class Apprentice:
    """The headless apprentice (module docstring); SB3-style :meth:`predict`, one car."""

    def __init__(
        self,
        advice: AdviceSource | None = None,
        *,
        learn: bool = True,
        params: DriverParams = APPRENTICE_PARAMS,
        seed: int = 0,
        forgetting: float = FORGETTING,
        follow_weight: float = FOLLOW_WEIGHT,
    ) -> None:
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {forgetting}")
        if not 0.0 <= follow_weight <= 1.0:
            raise ValueError(f"follow_weight must be in [0, 1], got {follow_weight}")
        self.advice, self.learn = advice, bool(learn)
        self.params = {
            "own_law": params,
            "learn": self.learn,
            "forgetting": forgetting,
            "follow": follow_weight,
        }
        self.seed = seed
        self.forgetting, self.follow_weight = forgetting, follow_weight
        self.prediction = Prediction(HumanLikeDriver(params, seed=seed), np.zeros((0, 2)))
        n = self.prediction.n_features
        self.theta = self.prediction.theta = np.zeros((n, 2))
        self.P = np.eye(n) / RLS_DELTA
        self._trace_start = float(np.trace(self.P))
        self.updates = 0

    def frozen(self) -> FrozenApprentice:
        """The prediction alone with a copy of the current theta (:class:`FrozenApprentice`)."""
        return FrozenApprentice(Prediction(self.prediction.own, self.theta.copy()))

    def _update(self, phi: np.ndarray, target: np.ndarray) -> None:
        """One RLS step towards ``target`` (2,) in units of :data:`COMMAND_SCALE` (module docstring)."""
        Pphi = self.P @ phi
        gain = Pphi / (self.forgetting + phi @ Pphi)
        self.theta += np.outer(gain, target - phi @ self.theta)
        self.P -= np.outer(gain, Pphi)
        if np.trace(self.P) < self._trace_start:
            self.P /= self.forgetting
        self.updates += 1

    def predict(
        self,
        observation: np.ndarray,
        state: ApprenticeState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, ApprenticeState]:
        """The command for ``observation`` (35,), learning from the advice shown for it (module docstring)."""
        batch = np.asarray(observation, dtype=np.float32).reshape(1, -1)
        start = None if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(1)
        own, phi, _, state = self.prediction.step(batch, state, start)
        shown = self.advice is not None and self.advice.advice_on
        if shown and self.learn:
            advice = np.asarray(self.advice.current_advice, dtype=np.float64)
            self._update(phi[0], (advice - own[0]) / COMMAND_SCALE)
        command = own[0] + COMMAND_SCALE * (phi[0] @ self.theta)
        if shown:
            command = (1 - self.follow_weight) * command + self.follow_weight * self.advice.current_advice
        return np.clip(command, _LOW, _HIGH).astype(np.float32), state
