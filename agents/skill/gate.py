"""The stability gate: only a stable model is optimised (the article's "Future Work").

Stable = completes at least :data:`STABLE_COMPLETION` (90 %) of :data:`N_TEST_ROADS` (20) unseen 2 km
random roads, seeds :data:`TEST_ROAD_SEED` .. + 19 (5000-5019: the unseen roads of
``experiments/hcs_fidelity.py``, on which no model of the project is trained). The same roads are the
test roads of an optimisation; its training roads (:mod:`agents.skill.optimise`, 6000 on) are others, and
the search's settings are chosen on a third set, the selection roads 7000-7019
(:func:`selection_roads`, ``experiments/skill_tuning.py``), driven by neither the search nor the report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from agents.skill.rollouts import drive_models, episodes_on

TEST_ROAD_SEED = 5000
N_TEST_ROADS = 20
TEST_ROAD_LENGTH_M = 2000.0
SELECTION_ROAD_SEED = 7000
"""First of the :data:`N_TEST_ROADS` 2 km selection roads the search's settings are chosen on."""
STABLE_COMPLETION = 0.9
"""Share of the test roads a stable model completes, at least."""


class UnstableModelError(ValueError):
    """The model is not stable enough to optimise (names the model and its completion)."""


def random_roads(seed: int, count: int, length_m: float) -> list[dict[str, Any]]:
    """Random roads ``seed`` .. ``seed + count - 1`` of ``length_m`` m (``hcs-gym record``'s roads)."""
    return [{"generator": "random_road", "seed": seed + k, "length_m": float(length_m)} for k in range(count)]


def unseen_roads() -> list[dict[str, Any]]:
    """The 20 unseen 2 km test roads (module docstring)."""
    return random_roads(TEST_ROAD_SEED, N_TEST_ROADS, TEST_ROAD_LENGTH_M)


def selection_roads() -> list[dict[str, Any]]:
    """The 20 2 km selection roads (module docstring): like the test roads, other seeds."""
    return random_roads(SELECTION_ROAD_SEED, N_TEST_ROADS, TEST_ROAD_LENGTH_M)


def completed_speed(rows: Sequence[Mapping[str, Any]]) -> float:
    """Mean average speed (progress / time) of the completed episodes ``rows``, m/s (NaN if none)."""
    speeds = [float(row["average_speed_mps"]) for row in rows if row["completed"]]
    return sum(speeds) / len(speeds) if speeds else math.nan


def completion(rows: Sequence[Mapping[str, Any]]) -> float:
    """Share of the episodes ``rows`` that completed their road."""
    return sum(bool(row["completed"]) for row in rows) / len(rows) if rows else 0.0


def check_stable(model: Any, name: str, *, use_ray: bool = False) -> list[dict[str, Any]]:
    """The criteria rows of ``model`` on the test roads if it completes >= 90 % of them, else
    :class:`UnstableModelError` naming ``name`` and its completion."""
    rows = drive_models([model], episodes_on(unseen_roads()), use_ray=use_ray)[0]
    if rows is None:
        raise UnstableModelError(f"{name}: its drive on the test roads failed in the Ray task")
    share = completion(rows)
    if share < STABLE_COMPLETION:
        last = TEST_ROAD_SEED + N_TEST_ROADS - 1
        raise UnstableModelError(
            f"{name} is not stable enough to optimise: it completes {share:.0%} of the {N_TEST_ROADS} unseen "
            f"{TEST_ROAD_LENGTH_M / 1000:g} km roads (seeds {TEST_ROAD_SEED}-{last}), at least "
            f"{STABLE_COMPLETION:.0%} needed"
        )
    return rows
