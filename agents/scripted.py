"""Scripted drivers for HCSDriving-v0, with Stable-Baselines3's ``predict`` interface.

:class:`LaneKeepingDriver` is a plain, deterministic controller: pure-pursuit steering on the
observation's preview points and a speed controller that slows for the bends ahead. The demo and
the env's tests use it.

:class:`HumanLikeDriver` builds a synthetic human on its two control laws, with the article's
unknowns as known parameters (:class:`DriverParams`: control delay, granularity, controller order,
preview distance, preferred speed, comfortable lateral acceleration, motor noise, smooth or abrupt
style), so that tests and input selection can check that they are recovered from its recordings.
:data:`PRESETS` names five of them (:func:`preset`):

* ``stan`` - calm and smooth, like the article's Stan (Fig. 5; n_s = n_c = 2);
* ``oliver`` - fast and abrupt, like Oliver (on/off pedals, dead-band steering; n_s = n_c = 10);
* ``nora`` - cautious: slow, long reaction time, far preview, very smooth;
* ``tom`` and ``tim`` - the matched pair: the same speed law, preview and noise (so nearly the same
  speed, steering and force distributions), but tom reacts in 3 steps with a new command every
  step and smooth steering, tim in 12 steps with a command every 8 steps and abrupt corrections.

Parameters are our choices (the article characterises its drivers only qualitatively, by average
speed - 56 vs 72 mph - and by the history lengths their models needed); each preset completes every
one of 200 generated 2 km roads (``experiments/driver_presets.py`` measures 40).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal, NamedTuple, TypeVar

import numpy as np

from hcs_gym.checks import check_non_negative_int, check_positive_int
from hcs_gym.dynamics import DEFAULT_VEHICLE, VehicleParams
from hcs_gym.hashing import GOLDEN_GAMMA, splitmix64, unit_floats
from hcs_gym.layout import (
    COMMAND_SLICE,
    DT_S,
    FORCE_MAX_N,
    FORCE_MIN_N,
    N_PREVIEW,
    OBS_SIZE,
    OBS_V_ETA,
    OBS_YAW_RATE,
    PREVIEW_SPACING_M,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
    STEER_LIMIT_RAD,
)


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

    def pursuit_curvature(self, observations: np.ndarray) -> np.ndarray:
        """(n,) curvature, 1/m, of the pure-pursuit arc to the aim point of a batch of observations."""
        speed = np.maximum(observations[:, OBS_V_ETA], 0.0)
        lookahead = np.maximum(self.lookahead_time_s * speed, self.min_lookahead_m)
        aim = point_ahead(preview_points(observations), lookahead)
        return 2.0 * aim[:, 1] / np.maximum(np.sum(aim * aim, axis=1), 1e-6)

    def steering_for(self, curvature: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
        """(n,) steady-state steering angle, rad, that drives ``curvature`` at ``speed_mps`` (unclipped)."""
        gain = (
            self.vehicle.wheelbase_m + self.vehicle.understeer_gradient_s2pm * np.maximum(speed_mps, 0.0) ** 2
        )
        return np.arctan(curvature * gain)

    def steering(self, observations: np.ndarray) -> np.ndarray:
        """(n,) steering angle, rad, of a batch of observations."""
        delta = self.steering_for(self.pursuit_curvature(observations), observations[:, OBS_V_ETA])
        return np.clip(delta, -STEER_LIMIT_RAD, STEER_LIMIT_RAD)

    def target_speed(self, observations: np.ndarray) -> np.ndarray:
        """(n,) speed, m/s, the driver wants now given the bends in the preview."""
        curvature, distance = curvature_ahead(preview_points(observations))
        bend_speed_sq = self.lat_accel_limit_mps2 / np.maximum(np.abs(curvature), 1e-9)
        reachable = np.sqrt(bend_speed_sq + 2.0 * self.brake_decel_mps2 * distance)
        return np.minimum(self.cruise_speed_mps, reachable.min(axis=1))

    def force(self, observations: np.ndarray) -> np.ndarray:
        """(n,) front-tyre force, N, of a batch of observations."""
        speed = observations[:, OBS_V_ETA]
        error = self.target_speed(observations) - speed
        force = self.vehicle.mass_kg * self.speed_gain_per_s * error + self.vehicle.resistance_n(speed)
        return np.clip(force, FORCE_MIN_N, FORCE_MAX_N)


# --- human-like drivers --------------------------------------------------------------------------
PedalStyle = Literal["proportional", "on_off"]


State = TypeVar("State", bound=tuple)


def batched_state(
    observation: np.ndarray,
    state: tuple | None,
    episode_start: np.ndarray | None,
    initial_state: Callable[[np.ndarray], State],
    state_type: Callable[..., State],
) -> tuple[bool, np.ndarray, State]:
    """The SB3 ``predict`` preamble of a per-car driver: (whether one observation was given, the (n, 35)
    float32 batch, the per-car state) - fresh for every car when ``state`` is None, else ``state`` (a
    plain tuple from SB3 is accepted) with the cars marked in ``episode_start`` restarted."""
    obs = np.asarray(observation, dtype=np.float32)
    single = obs.ndim == 1
    batch = obs[None, :] if single else obs
    if batch.ndim != 2 or batch.shape[1] != OBS_SIZE:
        raise ValueError(f"observation must have shape ({OBS_SIZE},) or (n, {OBS_SIZE}), got {obs.shape}")
    n = len(batch)
    if state is None:
        return single, batch, initial_state(batch)
    state = state_type(*state)
    if len(state[0]) != n:
        raise ValueError(f"state is for {len(state[0])} cars, the observation for {n}")
    starting = (
        np.zeros(n, bool)
        if episode_start is None
        else np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
    )
    if starting.any():
        fresh = initial_state(batch)
        state = state_type(
            *(
                np.where(starting.reshape((n,) + (1,) * (old.ndim - 1)), new, old)
                for old, new in zip(state, fresh, strict=True)
            )
        )
    return single, batch, state


def standard_normals(keys: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(n, 2) independent N(0, 1) draws, a pure function of (key, step): Box-Muller on hashed counters."""
    counters = steps.astype(np.uint64) * np.uint64(4)
    u = [unit_floats(splitmix64(keys + (counters + np.uint64(j + 1)) * GOLDEN_GAMMA)) for j in range(4)]
    radius = np.sqrt(-2.0 * np.log1p(-np.stack([u[0], u[2]], axis=1)))
    return radius * np.cos(2.0 * np.pi * np.stack([u[1], u[3]], axis=1))


def episode_keys(seed: int, first_observations: np.ndarray) -> np.ndarray:
    """(n,) noise keys: a hash of the driver's seed and the bits of each episode's first observation."""
    bits = np.ascontiguousarray(first_observations, dtype=np.float32).view(np.uint32).astype(np.uint64)
    keys = splitmix64(np.full(len(bits), np.uint64(seed & 0xFFFFFFFFFFFFFFFF), dtype=np.uint64))
    for column in bits.T:
        keys = splitmix64(keys ^ column)
    return keys


def _extrapolation_weights(order: int, spacing_s: float, horizon_s: float) -> np.ndarray:
    """Weights w with ``w @ samples`` = the least-squares line through ``order`` samples spaced
    ``spacing_s`` apart (newest first), evaluated ``horizon_s`` after the newest; order 1 → [1]."""
    if order == 1:
        return np.ones(1)
    times = -spacing_s * np.arange(order)
    fit = np.linalg.pinv(np.column_stack([np.ones(order), times]))  # (2, order): intercept, slope
    return fit[0] + horizon_s * fit[1]


@dataclass(frozen=True)
class DriverParams:
    """The true parameters of a :class:`HumanLikeDriver` (units in the names).

    The article's unknowns (eq. 11): ``delay_steps`` (control delay: the command of step k is decided
    from the observation of step k - delay), ``tau_steps`` (granularity: a new command every tau
    steps, held in between) and ``order`` (how many past states, tau apart, the steering law uses).
    Perception and preference: the aim point lies ``lookahead_time_s * speed`` ahead (at least
    ``min_lookahead_m``) - the preview distance; ``preferred_speed_mps``, the comfortable lateral
    acceleration ``lat_accel_mps2`` and the planned braking ``brake_decel_mps2`` set the speed.
    Motor noise: Gaussian, standard deviations ``steer_noise_rad`` and ``force_noise_n``, drawn at each
    decision. Style: ``steer_smoothing_s`` (first-order lag of the steering, 0 = none) and
    ``steer_deadband_rad`` (corrections smaller than this are not made; larger ones are made at once:
    abrupt steering, 0 = continuous); ``pedal`` "proportional" or "on_off" (full gas
    ``on_off_gas_n``, coasting at 0 N or braking ``on_off_brake_n``, switched when the speed leaves
    the band ``speed_band_mps`` around the target).
    """

    delay_steps: int = 0
    tau_steps: int = 1
    order: int = 1
    lookahead_time_s: float = 1.0
    min_lookahead_m: float = 8.0
    preferred_speed_mps: float = 22.0
    lat_accel_mps2: float = 3.0
    brake_decel_mps2: float = 3.0
    speed_gain_per_s: float = 0.5
    yaw_gain_s: float = 0.05
    steer_noise_rad: float = 0.0
    force_noise_n: float = 0.0
    steer_smoothing_s: float = 0.0
    steer_deadband_rad: float = 0.0
    pedal: PedalStyle = "proportional"
    on_off_gas_n: float = 3000.0
    on_off_brake_n: float = -5000.0
    speed_band_mps: float = 1.5

    def __post_init__(self) -> None:
        check_non_negative_int(self.delay_steps, "DriverParams.delay_steps")
        check_positive_int(self.tau_steps, "DriverParams.tau_steps")
        check_positive_int(self.order, "DriverParams.order")
        for name in (
            "lookahead_time_s",
            "min_lookahead_m",
            "preferred_speed_mps",
            "lat_accel_mps2",
            "brake_decel_mps2",
            "speed_gain_per_s",
            "speed_band_mps",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"DriverParams.{name} must be finite and > 0, got {value!r}")
        for name in (
            "yaw_gain_s",
            "steer_noise_rad",
            "force_noise_n",
            "steer_smoothing_s",
            "steer_deadband_rad",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"DriverParams.{name} must be finite and >= 0, got {value!r}")
        if self.pedal not in ("proportional", "on_off"):
            raise ValueError(f"DriverParams.pedal must be 'proportional' or 'on_off', got {self.pedal!r}")
        if not (0.0 < self.on_off_gas_n <= FORCE_MAX_N and FORCE_MIN_N <= self.on_off_brake_n < 0.0):
            raise ValueError(
                f"DriverParams on/off pedal forces must lie in (0, {FORCE_MAX_N}] and [{FORCE_MIN_N}, 0), "
                f"got {self.on_off_gas_n}, {self.on_off_brake_n}"
            )

    @property
    def history_steps(self) -> int:
        """Observations the driver keeps: the delayed one and ``order - 1`` more, tau apart."""
        return self.delay_steps + (self.order - 1) * self.tau_steps + 1

    @property
    def smooth(self) -> bool:
        """Whether the style is smooth (proportional pedal, no steering dead band)."""
        return self.pedal == "proportional" and self.steer_deadband_rad == 0.0


class DriverState(NamedTuple):
    """Per-car memory of a :class:`HumanLikeDriver`, carried in SB3's ``state`` (n cars)."""

    history: np.ndarray
    """(n, history_steps, 35) float32: o_k, o_{k-1}, ... (the first observation repeated before it)."""
    steps: np.ndarray
    """(n,) int64: steps driven in this episode."""
    command: np.ndarray
    """(n, 2) float64: the command being held, (delta_rad, P_f_N)."""
    pedal: np.ndarray
    """(n,) int8: on/off pedal mode, 1 gas, 0 coasting, -1 brake."""
    noise_key: np.ndarray
    """(n,) uint64: key of this episode's motor noise."""


class HumanLikeDriver:
    """A synthetic human driver with known control delay, granularity, order, preview, speed, noise, style.

    Built on :class:`LaneKeepingDriver`'s two laws. At step k (counted from the episode's start):

    * before ``delay_steps`` have passed the first observation has not been "perceived" yet and the
      driver holds the command it started with (the observation's previous command, 0 at reset);
    * at steps k = delay + j * tau it decides from the observation o_{k - delay}: steering
      ``atan(kappa (L + K v^2)) + yaw_gain_s (v kappa - r_hat)`` - pure pursuit on the aim point plus
      yaw-rate feedback, where ``r_hat`` extrapolates the least-squares line through the last
      ``order`` yaw rates (tau apart) over the delay, the way a driver anticipates with a longer
      memory (order 1: the perceived yaw rate itself) - and the force of the speed law (proportional,
      or on/off with a hysteresis band); then adds its motor noise and applies its style (smoothing
      lag, dead band);
    * in between it holds its command (tau steps per command).

    Motor noise is a pure function of ``seed``, the episode's first observation and the step, so a
    driver reproduces an episode exactly and car i of a batch drives like a single car.
    ``deterministic`` is accepted for SB3 compatibility: the seeded noise is part of the driver
    (zero the noise parameters for a noiseless one). ``params`` holds the true parameters.
    """

    def __init__(self, params: DriverParams, seed: int = 0, vehicle: VehicleParams = DEFAULT_VEHICLE) -> None:
        if not isinstance(params, DriverParams):
            raise ValueError(f"params must be DriverParams, got {type(params).__name__}")
        self.params = params
        self.seed = int(seed)
        self.base = LaneKeepingDriver(
            cruise_speed_mps=params.preferred_speed_mps,
            lat_accel_limit_mps2=params.lat_accel_mps2,
            brake_decel_mps2=params.brake_decel_mps2,
            lookahead_time_s=params.lookahead_time_s,
            min_lookahead_m=params.min_lookahead_m,
            speed_gain_per_s=params.speed_gain_per_s,
            vehicle=vehicle,
        )
        self._yaw_weights = _extrapolation_weights(
            params.order, params.tau_steps * DT_S, params.delay_steps * DT_S
        )
        self._yaw_rows = params.delay_steps + params.tau_steps * np.arange(params.order)
        self._smoothing = (
            1.0 - np.exp(-params.tau_steps * DT_S / params.steer_smoothing_s)
            if params.steer_smoothing_s > 0.0
            else 1.0
        )

    def initial_state(self, observations: np.ndarray) -> DriverState:
        """Fresh memory for cars whose episodes start with ``observations`` (n, 35)."""
        obs = np.asarray(observations, dtype=np.float32)
        n = len(obs)
        return DriverState(
            history=np.repeat(obs[:, None, :], self.params.history_steps, axis=1),
            steps=np.zeros(n, dtype=np.int64),
            command=obs[:, COMMAND_SLICE].astype(np.float64),
            pedal=np.zeros(n, dtype=np.int8),
            noise_key=episode_keys(self.seed, obs),
        )

    def predict(
        self,
        observation: np.ndarray,
        state: DriverState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, DriverState]:
        """SB3-style: (35,) → (2,) or (n, 35) → (n, 2) float32 commands, and the new per-car state.

        Cars with ``episode_start`` True (and all cars when ``state`` is None) start afresh.
        """
        single, batch, state = batched_state(
            observation, state, episode_start, self.initial_state, DriverState
        )
        history = np.concatenate([batch[:, None, :], state.history[:, :-1]], axis=1)
        command, pedal = state.command.copy(), state.pedal.copy()
        p = self.params
        lag = state.steps - p.delay_steps
        deciding = np.flatnonzero((lag >= 0) & (lag % p.tau_steps == 0))
        if deciding.size:
            command[deciding], pedal[deciding] = self._decide(
                history[deciding],
                command[deciding],
                pedal[deciding],
                state.noise_key[deciding],
                state.steps[deciding],
            )
        new_state = DriverState(history, state.steps + 1, command, pedal, state.noise_key)
        action = command.astype(np.float32)
        return (action[0] if single else action), new_state

    def _decide(
        self, history: np.ndarray, held: np.ndarray, pedal: np.ndarray, keys: np.ndarray, steps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """New commands (m, 2) and pedal modes (m,) of the cars deciding now."""
        p = self.params
        seen = history[:, p.delay_steps].astype(np.float64)
        speed = seen[:, OBS_V_ETA]
        noise = standard_normals(keys, steps)
        curvature = self.base.pursuit_curvature(seen)
        yaw_rate = history[:, self._yaw_rows, OBS_YAW_RATE].astype(np.float64) @ self._yaw_weights
        steer = (
            self.base.steering_for(curvature, speed)
            + p.yaw_gain_s * (speed * curvature - yaw_rate)
            + p.steer_noise_rad * noise[:, 0]
        )
        steer = held[:, 0] + self._smoothing * (steer - held[:, 0])
        if p.steer_deadband_rad > 0.0:
            steer = np.where(np.abs(steer - held[:, 0]) > p.steer_deadband_rad, steer, held[:, 0])
        if p.pedal == "proportional":
            force = self.base.force(seen) + p.force_noise_n * noise[:, 1]
        else:
            excess = speed - self.base.target_speed(seen)
            pedal = np.where(excess < -p.speed_band_mps, 1, np.where(excess > p.speed_band_mps, -1, pedal))
            pedal = np.where(((pedal == 1) & (excess >= 0.0)) | ((pedal == -1) & (excess <= 0.0)), 0, pedal)
            level = np.select([pedal == 1, pedal == -1], [p.on_off_gas_n, p.on_off_brake_n], 0.0)
            force = level + (pedal != 0) * p.force_noise_n * noise[:, 1]
        command = np.column_stack(
            [np.clip(steer, -STEER_LIMIT_RAD, STEER_LIMIT_RAD), np.clip(force, FORCE_MIN_N, FORCE_MAX_N)]
        )
        return command, pedal.astype(np.int8)


PRESETS: Mapping[str, DriverParams] = MappingProxyType(
    {
        # calm and smooth, like the article's Stan (56 mph on its roads; n_s = n_c = 2)
        "stan": DriverParams(
            delay_steps=8,
            tau_steps=2,
            order=2,
            lookahead_time_s=1.4,
            preferred_speed_mps=26.0,
            lat_accel_mps2=2.5,
            brake_decel_mps2=2.5,
            steer_smoothing_s=0.2,
            steer_noise_rad=0.001,
            force_noise_n=80.0,
        ),
        # fast and abrupt, like Oliver (72 mph; on/off pedals, sharp corrections; n_s = n_c = 10)
        "oliver": DriverParams(
            delay_steps=5,
            tau_steps=5,
            order=10,
            lookahead_time_s=1.0,
            preferred_speed_mps=33.0,
            lat_accel_mps2=5.0,
            brake_decel_mps2=4.0,
            steer_deadband_rad=0.012,
            pedal="on_off",
            on_off_gas_n=4000.0,
            on_off_brake_n=-6000.0,
            steer_noise_rad=0.003,
            force_noise_n=200.0,
        ),
        # cautious: slow, long reaction time, far preview, very smooth
        "nora": DriverParams(
            delay_steps=12,
            tau_steps=1,
            order=3,
            lookahead_time_s=1.8,
            preferred_speed_mps=20.0,
            lat_accel_mps2=2.0,
            brake_decel_mps2=2.0,
            steer_smoothing_s=0.35,
            steer_noise_rad=0.001,
            force_noise_n=60.0,
        ),
        # tom and tim: the same speed, preview and noise - nearly the same speed, steering and force
        # distributions - but tom is quick, fine-grained and smooth, tim slow, coarse and abrupt
        "tom": DriverParams(
            delay_steps=3,
            tau_steps=1,
            order=2,
            lookahead_time_s=1.2,
            preferred_speed_mps=28.0,
            lat_accel_mps2=3.5,
            brake_decel_mps2=3.0,
            steer_smoothing_s=0.1,
            steer_noise_rad=0.002,
            force_noise_n=150.0,
        ),
        "tim": DriverParams(
            delay_steps=12,
            tau_steps=8,
            order=6,
            lookahead_time_s=1.2,
            preferred_speed_mps=28.0,
            lat_accel_mps2=3.5,
            brake_decel_mps2=3.0,
            steer_deadband_rad=0.006,
            steer_noise_rad=0.002,
            force_noise_n=150.0,
        ),
    }
)


def preset(name: str, seed: int = 0) -> HumanLikeDriver:
    """The human-like driver of preset ``name`` with motor-noise seed ``seed``."""
    if name not in PRESETS:
        raise ValueError(f"unknown driver preset {name!r}; known presets: {', '.join(PRESETS)}")
    return HumanLikeDriver(PRESETS[name], seed=seed)
