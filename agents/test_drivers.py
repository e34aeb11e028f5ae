"""Synthetic test drivers whose control laws differ from every preset's (:mod:`agents.scripted`).

They exist to check that what is read off recordings - the control delay, the deadband
(:mod:`agents.imitation.estimation`) - and the imitation recipe work for drivers they were not tuned
on; nothing is chosen by looking at their results. Each has a known pure delay ``delay_steps`` (its
command at step k is decided from the observation o_{k - delay_steps}, the presets' convention, so
the representation's delay is ``delay_steps``), motor noise and parameters, and Stable-Baselines3's
``predict``; the per-car memory travels in ``state``, so a batch of cars drives like single cars
(the machinery of :mod:`agents.delayed_driver`, shared with the tuning drivers).

* :class:`TwoPointDriver` - Salvucci & Gray's two-point visual steering model (2004): the steering
  rate is ``k_far * d(theta_far)/dt + k_near * d(theta_near)/dt + k_int * theta_near``, theta the
  visual angles of a near point (fixed distance) and a far point (fixed time headway) on the road
  median; a PI speed loop toward a comfortable speed for the bends ahead.
* :class:`IntermittentDriver` - an intermittent (act-then-wait) controller: when its planned
  steering - a Stanley law (a share of the heading error plus ``atan(gain * offset / speed)`` and
  the curvature feed-forward) - differs from the wheel by more than a threshold, or after a longest
  wait, it moves the wheel there in a ballistic ramp, then waits a refractory time before it looks
  again; its pedal is a PI speed loop whose setting is renewed at each look.
* :class:`BandedDriver` - quantised steering and banded pedals: it aims at the mean visual angle of
  the median over a span of the road ahead (a far "tangent region" rather than one point), sets the
  wheel only in whole notches of ``notch_rad`` (a notch is taken once the wanted angle is more than
  ``switch_notches`` notches away: hysteresis), and its pedal takes one of five fixed levels, moved
  one level at a time when the speed error leaves a band.
* :class:`PreviewDriver` - an optimal-preview steering law (after MacAdam, 1981): the path
  curvature that best puts the car, predicted on an arc from its lateral velocity, onto the median
  at three preview times (least squares), turned into a wheel angle by the steady-state cornering
  relation with understeer, the hands moving toward it at a limited rate; its pedal follows a
  proportional speed law through a first-order lag of the foot.
* :class:`SpringHandsDriver` - a soft-saturating aim law with second-order hands: the wanted angle
  is ``max_rad * tanh(theta / theta0_rad)`` of the aim point's visual angle theta plus a damping
  share of its rate, and the wheel follows it as a damped spring (natural frequency, damping
  ratio), so it overshoots a little; its pedal lifts off ahead of bends (a share of the lateral
  acceleration the bend ahead will ask) on top of a proportional speed law.
* :class:`SatisficingDriver` - a time-to-line-crossing (TLC) driver (after Godthelp, 1986, and
  Boer's satisficing steering): it holds the wheel while the car would take longer than a threshold
  to drift out of a comfort band around the median, and only then steers toward the far point's
  angle plus the bend's feed-forward, at a limited rate; its pedal cruises toward a speed target and
  lifts off while the time to the band's edge is short.

Noise is a pure function of ``seed``, the episode's first observation and the step (the presets'
hashed normals), so a driver reproduces an episode exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.delayed_driver import (
    DelayedDriver,
    SpeedLoop,
    curvature_window,
    steady_steering_rad,
    visual_angle,
)
from agents.scripted import (
    point_ahead,
    preview_points,
)
from hcs_gym.dynamics import DEFAULT_VEHICLE
from hcs_gym.layout import (
    DT_S,
    OBS_V_ETA,
    OBS_V_XI,
    OBS_YAW_RATE,
    STEER_LIMIT_RAD,
)

GAIN_SCALE = 0.35
"""The scale of :class:`TwoPointDriver`'s gains (its docstring says how it was chosen)."""


class TwoPointDriver(DelayedDriver):
    """Salvucci & Gray's two-point steering (module docstring) on the perceived o_{k - delay}:
    ``delta_k = delta_{k-1} + k_far d(theta_far) + k_near d(theta_near) + k_int theta_near dt`` plus
    motor noise ``steer_noise_rad`` per step (a random walk of the hands, corrected by the loop);
    the near point lies ``near_m`` ahead, the far point ``far_time_s * v`` ahead (10 .. 100 m); the
    pedal is :class:`SpeedLoop` plus noise ``force_noise_n``. memory[:, 0]: the speed integral.

    The gains are the ratios 1 : 0.6 : 0.6 scaled by the largest of 1, 0.7, 0.5, 0.35, 0.25 at which
    the driver itself completes five 2 km roads from seed 6000 without a step at the steering limit
    (:data:`GAIN_SCALE`; judged on the driver's own runs, no model trained). At scale 1 it drove a
    full-lock limit cycle (|delta| at 0.2 rad on 47 % of the steps, 0.7 Hz, lateral acceleration
    5.3 m/s^2 rms): a relay, not a driver; at 0.7 and 0.5 it left every road; at 0.35 its largest
    angle is 0.061 rad (the presets' 0.064 .. 0.089) at 1.5 m/s^2 rms (docs, "Model yourself")."""

    def __init__(
        self,
        delay_steps: int = 10,
        k_far: float = GAIN_SCALE * 1.0,
        k_near: float = GAIN_SCALE * 0.6,
        k_int: float = GAIN_SCALE * 0.6,
        near_m: float = 8.0,
        far_time_s: float = 1.6,
        speed: SpeedLoop = SpeedLoop(preferred_speed_mps=22.0, lat_accel_mps2=2.5),
        steer_noise_rad: float = 0.0003,
        force_noise_n: float = 60.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.k_far, self.k_near, self.k_int = float(k_far), float(k_near), float(k_int)
        self.near_m, self.far_time_s, self.speed = float(near_m), float(far_time_s), speed
        self.params.update(k_far=k_far, k_near=k_near, k_int=k_int, near_m=near_m, far_time_s=far_time_s)
        self.params.update(speed=vars(speed))

    def _angles(self, observations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        far = np.clip(self.far_time_s * np.maximum(observations[:, OBS_V_ETA], 0.0), 10.0, 100.0)
        near = np.full(len(observations), self.near_m)
        return visual_angle(observations, near), visual_angle(observations, far)

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        near, far = self._angles(seen)
        near_before, far_before = self._angles(before)
        steer = (
            command[:, 0]
            + self.k_far * (far - far_before)
            + self.k_near * (near - near_before)
            + self.k_int * near * DT_S
            + self.steer_noise_rad * noise[:, 0]
        )
        force, memory[:, 0] = self.speed.force(seen, memory[:, 0])
        return np.column_stack([steer, force + self.force_noise_n * noise[:, 1]]), memory


class IntermittentDriver(DelayedDriver):
    """An act-then-wait driver (module docstring) on the perceived o_{k - delay}.

    When waiting is over (``refractory_s`` after the last move ended) it checks the path: if the
    Stanley steering (:meth:`stanley`) differs from the wheel by more than
    ``threshold_rad``, or ``max_wait_s`` has passed, it sets that steering (plus motor noise
    ``steer_noise_rad``) as its target and ramps the wheel there at ``ramp_radps``; its pedal
    setting (:class:`SpeedLoop` plus noise ``force_noise_n``) is renewed at each check.
    memory[:, 0] speed integral, [:, 1] steering target, [:, 2] steps since the last check,
    [:, 3] 1 while a move is under way.
    """

    def __init__(
        self,
        delay_steps: int = 7,
        stanley_gain: float = 0.8,
        heading_gain: float = 0.5,
        threshold_rad: float = 0.004,
        refractory_s: float = 0.2,
        max_wait_s: float = 0.6,
        ramp_radps: float = 0.4,
        speed: SpeedLoop = SpeedLoop(preferred_speed_mps=21.0, lat_accel_mps2=3.5),
        steer_noise_rad: float = 0.002,
        force_noise_n: float = 100.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.stanley_gain, self.threshold_rad = float(stanley_gain), float(threshold_rad)
        self.heading_gain = float(heading_gain)
        self.refractory_steps = round(refractory_s / DT_S)
        self.max_wait_steps = round(max_wait_s / DT_S)
        self.ramp_rad = float(ramp_radps) * DT_S
        self.speed = speed
        self.params.update(
            stanley_gain=stanley_gain,
            heading_gain=heading_gain,
            threshold_rad=threshold_rad,
            refractory_s=refractory_s,
        )
        self.params.update(max_wait_s=max_wait_s, ramp_radps=ramp_radps, speed=vars(speed))

    def stanley(self, observations: np.ndarray) -> np.ndarray:
        """(n,) rad: the Stanley steering ``heading_gain * psi + atan(stanley_gain * e / (v + 1)) +
        L kappa`` of a batch of observations - the median's heading psi, offset e (m) and curvature
        kappa at the car from a parabola through the first three preview points, L the wheelbase."""
        points = preview_points(observations)[:, :3]
        x, y = points[..., 0], points[..., 1]
        design = np.stack([np.ones_like(x), x, x * x], axis=-1)  # (n, 3, 3): y = e + b x + c x^2
        e, slope, bend = np.linalg.solve(design, y[..., None])[..., 0].T
        speed = np.maximum(observations[:, OBS_V_ETA], 0.0)
        wheelbase = DEFAULT_VEHICLE.wheelbase_m
        heading = self.heading_gain * np.arctan(slope)
        return heading + np.arctan(self.stanley_gain * e / (speed + 1.0)) + wheelbase * 2.0 * bend

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        moving = memory[:, 3] > 0.0
        memory[:, 2] += 1.0
        checking = ~moving & (memory[:, 2] >= self.refractory_steps)
        wanted = np.clip(
            self.stanley(seen) + self.steer_noise_rad * noise[:, 0], -STEER_LIMIT_RAD, STEER_LIMIT_RAD
        )
        act = checking & (
            (np.abs(wanted - command[:, 0]) > self.threshold_rad) | (memory[:, 2] >= self.max_wait_steps)
        )
        memory[act, 1], memory[act, 3], memory[act, 2] = wanted[act], 1.0, 0.0
        force, integral = self.speed.force(seen, memory[:, 0])
        memory[checking, 0] = integral[checking]
        command[checking, 1] = force[checking] + self.force_noise_n * noise[checking, 1]
        moving = memory[:, 3] > 0.0
        step = np.clip(memory[:, 1] - command[:, 0], -self.ramp_rad, self.ramp_rad)
        command[moving, 0] += step[moving]
        done = moving & (np.abs(memory[:, 1] - command[:, 0]) < 1e-12)
        memory[done, 3], memory[done, 2] = 0.0, 0.0
        return command, memory


class BandedDriver(DelayedDriver):
    """Quantised steering and banded pedals (module docstring) on the perceived o_{k - delay}.

    Wanted steering: ``gain`` times the mean visual angle of the median points from ``span_s[0] v``
    to ``span_s[1] v`` ahead (at least 10 m; five points), plus motor noise ``steer_noise_rad``;
    the wheel moves to the nearest notch of ``notch_rad`` when the wanted angle is more than
    ``switch_notches`` notches from it. Pedal: the level in :data:`PEDAL_LEVELS_N` goes up one when
    the speed is more than ``band_mps`` below the :class:`SpeedLoop` target, down one when more than
    ``band_mps`` above it, at most once every ``pedal_dwell_s``; ``force_noise_n`` is added to the
    level. memory[:, 0] the level counted from coasting (so a new car coasts), [:, 1] steps since the
    last change.
    """

    PEDAL_LEVELS_N = (-1800.0, -700.0, 0.0, 600.0, 1200.0)
    """The five pedal levels, N (hard brake, brake, coast, cruise, gas)."""
    COAST_LEVEL = 2
    """Index of coasting (0 N) in :data:`PEDAL_LEVELS_N`."""

    def __init__(
        self,
        delay_steps: int = 8,
        gain: float = 0.3,
        span_s: tuple[float, float] = (0.8, 1.6),
        notch_rad: float = 0.005,
        switch_notches: float = 0.8,
        speed: SpeedLoop = SpeedLoop(preferred_speed_mps=23.0, lat_accel_mps2=3.2),
        band_mps: float = 0.8,
        pedal_dwell_s: float = 0.4,
        steer_noise_rad: float = 0.001,
        force_noise_n: float = 40.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.check_positive(notch_rad=notch_rad)
        self.gain, self.span_s = float(gain), (float(span_s[0]), float(span_s[1]))
        self.notch_rad, self.switch_notches = float(notch_rad), float(switch_notches)
        self.speed, self.band_mps = speed, float(band_mps)
        self.dwell_steps = round(pedal_dwell_s / DT_S)
        self.params.update(gain=gain, span_s=list(self.span_s), notch_rad=notch_rad)
        self.params.update(switch_notches=switch_notches, band_mps=band_mps, pedal_dwell_s=pedal_dwell_s)
        self.params.update(speed=vars(speed), pedal_levels_n=list(self.PEDAL_LEVELS_N))

    def wanted_steering(self, observations: np.ndarray) -> np.ndarray:
        """(n,) rad: ``gain`` times the mean visual angle over the span ahead."""
        speed = np.maximum(observations[:, OBS_V_ETA], 0.0)
        shares = np.linspace(self.span_s[0], self.span_s[1], 5)
        angles = [visual_angle(observations, np.clip(share * speed, 10.0, 100.0)) for share in shares]
        return self.gain * np.mean(angles, axis=0)

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        wanted = self.wanted_steering(seen) + self.steer_noise_rad * noise[:, 0]
        move = np.abs(wanted - command[:, 0]) > self.switch_notches * self.notch_rad
        command[move, 0] = np.round(wanted[move] / self.notch_rad) * self.notch_rad
        error = self.speed.target(seen) - seen[:, OBS_V_ETA]
        memory[:, 1] += 1.0
        ready = memory[:, 1] >= self.dwell_steps
        step = np.where(error > self.band_mps, 1.0, np.where(error < -self.band_mps, -1.0, 0.0))
        changed = ready & (step != 0.0)
        top = len(self.PEDAL_LEVELS_N) - 1
        level = self.COAST_LEVEL + memory[:, 0]
        level = np.where(changed, np.clip(level + step, 0.0, top), level)
        memory[:, 0] = level - self.COAST_LEVEL
        memory[changed, 1] = 0.0
        levels = np.asarray(self.PEDAL_LEVELS_N)[level.astype(np.int64)]
        command[:, 1] = levels + self.force_noise_n * noise[:, 1]
        return command, memory


class PreviewDriver(DelayedDriver):
    """Optimal-preview steering and a lagged pedal (module docstring) on the perceived o_{k - delay}.

    Steering: with d_j = v t_j (10 .. 100 m) for t_j in ``preview_times_s``, y_j the median's lateral
    position at d_j and v_y the lateral velocity, the curvature
    ``kappa = sum((y_j - v_y t_j) d_j^2 / 2) / sum((d_j^2 / 2)^2)`` (least squares of the arc
    ``y = v_y t + kappa d^2 / 2``) gives the wanted angle ``gain * kappa * (L + K v^2)`` (L the
    wheelbase, K the understeer gradient of :data:`hcs_gym.dynamics.DEFAULT_VEHICLE`) plus motor
    noise ``steer_noise_rad``; the wheel moves toward it by at most ``hand_rate_radps``. Pedal: the
    wanted force ``mass * accel_gain_per_s * (target - v)`` plus the resistance (:class:`SpeedLoop`'s
    target), followed through a lag ``pedal_lag_s``, plus noise ``force_noise_n``. Its gains were set
    only so that it drives its own roads (five 2 km roads from seed 6000, none at the steering
    limit), before any model was trained on it.
    """

    def __init__(
        self,
        delay_steps: int = 11,
        preview_times_s: tuple[float, ...] = (0.6, 1.0, 1.4),
        gain: float = 1.0,
        hand_rate_radps: float = 0.15,
        accel_gain_per_s: float = 0.5,
        pedal_lag_s: float = 0.6,
        speed: SpeedLoop = SpeedLoop(preferred_speed_mps=21.0, lat_accel_mps2=2.8),
        steer_noise_rad: float = 0.001,
        force_noise_n: float = 50.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.check_positive(hand_rate_radps=hand_rate_radps, pedal_lag_s=pedal_lag_s)
        self.preview_times_s = np.asarray(preview_times_s, dtype=np.float64)
        self.gain, self.speed = float(gain), speed
        self.hand_step_rad = float(hand_rate_radps) * DT_S
        self.accel_gain_per_s = float(accel_gain_per_s)
        self.pedal_share = 1.0 - float(np.exp(-DT_S / pedal_lag_s))
        self.params.update(preview_times_s=list(preview_times_s), gain=gain, hand_rate_radps=hand_rate_radps)
        self.params.update(accel_gain_per_s=accel_gain_per_s, pedal_lag_s=pedal_lag_s, speed=vars(speed))

    def wanted_steering(self, observations: np.ndarray) -> np.ndarray:
        """(n,) rad: the optimal-preview wheel angle (class docstring), without noise."""
        speed = np.maximum(observations[:, OBS_V_ETA], 0.0)
        points = preview_points(observations)
        numerator = np.zeros(len(observations))
        denominator = np.zeros(len(observations))
        for time_s in self.preview_times_s:
            distance = np.clip(time_s * speed, 10.0, 100.0)
            lateral = point_ahead(points, distance)[:, 1]
            reach = 0.5 * distance**2
            numerator += (lateral - observations[:, OBS_V_XI] * time_s) * reach
            denominator += reach**2
        return self.gain * steady_steering_rad(numerator / denominator, speed)

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        wanted = self.wanted_steering(seen) + self.steer_noise_rad * noise[:, 0]
        command[:, 0] += np.clip(wanted - command[:, 0], -self.hand_step_rad, self.hand_step_rad)
        speed = seen[:, OBS_V_ETA]
        force = DEFAULT_VEHICLE.mass_kg * self.accel_gain_per_s * (self.speed.target(seen) - speed)
        force = force + DEFAULT_VEHICLE.resistance_n(speed)
        command[:, 1] += self.pedal_share * (force - command[:, 1]) + self.force_noise_n * noise[:, 1]
        return command, memory


class SpringHandsDriver(DelayedDriver):
    """Soft-saturating aim, second-order hands, lift-off pedal (module docstring) on o_{k - delay}.

    Wanted angle ``max_rad tanh(theta / theta0_rad) + damping_s d(theta)/dt`` (theta the visual
    angle of the median ``aim_time_s v`` ahead, 10 .. 100 m) plus motor noise ``steer_noise_rad``;
    the wheel angle delta with rate omega (memory[:, 0]) follows ``d(omega)/dt = w^2 (wanted -
    delta) - 2 zeta w omega`` (w = 2 pi ``hands_hz``, zeta = ``hands_damping``; semi-implicit Euler per
    step). Pedal: ``mass (speed_gain_per_s (target - v) - lift_share v^2 |kappa|)`` plus the resistance,
    kappa the sharpest curvature ``lift_window_s`` ahead, target :class:`SpeedLoop`'s, plus noise
    ``force_noise_n``. Its gains were set only so that it drives its own roads (five 2 km roads from
    seed 6000, none at the steering limit), before any model was trained on it: with theta0 0.12 rad
    (a slope of 0.75 at the centre) it oscillated and left one road; with 0.4 rad it drove all five.
    """

    def __init__(
        self,
        delay_steps: int = 14,
        aim_time_s: float = 1.2,
        max_rad: float = 0.09,
        theta0_rad: float = 0.4,
        damping_s: float = 0.15,
        hands_hz: float = 1.2,
        hands_damping: float = 0.6,
        speed_gain_per_s: float = 0.4,
        lift_share: float = 0.3,
        lift_window_s: tuple[float, float] = (0.5, 2.0),
        speed: SpeedLoop = SpeedLoop(preferred_speed_mps=22.5, lat_accel_mps2=3.0),
        steer_noise_rad: float = 0.0015,
        force_noise_n: float = 60.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.check_positive(theta0_rad=theta0_rad, hands_hz=hands_hz, hands_damping=hands_damping)
        self.aim_time_s, self.max_rad, self.theta0_rad = float(aim_time_s), float(max_rad), float(theta0_rad)
        self.damping_s = float(damping_s)
        self.omega_rad_s = 2.0 * np.pi * float(hands_hz)
        self.zeta = float(hands_damping)
        self.speed_gain_per_s, self.lift_share = float(speed_gain_per_s), float(lift_share)
        self.lift_window_s, self.speed = (float(lift_window_s[0]), float(lift_window_s[1])), speed
        self.params.update(aim_time_s=aim_time_s, max_rad=max_rad, theta0_rad=theta0_rad, damping_s=damping_s)
        self.params.update(hands_hz=hands_hz, hands_damping=hands_damping, speed_gain_per_s=speed_gain_per_s)
        self.params.update(lift_share=lift_share, lift_window_s=list(self.lift_window_s), speed=vars(speed))

    def aim_angle(self, observations: np.ndarray) -> np.ndarray:
        """(n,) rad: the visual angle of the aim point."""
        distance = np.clip(self.aim_time_s * np.maximum(observations[:, OBS_V_ETA], 0.0), 10.0, 100.0)
        return visual_angle(observations, distance)

    def wanted_steering(self, seen: np.ndarray, before: np.ndarray) -> np.ndarray:
        """(n,) rad: the soft-saturating aim with its rate's damping (class docstring), without noise."""
        angle = self.aim_angle(seen)
        rate = (angle - self.aim_angle(before)) / DT_S
        return self.max_rad * np.tanh(angle / self.theta0_rad) + self.damping_s * rate

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        wanted = self.wanted_steering(seen, before) + self.steer_noise_rad * noise[:, 0]
        accel = (
            self.omega_rad_s**2 * (wanted - command[:, 0]) - 2.0 * self.zeta * self.omega_rad_s * memory[:, 0]
        )
        memory[:, 0] += accel * DT_S
        command[:, 0] += memory[:, 0] * DT_S
        speed = seen[:, OBS_V_ETA]
        curvature, window = curvature_window(seen, *self.lift_window_s)
        sharpest = np.where(window, np.abs(curvature), 0.0).max(axis=1)
        accel_mps2 = (
            self.speed_gain_per_s * (self.speed.target(seen) - speed) - self.lift_share * speed**2 * sharpest
        )
        force = DEFAULT_VEHICLE.mass_kg * accel_mps2 + DEFAULT_VEHICLE.resistance_n(speed)
        command[:, 1] = force + self.force_noise_n * noise[:, 1]
        return command, memory


class SatisficingDriver(DelayedDriver):
    """Time-to-line-crossing steering and a lift-off pedal (module docstring) on o_{k - delay}.

    The time to line crossing TLC (:meth:`time_to_line_crossing`): how soon the car, kept on its
    present arc, would be more than ``band_m`` from the median. While TLC >= ``tlc_s`` the wheel holds;
    below, it moves toward ``far_gain * theta_far + kappa (L + K v^2)`` (theta_far the visual angle of
    the median ``far_time_s v`` ahead, kappa the mean curvature 0.5 .. 1.5 s ahead) by at most
    ``hand_rate_radps``, plus motor noise ``steer_noise_rad``. Pedal: the resistance plus
    ``mass * speed_gain_per_s (target - v)`` (:class:`SpeedLoop`'s target), and 0 N of drive while
    TLC < ``tlc_s`` (braking is kept), plus noise ``force_noise_n``. Its gains were set only so that
    it drives its own roads (five 2 km roads from seed 6000, none at the steering limit), before any
    model was trained on it.
    """

    TLC_TIMES_S = np.arange(0.5, 3.01, 0.1)
    """The look-ahead times of the crossing check, s (from 0.5 s: nearer, the first preview point is
    the median's nearest known point)."""

    def __init__(
        self,
        delay_steps: int = 9,
        band_m: float = 0.4,
        tlc_s: float = 1.5,
        far_time_s: float = 1.2,
        far_gain: float = 0.25,
        hand_rate_radps: float = 0.3,
        speed_gain_per_s: float = 0.5,
        speed: SpeedLoop = SpeedLoop(preferred_speed_mps=23.0, lat_accel_mps2=3.0),
        steer_noise_rad: float = 0.001,
        force_noise_n: float = 50.0,
        seed: int = 0,
    ) -> None:
        super().__init__(delay_steps, steer_noise_rad, force_noise_n, seed)
        self.check_positive(
            band_m=band_m, tlc_s=tlc_s, far_time_s=far_time_s, hand_rate_radps=hand_rate_radps
        )
        self.band_m, self.tlc_s, self.far_time_s = float(band_m), float(tlc_s), float(far_time_s)
        self.far_gain, self.hand_step_rad = float(far_gain), float(hand_rate_radps) * DT_S
        self.speed_gain_per_s, self.speed = float(speed_gain_per_s), speed
        self.params.update(band_m=band_m, tlc_s=tlc_s, far_time_s=far_time_s, far_gain=far_gain)
        self.params.update(
            hand_rate_radps=hand_rate_radps, speed_gain_per_s=speed_gain_per_s, speed=vars(speed)
        )

    def time_to_line_crossing(self, observations: np.ndarray) -> np.ndarray:
        """(n,) s: the first of the times :data:`TLC_TIMES_S` at which the car, kept on its present
        arc (lateral ``v_y t + v r t^2 / 2``, r the yaw rate), would lie more than ``band_m`` from the
        median point ``v t`` ahead; infinite if none."""
        points = preview_points(observations)
        speed = np.maximum(observations[:, OBS_V_ETA], 0.0)
        tlc = np.full(len(observations), np.inf)
        for time_s in self.TLC_TIMES_S[::-1]:
            median = point_ahead(points, speed * time_s)[:, 1]
            car = observations[:, OBS_V_XI] * time_s + 0.5 * speed * observations[:, OBS_YAW_RATE] * time_s**2
            tlc = np.where(np.abs(car - median) > self.band_m, time_s, tlc)
        return tlc

    def wanted_steering(self, observations: np.ndarray) -> np.ndarray:
        """(n,) rad: the far point's angle times ``far_gain`` plus the bend's feed-forward."""
        speed = np.maximum(observations[:, OBS_V_ETA], 0.0)
        far = visual_angle(observations, np.clip(self.far_time_s * speed, 10.0, 100.0))
        curvature, window = curvature_window(observations, 0.5, 1.5)
        bend = np.where(
            window.any(axis=1),
            np.sum(curvature * window, axis=1) / np.maximum(window.sum(axis=1), 1),
            curvature[:, 0],
        )
        return self.far_gain * far + steady_steering_rad(bend, speed)

    def _decide(
        self, seen: np.ndarray, before: np.ndarray, command: np.ndarray, memory: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        urgent = self.time_to_line_crossing(seen) < self.tlc_s
        wanted = self.wanted_steering(seen) + self.steer_noise_rad * noise[:, 0]
        step = np.clip(wanted - command[:, 0], -self.hand_step_rad, self.hand_step_rad)
        command[urgent, 0] += step[urgent]
        speed = seen[:, OBS_V_ETA]
        drive = DEFAULT_VEHICLE.mass_kg * self.speed_gain_per_s * (self.speed.target(seen) - speed)
        drive = np.where(urgent, np.minimum(drive, 0.0), drive)
        command[:, 1] = (
            DEFAULT_VEHICLE.resistance_n(speed) * ~urgent + drive + self.force_noise_n * noise[:, 1]
        )
        return command, memory


TEST_DRIVERS: dict[str, type[DelayedDriver]] = {
    "two_point": TwoPointDriver,
    "intermittent": IntermittentDriver,
    "banded": BandedDriver,
    "preview": PreviewDriver,
    "spring_hands": SpringHandsDriver,
    "satisficing": SatisficingDriver,
}
"""The test drivers by name (default parameters: delays 10, 7, 8, 11, 14 and 9 steps)."""


def make_test_driver(name: str, seed: int = 0, **params: Any) -> DelayedDriver:
    """Test driver ``name`` (:data:`TEST_DRIVERS`) with motor-noise seed ``seed`` and ``params``."""
    if name not in TEST_DRIVERS:
        raise ValueError(f"unknown test driver {name!r}; test drivers: {', '.join(TEST_DRIVERS)}")
    return TEST_DRIVERS[name](seed=seed, **params)
