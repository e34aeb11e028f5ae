"""Skill indices J: one number per model from the skill criteria of its episodes (lower is better).

The article's "Future Work" proposes optimising a stable HCS model "with respect to some skill
criterion" by SPSA. A skill index here is a callable ``J(rows) -> float`` over the per-episode rows of
:func:`hcs_gym.evaluation.skill_criteria` (one dict per episode), registered under a name in
:data:`SKILL_INDICES` (:func:`register_skill_index` adds one, :func:`skill_index` looks one up). J is
NaN when it cannot be measured: no episode, an episode the model ended with NaN or infinite commands
(end reason ``invalid_action``: a perturbed network that overflows), or a criterion it needs NaN in
some episode (the energy per km of a car that left the road within its first metre); the optimiser
then counts that evaluation as failed.

Both built-in indices are a mean over episodes of a per-episode cost plus the same two penalties
(:class:`Penalties`), in the cost's own unit:

* ``off_road`` per episode that did not complete its road (left it, spun, ran out of time, NaN
  commands) - default 1000, so a failed road costs about as much as one more road's energy;
* ``lat_accel`` per m/s^2 by which the episode's largest |lateral acceleration| exceeds
  ``lat_accel_limit_mps2`` - default 4.0 m/s^2, about 0.4 g, the usual limit of comfortable cornering
  for car passengers (the article's skill criterion (3), "maximum exhibited lateral forces"); 200 per
  m/s^2, so one m/s^2 over the limit costs about a third of a typical episode's energy per km.

``energy`` (the default): energy per km, ``energy_kJ_per_km`` of
:mod:`hcs_gym.evaluation.criteria` - the positive tractive work, the integral over the episode of
max(F_x, 0) v_eta dt (the env's ``info["energy_J"]``, the article's "fuel"), divided by the progress
along the median; braking returns nothing. ``lane``: the RMS distance from the median in cm
(criterion (2), ``rms_offset_m`` x 100), with the penalties in cm.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hcs_gym.checks import check_finite_number
from hcs_gym.evaluation import INVALID_ACTION

LAT_ACCEL_LIMIT_MPS2 = 4.0
"""Default lateral-acceleration limit, m/s^2 (about 0.4 g, module docstring)."""
OFF_ROAD_PENALTY = 1000.0
"""Default cost of an episode that did not complete its road (in the index's unit)."""
LAT_ACCEL_PENALTY = 200.0
"""Default cost per m/s^2 of lateral acceleration above the limit (in the index's unit, per episode)."""

Rows = Sequence[Mapping[str, Any]]
"""The skill-criteria rows of a model's episodes (:func:`hcs_gym.evaluation.skill_criteria`)."""


@dataclass(frozen=True)
class Penalties:
    """The penalties every built-in index adds per episode (module docstring)."""

    off_road: float = OFF_ROAD_PENALTY
    lat_accel: float = LAT_ACCEL_PENALTY
    lat_accel_limit_mps2: float = LAT_ACCEL_LIMIT_MPS2

    def __post_init__(self) -> None:
        for name in ("off_road", "lat_accel", "lat_accel_limit_mps2"):
            if not check_finite_number(getattr(self, name), f"penalty {name}") >= 0:
                raise ValueError(f"penalty {name} must be >= 0, got {getattr(self, name)}")

    def of(self, row: Mapping[str, Any]) -> float:
        """The penalty of one episode's row (needs ``completed`` and ``max_abs_lat_accel_mps2``)."""
        excess = max(float(row["max_abs_lat_accel_mps2"]) - self.lat_accel_limit_mps2, 0.0)
        return (0.0 if row["completed"] else self.off_road) + self.lat_accel * excess


@dataclass(frozen=True)
class SkillIndex:
    """A skill index J (module docstring): ``cost(row)`` of one episode in ``unit``, averaged over the
    episodes, plus the :class:`Penalties`. Call it on the rows of a model's episodes."""

    name: str
    unit: str
    description: str
    cost: Callable[[Mapping[str, Any]], float]
    penalties: Penalties = Penalties()

    def __call__(self, rows: Rows) -> float:
        """J of the episodes ``rows`` (lower is better); NaN when it cannot be measured."""
        if not rows:
            return math.nan
        total = 0.0
        for row in rows:
            if row["end_reason"] == INVALID_ACTION:
                return math.nan
            cost = float(self.cost(row))
            if not math.isfinite(cost):
                return math.nan
            total += cost + self.penalties.of(row)
        return total / len(rows)


def _energy(row: Mapping[str, Any]) -> float:
    return float(row["energy_kJ_per_km"])


def _lane(row: Mapping[str, Any]) -> float:
    return 100.0 * float(row["rms_offset_m"])


SKILL_INDICES: dict[str, SkillIndex] = {}
"""The registered skill indices by name (:func:`register_skill_index`)."""
DEFAULT_SKILL_INDEX = "energy"


def register_skill_index(index: SkillIndex) -> SkillIndex:
    """Add ``index`` to :data:`SKILL_INDICES` under its name (ValueError if the name is taken)."""
    if not index.name or index.name in SKILL_INDICES:
        taken = ", ".join(sorted(SKILL_INDICES))
        raise ValueError(f"a skill index needs a new name, got {index.name!r}; taken: {taken}")
    SKILL_INDICES[index.name] = index
    return index


def skill_index(name: str) -> SkillIndex:
    """The registered index ``name``, else ValueError listing the names."""
    if name not in SKILL_INDICES:
        raise ValueError(f"unknown skill criterion {name!r}; known: {', '.join(sorted(SKILL_INDICES))}")
    return SKILL_INDICES[name]


register_skill_index(
    SkillIndex("energy", "kJ/km", "positive tractive work per km of progress + penalties", _energy)
)
register_skill_index(SkillIndex("lane", "cm", "RMS distance from the median + penalties", _lane))
