"""SPSA skill optimisation (agents.skill): J, failed evaluations, a run, the model file, the gate, the CLI."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from agents.commands import optimize as optimize_command
from agents.imitation.hcs import HCSAgent
from agents.scripted import preset
from agents.skill import gate
from agents.skill import optimise as optimise_module
from agents.skill.index import SKILL_INDICES, Penalties, SkillIndex, skill_index
from agents.skill.optimise import (
    DEFAULT_FRESH_ROADS,
    DEFAULT_ITERATIONS,
    DEFAULT_SCOPE,
    FRESH_ROAD_SEED,
    N_TRAINING_ROADS,
    SCOPES,
    TRAINING_ROAD_LENGTH_M,
    TRAINING_ROAD_SEED,
    SkillObjective,
    optimise_skill,
    training_roads,
)
from agents.skill.rollouts import drive_models, episodes_on
from agents.skill.weights import weight_names, weight_steps, weight_vector, with_weights
from agents.spsa import SPSA, Parameter
from hcs_gym.evaluation import Trajectory, drive_batch, skill_criteria
from hcs_gym.recording import DriverInfo, Perturbation, record
from hcs_gym.representation import InputRepresentation

SHORT_ROADS = training_roads(count=2, length_m=200.0)


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> HCSAgent:
    """A small HCS model of stan (one hidden unit) trained on two perturbed 600 m runs."""
    driver = preset("stan", seed=1)
    path = tmp_path_factory.mktemp("rec") / "stan"
    record(
        driver,
        DriverInfo.of(driver, "stan", "scripted"),
        path,
        n_episodes=2,
        road_seed=100,
        road_length_m=600.0,
        perturbation=Perturbation(),
        progress=False,
    )
    representation = InputRepresentation(2, 2, tau=1, delay=8)
    return HCSAgent(representation, max_hidden_units=1, n_candidates=2, random_state=0, n_jobs=1).fit(path)


def straight_trajectory(lat_accel_mps2: float, end_reason: str) -> Trajectory:
    """100 steps along a straight at 20 m/s (0.4 m per step), 2 kJ of tractive work per step."""
    T = 100
    rows = T + 1
    arc = 0.4 * np.arange(rows)
    return Trajectory(
        commands=np.zeros((T, 2)),
        poses=np.column_stack([arc, np.zeros(rows), np.zeros(rows)]),
        arc_length_m=arc,
        lateral_offset_m=np.full(rows, 0.5),
        speed_mps=np.full(rows, 20.0),
        lat_accel_mps2=np.full(rows, lat_accel_mps2),
        lon_accel_mps2=np.zeros(rows),
        energy_J=2000.0 * np.arange(rows),
        curvature_per_m=np.zeros(rows),
        end_reason=end_reason,
        dt_s=0.02,
    )


def test_energy_index_on_a_closed_form_case() -> None:
    # 200 kJ over 40 m = 5000 kJ/km each; the second episode 1.5 m/s^2 over the 4 m/s^2 limit and off
    # the road: + 200 * 1.5 + 1000
    episodes = [straight_trajectory(3.0, "road_end"), straight_trajectory(5.5, "off_road")]
    rows = [skill_criteria(t) for t in episodes]
    energy = skill_index("energy")
    assert energy(rows) == pytest.approx((5000.0 + 5000.0 + 300.0 + 1000.0) / 2)
    assert skill_index("lane")(rows) == pytest.approx((50.0 + 50.0 + 300.0 + 1000.0) / 2)
    no_penalties = SkillIndex("plain", "kJ/km", "energy alone", energy.cost, Penalties(0.0, 0.0))
    assert no_penalties(rows) == pytest.approx(5000.0)
    assert math.isnan(energy([])) and math.isnan(energy([{**rows[0], "energy_kJ_per_km": math.nan}]))
    assert math.isnan(energy([rows[0], {**rows[1], "end_reason": "invalid_action"}]))
    with pytest.raises(ValueError, match="unknown skill criterion 'fuel'; known: energy, lane"):
        skill_index("fuel")


def test_spsa_can_evaluate_every_iterate_beside_its_pairs() -> None:
    sizes: list[int] = []

    def objective(points: list[dict]) -> list[float]:
        sizes.append(len(points))
        return [-((p["x"] - 3.0) ** 2) for p in points]

    run = SPSA(iterations=5, q=2, seed=0, evaluate_iterate=True).maximise(
        objective, [Parameter("x", -10.0, 10.0)], {"x": -5.0}
    )
    assert sizes == [5] * 5
    iterates = [e for e in run.history if e.side == 0]
    assert [e.iteration for e in iterates] == list(range(5))
    assert [run.iterate_value(k) for k in range(5)] == [-((e.point["x"] - 3.0) ** 2) for e in iterates]
    assert run.iterate_value(5) is None
    assert run.best_value == max(e.value for e in run.history)


def test_weights_round_trip_and_a_copy_leaves_the_original(model: HCSAgent) -> None:
    theta = weight_vector(model)
    assert theta.shape == (model.regressor_.n_weights_,) == (len(weight_names(model)),)
    assert (weight_steps(model) > 0).all()
    other = with_weights(model, theta * 1.1)
    np.testing.assert_allclose(weight_vector(other), theta * 1.1)
    np.testing.assert_array_equal(weight_vector(model), theta)
    with pytest.raises(ValueError, match=f"theta must hold the model's {theta.size} weights"):
        with_weights(model, theta[:-1])


def test_models_driven_together_drive_as_each_alone(model: HCSAgent) -> None:
    theta, names = weight_vector(model), weight_names(model)
    output_only = with_weights(model, theta + np.where([n.startswith("out") for n in names], 0.01, 0.0))
    hidden_too = with_weights(model, theta * 1.01)
    episodes = episodes_on(SHORT_ROADS)
    together = drive_models([model, output_only, hidden_too], episodes)
    for rows, alone in zip(together, [model, output_only, hidden_too], strict=True):
        assert rows == [skill_criteria(t) for t in drive_batch(alone, episodes)]
    assert together[0] != together[1]


def test_a_nan_evaluation_counts_as_failed_and_the_run_goes_on(model: HCSAgent) -> None:
    objective = SkillObjective(model, skill_index("energy"), episodes_on(SHORT_ROADS[:1]))
    objective.reference_J, objective.reference_speed_mps = 1.0, 1.0
    good = dict(zip(objective.names, objective.base[objective.searched], strict=True))
    broken = {**good, objective.names[0]: math.nan}  # NaN commands: invalid_action, J is NaN
    values = objective([good, broken])
    assert values[0] is not None and values[1] is None

    class Flaky:
        """The energy index, NaN on every third model."""

        name, unit, calls = "flaky", "kJ/km", 0

        def __call__(self, rows: list[dict]) -> float:
            self.calls += 1
            return math.nan if self.calls % 3 == 0 else skill_index("energy")(rows)

    result = optimise_skill(model, Flaky(), iterations=3, q=1, roads=SHORT_ROADS[:1])  # type: ignore[arg-type]
    assert result.spsa.n_failed >= 2 and len({e.iteration for e in result.spsa.history}) == 3


def test_a_small_seeded_run_improves_j_on_its_training_roads_deterministically(model: HCSAgent) -> None:
    def run() -> tuple[float, float]:
        energy = skill_index("energy")
        result = optimise_skill(
            model, energy, iterations=3, q=1, seed=1, roads=SHORT_ROADS[:1], fresh_roads=False
        )
        return result.before.J, result.after.J

    before, after = run()
    assert after < before
    assert run() == (before, after)


def test_fresh_roads_give_each_iteration_its_own_roads_and_judge_against_the_original_there(
    model: HCSAgent, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Iteration k drives roads FRESH_ROAD_SEED + k x count (apart from the fixed training roads),
    the original first; y scales J by |J_0| / |J_0,k|, so the original's own y there is -J_0; the
    result is judged against the original on the fixed roads and records the option."""
    driven: list[list[int]] = []
    original_drive = optimise_module.drive_models

    def recording_drive(models, episodes, *args, **kwargs):
        driven.append([int(e.road_spec["source"]["seed"]) for e in episodes])
        return original_drive(models, episodes, *args, **kwargs)

    monkeypatch.setattr(optimise_module, "drive_models", recording_drive)
    energy = skill_index("energy")
    result = optimise_skill(model, energy, iterations=2, q=1, seed=1, roads=SHORT_ROADS[:1], fresh_roads=True)
    fixed = [SHORT_ROADS[0]["seed"]]
    assert driven[0] == fixed  # the original on the training roads
    for k in range(2):  # per iteration: the original, then the 3 points, on the same fresh road
        assert driven[1 + 2 * k] == driven[2 + 2 * k] == [FRESH_ROAD_SEED + k] != fixed
    assert driven[-1] == fixed  # the final iterate, judged where the original was
    objective = SkillObjective(model, energy, episodes_on(SHORT_ROADS[:1]))
    objective.reference_J, objective.reference_speed_mps = 1000.0, 10.0
    here = objective.measure([model])[0]
    alone = objective.measure([model], reference=(here.J, here.speed_mps))[0]
    assert alone.objective == pytest.approx(-1000.0)
    assert result.model.training_["optimisation"]["fresh_roads"] is True


@pytest.fixture
def small_gate(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two 200 m test roads instead of twenty 2 km ones: the first 200 m of the model's training roads."""
    monkeypatch.setattr(gate, "TEST_ROAD_SEED", 100)
    monkeypatch.setattr(gate, "N_TEST_ROADS", 2)
    monkeypatch.setattr(gate, "TEST_ROAD_LENGTH_M", 200.0)


def test_the_cli_writes_a_normal_hcs_model_that_records_its_origin(
    model: HCSAgent, small_gate: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = model.save(tmp_path / "stan.npz")
    out = tmp_path / "out" / "stan-energy.npz"
    argv = [
        "optimize",
        str(source),
        "--out",
        str(out),
        "--iterations",
        "2",
        "--training-roads",
        "1",
        "--training-road-length",
        "200",
        "--seed",
        "3",
        "--quiet",
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "2 unseen roads" in printed and str(out) in printed
    optimised = HCSAgent.load(out)
    origin = optimised.training_["optimisation"]
    assert origin["source_sha256"] == optimize_command.file_sha256(source)
    assert (origin["criterion"], origin["iterations"], origin["seed"]) == ("energy", 2, 3)
    assert origin["J_after"] <= origin["J_before"] and math.isfinite(origin["unseen_J_after"])
    assert optimised.training_["n_samples"] == model.training_["n_samples"]
    assert drive_models([optimised], episodes_on(SHORT_ROADS[:1]))[0][0]["steps"] > 0


def test_an_unstable_model_is_refused_before_any_optimisation(
    model: HCSAgent, small_gate: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    theta = weight_vector(model)
    wild = with_weights(model, theta * 0.0 + np.where(np.arange(theta.size) % 2, 50.0, -50.0))
    with pytest.raises(gate.UnstableModelError, match=r"completes 0% of the 2 unseen 0.2 km roads"):
        gate.check_stable(wild, "wild")
    source = wild.save(tmp_path / "wild.npz")
    assert main(["optimize", str(source), "--out", str(tmp_path / "o.npz"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "wild.npz is not stable enough to optimise" in err and not (tmp_path / "o.npz").exists()


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        (["--criterion", "fuel"], "unknown skill criterion 'fuel'"),
        (["--iterations", "0"], "argument --iterations: must be an integer in [1, 10000]"),
        (["--scope", "half"], "argument --scope: invalid choice: 'half'"),
    ],
)
def test_bad_cli_input_is_named(
    extra: list[str], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], model: HCSAgent
) -> None:
    source = model.save(tmp_path / "m.npz")
    with pytest.raises(SystemExit) if extra[0] == "--scope" else contextlib.nullcontext():
        assert main(["optimize", str(source), "--out", str(tmp_path / "o.npz"), *extra]) == 2
    assert named in capsys.readouterr().err


def test_a_missing_model_and_the_source_as_output_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], model: HCSAgent
) -> None:
    assert main(["optimize", str(tmp_path / "none.npz"), "--out", str(tmp_path / "o.npz")]) == 2
    assert "none.npz" in capsys.readouterr().err
    source = model.save(tmp_path / "m.npz")
    assert main(["optimize", str(source), "--out", str(source)]) == 2
    assert "is the source model itself" in capsys.readouterr().err


def test_the_names_offered_are_the_libraries_names() -> None:
    assert tuple(SKILL_INDICES) == optimize_command.SKILL_NAMES
    assert SCOPES == optimize_command.SCOPE_NAMES
    parser = argparse.ArgumentParser()
    optimize_command.add_arguments(parser)
    defaults = parser.parse_args(["m.npz", "--out", "o.npz"])
    assert (defaults.training_roads, defaults.training_road_seed, defaults.training_road_length) == (
        N_TRAINING_ROADS,
        TRAINING_ROAD_SEED,
        TRAINING_ROAD_LENGTH_M,
    )
    assert (defaults.scope, defaults.iterations) == (DEFAULT_SCOPE, DEFAULT_ITERATIONS)
    assert (not defaults.fixed_roads) is DEFAULT_FRESH_ROADS


@pytest.mark.xdist_group("ray")
def test_on_ray_every_model_drives_as_here_and_a_failed_task_gives_no_rows(
    model: HCSAgent, ray_local: None
) -> None:
    episodes = episodes_on(SHORT_ROADS[:1])
    here = drive_models([model], episodes)
    assert drive_models([model, "not a model"], episodes, use_ray=True) == [*here, None]
