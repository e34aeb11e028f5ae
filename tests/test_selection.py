"""Input selection (agents.selection): bounds, cache, penalised evaluations, a tiny search on Ray, the CLI."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from agents.cli import main
from agents.imitation.demonstrations import load_episodes
from agents.scripted import preset
from agents.selection import SearchSettings, search_parameters, select_representation
from agents.selection import evaluation as evaluation_module
from agents.selection.cache import CACHE_FILE, EvaluationCache, cache_key, data_digest
from agents.selection.evaluation import EvaluationResult, evaluate_point, make_problem, penalised
from agents.selection.search import SELECTION_FILE
from agents.spsa import SPSA
from hcs_gym.recording import DriverInfo, record
from hcs_gym.recording.perturbation import DEMONSTRATION_PERTURBATION

ROAD_M = 450.0
SMALL = {"n_s": (1, 3), "n_c": (1, 3), "tau": (1, 3), "delay": (0, 12)}
TINY = SearchSettings(hidden_units=1, n_candidates=2, patience=1)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """stan on short roads: 3 clean training runs, 1 perturbed, 1 validation run (another road)."""
    out = tmp_path_factory.mktemp("selection-data")
    driver = preset("stan", seed=1)
    info = DriverInfo.of(driver, "stan", "scripted")
    common = {"road_length_m": ROAD_M, "progress": False}
    return {
        "train": record(driver, info, out / "train", n_episodes=3, road_seed=100, **common),
        "perturbed": record(
            driver,
            info,
            out / "perturbed",
            n_episodes=1,
            road_seed=103,
            perturbation=DEMONSTRATION_PERTURBATION,
            **common,
        ),
        "validation": record(driver, info, out / "validation", n_episodes=1, road_seed=300, **common),
    }


def serial_map(calls: list[Any], fake: bool = True):
    """A map_fn like hcs_gym.distributed.run_tasks, serial; ``fake``: results without training."""

    def run(fn, items, *, retries=1, progress=False, desc="", on_result=None):
        outcomes = []
        for index, item in enumerate(items):
            calls.append(dict(item))
            value = EvaluationResult(0.1 * item["n_s"], 1.0, 1, 0, 0.0) if fake else fn(item)
            outcome = SimpleNamespace(ok=True, value=value, error=None, attempts=1)
            if on_result is not None:
                on_result(index, outcome)
            outcomes.append(outcome)
        return outcomes

    return run


def test_cache_key_changes_with_every_ingredient() -> None:
    point = {"n_s": 2, "n_c": 2, "tau": 1, "delay": 8, "pedal_output": "continuous"}
    base = cache_key(point, "a" * 64, 0, {"hidden_units": 5}, "1.0")
    variants = [
        cache_key({**point, "delay": 9}, "a" * 64, 0, {"hidden_units": 5}, "1.0"),
        cache_key(point, "b" * 64, 0, {"hidden_units": 5}, "1.0"),
        cache_key(point, "a" * 64, 1, {"hidden_units": 5}, "1.0"),
        cache_key(point, "a" * 64, 0, {"hidden_units": 4}, "1.0"),
        cache_key(point, "a" * 64, 0, {"hidden_units": 5}, "1.1"),
    ]
    assert base == cache_key(dict(reversed(list(point.items()))), "a" * 64, 0, {"hidden_units": 5}, "1.0")
    assert len({base, *variants}) == 6


def test_data_digest_reads_the_arrays(recordings: dict[str, Path]) -> None:
    train = load_episodes(recordings["train"])
    assert data_digest(train) == data_digest(load_episodes(recordings["train"]))
    assert data_digest(train) != data_digest(train[:2])
    changed = [SimpleNamespace(observations=e.observations.copy(), commands=e.commands) for e in train]
    changed[0].observations[5, 0] += 1.0
    plain = [SimpleNamespace(observations=e.observations, commands=e.commands) for e in train]
    assert data_digest(changed) != data_digest(plain)


def test_cache_survives_an_interrupted_line(tmp_path: Path) -> None:
    cache = EvaluationCache(tmp_path / CACHE_FILE)
    result = EvaluationResult(0.5, 1.0, 3, 2, 1.5)
    cache.put("k1", {"n_s": 1}, result)
    with (tmp_path / CACHE_FILE).open("a") as handle:
        handle.write('{"key": "k2", "res')  # interrupted mid-line
    cache = EvaluationCache(tmp_path / CACHE_FILE)
    assert cache.get("k1") == result and cache.get("k2") is None
    cache.put("k3", {"n_s": 3}, result)
    assert EvaluationCache(tmp_path / CACHE_FILE).get("k3") == result


def test_resumed_run_does_not_re_evaluate(recordings: dict[str, Path], tmp_path: Path) -> None:
    training = [recordings["train"], recordings["perturbed"]]
    calls: list[Any] = []
    options = {"bounds": SMALL, "spsa": SPSA(iterations=2, seed=0), "settings": TINY, "out": tmp_path}
    known = {"n_s": 3, "n_c": 3, "tau": 2, "delay": 4, "pedal_output": "modes"}
    first = select_representation(
        training, recordings["validation"], map_fn=serial_map(calls), also=[known], **options
    )
    assert calls[3] == known and len(calls) == 6  # with the first iteration's batch
    assert first.also[0]["point"] == known and first.also[0]["value"] == pytest.approx(0.3)
    assert first.n_evaluations == 5 and first.n_cached == 0
    assert first.theta is not None and first.value == pytest.approx(0.1 * first.theta["n_s"])
    again: list[Any] = []
    second = select_representation(training, recordings["validation"], map_fn=serial_map(again), **options)
    assert again == [] and second.n_cached == 5 and second.theta == first.theta
    saved = json.loads((tmp_path / SELECTION_FILE).read_text())
    assert saved["theta"] == first.theta and len(saved["history"]) == 5
    other: list[Any] = []
    changed = {**options, "settings": SearchSettings(hidden_units=2, n_candidates=2, patience=1)}
    select_representation(training, recordings["validation"], map_fn=serial_map(other), **changed)
    assert other  # other settings: other keys


def test_bad_bounds_and_too_much_history_refused_before_training(recordings: dict[str, Path]) -> None:
    def never(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("no evaluation may start")

    training = [recordings["train"], recordings["perturbed"]]
    shortest = min(e.commands.shape[0] for e in load_episodes(training))
    with pytest.raises(ValueError, match="more history than the shortest training episode"):
        select_representation(
            training, recordings["validation"], bounds={"delay": (0, shortest)}, map_fn=never
        )
    with pytest.raises(ValueError, match="exclude every feasible representation"):
        search_parameters(100, {"tau": (60, 60), "delay": (50, 60)})
    with pytest.raises(ValueError, match="low 4 > high 2"):
        search_parameters(10_000, {"n_s": (4, 2)})
    with pytest.raises(ValueError, match="unknown theta parameter 'n_r'"):
        search_parameters(10_000, {"n_r": (1, 15)})
    with pytest.raises(ValueError, match="must be at most 15000 steps"):
        search_parameters(10**6, {"delay": (0, 20_000)})
    with pytest.raises(ValueError, match="pedal outputs"):
        search_parameters(10_000, pedal_outputs=["bang"])


class _Swerve:
    """A 'model' that steers hard left: it leaves the road within seconds."""

    regressor_ = SimpleNamespace(n_hidden_units_=0)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        batch = np.atleast_2d(observation).shape[0]
        action = np.tile(np.array([0.2, 4000.0], dtype=np.float32), (batch, 1))
        return (action if np.ndim(observation) > 1 else action[0]), state


def test_model_leaving_the_road_gets_a_penalised_value(
    recordings: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    problem = make_problem(load_episodes(recordings["train"]), load_episodes(recordings["validation"]), TINY)
    monkeypatch.setattr(evaluation_module, "train_model", lambda point, training, settings: _Swerve())
    result = evaluate_point(problem, {"n_s": 1, "n_c": 1, "tau": 1, "delay": 0, "pedal_output": "continuous"})
    assert result.completion == 0.0 and 0.0 <= result.sigma <= 1.0
    assert penalised(result) == pytest.approx(result.sigma - 1.0)


@pytest.mark.xdist_group("ray")
def test_select_through_the_cli_on_ray(
    recordings: dict[str, Path], ray_local: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = [str(recordings["train"]), str(recordings["perturbed"])]
    out = tmp_path / "select"
    validation = ["--validation", str(recordings["validation"])]
    argv = ["select", "--recordings", *data, *validation, "--iterations", "1", "--hidden", "1",
            "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    assert "selected {" in capsys.readouterr().out
    saved = json.loads((out / SELECTION_FILE).read_text())  # a tiny end-to-end selection on Ray
    assert saved["n_evaluations"] == 3 and saved["n_failed"] == 0 and saved["theta"] is not None
    assert 0.0 <= saved["result"]["sigma"] <= 1.0 and saved["result"]["n_rollouts"] == 1
    lines = (out / CACHE_FILE).read_text().splitlines()
    assert len(lines) == len({json.loads(line)["key"] for line in lines}) >= 2


@pytest.mark.xdist_group("ray")
def test_train_representation_auto_through_the_cli_on_ray(
    recordings: dict[str, Path], ray_local: None, tmp_path: Path
) -> None:
    from agents.imitation.hcs import HCSAgent

    data = [str(recordings["train"]), str(recordings["perturbed"])]
    validation = ["--validation", str(recordings["validation"])]
    model = tmp_path / "model.npz"
    argv = ["train", "--recordings", *data, *validation, "--representation", "auto",
            "--selection-iterations", "1", "--hidden", "1", "--out", str(model), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    agent = HCSAgent.load(model)
    theta = agent.training_["selection"]["theta"]
    assert agent.representation.to_dict() == {
        **{k: theta[k] for k in ("n_s", "n_c", "tau", "delay")},
        "n_r": 15,
    }
    assert (tmp_path / "model-selection" / CACHE_FILE).is_file()


def test_without_validation_the_model_me_split_chooses(recordings: dict[str, Path]) -> None:
    from agents.selection.runs import selection_runs

    episodes = load_episodes([recordings["train"], recordings["perturbed"], recordings["validation"]])
    training, validation, notes = selection_runs(episodes)
    assert len(validation) == 1 and validation[0] not in training
    assert len(training) + len(validation) < len(episodes)  # the held-out ceiling runs are left unseen
    assert any("split by the model-me rule" in note for note in notes)
    given = load_episodes(recordings["validation"])
    assert selection_runs(episodes[:4], given) == (episodes[:4], given, [])


def test_the_preset_recipe_reads_the_adopted_theta(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from agents.compare import recipes

    theta = {"n_s": 3, "n_c": 1, "tau": 2, "delay": 6, "pedal_output": "modes"}
    presets = {"stan": {"theta": theta, "adopted": True}, "oliver": {"theta": theta, "adopted": False}}
    path = tmp_path / "selected.json"
    path.write_text(json.dumps({"made_by": "a test", "presets": presets}))
    monkeypatch.setattr(recipes, "SELECTED_FILE", path)
    recipes._selected.cache_clear()
    try:
        assert recipes.preset_representation("stan").to_dict() == {
            **{k: theta[k] for k in theta if k != "pedal_output"},
            "n_r": 15,
        }
        assert recipes.preset_agent("stan").pedal_output == "modes"
        assert recipes.preset_representation("oliver") == recipes.hand_representation("oliver")
        assert recipes.preset_agent("oliver").pedal_output == "continuous"
        path.write_text("{not json")
        recipes._selected.cache_clear()
        with pytest.raises(ValueError, match="damaged selected representations"):
            recipes.preset_representation("stan")
    finally:
        recipes._selected.cache_clear()
