"""A person at the keyboard or gamepad as a policy: key state → command, as pure functions.

Keyboard (arrows or WASD): while left/right is held the steering angle ramps at a limited rate toward
its stop (+ is to the left, as in the env) and it re-centres when released; while gas is held P_f
ramps up to the action space's maximum (+4000 N), while brake is held down to its minimum (−8000 N)
— one signed P_f, as the article's eq. (30) note says — and with both pedals released it returns to
0 (coasting). Brake wins when both are held. The rates are :class:`RampRates`, our choice (the
article gives none): up to ``full_rate_speed_mps`` (10 m/s) the steering ramps at 0.5 rad/s and
re-centres at 1 rad/s, gas and brake take 0.5 s to the stop. Faster, the steering rates fall as
(v0/v)² — the lateral acceleration a steering angle gives grows as v², so this keeps the rate of
change of lateral acceleration a tap makes the same as at v0 — and the pedal ramps as v0/v (the
power P_f·v a pedal gives grows as v); letting a pedal go stays fast. A 0.2 s tap at 25 m/s
(90 km/h) moves the steering 0.5 · 0.16 · 0.2 = 0.016 rad.

Gamepad (pygame-ce joystick): one stick's horizontal axis steers (left = +delta), its vertical axis
(up = gas, down = brake) sets P_f proportionally, both with a dead zone. Analog axes already give a
person rate-limited hands, so no ramp is added; but the stick's steering range shrinks with speed
like the keyboard's rates, as (v0/v)² above ``full_range_speed_mps`` (10 m/s): the lateral
acceleration of a steering angle grows as v², so full travel then asks about the same lateral
acceleration at every speed (v0² δ_max / L ≈ 8 m/s², near the tyres' grip) instead of a spin at
90 km/h, and the stick keeps its resolution where small angles matter. At 25 m/s full travel is
0.2 · 0.16 = 0.032 rad.

Events are read from pygame's queue by :class:`InputTracker` through the key map every hcs-gym window
shares (:mod:`hcs_gym.recording.keymap`, which keeps its own set of held keys, so posted events drive it
exactly like real ones).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hcs_gym.layout import OBS_V_ETA, OBS_V_XI
from hcs_gym.recording.keymap import DRIVE_ACTIONS, Action, KeyInput


@dataclass(frozen=True)
class ControlKeys:
    """Which driving keys are held."""

    left: bool = False
    right: bool = False
    gas: bool = False
    brake: bool = False


def speed_factor(speed_mps: float, full_speed_mps: float, power: int) -> float:
    """min(1, (v0/v)^power) at the car's ``speed_mps``, v0 = ``full_speed_mps``."""
    return min(1.0, (full_speed_mps / max(abs(float(speed_mps)), 1e-9)) ** power)


@dataclass(frozen=True)
class RampRates:
    """How fast keyboard commands move, per second, up to ``full_rate_speed_mps`` (module docstring)."""

    steer_radps: float = 0.5
    """Toward the stop while left/right is held."""
    centre_radps: float = 1.0
    """Back toward 0 when released (or when steering against the current side)."""
    gas_nps: float = 8000.0
    brake_nps: float = 16000.0
    release_nps: float = 16000.0
    """Back toward 0 N with both pedals released (or when switching pedal); not scaled with speed."""
    full_rate_speed_mps: float = 10.0
    """v0: above it the steering rates fall as (v0/v)², the gas and brake ramps as v0/v."""

    def steer_scale(self, speed_mps: float) -> float:
        """The factor on the steering rates at ``speed_mps``: min(1, (v0/v)²)."""
        return speed_factor(speed_mps, self.full_rate_speed_mps, 2)

    def pedal_scale(self, speed_mps: float) -> float:
        """The factor on the gas and brake ramps at ``speed_mps``: min(1, v0/v)."""
        return speed_factor(speed_mps, self.full_rate_speed_mps, 1)

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not value > 0:
                raise ValueError(f"RampRates.{name} must be > 0, got {value}")


@dataclass(frozen=True)
class GamepadAxes:
    """Which joystick axes drive, the dead zone (fraction of full travel) around rest, and the speed
    up to which full travel reaches the steering stop (module docstring)."""

    steer: int = 0
    pedal: int = 1
    deadzone: float = 0.08
    full_range_speed_mps: float = 10.0

    def __post_init__(self) -> None:
        if not 0 <= self.deadzone < 1:
            raise ValueError(f"GamepadAxes.deadzone must be in [0, 1), got {self.deadzone}")
        if not self.full_range_speed_mps > 0:
            raise ValueError(f"GamepadAxes.full_range_speed_mps must be > 0, got {self.full_range_speed_mps}")

    def steer_range(self, speed_mps: float) -> float:
        """The share of the steering stop full travel reaches at ``speed_mps``: min(1, (v0/v)²)."""
        return speed_factor(speed_mps, self.full_range_speed_mps, 2)


DEFAULT_RAMP_RATES = RampRates()
DEFAULT_GAMEPAD_AXES = GamepadAxes()


def _approach(value: float, target: float, max_step: float) -> float:
    """``value`` moved toward ``target`` by at most ``max_step``."""
    return float(np.clip(target, value - max_step, value + max_step))


def ramp_command(
    command: np.ndarray,
    keys: ControlKeys,
    low: np.ndarray,
    high: np.ndarray,
    dt_s: float,
    rates: RampRates = DEFAULT_RAMP_RATES,
    speed_mps: float = 0.0,
) -> np.ndarray:
    """The keyboard command one step of ``dt_s`` after ``command`` = (delta_rad, P_f_N) with ``keys`` held.

    ``low``/``high`` are the action bounds (the stops). Steering toward the side it already points
    to moves at ``steer_radps``; back toward (and through) the centre at least at ``centre_radps``;
    both times :meth:`RampRates.steer_scale` of the car's ``speed_mps``, the gas and brake ramps
    times :meth:`RampRates.pedal_scale`.
    """
    steer, force = float(command[0]), float(command[1])
    direction = int(keys.left) - int(keys.right)
    steer_target = float(high[0]) if direction > 0 else float(low[0]) if direction < 0 else 0.0
    if direction == 0:
        steer_rate = rates.centre_radps
    elif steer * direction < 0:  # steering back through the centre to the other side
        steer_rate = max(rates.steer_radps, rates.centre_radps)
    else:
        steer_rate = rates.steer_radps
    steer_rate *= rates.steer_scale(speed_mps)
    if keys.brake:
        force_target, force_rate = float(low[1]), rates.brake_nps * rates.pedal_scale(speed_mps)
    elif keys.gas:
        force_target, force_rate = float(high[1]), rates.gas_nps * rates.pedal_scale(speed_mps)
    else:
        force_target, force_rate = 0.0, rates.release_nps
    if force * force_target < 0:  # switching pedal: lift off at least as fast as releasing
        force_rate = max(force_rate, rates.release_nps)
    return np.array(
        [_approach(steer, steer_target, steer_rate * dt_s), _approach(force, force_target, force_rate * dt_s)]
    )


def _deadzoned(value: float, deadzone: float) -> float:
    magnitude = max(0.0, min(1.0, abs(value)) - deadzone) / (1.0 - deadzone)
    return float(np.copysign(magnitude, value))


def gamepad_command(
    steer_axis: float,
    pedal_axis: float,
    low: np.ndarray,
    high: np.ndarray,
    deadzone: float = DEFAULT_GAMEPAD_AXES.deadzone,
    steer_range: float = 1.0,
) -> np.ndarray:
    """Command from stick positions in [−1, 1] (SDL: left and up are negative).

    Stick left → +delta up to ``steer_range`` × ``high[0]``, right → down to ``steer_range`` ×
    ``low[0]`` (:meth:`GamepadAxes.steer_range` of the car's speed); stick up → P_f up to ``high[1]``
    (gas), down → down to ``low[1]`` (brake); linear outside the dead zone.
    """
    steer = _deadzoned(steer_axis, deadzone) * steer_range
    pedal = _deadzoned(pedal_axis, deadzone)
    delta = -steer * float(high[0]) if steer < 0 else steer * float(low[0])
    force = -pedal * float(high[1]) if pedal < 0 else pedal * float(low[1])
    return np.array([delta + 0.0, force + 0.0])  # + 0.0 turns -0.0 into 0.0


@dataclass
class InputTracker(KeyInput):
    """The person's input, read by :meth:`poll` through the windows' one key map (driving keys too)."""

    actions: tuple[Action, ...] = DRIVE_ACTIONS

    def controls(self) -> ControlKeys:
        """The driving keys held now."""
        return ControlKeys(**{name: Action(name) in self.held for name in ("left", "right", "gas", "brake")})


class HumanDriver:
    """A person as an SB3-style policy: ``predict`` returns the command their input gives now.

    The caller polls ``tracker`` once per frame (for pause and quit as well); ``predict`` advances
    the keyboard ramp by one step at the observation's speed (|(v_xi, v_eta)|), or reads the gamepad's
    axes (their steering range at that speed).
    Single env only (a person drives one car); ``episode_start`` re-centres the controls.
    """

    def __init__(
        self,
        low: np.ndarray,
        high: np.ndarray,
        dt_s: float,
        tracker: InputTracker,
        rates: RampRates = DEFAULT_RAMP_RATES,
        joystick: Any | None = None,
        axes: GamepadAxes = DEFAULT_GAMEPAD_AXES,
    ) -> None:
        self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        self.dt_s, self.tracker, self.rates = dt_s, tracker, rates
        self.joystick, self.axes = joystick, axes
        self.command = np.zeros(2)

    @property
    def params(self) -> dict[str, Any]:
        """What the recording stores as ``driver_params``."""
        if self.joystick is not None:
            return {"input": "gamepad", "joystick_name": self.joystick.get_name(), **asdict(self.axes)}
        return {"input": "keyboard", **asdict(self.rates)}

    def predict(
        self,
        observation: np.ndarray,
        state: None = None,
        episode_start: np.ndarray | bool | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The command for this step, (delta_rad, P_f_N) float32, and no recurrent state."""
        if np.asarray(observation).ndim != 1:
            raise ValueError(f"HumanDriver drives one car: observation shape {np.shape(observation)}")
        if episode_start is not None and np.any(episode_start):
            self.command = np.zeros(2)
        speed_mps = float(np.hypot(observation[OBS_V_XI], observation[OBS_V_ETA]))
        if self.joystick is not None:
            self.command = gamepad_command(
                self.joystick.get_axis(self.axes.steer),
                self.joystick.get_axis(self.axes.pedal),
                self.low,
                self.high,
                self.axes.deadzone,
                self.axes.steer_range(speed_mps),
            )
        else:
            self.command = ramp_command(
                self.command, self.tracker.controls(), self.low, self.high, self.dt_s, self.rates, speed_mps
            )
        return self.command.astype(np.float32), None
