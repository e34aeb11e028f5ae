"""Skill criteria (hcs_gym.evaluation.criteria) against hand computation; the table's statistics and files."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from hcs_gym.evaluation import (
    CRITERION_NAMES,
    CriteriaSettings,
    EvaluationTable,
    Table,
    Trajectory,
    evaluate,
    skill_criteria,
)
from hcs_gym.recording.shipped import shipped_recordings_dir
from hcs_gym.road import Road

RECORDINGS = shipped_recordings_dir()


def hand_made(**overrides: object) -> Trajectory:
    """T = 4 steps of 0.5 s; row 0 (the reset) carries values that must be ignored (lon accel 9)."""
    fields: dict[str, object] = {
        "commands": [[0.0, 1000.0], [0.1, 1000.0], [0.1, 3000.0], [-0.05, -2000.0]],
        "poses": np.zeros((5, 3)),
        "arc_length_m": [0.0, 10.0, 20.0, 30.0, 40.0],
        "lateral_offset_m": [0.0, 1.0, -1.0, 2.0, 0.0],
        "speed_mps": [20.0, 18.0, 22.0, 19.0, 21.0],
        "lat_accel_mps2": [0.0, 1.0, -3.0, 2.0, 0.5],
        "lon_accel_mps2": [9.0, -1.0, 0.5, 4.0, -2.0],
        "energy_J": [100.0, 1100.0, 2100.0, 5100.0, 8100.0],
        # radii 50 m (tight), 200 m, 100 m (tight: at the threshold), straight
        "curvature_per_m": [0.0, 0.02, 0.005, -0.01, 0.0],
        "end_reason": "road_end",
        "dt_s": 0.5,
    }
    fields.update(overrides)
    return Trajectory(**fields)  # type: ignore[arg-type]


def test_criteria_of_a_hand_made_trajectory_match_hand_computed_values() -> None:
    c = skill_criteria(hand_made(), CriteriaSettings(tight_radius_m=100.0))
    assert tuple(c) == CRITERION_NAMES
    expected = {
        "completed": True,
        "end_reason": "road_end",
        "steps": 4,
        "time_s": 2.0,
        "distance_m": 40.0,
        "energy_kJ_per_km": 8000.0 / 40.0,  # J per m = kJ per km
        "rms_offset_m": math.sqrt((1 + 1 + 4 + 0) / 4),
        "max_abs_offset_m": 2.0,
        "max_abs_lat_accel_mps2": 3.0,
        "max_abs_lon_accel_mps2": 4.0,  # not the reset row's 9
        "tight_turn_fraction": 0.5,
        "tight_mean_speed_mps": (18.0 + 19.0) / 2,
        "tight_rms_offset_m": math.sqrt((1 + 4) / 2),
        "tight_max_abs_lat_accel_mps2": 2.0,
        "average_speed_mps": 20.0,
        "rms_steer_rad": math.sqrt((0 + 0.01 + 0.01 + 0.0025) / 4),
        "max_abs_steer_rad": 0.1,
        "rms_force_N": math.sqrt((1e6 + 1e6 + 9e6 + 4e6) / 4),
        "max_abs_force_N": 3000.0,
        "rms_steer_rate_radps": math.sqrt((0.1**2 + 0 + 0.15**2) / 3) / 0.5,
        "rms_force_rate_Nps": math.sqrt((0 + 2000**2 + 5000**2) / 3) / 0.5,
        "steer_jumps": 2,  # |0.1| and |-0.15| exceed 0.01 rad
        "force_jumps": 2,  # 2000 and 5000 exceed 1200 N
    }
    for name, value in expected.items():
        assert c[name] == (value if isinstance(value, str) else pytest.approx(value, rel=1e-12)), name


def test_thresholds_move_the_tight_turn_subset_and_the_jump_counts() -> None:
    c = skill_criteria(
        hand_made(), CriteriaSettings(tight_radius_m=60.0, steer_jump_rad=0.12, force_jump_N=2500)
    )
    assert c["tight_turn_fraction"] == 0.25  # only the 50 m radius is at most 60 m
    assert c["tight_mean_speed_mps"] == 18.0
    assert (c["steer_jumps"], c["force_jumps"]) == (1, 1)


def test_undefined_criteria_are_nan_without_warnings() -> None:
    empty = hand_made(
        commands=np.zeros((0, 2)),
        poses=np.zeros((1, 3)),
        **{k: [0.0] for k in ("arc_length_m", "lateral_offset_m", "speed_mps", "lat_accel_mps2")},
        lon_accel_mps2=[0.0],
        energy_J=[0.0],
        curvature_per_m=[0.0],
        end_reason="invalid_action",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = skill_criteria(empty)
    assert not c["completed"] and c["steps"] == 0
    for name in ("energy_kJ_per_km", "rms_offset_m", "average_speed_mps", "rms_steer_rate_radps"):
        assert math.isnan(c[name]), name
    straight = skill_criteria(hand_made(curvature_per_m=np.zeros(5)))
    assert straight["tight_turn_fraction"] == 0.0 and math.isnan(straight["tight_mean_speed_mps"])


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"commands": np.zeros((4, 3))}, "commands"),
        ({"speed_mps": np.zeros(4)}, "speed_mps"),
        ({"energy_J": [0.0, np.nan, 0.0, 0.0, 0.0]}, "energy_J"),
        ({"dt_s": 0.0}, "dt_s"),
        ({"end_reason": ""}, "end_reason"),
    ],
)
def test_malformed_trajectories_are_rejected(overrides: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        hand_made(**overrides)


def test_bad_settings_are_rejected() -> None:
    with pytest.raises(ValueError, match="tight_radius_m"):
        CriteriaSettings(tight_radius_m=-1.0)


def _table(values: list[float], roads: list[int], seeds: list[int]) -> EvaluationTable:
    n = len(values)
    return EvaluationTable(
        {
            "episode": np.arange(n),
            "road": roads,
            "road_name": [f"r{r}" for r in roads],
            "seed": seeds,
            "start_speed_mps": np.full(n, 20.0),
            "completed": [v > 1.5 for v in values],
            "end_reason": ["road_end" if v > 1.5 else "off_road" for v in values],
            "rms_offset_m": values,
        }
    )


def test_summary_statistics_and_consistency_across_seeds() -> None:
    table = _table([1.0, 3.0, 2.0, 2.0, np.nan], roads=[0, 0, 1, 1, 2], seeds=[0, 1, 0, 1, 0])
    summary = {row["criterion"]: row for row in table.summary().rows()}
    offset = summary["rms_offset_m"]
    assert offset["count"] == 4 and offset["mean"] == 2.0 and (offset["min"], offset["max"]) == (1.0, 3.0)
    assert offset["std"] == pytest.approx(np.std([1.0, 3.0, 2.0, 2.0], ddof=1))
    # road 0: std/mean of (1, 3) = sqrt(2)/2; road 1 agrees exactly (0); road 2 has one defined run
    assert offset["cv_seeds"] == pytest.approx((math.sqrt(2.0) / 2.0 + 0.0) / 2.0)
    assert summary["completed"]["mean"] == table.completion_rate == 0.6
    assert table.end_reasons() == {"off_road": 2, "road_end": 3}
    markdown = table.to_markdown()
    assert "**cv_seeds**" in markdown and "off_road 2, road_end 3" in markdown
    assert math.isnan(_table([1.0], [0], [0]).statistic("rms_offset_m", "cv_seeds"))


def test_concatenated_runs_measure_consistency_across_driver_instances() -> None:
    runs = [_table([v], roads=[0], seeds=[0]) for v in (1.0, 3.0)]
    both = EvaluationTable.concat(runs, seed=[5, 6], episode=[0, 1])
    assert isinstance(both, EvaluationTable) and list(both["seed"]) == [5, 6]
    assert both.statistic("rms_offset_m", "cv_seeds") == pytest.approx(math.sqrt(2.0) / 2.0)
    with pytest.raises(ValueError, match="unknown columns"):
        EvaluationTable.concat(runs, noise=[1, 2])


def test_tables_round_trip_through_csv(tmp_path: Path) -> None:
    table = _table([1.0, 3.0, 0.1 + 0.2, np.nan], roads=[0, 0, 1, 1], seeds=[0, 1, 0, 1])
    path = table.to_csv(tmp_path / "t.csv")
    again = EvaluationTable.from_csv(path)
    assert again.equals(table) and again["rms_offset_m"][2] == 0.1 + 0.2
    assert Table.from_csv(table.summary().to_csv(tmp_path / "s.csv")).equals(table.summary())


def test_damaged_or_foreign_csv_files_name_the_file(tmp_path: Path) -> None:
    path = _table([1.0], [0], [0]).to_csv(tmp_path / "t.csv")
    text = path.read_text()
    (tmp_path / "v.csv").write_text(text.replace("format_version=1", "format_version=9"))
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    (tmp_path / "c.csv").write_text(text.replace("True", "maybe").replace("False", "maybe"))
    for name, message in (("v.csv", "format_version"), ("x.csv", "not an hcs-gym table"), ("c.csv", "bool")):
        with pytest.raises(ValueError, match=message) as error:
            EvaluationTable.from_csv(tmp_path / name)
        assert name in str(error.value)


def test_recorded_and_rolled_out_episodes_score_identically() -> None:
    """A shipped recording of a scripted driver (Trajectory.from_episode) and evaluate() re-driving it
    in the vector env give the same criteria, bit for bit: the recorder and the evaluator see the same
    episode."""
    from agents.scripted import preset
    from hcs_gym.recording import load

    episode = load(RECORDINGS / "stan-test-v0", episodes=[0])[0]
    meta = episode.metadata
    recorded = skill_criteria(Trajectory.from_episode(episode))
    table = evaluate(
        preset(meta.driver, seed=meta.noise_seed),
        [Road.from_spec(meta.road_spec)],
        seeds=[meta.reset_seed],
        speed_mps=meta.reset_options["speed_mps"],
        progress=False,
    )
    rolled = table.rows()[0]
    assert rolled["end_reason"] == recorded["end_reason"] == "road_end"
    for name in CRITERION_NAMES[2:]:
        assert rolled[name] == recorded[name] or (math.isnan(rolled[name]) and math.isnan(recorded[name])), (
            name
        )
