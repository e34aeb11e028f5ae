"""Skill criteria of one driving episode, after the article's "Future Work" section.

The article names task-dependent skill criteria for driving - "(1) average fuel consumption per mile,
(2) RMS distance from the center of the lane, (3) maximum exhibited lateral and longitudinal forces,
(4) performance in tight turns, (5) average velocity, and (6) control output (i.e. steering and power)
magnitudes" - and task-independent ones, "(1) long-term consistency, (2) generalizability, and (3)
robustness", and contrasts Stan's smoother, more fuel-efficient ride with Oliver's higher speed and
broader stability (Fig. 5, Fig. 9). :func:`skill_criteria` computes, per episode (:data:`CRITERIA`
lists every column with its unit and the article's item):

* completion - ``completed`` (``end_reason == "road_end"``), ``end_reason``; ``steps``, ``time_s``,
  ``distance_m`` (progress along the median, final minus initial arc length);
* (1) ``energy_kJ_per_km``: positive tractive work (``info["energy_J"]``, the env's "fuel") per km of
  progress - SI units for the article's "per mile"; undefined (NaN) below 1 m of progress;
* (2) ``rms_offset_m`` and ``max_abs_offset_m``: distance from the median (the lane's centre);
* (3) ``max_abs_lat_accel_mps2``, ``max_abs_lon_accel_mps2``: the largest body-frame accelerations,
  i.e. the article's forces divided by the car's mass;
* (4) tight turns: the samples where the median's radius is at most ``tight_radius_m`` (default 100 m:
  the tightest third of the 50-400 m log-uniform radii of the env's random roads) -
  ``tight_turn_fraction`` (share of the driving time spent there), ``tight_mean_speed_mps``,
  ``tight_rms_offset_m``, ``tight_max_abs_lat_accel_mps2`` (NaN when the car met no tight turn);
* (5) ``average_speed_mps``: progress along the median / elapsed time;
* (6) control magnitudes ``rms_steer_rad``, ``max_abs_steer_rad``, ``rms_force_N``, ``max_abs_force_N``
  and smoothness (the article's "smoother ride"): ``rms_steer_rate_radps``, ``rms_force_rate_Nps``
  (RMS of the command's change per step / dt) and ``steer_jumps``, ``force_jumps``: steps whose
  command changes by more than ``steer_jump_rad`` (default 0.01 rad in one 20 ms step, 0.5 rad/s at
  the road wheel - about 7 degrees of steering wheel at a 15:1 ratio - faster than deliberate smooth
  steering: the smooth presets never do it, the abrupt ones about once a second) or ``force_jump_N``
  (default 1200 N, a tenth of the force range, 0.7 m/s^2 of acceleration for the 1715 kg car, in one
  step: a pedal switched rather than pressed).

Sample conventions: state criteria use rows 1..T (the states the policy's commands produced; row 0,
the reset, is the same for every policy); command criteria use u_0..u_{T-1}, rates their T - 1
successive differences. A criterion with no sample to measure is NaN. Long-term consistency, the
task-independent criterion (1), is measured across episodes, not within one: see
:meth:`hcs_gym.evaluation.table.EvaluationTable.summary` (coefficient of variation over the seeds of
each road). Robustness is the stability profile (:mod:`hcs_gym.evaluation.stability`);
generalisability is completion and spread over unseen roads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from hcs_gym.evaluation.trajectory import Trajectory
from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N

MIN_DISTANCE_FOR_ENERGY_M = 1.0
"""Below this progress (m) energy per km is undefined (NaN) rather than huge."""


class Criterion(NamedTuple):
    """One column of the per-episode table: its name, unit, the article's item and a description."""

    name: str
    unit: str
    item: str
    description: str


CRITERIA: tuple[Criterion, ...] = (
    Criterion("completed", "", "completion", "reached the road's end (end_reason == road_end)"),
    Criterion("end_reason", "", "completion", "road_end, off_road, spin_out, time_limit or invalid_action"),
    Criterion("steps", "", "completion", "T, commands applied"),
    Criterion("time_s", "s", "completion", "T x dt"),
    Criterion("distance_m", "m", "completion", "progress along the median"),
    Criterion("energy_kJ_per_km", "kJ/km", "(1) fuel per mile", "positive tractive work per km of progress"),
    Criterion("rms_offset_m", "m", "(2) RMS distance from the centre", "RMS lateral offset from the median"),
    Criterion("max_abs_offset_m", "m", "(2) RMS distance from the centre", "largest |lateral offset|"),
    Criterion("max_abs_lat_accel_mps2", "m/s^2", "(3) max lateral force", "largest |lateral acceleration|"),
    Criterion(
        "max_abs_lon_accel_mps2", "m/s^2", "(3) max longitudinal force", "largest |longitudinal accel.|"
    ),
    Criterion("tight_turn_fraction", "", "(4) tight turns", "share of the time on radii <= tight_radius_m"),
    Criterion("tight_mean_speed_mps", "m/s", "(4) tight turns", "mean speed in tight turns"),
    Criterion("tight_rms_offset_m", "m", "(4) tight turns", "RMS lateral offset in tight turns"),
    Criterion(
        "tight_max_abs_lat_accel_mps2", "m/s^2", "(4) tight turns", "largest |lat. accel.| in tight turns"
    ),
    Criterion("average_speed_mps", "m/s", "(5) average velocity", "progress / time"),
    Criterion("rms_steer_rad", "rad", "(6) control magnitudes", "RMS steering angle"),
    Criterion("max_abs_steer_rad", "rad", "(6) control magnitudes", "largest |steering angle|"),
    Criterion("rms_force_N", "N", "(6) control magnitudes", "RMS front-tyre force"),
    Criterion("max_abs_force_N", "N", "(6) control magnitudes", "largest |front-tyre force|"),
    Criterion("rms_steer_rate_radps", "rad/s", "(6) smoothness", "RMS of the steering change per step / dt"),
    Criterion("rms_force_rate_Nps", "N/s", "(6) smoothness", "RMS of the force change per step / dt"),
    Criterion(
        "steer_jumps", "", "(6) smoothness", "steps whose steering changes by more than steer_jump_rad"
    ),
    Criterion("force_jumps", "", "(6) smoothness", "steps whose force changes by more than force_jump_N"),
)
CRITERION_NAMES: tuple[str, ...] = tuple(c.name for c in CRITERIA)


@dataclass(frozen=True)
class CriteriaSettings:
    """Thresholds of the criteria (module docstring gives the defaults' reasons)."""

    tight_radius_m: float = 100.0
    steer_jump_rad: float = 0.01
    force_jump_N: float = 0.1 * (FORCE_MAX_N - FORCE_MIN_N)  # noqa: N815  (N, the unit)

    def __post_init__(self) -> None:
        for name in ("tight_radius_m", "steer_jump_rad", "force_jump_N"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"CriteriaSettings.{name} must be a finite number > 0, got {value!r}")


def skill_criteria(trajectory: Trajectory, settings: CriteriaSettings | None = None) -> dict[str, Any]:
    """The criteria of one episode, keyed and ordered as :data:`CRITERION_NAMES` (module docstring)."""
    s = settings or CriteriaSettings()
    t = trajectory
    T = t.n_steps
    time_s = T * t.dt_s
    distance = float(t.arc_length_m[-1] - t.arc_length_m[0])
    energy = float(t.energy_J[-1] - t.energy_J[0])
    offset, speed = t.lateral_offset_m[1:], t.speed_mps[1:]
    lat, lon = t.lat_accel_mps2[1:], t.lon_accel_mps2[1:]
    tight = np.abs(t.curvature_per_m[1:]) * s.tight_radius_m >= 1.0
    steer, force = t.commands[:, 0], t.commands[:, 1]
    steer_change, force_change = np.diff(steer), np.diff(force)
    return {
        "completed": t.completed,
        "end_reason": t.end_reason,
        "steps": T,
        "time_s": time_s,
        "distance_m": distance,
        "energy_kJ_per_km": energy / distance if distance >= MIN_DISTANCE_FOR_ENERGY_M else math.nan,
        "rms_offset_m": _rms(offset),
        "max_abs_offset_m": _max_abs(offset),
        "max_abs_lat_accel_mps2": _max_abs(lat),
        "max_abs_lon_accel_mps2": _max_abs(lon),
        "tight_turn_fraction": float(tight.mean()) if T else math.nan,
        "tight_mean_speed_mps": float(speed[tight].mean()) if tight.any() else math.nan,
        "tight_rms_offset_m": _rms(offset[tight]),
        "tight_max_abs_lat_accel_mps2": _max_abs(lat[tight]),
        "average_speed_mps": distance / time_s if T else math.nan,
        "rms_steer_rad": _rms(steer),
        "max_abs_steer_rad": _max_abs(steer),
        "rms_force_N": _rms(force),
        "max_abs_force_N": _max_abs(force),
        "rms_steer_rate_radps": _rms(steer_change) / t.dt_s,
        "rms_force_rate_Nps": _rms(force_change) / t.dt_s,
        "steer_jumps": int(np.count_nonzero(np.abs(steer_change) > s.steer_jump_rad)),
        "force_jumps": int(np.count_nonzero(np.abs(force_change) > s.force_jump_N)),
    }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else math.nan
