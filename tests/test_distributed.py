"""hcs_gym.distributed: tasks on the shared local Ray instance, retries after a dead worker, one thread
per worker, the temp dir and a cluster that is not there."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hcs_gym.distributed import MAX_TEMP_DIR_CHARS, TaskOutcome, ray_session, ray_temp_dir, run_tasks

ray_group = pytest.mark.xdist_group("ray")


def _threads(_: int) -> dict[str, object]:
    import numba
    from threadpoolctl import threadpool_info

    import hcs_gym.dynamics  # noqa: F401  (numba, as the simulation's kernels load it)

    names = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
    return {
        "env": [os.environ.get(name) for name in names],
        "numba": numba.get_num_threads(),
        "blas": sorted({pool["num_threads"] for pool in threadpool_info()}),
    }


@ray_group
def test_every_task_runs_on_one_thread_and_results_keep_item_order(ray_local):
    outcomes = run_tasks(_threads, [0, 1], retries=0)
    for outcome in outcomes:
        assert outcome.ok, outcome.error
        assert outcome.value == {"env": ["1"] * 4, "numba": 1, "blas": [1]}
    assert run_tasks(str, [3, 1, 2]) == [TaskOutcome(s, None, 1) for s in ("3", "1", "2")]
    assert run_tasks(str, []) == []


@ray_group
def test_evaluate_and_stability_on_ray_give_the_serial_results(ray_local):
    from agents.scripted import preset
    from hcs_gym.evaluation import evaluate, rollout, stability_profile
    from hcs_gym.road import random_road

    roads = [random_road(11, length_m=250.0), random_road(12, length_m=250.0)]
    kwargs = {"seeds": (0, 1), "batch_size": 1, "progress": False}
    serial = evaluate(preset("oliver"), roads, n_jobs=1, **kwargs)
    assert evaluate(preset("oliver"), roads, backend="ray", **kwargs).equals(serial)
    ray_runs = rollout(preset("oliver"), roads[:1], backend="ray", progress=False)
    assert (ray_runs[0].commands == rollout(preset("oliver"), roads[:1], progress=False)[0].commands).all()
    grid = {"radii_m": [40.0], "speeds_mps": [10.0, 20.0], "lead_in_m": 20.0, "lead_out_m": 20.0}
    profile = stability_profile(preset("stan"), backend="ray", progress=False, **grid)
    assert profile.table.equals(stability_profile(preset("stan"), progress=False, **grid).table)


@ray_group
def test_compare_scores_its_policies_on_ray_as_in_process(ray_local):
    from agents.compare.jobs import in_process, on_ray
    from agents.compare.scoring import criteria_tables
    from agents.compare.training import scripted_entries

    entries = scripted_entries(["stan", "oliver"], [0])
    roads = [{"generator": "random_road", "seed": 5000, "length_m": 250.0}]
    here, there = in_process(False), on_ray(False)
    ray_tables = criteria_tables(entries, roads, {}, False, there)
    for label, table in criteria_tables(entries, roads, {}, False, here).items():
        assert ray_tables[label].equals(table)


def _dies_once_or_always(item: tuple[str, Path]) -> str:
    """'ok' returns; 'once' kills its worker on the first attempt (a marker file remembers it);
    'always' kills every worker it runs in; 'raises' raises."""
    kind, marker = item
    if kind == "once" and not marker.exists():
        marker.touch()
        os._exit(1)
    if kind == "always":
        os._exit(1)
    if kind == "raises":
        raise RuntimeError("no road\nsecond line")
    return kind


@ray_group
def test_a_dead_worker_is_retried_once_then_recorded_failed_and_the_others_finish(ray_local, tmp_path):
    kinds = ["ok", "once", "always", "raises", "ok"]
    items = [(kind, tmp_path / f"marker{i}") for i, kind in enumerate(kinds)]
    arrived: list[int] = []
    outcomes = run_tasks(_dies_once_or_always, items, on_result=lambda i, o: arrived.append(i))
    assert sorted(arrived) == list(range(len(kinds)))
    assert [o.ok for o in outcomes] == [True, True, False, False, True]
    assert outcomes[0] == TaskOutcome("ok", None, 1)
    assert outcomes[1] == TaskOutcome("once", None, 2)
    assert outcomes[2].attempts == 2 and outcomes[2].value is None
    assert "WorkerCrashedError" in outcomes[2].error
    assert outcomes[3].error == "RuntimeError: no road" and outcomes[3].attempts == 2


class _Fails:
    """A policy whose every batch raises."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        raise FloatingPointError("no command")


@ray_group
def test_a_batch_that_fails_again_on_its_retry_is_an_error_naming_it(ray_local):
    from hcs_gym.evaluation import evaluate
    from hcs_gym.road import random_road

    with pytest.raises(
        RuntimeError,
        match=r"evaluate: 1 of 1 failed on Ray; item 0 after 2 attempts: FloatingPointError: no command",
    ):
        evaluate(_Fails(), random_road(11, length_m=250.0), batched=True, backend="ray", progress=False)


def test_an_address_nobody_answers_is_an_error_naming_it_at_once():
    with (
        pytest.raises(ValueError, match=r"--ray-address '127\.0\.0\.1:9'.*cannot reach"),
        ray_session("127.0.0.1:9"),
    ):
        pass
    with pytest.raises(ValueError, match="expected 'auto', 'host:port'"), ray_session("nonsense"):
        pass


def test_bad_arguments_are_refused_before_any_task():
    with pytest.raises(ValueError, match="retries"):
        run_tasks(str, [1], retries=-1)
    with pytest.raises(ValueError, match="fn must be callable"):
        run_tasks(None, [1])
    with pytest.raises(ValueError, match="num_cpus"), ray_session(num_cpus=0):
        pass


def test_a_temp_dir_too_long_for_rays_sockets_falls_back_to_the_system_temp_dir(tmp_path):
    short = Path("/tmp/r")
    assert ray_temp_dir(short) == short / "ray"
    fits = Path("/" + "x" * (MAX_TEMP_DIR_CHARS - len("/ray") - 1))  # 43 characters with /ray
    assert ray_temp_dir(fits) == fits / "ray"
    assert ray_temp_dir(None).name == "hcs-ray"
    long = tmp_path / ("x" * (MAX_TEMP_DIR_CHARS + 4))
    with pytest.warns(UserWarning, match="107-byte limit"):
        assert ray_temp_dir(long) == ray_temp_dir(None)


def test_compare_trains_its_imitation_models_as_jobs_of_its_runner(tmp_path):
    from agents.compare.budget import BUDGETS
    from agents.compare.training import Entry, ModelCache, imitation_entries

    calls: list[tuple[str, list]] = []

    def run(fn, items, desc):
        calls.append((desc, list(items)))
        return [
            Entry("hcs" if desc == "HCS models" else "bc", *item[:2], desc, 0.0, 0, 0.02, "")
            for item in items
        ]

    cache = ModelCache(tmp_path, "full")  # full: the shipped demonstrations, nothing recorded
    entries = imitation_entries(["stan", "tom"], [0, 1], BUDGETS["full"], cache, {}, run=run)
    assert calls[0] == ("HCS models", [("stan", 0), ("stan", 1), ("tom", 0), ("tom", 1)])
    assert [item[:2] for item in calls[1][1]] == calls[0][1] and calls[1][0] == "BC models"
    assert calls[1][1][3][2] == "HCS models"  # each BC model sized after its seed's HCS model (its policy)
    assert [(e.kind, e.driver, e.seed) for e in entries[:4]] == [
        ("hcs", "stan", 0),
        ("hcs", "stan", 1),
        ("bc", "stan", 0),
        ("bc", "stan", 1),
    ]


def test_compare_refuses_a_ray_address_nobody_answers_before_training(tmp_path, capsys):
    from agents.cli import main

    argv = ["compare", "--budget", "tiny", "--presets", "stan", "--rl-algos", "--out", str(tmp_path / "c")]
    assert main([*argv, "--ray-address", "127.0.0.1:9", "--quiet"]) == 2
    assert "--ray-address '127.0.0.1:9': cannot reach" in capsys.readouterr().err
    assert not (tmp_path / "c" / "models").exists()
