"""What a log's columns hold and in which units, and their conversion to the env's command layout.

A log's command becomes ``[delta_rad, P_f_N]`` (``HCSDriving-v0``'s action, eq. 30-31):

* steering in rad, deg, or normalised to [-1, 1] of a stated full lock (rad); ``steer_positive``
  says which way a positive value turns (the env's ``+delta`` is to the left);
* the longitudinal command from one force column (N, as is), or from normalised pedals: throttle
  in [-1, 1] (a negative throttle brakes, as in some Udacity simulator versions), brake in [0, 1], or
  one combined pedal (throttle - brake) in [-1, 1]. Pedals map onto the env's force limits of
  :mod:`hcs_gym.layout`: ``P_f = FORCE_MAX_N * drive + FORCE_MIN_N * braking`` = 4000 N * drive -
  8000 N * braking, with drive = max(throttle, 0) and braking = max(brake, -min(throttle, 0)) (the
  harder of the two pedals); a pedal the log lacks counts as released;
* speed in m/s, km/h or mph, stored in m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N

SteerUnit = Literal["rad", "deg", "normalised"]
SpeedUnit = Literal["m/s", "km/h", "mph"]
STEER_UNITS: tuple[SteerUnit, ...] = ("rad", "deg", "normalised")
SPEED_UNITS: tuple[SpeedUnit, ...] = ("m/s", "km/h", "mph")
STEER_DIRECTIONS = ("left", "right")
MPS_PER_SPEED_UNIT = {"m/s": 1.0, "km/h": 1.0 / 3.6, "mph": 0.44704}
"""m/s per unit of speed (1 mph = 0.44704 m/s exactly)."""

UDACITY_COLUMNS = ("center", "left", "right", "steering", "throttle", "brake", "speed")
"""The columns of the Udacity simulator's ``driving_log.csv``, in order (the simulator writes no header)."""
UDACITY_FULL_LOCK_RAD = math.radians(25.0)
"""The Udacity simulator's full lock: it logs the steering angle over its car's 25-degree maximum."""


@dataclass(frozen=True)
class LogColumns:
    """Which header column holds what. ``steer`` and one longitudinal command are required: ``force``
    (N), or ``pedal`` (throttle - brake), or ``throttle`` and/or ``brake``; ``time`` is required by
    the ``csv`` format (the Udacity format reads it from the image names); ``speed`` is optional."""

    steer: str
    time: str | None = None
    throttle: str | None = None
    brake: str | None = None
    pedal: str | None = None
    force: str | None = None
    speed: str | None = None

    def __post_init__(self) -> None:
        kinds = [name for name in ("force", "pedal") if getattr(self, name) is not None]
        if self.throttle is not None or self.brake is not None:
            kinds.append("throttle/brake")
        if len(kinds) != 1:
            raise ValueError(
                "give one longitudinal command: a force column (N), a pedal column (throttle - brake) or "
                f"throttle and/or brake columns; got {kinds or 'none'}"
            )

    def roles(self) -> dict[str, str]:
        """role -> column name, for the columns given."""
        return {role: name for role, name in vars(self).items() if name is not None}


@dataclass(frozen=True)
class LogUnits:
    """The units of a log's columns (see the module docstring). ``time_format``: a ``strptime``
    format of the time column's datetimes, ``None`` when it holds seconds."""

    steer: SteerUnit = "rad"
    full_lock_rad: float | None = None
    steer_positive: Literal["left", "right"] = "left"
    speed: SpeedUnit = "m/s"
    time_format: str | None = None

    def __post_init__(self) -> None:
        if self.steer not in STEER_UNITS:
            raise ValueError(f"steering unit must be one of {STEER_UNITS}, got {self.steer!r}")
        if self.speed not in SPEED_UNITS:
            raise ValueError(f"speed unit must be one of {SPEED_UNITS}, got {self.speed!r}")
        if self.steer_positive not in STEER_DIRECTIONS:
            raise ValueError(f"steer_positive must be one of {STEER_DIRECTIONS}, got {self.steer_positive!r}")
        lock = self.full_lock_rad
        if (self.steer == "normalised") != (lock is not None):
            raise ValueError(
                "normalised steering needs its full lock (rad), and only normalised steering has one"
            )
        if lock is not None and not (math.isfinite(lock) and 0 < lock < math.pi / 2):
            raise ValueError(f"full lock must be in (0, pi/2) rad, got {lock}")


UDACITY_UNITS = LogUnits("normalised", UDACITY_FULL_LOCK_RAD, "right", "mph")
"""The Udacity simulator's units: steering normalised to its 25-degree lock, positive to the right
(Unity's wheel steer angle); speed in mph (``CarController.CurrentSpeed``)."""


def first_outside(values: np.ndarray, low: float, high: float) -> int | None:
    """Index of the first value outside [low, high], or None."""
    bad = (values < low) | (values > high)
    return int(np.argmax(bad)) if bad.any() else None


def steering_rad(values: np.ndarray, units: LogUnits) -> np.ndarray:
    """The env's delta (rad, + to the left) of a steering column (normalised values checked by the caller)."""
    if units.steer == "deg":
        delta = np.radians(values)
    elif units.steer == "normalised":
        delta = values * units.full_lock_rad
    else:
        delta = values.astype(np.float64)
    return -delta if units.steer_positive == "right" else delta


def force_n(
    throttle: np.ndarray | None,
    brake: np.ndarray | None,
    pedal: np.ndarray | None,
    force: np.ndarray | None,
    n: int,
) -> np.ndarray:
    """P_f, N, of the longitudinal columns given (see the module docstring)."""
    if force is not None:
        return force.astype(np.float64)
    if pedal is not None:
        throttle = pedal
    drive = np.zeros(n) if throttle is None else np.maximum(throttle, 0.0)
    braking = np.zeros(n) if throttle is None else -np.minimum(throttle, 0.0)
    if brake is not None:
        braking = np.maximum(braking, brake)
    return FORCE_MAX_N * drive + FORCE_MIN_N * braking


def speed_mps(values: np.ndarray, units: LogUnits) -> np.ndarray:
    """A speed column in m/s."""
    return values * MPS_PER_SPEED_UNIT[units.speed]
