"""Synthetic tuning drivers: the development set of what is read off recordings.

The delay and deadband estimators (:mod:`agents.imitation.estimation`) and the model-yourself recipe
(:mod:`agents.model_me.training`) are developed and checked on the scripted presets and on these
drivers; the test drivers of :mod:`agents.test_drivers` stay held out. Their control laws differ from
both: no yaw-rate feedback (the presets') and no visual-angle or Stanley law (the test drivers').
Each has a known pure delay ``delay_steps`` (the command of step k is decided from o_{k - delay}),
the test drivers' machinery (:class:`agents.delayed_driver.DelayedDriver`: history, hashed motor
noise, SB3 ``predict``, batches drive like single cars).

* :class:`LaggedPursuitDriver` - pure pursuit toward an aim point ``lookahead_time_s`` ahead, the
  wheel following the wanted angle through a first-order lag of the hands (time constant ``lag_s``);
  a proportional pedal. It changes its command every step.
* :class:`SampledPredictorDriver` - decides only every ``hold_steps`` steps (jittered by up to
  ``jitter_steps``, the clock's phase drawn per episode, so it is not tied to the episode start):
  it predicts where the car will be ``preview_time_s`` ahead from its lateral velocity and yaw rate,
  and moves the wheel by ``gain`` times the angle of the median there from that point (an integrating
  law); a banded on/off pedal (gas, coast, brake) renewed at each decision.

:data:`TUNING_DRIVERS` names four configurations with delays 6, 9, 5 and 12 steps.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.delayed_driver import DelayedDriver, SpeedLoop
from agents.scripted import LaneKeepingDriver, point_ahead, preview_points
from hcs_gym.layout import DT_S, OBS_V_ETA, OBS_V_XI, OBS_YAW_RATE

MIN_PREVIEW_M = 8.0
"""The sampled driver's nearest aim point, m (at low speed ``v T`` would lie under the bonnet)."""
SAMPLED_SPEED = SpeedLoop(preferred_speed_mps=22.0, lat_accel_mps2=3.0)
"""The sampled driver's speed target."""


class LaggedPursuitDriver(DelayedDriver):
    """Pure pursuit through a first-order lag of the hands (module docstring): ``delta_k = delta_{k-1}
    + (1 - exp(-dt / lag_s)) (pursuit(o_{k - delay}) + noise - delta_{k-1})``; the pedal is
    :class:`~agents.scripted.LaneKeepingDriver`'s force plus noise ``force_noise_n``."""

    def __init__(
        self,
        delay_steps: int = 6,
        lookahead_time_s: float = 1.0,
        lag_s: float = 0.15,
        cruise_speed_mps: float = 23.0,
        steer_noise_rad: float = 0.002,
        force_noise_n: float = 80.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.check_positive(lag_s=lag_s)
        self.aim = LaneKeepingDriver(cruise_speed_mps=cruise_speed_mps, lookahead_time_s=lookahead_time_s)
        self.share = 1.0 - float(np.exp(-DT_S / lag_s))
        self.params.update(lookahead_time_s=lookahead_time_s, lag_s=lag_s, cruise_speed_mps=cruise_speed_mps)

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        wanted = self.aim.steering(seen) + self.steer_noise_rad * noise[:, 0]
        steer = command[:, 0] + self.share * (wanted - command[:, 0])
        return np.column_stack([steer, self.aim.force(seen) + self.force_noise_n * noise[:, 1]]), memory


class SampledPredictorDriver(DelayedDriver):
    """A driver who decides every few steps on a predicted lateral error (module docstring).

    At a decision it predicts the car's lateral position ``v_xi T + v r T^2 / 2`` at ``T =
    preview_time_s`` (from o_{k - delay}), takes the angle of the median point ``v T`` (at least
    :data:`MIN_PREVIEW_M`) ahead from there, and adds ``gain`` times it (plus noise
    ``steer_noise_rad``) to the wheel; the next decision comes ``hold_steps`` plus a uniform integer
    in [-jitter, jitter] steps later. Pedal: ``gas_n`` below the
    :class:`~agents.delayed_driver.SpeedLoop` target by more than ``speed_band_mps``, ``brake_n``
    above it by more, else coasting (0 N), renewed at decisions.
    memory[:, 0] steps to the next decision, [:, 1] 1 once the clock has started, [:, 2] pedal mode.
    """

    def __init__(
        self,
        delay_steps: int = 9,
        hold_steps: int = 4,
        jitter_steps: int = 0,
        preview_time_s: float = 0.9,
        gain: float = 0.25,
        speed: SpeedLoop = SAMPLED_SPEED,
        speed_band_mps: float = 1.0,
        gas_n: float = 1500.0,
        brake_n: float = -2500.0,
        steer_noise_rad: float = 0.001,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, 0.0, seed)
        if not (hold_steps >= 1 and 0 <= jitter_steps < hold_steps):
            raise ValueError(
                f"need hold_steps >= 1 and 0 <= jitter_steps < hold_steps, got {hold_steps}, {jitter_steps}"
            )
        self.hold, self.jitter = int(hold_steps), int(jitter_steps)
        self.preview_time_s, self.gain, self.speed = float(preview_time_s), float(gain), speed
        self.speed_band_mps, self.gas_n, self.brake_n = float(speed_band_mps), float(gas_n), float(brake_n)
        self.params.update(hold_steps=hold_steps, jitter_steps=jitter_steps, preview_time_s=preview_time_s)
        self.params.update(
            gain=gain, speed=vars(speed), speed_band_mps=speed_band_mps, gas_n=gas_n, brake_n=brake_n
        )

    def _draw(self, noise: np.ndarray, spread: int) -> np.ndarray:
        """(n,) integers uniform in [0, spread] from standard normals (their normal CDF)."""
        from scipy.special import ndtr

        return np.minimum(np.floor(ndtr(noise) * (spread + 1)), spread)

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        starting = memory[:, 1] == 0.0
        memory[starting, 0] = self._draw(noise[starting, 1], self.hold - 1)  # the clock's phase
        memory[starting, 1] = 1.0
        deciding = memory[:, 0] <= 0.0
        memory[:, 0] -= 1.0
        if not deciding.any():
            return command, memory
        obs = seen[deciding]
        speed = np.maximum(obs[:, OBS_V_ETA], 0.0)
        horizon = self.preview_time_s
        lateral = obs[:, OBS_V_XI] * horizon + 0.5 * speed * obs[:, OBS_YAW_RATE] * horizon**2
        point = point_ahead(preview_points(obs), np.maximum(speed * horizon, MIN_PREVIEW_M))
        angle = np.arctan2(point[:, 1] - lateral, point[:, 0])
        command[deciding, 0] += self.gain * angle + self.steer_noise_rad * noise[deciding, 0]
        excess = speed - self.speed.target(obs)
        mode = memory[deciding, 2]
        mode = np.where(
            excess < -self.speed_band_mps, 1.0, np.where(excess > self.speed_band_mps, -1.0, mode)
        )
        mode = np.where(((mode == 1.0) & (excess >= 0.0)) | ((mode == -1.0) & (excess <= 0.0)), 0.0, mode)
        memory[deciding, 2] = mode
        command[deciding, 1] = np.select([mode == 1.0, mode == -1.0], [self.gas_n, self.brake_n], 0.0)
        spread = self._draw(noise[deciding, 1], 2 * self.jitter) - self.jitter
        memory[deciding, 0] = self.hold - 1 + spread
        return command, memory


TUNING_DRIVERS: dict[str, tuple[type[DelayedDriver], dict[str, Any]]] = {
    "lagged_pursuit": (LaggedPursuitDriver, {"delay_steps": 6}),
    "sampled": (
        SampledPredictorDriver,
        {"delay_steps": 9, "hold_steps": 4, "gain": 0.08, "preview_time_s": 1.2},
    ),
    "jittered": (SampledPredictorDriver, {"delay_steps": 5, "hold_steps": 6, "jitter_steps": 2, "gain": 0.3}),
    "slow_hands": (LaggedPursuitDriver, {"delay_steps": 12, "lag_s": 0.3, "lookahead_time_s": 1.4}),
}
"""The tuning drivers by name: (law, parameters) - known delays 6, 9, 5 and 12 steps."""


def make_tuning_driver(name: str, seed: int = 0) -> DelayedDriver:
    """Tuning driver ``name`` (:data:`TUNING_DRIVERS`) with motor-noise seed ``seed``."""
    if name not in TUNING_DRIVERS:
        raise ValueError(f"unknown tuning driver {name!r}; tuning drivers: {', '.join(TUNING_DRIVERS)}")
    law, params = TUNING_DRIVERS[name]
    return law(seed=seed, **params)
