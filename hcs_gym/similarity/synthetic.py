"""Driving-like synthetic trajectories (states + on-off commands) for benchmarks and tests.

Not a vehicle simulation (that is :mod:`hcs_gym.env`): a cheap, vectorised generator whose signals
have the character the similarity measure must handle — smooth states, sharply discontinuous
commands — with a known "style", so different styles must come out dissimilar and two draws of
the same style similar. Columns follow the shared trajectory layout: ``v_xi`` (m/s), ``v_eta`` (m/s),
``theta_dot`` (rad/s), ``delta`` (rad), ``P_f`` (N), one row per 0.02 s step.

Model: road curvature is low-pass filtered noise (m^-1); steering follows the curvature through the
wheelbase (Ackermann) plus filtered motor noise, optionally held in keyboard-like steps; the force
switches between throttle, coasting and braking with exponentially distributed hold times; speed
responds to the force through a linearised drag about the style's cruising speed; yaw rate and
lateral velocity follow the kinematic single-track model through a first-order lag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

WHEELBASE_M = 2.54
REAR_AXLE_TO_CG_M = 1.47
MASS_KG = 1715.0


@dataclass(frozen=True)
class DrivingStyle:
    """Parameters of a synthetic driver.

    Attributes:
        speed_mps: cruising speed.
        steer_noise_rad: standard deviation of the filtered steering noise.
        steer_step_rad: steering held in steps of this size (keyboard taps); 0 = continuous.
        throttle_n, brake_n: force levels of the on-off accelerator and brake.
        hold_s: mean duration of one force level.
        brake_fraction: probability that a new force level is braking (else throttle / coasting).
        curvature_per_m: standard deviation of the road's curvature.
    """

    speed_mps: float = 25.0
    steer_noise_rad: float = 0.004
    steer_step_rad: float = 0.0
    throttle_n: float = 1200.0
    brake_n: float = -2500.0
    hold_s: float = 1.5
    brake_fraction: float = 0.15
    curvature_per_m: float = 0.004


CALM = DrivingStyle()
"""A smooth driver in the spirit of the article's "Stan" (56 mph, calm)."""
AGGRESSIVE = DrivingStyle(
    speed_mps=32.0,
    steer_noise_rad=0.01,
    steer_step_rad=0.015,
    throttle_n=4000.0,
    brake_n=-8000.0,
    hold_s=0.4,
    brake_fraction=0.35,
)
"""A faster driver with discontinuous, bang-bang commands in the spirit of "Oliver" (72 mph)."""


def _lowpass(signal: np.ndarray, time_constant_s: float, dt_s: float) -> np.ndarray:
    """First-order lag with unit DC gain, along axis 0."""
    a = np.exp(-dt_s / time_constant_s)
    return lfilter([1.0 - a], [1.0, -a], signal, axis=0)


def _on_off_force(n_samples: int, style: DrivingStyle, dt_s: float, rng: np.random.Generator) -> np.ndarray:
    """Piecewise-constant force: throttle / coast / brake levels with exponential hold times."""
    n_segments = int(n_samples * dt_s / style.hold_s) + 8
    while True:
        holds = np.maximum(1, np.round(rng.exponential(style.hold_s / dt_s, n_segments))).astype(int)
        if holds.sum() >= n_samples:
            break
        n_segments *= 2
    pick = rng.random(n_segments)
    coast = (1.0 - style.brake_fraction) / 2.0
    levels = np.where(
        pick < style.brake_fraction,
        style.brake_n,
        np.where(pick < style.brake_fraction + coast, 0.0, style.throttle_n),
    )
    return np.repeat(levels, holds)[:n_samples]


def synthetic_trajectory(
    n_samples: int,
    style: DrivingStyle = CALM,
    random_state: int | np.random.Generator | None = None,
    dt_s: float = 0.02,
) -> np.ndarray:
    """A (n_samples, 5) driving-like trajectory ``[v_xi, v_eta, theta_dot, delta, P_f]`` in SI units."""
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples}")
    rng = np.random.default_rng(random_state)
    curvature = (
        style.curvature_per_m
        * _lowpass(rng.standard_normal(n_samples), 4.0, dt_s)
        / np.sqrt(dt_s / (2 * 4.0))
    )
    motor = style.steer_noise_rad * _lowpass(rng.standard_normal(n_samples), 0.3, dt_s) / np.sqrt(dt_s / 0.6)
    steer = WHEELBASE_M * curvature + motor
    if style.steer_step_rad > 0:
        steer = style.steer_step_rad * np.round(steer / style.steer_step_rad)
    steer = np.clip(steer, -0.2, 0.2)
    force = _on_off_force(n_samples, style, dt_s, rng)
    # linearised drag about the cruising speed: time constant ~ 10 s
    speed = style.speed_mps + lfilter([dt_s / MASS_KG], [1.0, -(1.0 - dt_s / 10.0)], force - force.mean())
    yaw_rate = _lowpass(speed * np.tan(steer) / WHEELBASE_M, 0.15, dt_s)
    lateral = _lowpass(REAR_AXLE_TO_CG_M * yaw_rate - 0.05 * speed * steer, 0.1, dt_s)
    lateral += 0.01 * rng.standard_normal(n_samples)
    return np.column_stack([lateral, speed, yaw_rate, steer, force])
