"""Synthetic drivers whose control laws differ from the presets', and populations of "people" built on them.

The presets of :mod:`agents.scripted` all steer by pure pursuit with yaw feedback and hold white-noise
perturbed commands. The laws here are built differently, to test the similarity measure on drivers it
was not tuned on:

* :class:`PreviewDriver` - linear-quadratic preview control: steering from the estimated lateral offset
  and heading error of the car on the median (feedback gains) plus a feed-forward sum of the curvatures
  ahead weighted by a decaying preview kernel; a PI speed law; coloured (AR(1)) motor noise.
* :class:`PredictiveDriver` - model-predictive: every ``replan_s`` it tries a small set of steering
  changes on a kinematic single-track model over ``horizon_s`` and keeps the one of least squared
  distance to the median; the force is one of a few discrete pedal levels, picked the same way.
* :class:`KeyboardDriver` - bang-bang keys: a steering key is pressed or released after a lognormal
  reaction time when the wanted steering (pure pursuit) leaves or enters a band; while a key is held
  the steering ramps at ``ramp_radps``, otherwise it returns to centre at ``centre_radps``; gas and
  brake keys switch fixed forces on and off.

Each is an SB3-style policy, ``predict(obs, state, episode_start, deterministic) -> (action, state)``,
on one HCSDriving-v0 observation (35,); the per-episode memory and the noise generator travel in
``state``. :data:`POPULATIONS` names populations of six people, each a law with its own parameters
drawn from the population's ranges (:func:`population`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from agents.scripted import DriverParams, HumanLikeDriver, LaneKeepingDriver, curvature_ahead, preview_points
from hcs_gym.dynamics import DEFAULT_VEHICLE, VehicleParams
from hcs_gym.layout import (
    DT_S,
    FORCE_MAX_N,
    FORCE_MIN_N,
    OBS_SIZE,
    OBS_STEER,
    OBS_V_ETA,
    STEER_LIMIT_RAD,
)
from hcs_gym.similarity_study.people import CommandLog


def _single(observation: np.ndarray) -> np.ndarray:
    obs = np.asarray(observation, dtype=np.float64)
    if obs.shape != (OBS_SIZE,):
        raise ValueError(f"observation must have shape ({OBS_SIZE},) (one car), got {obs.shape}")
    return obs


def median_pose(obs: np.ndarray) -> tuple[float, float]:
    """(lateral offset of the car from the median, m, + left; heading error, rad) from the first two
    preview points of one observation, the median extrapolated back to the car."""
    points = preview_points(obs[None, :])[0]
    (x1, y1), (x2, y2) = points[0], points[1]
    slope = (y2 - y1) / max(x2 - x1, 1e-6)
    return -(y1 - slope * x1), -float(np.arctan(slope))


@dataclass
class LawState:
    """Per-episode memory of a control law: its noise generator, steps, held command and extra fields."""

    rng: np.random.Generator
    steps: int = 0
    command: np.ndarray = field(default_factory=lambda: np.zeros(2))
    memory: dict[str, Any] = field(default_factory=dict)


class ControlLaw:
    """Base of the laws: SB3 ``predict`` on one observation, fresh state per episode (seeded)."""

    def __init__(self, seed: int = 0, vehicle: VehicleParams = DEFAULT_VEHICLE) -> None:
        self.seed = int(seed)
        self.vehicle = vehicle
        self._episodes = 0

    def initial_state(self, obs: np.ndarray) -> LawState:
        """A fresh memory; every episode draws its noise from the next stream of ``seed``."""
        self._episodes += 1
        rng = np.random.default_rng([self.seed, self._episodes])
        return LawState(rng, 0, np.array(obs[OBS_STEER : OBS_STEER + 2], dtype=np.float64))

    def predict(
        self,
        observation: np.ndarray,
        state: LawState | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, LawState]:
        """(35,) observation -> (2,) float32 command (delta rad, P_f N) and the new state."""
        obs = _single(observation)
        if state is None or bool(np.any(episode_start)):
            state = self.initial_state(obs)
        command = self.command(obs, state)
        state.command = np.array(
            [
                np.clip(command[0], -STEER_LIMIT_RAD, STEER_LIMIT_RAD),
                np.clip(command[1], FORCE_MIN_N, FORCE_MAX_N),
            ]
        )
        state.steps += 1
        return state.command.astype(np.float32), state

    def command(self, obs: np.ndarray, state: LawState) -> np.ndarray:
        """The law's (delta rad, P_f N) for this step."""
        raise NotImplementedError

    def steady_steering(self, curvature: float, speed_mps: float) -> float:
        """Steady-state steering angle, rad, that drives ``curvature`` (1/m) at ``speed_mps``."""
        v = self.vehicle
        return float(
            np.arctan(curvature * (v.wheelbase_m + v.understeer_gradient_s2pm * max(speed_mps, 0.0) ** 2))
        )

    def bend_speed(
        self, obs: np.ndarray, preferred_mps: float, lat_accel_mps2: float, decel_mps2: float
    ) -> float:
        """Speed, m/s, allowing every bend in the preview to be reached braking at ``decel_mps2``."""
        curvature, distance = curvature_ahead(preview_points(obs[None, :]))
        reachable = np.sqrt(
            lat_accel_mps2 / np.maximum(np.abs(curvature[0]), 1e-9) + 2.0 * decel_mps2 * distance
        )
        return float(min(preferred_mps, reachable.min()))


@dataclass(frozen=True)
class PreviewParams:
    """:class:`PreviewDriver`'s parameters: feedback gains on offset (rad/m) and heading (rad/rad), the
    preview kernel's length (m) and feed-forward weight, speed law (PI gains), AR(1) motor noise."""

    offset_gain_radpm: float = 0.02
    heading_gain: float = 0.6
    preview_length_m: float = 25.0
    feedforward: float = 1.0
    preferred_speed_mps: float = 24.0
    lat_accel_mps2: float = 3.0
    speed_p_per_s: float = 0.6
    speed_i_per_s2: float = 0.05
    noise_rad: float = 0.002
    noise_force_n: float = 100.0
    noise_time_s: float = 0.5


class PreviewDriver(ControlLaw):
    """Linear-quadratic preview steering and a PI speed law (module docstring)."""

    def __init__(
        self, params: PreviewParams, seed: int = 0, vehicle: VehicleParams = DEFAULT_VEHICLE
    ) -> None:
        super().__init__(seed, vehicle)
        self.params = params

    def command(self, obs: np.ndarray, state: LawState) -> np.ndarray:
        p, speed = self.params, float(obs[OBS_V_ETA])
        offset, heading = median_pose(obs)
        curvature, distance = curvature_ahead(preview_points(obs[None, :]))
        kernel = np.exp(-distance / p.preview_length_m)
        ahead = float(curvature[0] @ kernel / kernel.sum())
        steer = p.feedforward * self.steady_steering(ahead, speed) - p.offset_gain_radpm * offset
        steer -= p.heading_gain * heading
        target = self.bend_speed(obs, p.preferred_speed_mps, p.lat_accel_mps2, 2.5)
        error = target - speed
        integral = state.memory.get("integral", 0.0) + error * DT_S
        state.memory["integral"] = float(np.clip(integral, -20.0, 20.0))
        force = self.vehicle.mass_kg * (p.speed_p_per_s * error + p.speed_i_per_s2 * state.memory["integral"])
        force += float(self.vehicle.resistance_n(np.array([speed]))[0])
        decay = np.exp(-DT_S / p.noise_time_s)
        noise = state.memory.get("noise", np.zeros(2))
        noise = decay * noise + np.sqrt(1.0 - decay**2) * state.rng.standard_normal(2)
        state.memory["noise"] = noise
        return np.array([steer + p.noise_rad * noise[0], force + p.noise_force_n * noise[1]])


@dataclass(frozen=True)
class PredictiveParams:
    """:class:`PredictiveDriver`'s parameters: horizon (s), replanning period (s), steering step (rad)
    of the candidate set, penalty of a steering change (m^2/rad^2), pedal levels (N), speed target."""

    horizon_s: float = 1.5
    replan_s: float = 0.2
    steer_step_rad: float = 0.004
    change_penalty: float = 50.0
    pedal_levels_n: tuple[float, ...] = (-3000.0, 0.0, 1000.0, 2500.0)
    preferred_speed_mps: float = 24.0
    lat_accel_mps2: float = 3.0
    noise_rad: float = 0.001


class PredictiveDriver(ControlLaw):
    """Model-predictive steering over a kinematic model, discrete pedal levels (module docstring)."""

    _OFFSETS = np.array([-3.0, -1.0, 0.0, 1.0, 3.0])

    def __init__(
        self, params: PredictiveParams, seed: int = 0, vehicle: VehicleParams = DEFAULT_VEHICLE
    ) -> None:
        super().__init__(seed, vehicle)
        self.params = params
        self._replan_steps = max(1, round(params.replan_s / DT_S))

    def command(self, obs: np.ndarray, state: LawState) -> np.ndarray:
        if state.steps % self._replan_steps:
            return state.command
        p, speed = self.params, max(float(obs[OBS_V_ETA]), 1.0)
        points = preview_points(obs[None, :])[0]
        offset, _ = median_pose(obs)
        path_x = np.concatenate([[0.0], points[:, 0]])
        path_y = np.concatenate([[-offset], points[:, 1]])
        candidates = state.command[0] + p.steer_step_rad * self._OFFSETS
        times = np.arange(1, 11) * (p.horizon_s / 10)
        cost = []
        for delta in candidates:
            curvature = np.tan(delta) / (
                self.vehicle.wheelbase_m + self.vehicle.understeer_gradient_s2pm * speed**2
            )
            arc = speed * times
            heading = curvature * arc
            x = np.where(abs(curvature) > 1e-9, np.sin(heading) / np.where(curvature == 0, 1, curvature), arc)
            y = np.where(
                abs(curvature) > 1e-9, (1 - np.cos(heading)) / np.where(curvature == 0, 1, curvature), 0.0
            )
            error = y - np.interp(x, path_x, path_y)
            cost.append(float(error @ error) + p.change_penalty * (delta - state.command[0]) ** 2)
        steer = float(candidates[int(np.argmin(cost))]) + p.noise_rad * state.rng.standard_normal()
        target = self.bend_speed(obs, p.preferred_speed_mps, p.lat_accel_mps2, 3.0)
        drag = float(self.vehicle.resistance_n(np.array([speed]))[0])
        levels = np.asarray(p.pedal_levels_n)
        predicted = speed + (levels - drag) / self.vehicle.mass_kg * p.horizon_s
        force = float(levels[int(np.argmin(np.abs(predicted - target)))])
        return np.array([steer, force])


@dataclass(frozen=True)
class KeyboardParams:
    """:class:`KeyboardDriver`'s parameters: lognormal reaction time between key decisions (median s,
    log sigma), steering ramp and centring rates (rad/s), the smallest correction keyed (rad), the log
    sigma of the hold-time misjudgement, pedal forces (N), speed band (m/s) and aim preview (s)."""

    reaction_median_s: float = 0.25
    reaction_sigma: float = 0.3
    ramp_radps: float = 0.08
    centre_radps: float = 0.01
    press_band_rad: float = 0.006
    hold_sigma: float = 0.2
    gas_n: float = 2500.0
    brake_n: float = -4000.0
    preferred_speed_mps: float = 22.0
    speed_band_mps: float = 1.5
    lookahead_time_s: float = 1.2


class KeyboardDriver(ControlLaw):
    """Steering keys tapped for a judged time, a reaction time apart; on/off pedal keys (module docstring).

    A steering decision, a lognormal reaction time after the last key release, keys the gap between
    the wanted steering (pure pursuit) and the held one when it exceeds ``press_band_rad``: the key is
    held for ``|gap| / ramp_radps`` times a lognormal misjudgement, the steering ramping meanwhile.
    """

    def __init__(
        self, params: KeyboardParams, seed: int = 0, vehicle: VehicleParams = DEFAULT_VEHICLE
    ) -> None:
        super().__init__(seed, vehicle)
        self.params = params
        self.aim = LaneKeepingDriver(
            cruise_speed_mps=params.preferred_speed_mps,
            lookahead_time_s=params.lookahead_time_s,
            vehicle=vehicle,
        )

    def _reaction_steps(self, state: LawState) -> int:
        p = self.params
        return round(p.reaction_median_s * np.exp(p.reaction_sigma * state.rng.standard_normal()) / DT_S)

    def command(self, obs: np.ndarray, state: LawState) -> np.ndarray:
        p, memory, steer = self.params, state.memory, float(state.command[0])
        key = memory.get("key", 0)
        if key and state.steps >= memory["release"]:
            key, memory["decide"] = 0, state.steps + self._reaction_steps(state)
        if not key and state.steps >= memory.get("decide", 0):
            gap = float(self.aim.steering(obs[None, :])[0]) - steer
            if abs(gap) > p.press_band_rad:
                hold = abs(gap) / p.ramp_radps * np.exp(p.hold_sigma * state.rng.standard_normal())
                key, memory["release"] = int(np.sign(gap)), state.steps + max(1, round(hold / DT_S))
        memory["key"] = key
        if key:
            steer += key * p.ramp_radps * DT_S
        else:
            steer -= np.sign(steer) * min(abs(steer), p.centre_radps * DT_S)
        excess = float(obs[OBS_V_ETA]) - self.bend_speed(obs, p.preferred_speed_mps, 3.0, 3.0)
        pedal = memory.get("pedal", 0)
        if state.steps >= memory.get("pedal_decide", 0):
            wanted = 1 if excess < -p.speed_band_mps else (-1 if excess > p.speed_band_mps else pedal)
            if (pedal == 1 and excess >= 0.0) or (pedal == -1 and excess <= 0.0):
                wanted = 0
            if wanted != pedal:
                pedal, memory["pedal_decide"] = wanted, state.steps + self._reaction_steps(state)
        memory["pedal"] = pedal
        return np.array([steer, {1: p.gas_n, -1: p.brake_n, 0: 0.0}[pedal]])


# --- populations ------------------------------------------------------------------------------------
Person = tuple[str, Callable[[int], Any]]
"""A person: a name and a factory of its policy from a noise seed."""


def _uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(rng.uniform(low, high))


def preview_people(seed: int, n: int = 6) -> list[Person]:
    """``n`` preview-optimal people with gains, preview, speed and noise drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    people = []
    for i in range(n):
        params = PreviewParams(
            offset_gain_radpm=_uniform(rng, 0.005, 0.04),
            heading_gain=_uniform(rng, 0.2, 1.0),
            preview_length_m=_uniform(rng, 8.0, 50.0),
            feedforward=_uniform(rng, 0.7, 1.1),
            preferred_speed_mps=_uniform(rng, 18.0, 30.0),
            lat_accel_mps2=_uniform(rng, 2.0, 4.0),
            speed_p_per_s=_uniform(rng, 0.2, 1.2),
            speed_i_per_s2=_uniform(rng, 0.0, 0.15),
            noise_rad=_uniform(rng, 0.0005, 0.004),
            noise_force_n=_uniform(rng, 30.0, 300.0),
            noise_time_s=_uniform(rng, 0.1, 1.5),
        )
        people.append((f"preview-{seed}-{i}", lambda s, p=params: PreviewDriver(p, s)))
    return people


def predictive_people(seed: int, n: int = 6) -> list[Person]:
    """``n`` model-predictive people: horizon, replanning, steering step, pedals and speed from ``seed``."""
    rng = np.random.default_rng(seed)
    people = []
    for i in range(n):
        gas = _uniform(rng, 1500.0, 3500.0)
        params = PredictiveParams(
            horizon_s=_uniform(rng, 1.2, 2.5),
            replan_s=float(rng.choice([0.04, 0.1, 0.2, 0.3])),
            steer_step_rad=_uniform(rng, 0.002, 0.01),
            change_penalty=_uniform(rng, 5.0, 200.0),
            pedal_levels_n=(_uniform(rng, -5000.0, -2000.0), 0.0, gas / 2.0, gas),
            preferred_speed_mps=_uniform(rng, 18.0, 30.0),
            lat_accel_mps2=_uniform(rng, 2.0, 4.0),
            noise_rad=_uniform(rng, 0.0, 0.002),
        )
        people.append((f"predictive-{seed}-{i}", lambda s, p=params: PredictiveDriver(p, s)))
    return people


def keyboard_people(seed: int, n: int = 6) -> list[Person]:
    """``n`` keyboard people with reaction times, ramp rates, bands, pedals and speed from ``seed``."""
    rng = np.random.default_rng(seed)
    people = []
    for i in range(n):
        params = KeyboardParams(
            reaction_median_s=_uniform(rng, 0.15, 0.35),
            reaction_sigma=_uniform(rng, 0.1, 0.5),
            ramp_radps=_uniform(rng, 0.05, 0.15),
            centre_radps=_uniform(rng, 0.0, 0.02),
            press_band_rad=_uniform(rng, 0.002, 0.012),
            hold_sigma=_uniform(rng, 0.05, 0.4),
            gas_n=_uniform(rng, 1500.0, 4000.0),
            brake_n=_uniform(rng, -7000.0, -2500.0),
            preferred_speed_mps=_uniform(rng, 18.0, 28.0),
            speed_band_mps=_uniform(rng, 0.5, 3.0),
            lookahead_time_s=_uniform(rng, 1.0, 1.8),
        )
        people.append((f"keyboard-{seed}-{i}", lambda s, p=params: KeyboardDriver(p, s)))
    return people


def human_like_people(seed: int, n: int = 6) -> list[Person]:
    """``n`` people on the presets' law (:class:`~agents.scripted.HumanLikeDriver`), each a preset with
    its delay, granularity, preview, speed and noise redrawn from ``seed``."""
    from agents.scripted import PRESETS

    rng = np.random.default_rng(seed)
    names = list(PRESETS)
    people = []
    for i in range(n):
        base: DriverParams = PRESETS[names[i % len(names)]]
        params = replace(
            base,
            delay_steps=int(rng.integers(2, 14)),
            tau_steps=int(rng.integers(1, 9)),
            lookahead_time_s=_uniform(rng, 0.9, 1.8),
            preferred_speed_mps=_uniform(rng, 18.0, 30.0),
            steer_noise_rad=_uniform(rng, 0.0005, 0.003),
            force_noise_n=_uniform(rng, 50.0, 250.0),
        )
        people.append((f"human-like-{seed}-{i}", lambda s, p=params: HumanLikeDriver(p, s)))
    return people


def mixed_people(seed: int) -> list[Person]:
    """Two people of each of the three new laws, parameters drawn from ``seed``."""
    return [*preview_people(seed, 2), *predictive_people(seed + 1, 2), *keyboard_people(seed + 2, 2)]


POPULATIONS: Mapping[str, tuple[str, Callable[[], list[Person]]]] = MappingProxyType(
    {
        "preview": ("tuning", lambda: preview_people(11)),
        "keyboard": ("tuning", lambda: keyboard_people(12)),
        "human-like": ("tuning", lambda: human_like_people(13)),
        "predictive": ("held-out", lambda: predictive_people(21)),
        "mixed": ("held-out", lambda: mixed_people(22)),
        "keyboard-2": ("held-out", lambda: keyboard_people(23)),
    }
)
"""Population name -> (role, its people): the tuning populations chose the codebook rule; the held-out
ones played no part in choosing it (docs/similarity.md, "Test populations")."""


def population(name: str) -> list[Person]:
    """The people of population ``name`` (:data:`POPULATIONS`)."""
    if name not in POPULATIONS:
        raise ValueError(f"unknown population {name!r}; known: {', '.join(POPULATIONS)}")
    return POPULATIONS[name][1]()


# --- simulated command logs ------------------------------------------------------------------------
def drive_log(
    person: Person,
    seed: int,
    *,
    duration_s: tuple[float, float] = (180.0, 480.0),
    road_length_m: float = 2000.0,
    rate_hz: tuple[float, float] = (8.0, 14.0),
    n_gaps: tuple[int, int] = (1, 2),
) -> CommandLog:
    """A simulated human command log of ``person``: driven on seeded random roads (one episode per
    piece) for a duration drawn from ``duration_s``, sampled at jittered times 8-14 Hz apart (zero-order
    hold of the 50 Hz commands), one or two gaps of 1.2-3 s cut out, pieces separated by 5-30 s.

    Channels: steering (rad) and throttle - brake (the force over its full-gas limit, 1 = full gas).
    """
    import gymnasium as gym

    import hcs_gym  # noqa: F401  (registers HCSDriving-v0)
    from hcs_gym.recording.recorder import random_road_options

    name, make = person
    rng = np.random.default_rng([seed, 7])
    policy = make(seed)
    total_steps = round(rng.uniform(*duration_s) / DT_S)
    env = gym.make("HCSDriving-v0")
    pieces: list[np.ndarray] = []
    road = 1000 * seed
    while sum(len(p) for p in pieces) < total_steps:
        obs, _ = env.reset(seed=road, options=random_road_options(road, road_length_m))
        road += 1
        state, start, commands = None, True, []
        while len(commands) + sum(len(p) for p in pieces) < total_steps:
            action, state = policy.predict(obs, state, np.array([start]), True)
            obs, _, terminated, truncated, _ = env.step(action)
            commands.append(obs[OBS_STEER : OBS_STEER + 2].astype(np.float64))
            start = False
            if terminated or truncated:
                break
        pieces.append(np.array(commands))
    env.close()
    times, values, clock = [], [], 0.0
    gaps = set(rng.choice(len(pieces), size=min(len(pieces), int(rng.integers(n_gaps[0], n_gaps[1] + 1)))))
    for k, piece in enumerate(pieces):
        length_s = len(piece) * DT_S
        t = np.cumsum(rng.uniform(1.0 / rate_hz[1], 1.0 / rate_hz[0], size=int(length_s * rate_hz[1]) + 1))
        t = t[t < length_s]
        if k in gaps:
            gap_start = rng.uniform(0.2, 0.8) * length_s
            t = t[(t < gap_start) | (t > gap_start + rng.uniform(1.2, 3.0))]
        sampled = piece[np.minimum((t / DT_S).astype(np.int64), len(piece) - 1)]
        times.append(clock + t)
        values.append(sampled / np.array([1.0, FORCE_MAX_N]))
        clock += length_s + rng.uniform(5.0, 30.0)
    return CommandLog(name, np.concatenate(times), np.concatenate(values))
