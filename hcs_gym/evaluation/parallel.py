"""Episodes in batches, batches across joblib workers or Ray tasks: the machinery of evaluate and stability.

Episodes are cut into batches that depend only on the episodes and ``batch_size`` - grouped by seed
in the order given - never on ``n_jobs``, so the same call gives the same results serially, on
two loky workers or on a cluster (even for a policy whose batched output depends on the batch, such
as a torch network). Batches run through ``joblib.Parallel``: ``backend=None`` uses joblib's active
backend (loky unless inside ``with joblib.parallel_config(backend=...)``), a name overrides it, and
one batch or one job runs in this process without pickling anything. ``backend="ray"`` instead runs
every batch as a task of :func:`hcs_gym.distributed.run_tasks` - one CPU and one thread each, retried
once if its worker dies, in the open Ray session (a local instance or a cluster,
:func:`hcs_gym.distributed.ray_session`) or a local instance started for the call; ``n_jobs`` is then
unused (the session's CPUs decide).

The policy comes as an object (pickled to each worker with cloudpickle, as loky does) or as a
zero-argument ``policy_factory`` called once per batch inside the worker - the way to ship a policy
that does not pickle (an SB3 model with its env: ``policy_factory=lambda: PPO.load(path)``).
Before every batch the policy's ``set_random_seed(seed)`` (SB3's method name), when it has one, is
called with the batch's seed, so stochastic policies (``deterministic=False``) reproduce.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from hcs_gym.checks import check_positive_int, check_seeds
from hcs_gym.evaluation.batch import ENV_KWARGS, EpisodeSpec, drive_batch
from hcs_gym.evaluation.criteria import CriteriaSettings, skill_criteria
from hcs_gym.simulation import EnvConfig, check_road, check_speed


@dataclass(frozen=True)
class PolicySource:
    """A policy, or a zero-argument factory that builds one (exactly one of the two)."""

    policy: Any = None
    factory: Callable[[], Any] | None = None

    @classmethod
    def of(cls, policy: Any, policy_factory: Callable[[], Any] | None) -> PolicySource:
        if (policy is None) == (policy_factory is None):
            raise ValueError("pass exactly one of policy (an object with predict) and policy_factory")
        if policy_factory is not None and not callable(policy_factory):
            raise ValueError(f"policy_factory must be a zero-argument callable, got {policy_factory!r}")
        if policy is not None:
            _check_policy(policy, "policy")
        return cls(policy, policy_factory)

    def build(self) -> Any:
        """The policy (the factory's result is checked for a ``predict`` method)."""
        if self.factory is None:
            return self.policy
        return _check_policy(self.factory(), "policy_factory()")


def _check_policy(policy: Any, name: str) -> Any:
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"{name} must have an SB3-style predict method, got {type(policy).__name__}")
    return policy


@dataclass(frozen=True)
class BatchJob:
    """What one worker runs: a batch of episodes of one seed, and whether to return criteria."""

    source: PolicySource
    episodes: tuple[EpisodeSpec, ...]
    env_kwargs: Mapping[str, Any]
    deterministic: bool
    batched: bool | None
    criteria: CriteriaSettings | None  # None: return the trajectories themselves


def run_job(job: BatchJob) -> list[Any]:
    """Drive one batch; its trajectories, or their criteria dicts when ``job.criteria`` is set."""
    policy = job.source.build()
    seeder = getattr(policy, "set_random_seed", None)
    if callable(seeder):
        seeder(job.episodes[0].seed)
    trajectories = drive_batch(
        policy, job.episodes, job.env_kwargs, deterministic=job.deterministic, batched=job.batched
    )
    if job.criteria is None:
        return trajectories
    return [
        {"start_speed_mps": float(t.speed_mps[0]), **skill_criteria(t, job.criteria)} for t in trajectories
    ]


def batches(episodes: Sequence[EpisodeSpec], batch_size: int) -> list[tuple[EpisodeSpec, ...]]:
    """Consecutive episodes of one seed, at most ``batch_size`` per batch (module docstring)."""
    check_positive_int(batch_size, "batch_size")
    out: list[tuple[EpisodeSpec, ...]] = []
    current: list[EpisodeSpec] = []
    for episode in episodes:
        if current and (len(current) == batch_size or current[0].seed != episode.seed):
            out.append(tuple(current))
            current = []
        current.append(episode)
    if current:
        out.append(tuple(current))
    return out


def run_jobs(
    jobs: Sequence[BatchJob],
    *,
    n_jobs: int | None,
    backend: str | None,
    progress: bool,
    desc: str,
) -> list[Any]:
    """The concatenated results of ``jobs`` (in order), through joblib or Ray (module docstring)."""
    import joblib
    from tqdm.auto import tqdm

    if backend == "ray":
        return _run_on_ray(jobs, progress, desc)
    with _backend(backend):
        workers = min(joblib.effective_n_jobs(n_jobs), len(jobs))
        results: Iterator[list[Any]]
        if workers <= 1:
            results = (run_job(job) for job in jobs)
        else:
            _check_picklable(jobs[0].source)
            parallel = joblib.Parallel(n_jobs=n_jobs, return_as="generator")
            results = parallel(joblib.delayed(run_job)(job) for job in jobs)
        bar = tqdm(results, total=len(jobs), desc=desc, unit="batch", disable=not progress)
        return [item for batch in bar for item in batch]


def _run_on_ray(jobs: Sequence[BatchJob], progress: bool, desc: str) -> list[Any]:
    """Every batch as a task of :func:`hcs_gym.distributed.map_tasks` (the open Ray session, or a local
    instance for the call); a batch that still fails after its retry is a RuntimeError naming it."""
    from hcs_gym.distributed import map_tasks

    _check_picklable(jobs[0].source)
    return [item for batch in map_tasks(run_job, jobs, progress=progress, desc=desc) for item in batch]


def _backend(backend: str | None) -> contextlib.AbstractContextManager[Any]:
    """joblib's ``parallel_config(backend=...)``, or nothing for None (keep the active backend)."""
    import joblib

    if backend is None:
        return contextlib.nullcontext()
    try:
        return joblib.parallel_config(backend=backend)
    except ValueError as error:
        raise ValueError(
            f"backend: {error}. 'ray' is built in; other joblib backends register first (Dask: "
            "connect a dask.distributed.Client)"
        ) from None


def _check_picklable(source: PolicySource) -> None:
    """A clear error, before any worker starts, for a policy that process workers cannot receive."""
    import cloudpickle  # a dependency of joblib, which pickles tasks with it
    import joblib.parallel

    backend, _ = joblib.parallel.get_active_backend()
    if getattr(backend, "uses_threads", False):
        return
    try:
        cloudpickle.dumps(source)
    except Exception as error:
        what = type(source.policy).__name__ if source.factory is None else "policy_factory"
        raise ValueError(
            f"{what} cannot be pickled for worker processes ({error}); pass policy_factory= a zero-argument "
            "function that builds the policy inside the worker, or n_jobs=1"
        ) from None


def resolve_env_kwargs(env_kwargs: Mapping[str, Any] | None) -> tuple[dict[str, Any], EnvConfig]:
    """Validated env keyword arguments (only :data:`ENV_KWARGS`) and the config they make."""
    kwargs = dict(env_kwargs or {})
    unknown = sorted(set(kwargs) - set(ENV_KWARGS))
    if unknown:
        raise ValueError(
            f"env_kwargs {unknown} are not allowed here: use {list(ENV_KWARGS)} (roads and start speeds "
            "are evaluation arguments)"
        )
    return kwargs, EnvConfig.build(**kwargs)


class Prepared(NamedTuple):
    """A validated evaluation request: where the policy comes from, env arguments, the episodes."""

    source: PolicySource
    env_kwargs: dict[str, Any]
    config: EnvConfig
    episodes: list[EpisodeSpec]


def prepare(
    policy: Any,
    policy_factory: Callable[[], Any] | None,
    roads: Sequence[Any],
    seeds: Sequence[int],
    speeds_mps: Sequence[float | None],
    env_kwargs: Mapping[str, Any] | None,
) -> Prepared:
    """Validate everything an evaluation takes before any episode runs (ValueError naming the argument)."""
    source = PolicySource.of(policy, policy_factory)
    kwargs, config = resolve_env_kwargs(env_kwargs)
    return Prepared(source, kwargs, config, episode_specs(roads, seeds, speeds_mps, config))


def episode_specs(
    roads: Sequence[Any], seeds: Sequence[int], speeds_mps: Sequence[float | None], config: EnvConfig
) -> list[EpisodeSpec]:
    """One episode per (seed, road, speed) - seed-major - with roads and speeds validated."""
    from hcs_gym.road import resolve_road

    specs = []
    for j, road in enumerate(roads):
        try:
            resolved = check_road(resolve_road(road), f"roads[{j}]")
        except ValueError as error:
            raise ValueError(f"roads[{j}]: {error}") from None
        if resolved is None:
            raise ValueError(f"roads[{j}] must be a road, not {road!r} (evaluation needs fixed roads)")
        specs.append(resolved.spec)
    for v in speeds_mps:
        if v is not None:
            check_speed(v, config.vehicle, "speed_mps")
    return [
        EpisodeSpec(spec, int(seed), None if v is None else float(v), j)
        for seed in check_seeds(seeds)
        for j, spec in enumerate(specs)
        for v in speeds_mps
    ]
