"""The skill optimisation's settings are chosen on roads neither the search nor its report drives."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

from agents.skill.gate import completed_speed, selection_roads, unseen_roads
from agents.skill.optimise import TRAINING_ROAD_SEED, training_roads

TUNING_FILE = Path(__file__).resolve().parents[1] / "experiments" / "skill_tuning.py"


def tuning() -> ModuleType:
    """``experiments/skill_tuning.py`` (``experiments`` is a folder of scripts, not a package)."""
    spec = importlib.util.spec_from_file_location("experiments_skill_tuning", TUNING_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def seeds(roads: list[dict]) -> set[int]:
    return {road["seed"] for road in roads}


def test_selection_training_and_test_roads_are_three_disjoint_sets() -> None:
    script = tuning()
    most = max({**script.BASE, **change}["roads"] for change in script.GRID.values())
    selection, test = seeds(selection_roads()), seeds(unseen_roads())
    training = seeds(training_roads(count=most))
    assert min(training) == TRAINING_ROAD_SEED and len(selection) == len(test) == 20
    assert not selection & test and not selection & training and not test & training
    assert {road["length_m"] for road in selection_roads()} == {2000.0}


def test_the_rule_keeps_only_runs_that_hold_completion_and_speed_on_the_selection_roads() -> None:
    eligible = tuning().eligible
    original = {"completion": 0.95, "speed_mps": 20.0}
    assert eligible({"completion": 0.95, "speed_mps": 19.0}, original)
    assert not eligible({"completion": 0.9, "speed_mps": 25.0}, original)
    assert not eligible({"completion": 1.0, "speed_mps": 18.9}, original)


def test_completed_speed_is_the_mean_over_completed_episodes_only() -> None:
    rows = [
        {"completed": True, "average_speed_mps": 20.0},
        {"completed": False, "average_speed_mps": 5.0},
        {"completed": True, "average_speed_mps": 24.0},
    ]
    assert completed_speed(rows) == 22.0
    assert math.isnan(completed_speed(rows[1:2]))
