"""What evaluation keeps of one episode: the applied commands and the car's per-step info, as arrays.

A :class:`Trajectory` of T steps holds the commands u_0..u_{T-1} the env applied (float32-cast and
clipped, read back from the observations o_1..o_T, so they are exactly what drove the car) and, for
k = 0..T (row 0 is the reset), the info values the skill criteria need: world pose, arc length along
the median, lateral offset, speed, body-frame lateral and longitudinal acceleration, cumulative
positive tractive energy ("fuel"), and the curvature of the median at the car's arc length.

Its ``end_reason`` is the env's (``road_end``, ``off_road``, ``spin_out``, ``time_limit``) or
:data:`INVALID_ACTION` when the policy returned a NaN/inf command: the episode then stops at the
last valid state, recorded as a failed episode rather than raised.
:meth:`Trajectory.from_episode` reads a recorded demonstration (:func:`hcs_gym.recording.load`), so a
driver's recordings and a model's rollouts are scored by the same code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hcs_gym.road import Road

COMPLETED = "road_end"
"""The only end reason of a *completed* episode."""
INVALID_ACTION = "invalid_action"
"""End reason of an episode whose policy returned a non-finite command (NaN, inf, or a value whose
float32 cast overflows): not an env end reason, an evaluation one."""

_ROW_ARRAYS = (
    "arc_length_m",
    "lateral_offset_m",
    "speed_mps",
    "lat_accel_mps2",
    "lon_accel_mps2",
    "energy_J",
    "curvature_per_m",
)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One episode of T steps (module docstring). Arrays are float64 and read-only.

    ``commands`` (T, 2) = (delta_rad, P_f_N) of u_0..u_{T-1}; ``poses`` (T + 1, 3) world (x_m, y_m,
    psi_rad); each of ``arc_length_m``, ``lateral_offset_m`` (+ left), ``speed_mps``,
    ``lat_accel_mps2``, ``lon_accel_mps2`` (body-frame specific forces, mean over the step that led
    to row k; 0 at the reset), ``energy_J`` (cumulative) and ``curvature_per_m`` (of the median at
    ``arc_length_m``, + left) is (T + 1,). ``dt_s`` is the env step (0.02 s x action repeat);
    ``road_spec`` rebuilds the road (:meth:`hcs_gym.road.Road.from_spec`); ``seed`` is the reset
    seed (None if none).
    """

    commands: np.ndarray
    poses: np.ndarray
    arc_length_m: np.ndarray
    lateral_offset_m: np.ndarray
    speed_mps: np.ndarray
    lat_accel_mps2: np.ndarray
    lon_accel_mps2: np.ndarray
    energy_J: np.ndarray  # noqa: N815  (the env's info key)
    curvature_per_m: np.ndarray
    end_reason: str
    dt_s: float
    road_spec: dict[str, Any] = field(default_factory=dict)
    seed: int | None = None

    def __post_init__(self) -> None:
        commands = _frozen(self.commands, "commands")
        if commands.ndim != 2 or commands.shape[1] != 2:
            raise ValueError(f"trajectory commands must have shape (T, 2), got {commands.shape}")
        rows = commands.shape[0] + 1
        poses = _frozen(self.poses, "poses")
        if poses.shape != (rows, 3):
            raise ValueError(
                f"trajectory poses must have shape ({rows}, 3) for T = {rows - 1}, got {poses.shape}"
            )
        object.__setattr__(self, "commands", commands)
        object.__setattr__(self, "poses", poses)
        for name in _ROW_ARRAYS:
            values = _frozen(getattr(self, name), name)
            if values.shape != (rows,):
                raise ValueError(
                    f"trajectory {name} must have shape ({rows},) (T + 1, reset first), not {values.shape}"
                )
            object.__setattr__(self, name, values)
        if not (isinstance(self.end_reason, str) and self.end_reason):
            raise ValueError(f"trajectory end_reason must be a non-empty string, got {self.end_reason!r}")
        if not (np.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ValueError(f"trajectory dt_s must be finite and > 0, got {self.dt_s!r}")
        object.__setattr__(self, "dt_s", float(self.dt_s))

    @property
    def n_steps(self) -> int:
        """T, the number of commands."""
        return self.commands.shape[0]

    @property
    def completed(self) -> bool:
        """Whether the car reached the road's end (``end_reason == "road_end"``)."""
        return self.end_reason == COMPLETED

    @classmethod
    def from_episode(cls, episode: Any) -> Trajectory:
        """The trajectory of a recorded :class:`hcs_gym.recording.Episode` (or any object with its
        ``commands``, ``poses``, ``infos`` and ``metadata.road_spec / end_reason / dt_s / reset_seed``)."""
        meta = episode.metadata
        infos = episode.infos
        missing = [k for k in _ROW_ARRAYS[:-1] if k not in infos]
        if missing:
            raise ValueError(f"episode {getattr(episode, 'index', '?')} lacks the info keys {missing}")
        arc = np.asarray(infos["arc_length_m"], dtype=np.float64)
        road = Road.from_spec(meta.road_spec)
        return cls(
            commands=episode.commands,
            poses=episode.poses,
            **{k: infos[k] for k in _ROW_ARRAYS[:-1]},
            curvature_per_m=road.curvature_at(arc),
            end_reason=str(meta.end_reason),
            dt_s=float(meta.dt_s),
            road_spec=dict(meta.road_spec),
            seed=meta.reset_seed,
        )


def _frozen(values: Any, name: str) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    if not np.isfinite(array).all():
        raise ValueError(f"trajectory {name} holds NaN or inf values")
    array.flags.writeable = False
    return array
