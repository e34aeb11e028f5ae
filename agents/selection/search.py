"""The input selection (eq. 36-38): SPSA over theta, the evaluations of each iteration as Ray tasks.

:func:`select_representation` checks theta's bounds against the training runs, fits the driver's
sigma measure once, and runs :class:`agents.spsa.SPSA` (12 iterations, one gradient estimate per
iteration by default: 2 evaluations an iteration, the start point with the first) from the hand
recipe's theta (:func:`agents.selection.space.start_point`). The 2 q points of an iteration that the
cache does not hold go to :func:`hcs_gym.distributed.run_tasks` together (one Ray task each, one
thread per worker; a task whose worker dies or raises is retried once, then counted as failed -
SPSA drops its pair - and the run goes on), with a progress bar per iteration; each result is
written to the cache as it arrives (:mod:`agents.selection.cache`), so a run started again with
the same output directory re-evaluates nothing it already has.

The selected theta is the best *evaluated* point (SPSA's ``best``), not the last iterate: each
evaluation is a full model, so the best one is a model that exists, and its value is measured, not
extrapolated. ``selection.json`` in the output directory holds theta, its value, the start, the
settings and every evaluation (rewritten after each iteration).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import hcs_gym
from agents.imitation.demonstrations import EpisodeSource, load_episodes
from agents.selection.cache import CACHE_FILE, EvaluationCache, cache_key, data_digest
from agents.selection.evaluation import (
    EvaluationResult,
    Problem,
    SearchSettings,
    evaluate_point,
    make_problem,
    objective_of,
)
from agents.selection.space import search_parameters, start_point
from agents.spsa import SPSA, Point

SELECTION_FILE = "selection.json"
"""Name of the selection's summary in its output directory."""
DEFAULT_SPSA = SPSA(iterations=12, q=1, seed=0)
"""The search's SPSA settings (Spall's gains, ``a`` calibrated so the first step is one step of
each parameter, at most 2 steps per iteration; module docstring of :mod:`agents.spsa`)."""

MapFn = Callable[..., Sequence[Any]]
"""``map_fn(fn, items, *, retries, progress, desc, on_result) -> outcomes`` with ``.ok``,
``.value``, ``.error`` - :func:`hcs_gym.distributed.run_tasks`'s signature."""


@dataclass
class Selection:
    """What a selection found: ``theta`` (the best evaluated point), its ``value`` and ``result``,
        the ``start`` and its value, every evaluation in order (``history``: iteration, pair, side,
        point, value, sigma, completion, cached), counts, wall time (s), the settings used, and the
    ``also`` points evaluated beside the search (point, value, sigma, completion)."""

    theta: Point | None
    value: float | None
    result: EvaluationResult | None
    start: Point
    start_value: float | None
    history: list[dict[str, Any]] = field(default_factory=list)
    n_cached: int = 0
    n_failed: int = 0
    seconds: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)
    also: list[dict[str, Any]] = field(default_factory=list)

    @property
    def n_evaluations(self) -> int:
        return len(self.history)

    def to_dict(self) -> dict[str, Any]:
        return {
            "theta": self.theta,
            "value": self.value,
            "result": None if self.result is None else self.result.to_dict(),
            "start": self.start,
            "start_value": self.start_value,
            "n_evaluations": self.n_evaluations,
            "n_cached": self.n_cached,
            "n_failed": self.n_failed,
            "seconds": self.seconds,
            "settings": self.settings,
            "package_version": hcs_gym.__version__,
            "history": self.history,
            "also": self.also,
        }

    def describe(self) -> str:
        """One line: theta, value, evaluations."""
        if self.theta is None:
            return f"no evaluation succeeded ({self.n_failed} failed)"
        assert self.result is not None
        return (
            f"selected {self.theta}: value {self.value:.3f} (sigma {self.result.sigma:.3f}, completion "
            f"{self.result.completion:.0%}; start {self.start} {_shown(self.start_value)}); "
            f"{self.n_evaluations} evaluations ({self.n_cached} cached, {self.n_failed} failed), "
            f"{self.seconds:.0f} s"
        )


def _shown(value: float | None) -> str:
    return "failed" if value is None else f"{value:.3f}"


def write_json(path: Path, payload: Mapping[str, Any]) -> None:
    """``payload`` as JSON at ``path``, written beside it and renamed (a failed write loses nothing)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial_path = path.with_name(path.name + ".partial")
    partial_path.write_text(json.dumps(payload, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(partial_path, path)


class CachedEvaluator:
    """Evaluates batches of theta for one problem: from ``cache`` where it holds them, the others
    through a ``map_fn`` together (each written to the cache as it arrives); keeps every result."""

    def __init__(self, problem: Problem, digest: str, cache: EvaluationCache | None, progress: bool) -> None:
        self.problem, self.digest, self.cache, self.progress = problem, digest, cache, progress
        self.results: dict[str, EvaluationResult] = {}
        self.cached_keys: set[str] = set()

    def key_of(self, point: Point) -> str:
        settings = self.problem.settings
        return cache_key(point, self.digest, settings.seed, settings.to_dict())

    def __call__(self, points: Sequence[Point], run: MapFn, desc: str) -> list[EvaluationResult | None]:
        keys = [self.key_of(p) for p in points]
        todo: dict[str, Point] = {}
        for key, point in zip(keys, points, strict=True):
            stored = None if self.cache is None else self.cache.get(key)
            if stored is not None:
                self.results[key] = stored
                self.cached_keys.add(key)
            elif key not in self.results:
                todo[key] = point
        order = list(todo)

        def arrived(index: int, outcome: Any) -> None:
            if outcome.ok:
                self.results[order[index]] = outcome.value
                if self.cache is not None:
                    self.cache.put(order[index], todo[order[index]], outcome.value)

        if todo:
            run(
                partial(evaluate_point, self.problem),
                list(todo.values()),
                retries=1,
                progress=self.progress,
                desc=desc,
                on_result=arrived,
            )
        return [self.results.get(k) for k in keys]


def _ray_map(ray_address: str | None) -> tuple[MapFn, AbstractContextManager[Any]]:
    from hcs_gym.distributed import ray_session, run_tasks

    return run_tasks, ray_session(ray_address)


def select_representation(
    training: EpisodeSource | Sequence[EpisodeSource],
    validation: EpisodeSource | Sequence[EpisodeSource],
    *,
    bounds: Mapping[str, Sequence[int]] | None = None,
    pedal_outputs: Sequence[str] | None = None,
    start: Mapping[str, Any] | None = None,
    spsa: SPSA = DEFAULT_SPSA,
    settings: SearchSettings | None = None,
    objective: str | Callable[[EvaluationResult], float] = "penalised",
    ray_address: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool = True,
    map_fn: MapFn | None = None,
    also: Sequence[Mapping[str, Any]] = (),
) -> Selection:
    """Select theta for the driver of ``training`` / ``validation`` (episodes or dataset paths;
        module docstring). ``bounds``/``pedal_outputs``: :func:`agents.selection.space.search_parameters`;
        ``start``: theta to start from (default: the hand recipe's); ``objective``: a name of
        :data:`agents.selection.evaluation.OBJECTIVES` or a function of an
        :class:`~agents.selection.evaluation.EvaluationResult`; ``ray_address``: None starts a local Ray
        instance, an address joins that cluster; ``out``: the directory of the cache and
        ``selection.json`` (None: nothing written, nothing cached); ``map_fn``: instead of Ray (same
        signature as :func:`hcs_gym.distributed.run_tasks`); ``also``: further points evaluated with
    the first iteration, by the same settings and cache (:attr:`Selection.also`, e.g. a known theta
    to compare with). ValueError on bad bounds before any training."""
    began = time.perf_counter()
    settings = SearchSettings() if settings is None else settings
    value_of = objective_of(objective)
    train_episodes, validation_episodes = load_episodes(training), load_episodes(validation)
    shortest = min(episode.commands.shape[0] for episode in train_episodes)
    extra = {} if pedal_outputs is None else {"pedal_outputs": pedal_outputs}
    parameters = search_parameters(shortest, bounds, **extra)
    first = start_point(train_episodes, parameters) if start is None else dict(start)
    problem = make_problem(train_episodes, validation_episodes, settings)
    digest = data_digest(train_episodes, validation_episodes)
    out_dir = None if out is None else Path(out)
    cache = EvaluationCache(out_dir / CACHE_FILE) if out_dir is not None else None
    evaluator = CachedEvaluator(problem, digest, cache, progress)
    key_of = evaluator.key_of
    results = evaluator.results
    cached_keys = evaluator.cached_keys
    iteration = [0]

    compared = [dict(p) for p in also]

    def evaluate(points: list[Point], run: MapFn) -> list[float | None]:
        iteration[0] += 1
        extra = compared if iteration[0] == 1 else []  # with the first batch: the workers stay busy
        measured = evaluator([*points, *extra], run, f"SPSA iteration {iteration[0]}/{spsa.iterations}")
        return [None if m is None else value_of(m) for m in measured[: len(points)]]

    def summary(result: Any) -> Selection:
        history = []
        for e in result.history:
            key = key_of(e.point)
            measured = results.get(key)
            history.append(
                {
                    "iteration": e.iteration,
                    "pair": e.pair,
                    "side": e.side,
                    "point": e.point,
                    "value": e.value,
                    "sigma": None if measured is None else measured.sigma,
                    "completion": None if measured is None else measured.completion,
                    "cached": key in cached_keys,
                }
            )
        best = None if result.best is None else results[key_of(result.best)]
        start_entry = history[0] if history else {"value": None}
        return Selection(
            theta=result.best,
            value=result.best_value,
            result=best,
            start=first,
            start_value=start_entry["value"],
            history=history,
            n_cached=sum(h["cached"] for h in history),
            n_failed=sum(h["value"] is None for h in history),
            seconds=time.perf_counter() - began,
            settings={
                "search": settings.to_dict(),
                "spsa": {name: getattr(spsa, name) for name in spsa.__dataclass_fields__},
                "objective": objective
                if isinstance(objective, str)
                else getattr(objective, "__name__", "custom"),
                "parameters": [
                    {"name": p.name, "low": p.low, "high": p.high, "choices": list(p.choices)}
                    for p in parameters
                ],
                "data_sha256": digest,
            },
        )

    def save(_: int, result: Any) -> None:
        if out_dir is not None:
            write_json(out_dir / SELECTION_FILE, summary(result).to_dict())

    runner, session = (map_fn, nullcontext()) if map_fn is not None else _ray_map(ray_address)
    with session:
        result = spsa.maximise(lambda points: evaluate(points, runner), parameters, first, on_iteration=save)
    measured = [evaluator.results.get(key_of(p)) for p in compared]
    selection = summary(result)
    selection.also = [
        {"point": p, "value": None if m is None else value_of(m), **({} if m is None else m.to_dict())}
        for p, m in zip(compared, measured, strict=True)
    ]
    if out_dir is not None:
        write_json(out_dir / SELECTION_FILE, selection.to_dict())
    return selection
