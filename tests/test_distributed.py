"""hcs_gym.distributed: tasks on the shared local Ray instance, retries after a dead worker, one thread
per worker, the temp dir and a cluster that is not there."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hcs_gym.distributed import MAX_TEMP_DIR_CHARS, TaskOutcome, ray_session, ray_temp_dir, run_tasks

ray_group = pytest.mark.xdist_group("ray")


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
    assert ray_temp_dir(None).name == "hcs-ray"
    long = tmp_path / ("x" * MAX_TEMP_DIR_CHARS)
    with pytest.warns(UserWarning, match="107-byte limit"):
        assert ray_temp_dir(long) == ray_temp_dir(None)
