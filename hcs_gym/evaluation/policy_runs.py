"""``evaluate(policy, roads)``: the skill-criteria table of any SB3-style policy; ``rollout``: trajectories.

One episode per (seed, road): every road in ``roads`` is driven once per seed in ``seeds``, the car
starting on the road's median at ``speed_mps`` (default: the env's 20 m/s). Episodes run in batches
of ``batch_size`` cars through the natively batched vector env (a policy that only takes single
observations is detected and driven one car at a time), batches across ``n_jobs`` joblib workers
(:mod:`hcs_gym.evaluation.parallel`) or as Ray tasks (``backend="ray"``). Results do not depend on
``n_jobs`` or the backend.

Running on a Ray cluster takes one line around the call (docs/distributed.md)::

    with ray_session("auto"):                     # hcs_gym.distributed; a local instance without address
        table = evaluate(policy, roads, backend="ray")

(``backend="dask"`` with a ``dask.distributed.Client`` connected, through joblib). Policies travel to
the workers by pickle - or pass ``policy_factory``, a zero-argument function that builds the policy in
the worker.

An unstable policy is an evaluation result, never an exception out of ``evaluate``: leaving the road
(``off_road``), spinning (``spin_out``), running out of time (``time_limit``) or returning NaN/inf
commands (``invalid_action``) are failed episodes with their end reason.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from hcs_gym.evaluation.batch import EpisodeSpec
from hcs_gym.evaluation.criteria import CriteriaSettings
from hcs_gym.evaluation.parallel import BatchJob, PolicySource, batches, prepare, run_jobs
from hcs_gym.evaluation.table import EvaluationTable
from hcs_gym.evaluation.trajectory import Trajectory
from hcs_gym.road import Road

DEFAULT_BATCH_SIZE = 8
"""Cars per batch: enough to amortise the per-step Python cost, small enough to split a few dozen
episodes over several workers."""


def road_label(spec: Mapping[str, Any]) -> str:
    """A short name of a road from its spec's source, e.g. ``random_road 200`` or ``s_curve R=60 m``."""
    source = spec.get("source") or {}
    kind = source.get("generator", "custom")
    if kind == "random_road":
        return f"random_road {source.get('seed')}"
    if kind == "s_curve":
        return f"s_curve R={source.get('radius_m'):g} m"
    length = sum(length for length, _ in spec.get("segments", []))
    return f"{kind} {length:.0f} m"


def _jobs(
    episodes: Sequence[EpisodeSpec],
    source: PolicySource,
    env_kwargs: Mapping[str, Any],
    batch_size: int,
    deterministic: bool,
    batched: bool | None,
    criteria: CriteriaSettings | None,
) -> list[BatchJob]:
    return [
        BatchJob(source, batch, env_kwargs, bool(deterministic), batched, criteria)
        for batch in batches(episodes, batch_size)
    ]


def _as_list(roads: Any) -> list[Any]:
    if isinstance(roads, Road | Mapping | str):
        return [roads]
    roads = list(roads)
    if not roads:
        raise ValueError("roads must hold at least one road")
    return roads


def evaluate_episodes(
    source: PolicySource,
    episodes: Sequence[EpisodeSpec],
    env_kwargs: Mapping[str, Any],
    *,
    criteria: CriteriaSettings,
    n_jobs: int | None,
    backend: str | None,
    batch_size: int,
    batched: bool | None,
    deterministic: bool,
    progress: bool,
    desc: str,
) -> EvaluationTable:
    """The table of already validated episodes (shared by :func:`evaluate` and the stability profile)."""
    jobs = _jobs(episodes, source, env_kwargs, batch_size, deterministic, batched, criteria)
    rows = run_jobs(jobs, n_jobs=n_jobs, backend=backend, progress=progress, desc=desc)
    keys = [
        {"episode": k, "road": e.road_index, "road_name": road_label(e.road_spec), "seed": e.seed}
        for k, e in enumerate(episodes)
    ]
    return EvaluationTable.from_results(keys, rows)


def evaluate(
    policy: Any = None,
    roads: Any = (),
    *,
    policy_factory: Callable[[], Any] | None = None,
    seeds: Sequence[int] = (0,),
    speed_mps: float | None = None,
    criteria: CriteriaSettings | None = None,
    n_jobs: int | None = None,
    backend: str | None = None,
    batch_size: int = DEFAULT_BATCH_SIZE,
    batched: bool | None = None,
    deterministic: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
) -> EvaluationTable:
    """Drive ``policy`` once per (seed, road) and tabulate the skill criteria of every episode.

    Parameters
    ----------
    policy, policy_factory
        Exactly one: an object with SB3's ``predict(observation, state=None, episode_start=None,
        deterministic=True)``, sent to process workers by pickle; or a zero-argument callable that
        builds one (called once per batch, in the worker).
    roads
        Roads to drive - each a :class:`~hcs_gym.road.Road`, a road spec, a generator dict such as
        ``{"generator": "random_road", "seed": 200, "length_m": 2000}``, or a highway-env id.
    seeds
        Reset seeds; each road is driven once per seed, the batch of a seed first calling the
        policy's ``set_random_seed(seed)`` when it has one (SB3 models). A deterministic policy on a
        fixed road drives the same episode for every seed (``cv_seeds`` then is 0).
    speed_mps
        Start speed (m/s), default the env's 20 m/s.
    criteria
        Thresholds of the criteria (:class:`~hcs_gym.evaluation.criteria.CriteriaSettings`).
    n_jobs, backend
        joblib's: ``n_jobs=None`` is 1 unless a ``joblib.parallel_config`` says otherwise, -1 all
        cores; ``backend=None`` is joblib's active backend (loky by default), or a backend name
        ("loky", "threading", "dask" once registered); "ray": every batch a Ray task
        (:func:`hcs_gym.distributed.run_tasks`, ``n_jobs`` unused).
    batch_size
        Cars driven side by side in one vector env (results do not depend on it for policies whose
        commands for one car do not depend on the others in the batch).
    batched
        None: probe whether ``predict`` takes (n, 35) batches; True / False: it does / does not.
    deterministic
        Passed to ``predict``.
    env_kwargs
        ``action_repeat``, ``time_limit_s``, ``lateral_penalty_mps``, ``vehicle`` of the env.
    progress
        Show a tqdm bar over batches.

    Returns
    -------
    EvaluationTable
        One row per episode, seed-major (``episode``, ``road``, ``road_name``, ``seed``,
        ``start_speed_mps``, then :data:`~hcs_gym.evaluation.criteria.CRITERION_NAMES`);
        ``summary()`` and ``to_markdown()`` add the aggregate and consistency rows.
    """
    request = prepare(policy, policy_factory, _as_list(roads), seeds, [speed_mps], env_kwargs)
    return evaluate_episodes(
        request.source,
        request.episodes,
        request.env_kwargs,
        criteria=criteria or CriteriaSettings(),
        n_jobs=n_jobs,
        backend=backend,
        batch_size=batch_size,
        batched=batched,
        deterministic=deterministic,
        progress=progress,
        desc="evaluate",
    )


def rollout(
    policy: Any = None,
    roads: Any = (),
    *,
    policy_factory: Callable[[], Any] | None = None,
    seeds: Sequence[int] = (0,),
    speed_mps: float | None = None,
    n_jobs: int | None = None,
    backend: str | None = None,
    batch_size: int = DEFAULT_BATCH_SIZE,
    batched: bool | None = None,
    deterministic: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
) -> list[Trajectory]:
    """The :class:`~hcs_gym.evaluation.trajectory.Trajectory` of every (seed, road) episode, seed-major;
    the arguments are :func:`evaluate`'s. ``skill_criteria(t)`` scores one; traces for plots."""
    request = prepare(policy, policy_factory, _as_list(roads), seeds, [speed_mps], env_kwargs)
    jobs = _jobs(
        request.episodes, request.source, request.env_kwargs, batch_size, deterministic, batched, None
    )
    return run_jobs(jobs, n_jobs=n_jobs, backend=backend, progress=progress, desc="rollout")
