"""Scripted drivers for HCSDriving-v0, with Stable-Baselines3's ``predict`` interface.

:class:`LaneKeepingDriver` is a plain, deterministic controller: pure-pursuit steering on the
observation's preview points and a speed controller that slows for the bends ahead. The demo and
the env's tests use it; human-like drivers (style, delay, granularity) build on its two control laws
(:meth:`LaneKeepingDriver.steering` and :meth:`LaneKeepingDriver.force`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hcs_gym.dynamics import DEFAULT_VEHICLE, VehicleParams
from hcs_gym.env import (
    FORCE_MAX_N,
    FORCE_MIN_N,
    N_PREVIEW,
    OBS_SIZE,
    PREVIEW_SPACING_M,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
    STEER_LIMIT_RAD,
)

_V_ETA = 1  # observation index of the longitudinal velocity


def preview_points(observations: np.ndarray) -> np.ndarray:
    """(n, 15, 2) body-frame preview points (x forward, y left) of a batch of observations."""
    return np.stack([observations[:, PREVIEW_X_SLICE], observations[:, PREVIEW_Y_SLICE]], axis=-1)


def point_ahead(points: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
    """(n, 2) median point ``distance_m`` ahead along the median, interpolating the preview points
    (point j lies j * 100/15 m ahead; distances outside [100/15, 100] m are clamped)."""
    position = np.clip(distance_m / PREVIEW_SPACING_M - 1.0, 0.0, N_PREVIEW - 1.0)
    lower = np.minimum(position.astype(np.int64), N_PREVIEW - 2)
    frac = (position - lower)[:, None]
    rows = np.arange(points.shape[0])
    return (1.0 - frac) * points[rows, lower] + frac * points[rows, lower + 1]


def curvature_ahead(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Curvature (1/m) of the median along the preview, from the turn between successive chords.

    Returns ``(curvature (n, 13), distance_m (13,))``: the chord from point j to j+1 turning into the
    next one, an estimate that is exact on arcs, placed at the arc length of point j+1.
    """
    chords = np.diff(points, axis=1)
    headings = np.arctan2(chords[..., 1], chords[..., 0])
    turn = np.angle(np.exp(1j * np.diff(headings, axis=1)))
    distance = PREVIEW_SPACING_M * np.arange(2, N_PREVIEW)
    return turn / PREVIEW_SPACING_M, distance


class LaneKeepingDriver:
    """Pure-pursuit steering and a curvature-aware speed controller.

    Steering: aim at the median point ``lookahead_time_s * v`` ahead (at least ``min_lookahead_m``),
    take the pure-pursuit curvature ``2 y / (x^2 + y^2)`` of the arc to it, and steer
    ``atan(kappa (L + K v^2))`` - the steady-state angle that yields that curvature for a car with
    wheelbase L and understeer gradient K (:class:`~hcs_gym.dynamics.VehicleParams`).

    Speed: the target is ``cruise_speed_mps``, lowered so that every preview point can be reached
    braking at ``brake_decel_mps2`` with the speed whose lateral acceleration on the curvature there
    is ``lat_accel_limit_mps2``; the force is ``m * speed_gain_per_s * (target - v)`` plus drag and
    rolling resistance, within the article's force limits.
    """

    def __init__(
        self,
        cruise_speed_mps: float = 22.0,
        lat_accel_limit_mps2: float = 4.0,
        brake_decel_mps2: float = 3.0,
        lookahead_time_s: float = 0.8,
        min_lookahead_m: float = 8.0,
        speed_gain_per_s: float = 1.0,
        vehicle: VehicleParams = DEFAULT_VEHICLE,
    ) -> None:
        for name, value in (
            ("cruise_speed_mps", cruise_speed_mps),
            ("lat_accel_limit_mps2", lat_accel_limit_mps2),
            ("brake_decel_mps2", brake_decel_mps2),
            ("lookahead_time_s", lookahead_time_s),
            ("min_lookahead_m", min_lookahead_m),
            ("speed_gain_per_s", speed_gain_per_s),
        ):
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"LaneKeepingDriver {name} must be finite and > 0, got {value!r}")
        self.cruise_speed_mps = float(cruise_speed_mps)
        self.lat_accel_limit_mps2 = float(lat_accel_limit_mps2)
        self.brake_decel_mps2 = float(brake_decel_mps2)
        self.lookahead_time_s = float(lookahead_time_s)
        self.min_lookahead_m = float(min_lookahead_m)
        self.speed_gain_per_s = float(speed_gain_per_s)
        self.vehicle = vehicle

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style: observation (35,) -> action (2,), or (n, 35) -> (n, 2), float32; ``state`` is
        passed through (the driver has no memory)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[1] != OBS_SIZE:
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (n, {OBS_SIZE}), got {obs.shape}")
        action = np.column_stack([self.steering(batch), self.force(batch)]).astype(np.float32)
        return (action[0] if single else action), state

    def steering(self, observations: np.ndarray) -> np.ndarray:
        """(n,) steering angle, rad, of a batch of observations."""
        speed = np.maximum(observations[:, _V_ETA], 0.0)
        lookahead = np.maximum(self.lookahead_time_s * speed, self.min_lookahead_m)
        aim = point_ahead(preview_points(observations), lookahead)
        curvature = 2.0 * aim[:, 1] / np.maximum(np.sum(aim * aim, axis=1), 1e-6)
        gain = self.vehicle.wheelbase_m + self.vehicle.understeer_gradient_s2pm * speed**2
        return np.clip(np.arctan(curvature * gain), -STEER_LIMIT_RAD, STEER_LIMIT_RAD)

    def target_speed(self, observations: np.ndarray) -> np.ndarray:
        """(n,) speed, m/s, the driver wants now given the bends in the preview."""
        curvature, distance = curvature_ahead(preview_points(observations))
        bend_speed_sq = self.lat_accel_limit_mps2 / np.maximum(np.abs(curvature), 1e-9)
        reachable = np.sqrt(bend_speed_sq + 2.0 * self.brake_decel_mps2 * distance)
        return np.minimum(self.cruise_speed_mps, reachable.min(axis=1))

    def force(self, observations: np.ndarray) -> np.ndarray:
        """(n,) front-tyre force, N, of a batch of observations."""
        speed = observations[:, _V_ETA]
        error = self.target_speed(observations) - speed
        force = self.vehicle.mass_kg * self.speed_gain_per_s * error + self.vehicle.resistance_n(speed)
        return np.clip(force, FORCE_MIN_N, FORCE_MAX_N)
