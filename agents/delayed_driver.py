"""The machinery the synthetic test and tuning drivers share (:mod:`agents.test_drivers`,
:mod:`agents.tuning_drivers`): a known pure delay (the command of step k is decided from the
observation o_{k - delay_steps}), hashed motor noise, Stable-Baselines3's ``predict`` with the
per-car memory in ``state`` (a batch of cars drives like single cars), a PI speed loop toward the
comfortable speed for the bends ahead, and the visual angle of a median point ahead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from agents.scripted import (
    batched_state,
    curvature_ahead,
    episode_keys,
    point_ahead,
    preview_points,
    standard_normals,
)
from hcs_gym.dynamics import DEFAULT_VEHICLE
from hcs_gym.layout import (
    COMMAND_SLICE,
    DT_S,
    FORCE_MAX_N,
    FORCE_MIN_N,
    OBS_V_ETA,
    STEER_LIMIT_RAD,
)


class DelayedDriverState(NamedTuple):
    """Per-car memory (n cars): the last ``delay + 2`` observations, steps, held command, extras."""

    history: np.ndarray
    """(n, delay + 2, 35) float32: o_k, o_{k-1}, ... (the first observation repeated before it)."""
    steps: np.ndarray
    """(n,) int64: steps driven in this episode."""
    command: np.ndarray
    """(n, 2) float64: the command being applied."""
    memory: np.ndarray
    """(n, 4) float64: the law's own variables (integrators, targets, timers)."""
    noise_key: np.ndarray
    """(n,) uint64: key of this episode's motor noise."""


@dataclass(frozen=True)
class SpeedLoop:
    """PI speed control toward the comfortable speed for the bends ahead (units in the names)."""

    preferred_speed_mps: float = 24.0
    lat_accel_mps2: float = 3.0
    kp_n_per_mps: float = 900.0
    ki_n_per_m: float = 120.0

    def target(self, observations: np.ndarray) -> np.ndarray:
        """(n,) m/s: the preferred speed, lowered to ``sqrt(a_lat / |curvature|)`` of the sharpest
        bend in the preview."""
        curvature, _ = curvature_ahead(preview_points(observations))
        bend = np.sqrt(self.lat_accel_mps2 / np.maximum(np.abs(curvature).max(axis=1), 1e-9))
        return np.minimum(self.preferred_speed_mps, bend)

    def force(self, observations: np.ndarray, integral: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(force N, updated integral of the speed error m) for a decision on ``observations``."""
        error = self.target(observations) - observations[:, OBS_V_ETA]
        integral = np.clip(integral + error * DT_S, -20.0, 20.0)
        force = self.kp_n_per_mps * error + self.ki_n_per_m * integral
        force = force + DEFAULT_VEHICLE.resistance_n(observations[:, OBS_V_ETA])
        return force, integral


class DelayedDriver:
    """Shared SB3 machinery: keep the history, perceive o_{k - delay}, hold the start command until
    the first perception, add motor noise; subclasses give :meth:`_decide`."""

    def __init__(self, delay_steps: int, steer_noise_rad: float, force_noise_n: float, seed: int) -> None:
        if isinstance(delay_steps, bool) or not isinstance(delay_steps, int | np.integer) or delay_steps < 0:
            raise ValueError(f"delay_steps must be an int >= 0, got {delay_steps!r}")
        for name, value in (("steer_noise_rad", steer_noise_rad), ("force_noise_n", force_noise_n)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        self.delay_steps = int(delay_steps)
        self.steer_noise_rad = float(steer_noise_rad)
        self.force_noise_n = float(force_noise_n)
        self.seed = int(seed)
        self.params: dict[str, Any] = {
            "delay_steps": self.delay_steps,
            "steer_noise_rad": self.steer_noise_rad,
            "force_noise_n": self.force_noise_n,
        }
        """The driver's true parameters (recorded in a dataset's metadata)."""

    @staticmethod
    def check_positive(**values: float) -> None:
        """ValueError naming the first of ``values`` that is not finite and > 0."""
        for name, value in values.items():
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")

    def initial_state(self, observations: np.ndarray) -> DelayedDriverState:
        obs = np.asarray(observations, dtype=np.float32)
        n = len(obs)
        return DelayedDriverState(
            history=np.repeat(obs[:, None, :], self.delay_steps + 2, axis=1),
            steps=np.zeros(n, dtype=np.int64),
            command=obs[:, COMMAND_SLICE].astype(np.float64),
            memory=np.zeros((n, 4)),
            noise_key=episode_keys(self.seed, obs),
        )

    def predict(
        self,
        observation: np.ndarray,
        state: DelayedDriverState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, DelayedDriverState]:
        """SB3-style: (35,) -> (2,) or (n, 35) -> (n, 2) float32 commands, and the new state."""
        single, batch, state = batched_state(
            observation, state, episode_start, self.initial_state, DelayedDriverState
        )
        history = np.concatenate([batch[:, None, :], state.history[:, :-1]], axis=1)
        command, memory = state.command.copy(), state.memory.copy()
        live = np.flatnonzero(state.steps >= self.delay_steps)
        if live.size:
            seen = history[live, self.delay_steps].astype(np.float64)
            before = history[live, self.delay_steps + 1].astype(np.float64)
            noise = standard_normals(state.noise_key[live], state.steps[live])
            command[live], memory[live] = self._decide(seen, before, command[live], memory[live], noise)
            command[:, 0] = np.clip(command[:, 0], -STEER_LIMIT_RAD, STEER_LIMIT_RAD)
            command[:, 1] = np.clip(command[:, 1], FORCE_MIN_N, FORCE_MAX_N)
        new_state = DelayedDriverState(history, state.steps + 1, command, memory, state.noise_key)
        action = command.astype(np.float32)
        return (action[0] if single else action), new_state

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


def visual_angle(observations: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
    """(n,) rad: the angle, from the car's heading, of the median point ``distance_m`` ahead."""
    point = point_ahead(preview_points(observations), distance_m)
    return np.arctan2(point[:, 1], point[:, 0])


def steady_steering_rad(curvature_per_m: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
    """(n,) rad: the wheel angle that holds ``curvature_per_m`` at ``speed_mps`` in the linear
    single-track model, ``kappa (L + K v^2)`` (L, K of :data:`hcs_gym.dynamics.DEFAULT_VEHICLE`)."""
    vehicle = DEFAULT_VEHICLE
    return curvature_per_m * (vehicle.wheelbase_m + vehicle.understeer_gradient_s2pm * speed_mps**2)


def curvature_window(observations: np.ndarray, start_s: float, end_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The preview's curvature (n, 13), 1/m (:func:`agents.scripted.curvature_ahead`) and the mask
    of its places between ``start_s v`` and ``end_s v`` ahead (v the speed, at least 0)."""
    curvature, distance_m = curvature_ahead(preview_points(observations))
    speed = np.maximum(observations[:, OBS_V_ETA], 0.0)[:, None]
    return curvature, (distance_m >= start_s * speed) & (distance_m <= end_s * speed)
