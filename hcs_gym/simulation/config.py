"""The env's configuration: :class:`EnvConfig` and the checks of start speeds and roads."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from hcs_gym.checks import check_finite_number, check_positive_int
from hcs_gym.dynamics import DEFAULT_VEHICLE, VehicleParams
from hcs_gym.layout import (
    DEFAULT_LATERAL_PENALTY_MPS,
    DEFAULT_SPEED_MPS,
    DEFAULT_TIME_LIMIT_S,
    DT_S,
    PREVIEW_HORIZON_M,
)
from hcs_gym.road.geometry import Road
from hcs_gym.road.random_road import RandomRoadConfig
from hcs_gym.road.resolve import resolve_road

MAX_TIME_LIMIT_S = 86_400.0
"""Bound of an env's ``time_limit_s`` (one day, 4.32 million physics steps at 50 Hz): what the
recorded datasets hold at most per episode (:data:`hcs_gym.recording.manifest.MAX_EPISODE_STEPS`)."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything that fixes an env's dynamics, roads and scoring (validated; see HCSDrivingEnv)."""

    road: Road | None = None
    random_road: RandomRoadConfig = field(default_factory=RandomRoadConfig)
    speed_mps: float = DEFAULT_SPEED_MPS
    action_repeat: int = 1
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    lateral_penalty_mps: float = DEFAULT_LATERAL_PENALTY_MPS
    vehicle: VehicleParams = DEFAULT_VEHICLE

    @classmethod
    def build(
        cls,
        road: Any = None,
        random_road: RandomRoadConfig | Mapping[str, Any] | None = None,
        speed_mps: float = DEFAULT_SPEED_MPS,
        action_repeat: int = 1,
        time_limit_s: float = DEFAULT_TIME_LIMIT_S,
        lateral_penalty_mps: float = DEFAULT_LATERAL_PENALTY_MPS,
        vehicle: VehicleParams | Mapping[str, Any] | None = None,
    ) -> EnvConfig:
        """Validate the env's keyword arguments (ValueError naming the argument)."""
        vehicle = _parameters(vehicle, VehicleParams, "vehicle", DEFAULT_VEHICLE)
        random_road = _parameters(random_road, RandomRoadConfig, "random_road", RandomRoadConfig())
        time_limit_s = check_finite_number(time_limit_s, "time_limit_s")
        if not DT_S <= time_limit_s <= MAX_TIME_LIMIT_S:
            raise ValueError(
                f"time_limit_s must be finite and > 0, at least one physics step of {DT_S} s, and at most "
                f"{MAX_TIME_LIMIT_S:,.0f} s (one day), got {time_limit_s!r}"
            )
        action_repeat = check_positive_int(action_repeat, "action_repeat")
        time_limit_steps = round(time_limit_s / DT_S)
        if action_repeat > time_limit_steps:
            raise ValueError(
                f"action_repeat must be <= the time limit's {time_limit_steps} physics steps "
                f"(time_limit_s / {DT_S} s), got {action_repeat}"
            )
        lateral_penalty_mps = check_finite_number(lateral_penalty_mps, "lateral_penalty_mps", 0.0)
        resolved = check_road(resolve_road(road), "road")
        return cls(
            resolved,
            random_road,
            check_speed(speed_mps, vehicle, "speed_mps"),
            action_repeat,
            time_limit_s,
            lateral_penalty_mps,
            vehicle,
        )

    @property
    def time_limit_steps(self) -> int:
        """Physics steps (of DT_S) before the episode is truncated."""
        return round(self.time_limit_s / DT_S)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable description (the road as its spec)."""
        return {
            "road": None if self.road is None else self.road.spec,
            "random_road": self.random_road.to_dict(),
            "speed_mps": self.speed_mps,
            "action_repeat": self.action_repeat,
            "time_limit_s": self.time_limit_s,
            "lateral_penalty_mps": self.lateral_penalty_mps,
            "vehicle": self.vehicle.to_dict(),
        }


def check_speed(speed_mps: Any, vehicle: VehicleParams, name: str) -> float:
    """A start speed in [0, top speed] m/s, else ValueError naming ``name``."""
    speed = check_finite_number(speed_mps, name, 0.0)
    top = vehicle.top_speed_mps()
    if speed > top:
        raise ValueError(f"{name} must be in [0, {top:.2f}] m/s (the car's top speed), got {speed_mps!r}")
    return speed


def check_road(road: Road | None, name: str) -> Road | None:
    """Reject roads shorter than the preview horizon."""
    if road is not None and road.length_m < PREVIEW_HORIZON_M:
        raise ValueError(
            f"{name} is {road.length_m:.1f} m long, shorter than the {PREVIEW_HORIZON_M:.0f} m preview "
            "horizon"
        )
    return road


def _parameters(value: Any, kind: type, name: str, default: Any) -> Any:
    """``value`` as a ``kind`` (VehicleParams or RandomRoadConfig): None gives ``default``, a mapping
    its keyword arguments (unknown keys raise ValueError listing the known ones)."""
    if value is None:
        return default
    if isinstance(value, kind):
        return value
    if not isinstance(value, Mapping):
        raise ValueError(
            f"{name} must be None, a {kind.__name__} or a dict of its keyword arguments, got {value!r}"
        )
    known = [f.name for f in fields(kind) if f.init]
    unknown = sorted((key for key in value if key not in known), key=repr)
    if unknown:
        raise ValueError(f"{name} has unknown key(s) {unknown}; known: {known}")
    return kind(**value)
