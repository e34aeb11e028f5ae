"""SPSA over an HCS model's weights for a skill index J (the article's "Future Work", eq. 38).

theta = the model's weights (:mod:`agents.skill.weights`) - all of them, or with ``scope="output"``
the output layer's only (the linear read-out of the frozen hidden units) - each a real
:class:`~agents.spsa.Parameter` searched in its own step (5 % of its magnitude by default) within
:data:`BOUND_STEPS` steps of its trained value. :class:`agents.spsa.SPSA` maximises

    y(theta) = -(J(theta) + |J_0| x SPEED_PENALTY x max(0, speed_ratio - v(theta) / v_0))

on the training roads: J of the model with weights theta (:mod:`agents.skill.index`), J_0 and v_0
the original model's J and mean speed there, v(theta) the mean of the episodes' average speeds. The
speed term is the guard that driving slower cannot buy the gain: each per cent of mean speed below
``speed_ratio`` of the original's costs :data:`SPEED_PENALTY` per cent of J_0, far more than a per
cent of speed saves in energy (drag grows with v^2). The figure to hold is :data:`SPEED_RATIO`
(95 %) on unseen roads; the guard asks :data:`SPEED_MARGIN` more on the training roads, because
the ratio measured on a few roads does not carry over exactly.

Each iteration drives its 2 q perturbed models and its iterate together
(:func:`agents.skill.rollouts.drive_models`: one vector env, or one Ray task per model). The iterate
is evaluated too (``SPSA(evaluate_iterate=True)``): the objective is deterministic, and in so many
dimensions the perturbed points are mostly worse than the iterate between them. A model whose J is
NaN, or whose Ray task failed, is a failed evaluation - SPSA drops its pair and the iteration goes
on.

Training roads: :data:`N_TRAINING_ROADS` random roads of :data:`TRAINING_ROAD_LENGTH_M` from seed
:data:`TRAINING_ROAD_SEED` (6000 on) - never the unseen test roads 5000-5019 of the stability gate,
on which the result is judged. The returned model is the better, on the training roads, of the best
evaluated point and the final iterate; the original's weights when neither beats them. Its
training summary gets an ``optimisation`` entry recording where it came from.

With ``fresh_roads`` every iteration drives its own set of as many roads (random roads
:data:`FRESH_ROAD_SEED` + k x count for iteration k), so SPSA follows the gradient of J over the
road distribution instead of fitting one set of roads; the original is driven on each set too, and
y is measured against it there: ``y = -(J x |J_0| / |J_0,k| + |J_0| x SPEED_PENALTY x
max(0, speed_ratio - v(theta) / v_0,k))`` (with one set, J_0,k = J_0 and this is the y above).
Points of different iterations are then not comparable, so the returned model is the final iterate
if it beats the original on the fixed training roads, else the original.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from agents.imitation.hcs import HCSAgent
from agents.skill.gate import completion, random_roads
from agents.skill.index import SkillIndex
from agents.skill.rollouts import EpisodeSpec, drive_models, episodes_on
from agents.skill.weights import RELATIVE_STEP, weight_names, weight_steps, weight_vector, with_weights
from agents.spsa import SPSA, Parameter, SPSAResult
from hcs_gym.checks import check_positive_int
from hcs_gym.road import resolve_road

TRAINING_ROAD_SEED = 6000
N_TRAINING_ROADS = 20
TRAINING_ROAD_LENGTH_M = 1000.0
SPEED_RATIO = 0.95
"""The optimised model's mean speed must stay >= this share of the original's (on unseen roads)."""
SPEED_MARGIN = 0.02
"""The guard on the few training roads asks this much more (module docstring)."""
SPEED_PENALTY = 10.0
"""Per unit of speed shortfall (as a share of v_0), this many times |J_0| is added to J."""
BOUND_STEPS = 40.0
"""Each weight stays within this many steps of its trained value (2 x its magnitude by default)."""
PERTURBATION = 0.2
"""SPSA's c: the perturbation at k = 0, in weight steps (1 % of each weight by default)."""
FIRST_STEP = 0.3
"""SPSA's calibrated first step of the largest component, in weight steps (at most twice this later)."""
SCOPES = ("all", "output")
"""Which weights theta holds: all of them, or the output weights only (the linear read-out)."""
DEFAULT_SCOPE = "output"
DEFAULT_ITERATIONS = 120
"""SPSA iterations by default (chosen with fresh roads on the selection roads: docs, "Skill optimisation")."""
DEFAULT_FRESH_ROADS = True
"""Whether each iteration drives its own roads by default (module docstring; chosen as the iterations)."""
DEFAULT_Q = 2
"""Gradient estimates per iteration (2 q = 4 perturbed models driven together)."""
FRESH_ROAD_SEED = 10_000
"""With ``fresh_roads``, iteration k drives random roads from ``FRESH_ROAD_SEED + k x count``: apart
from every other road set of the project (recordings 100-302 and 300 on, unseen 5000 on, training
6000 on, selection 7000 on, the model-yourself checks 8000 on)."""


def training_roads(
    count: int = N_TRAINING_ROADS, seed: int = TRAINING_ROAD_SEED, length_m: float = TRAINING_ROAD_LENGTH_M
) -> list[dict[str, Any]]:
    """The training roads (module docstring)."""
    return random_roads(seed, check_positive_int(count, "training roads"), length_m)


def _fresh_episodes(count: int, length_m: float, call: int) -> list[EpisodeSpec]:
    """Call ``call``'s ``count`` fresh roads of ``length_m`` (module docstring)."""
    return episodes_on(random_roads(FRESH_ROAD_SEED + call * count, count, length_m))


def mean_speed(rows: Sequence[Mapping[str, Any]]) -> float:
    """Mean of the episodes' average speeds (progress / time), m/s."""
    return float(np.mean([row["average_speed_mps"] for row in rows])) if rows else math.nan


@dataclass(frozen=True)
class Measure:
    """What one model scored on the training roads: J, the mean speed (m/s), the completion share and
    the objective y SPSA maximises (None: a failed evaluation)."""

    J: float
    speed_mps: float
    completion: float
    objective: float | None


@dataclass
class SkillObjective:
    """y(theta) of the module docstring for a batch of SPSA points (call it with the points)."""

    agent: HCSAgent
    index: SkillIndex
    episodes: Sequence[EpisodeSpec]
    reference_J: float = math.nan  # noqa: N815  (J_0 of the module docstring)
    reference_speed_mps: float = math.nan
    speed_ratio: float = SPEED_RATIO
    use_ray: bool = False
    env_kwargs: Mapping[str, Any] | None = None
    scope: str = DEFAULT_SCOPE
    fresh_episodes: Callable[[int], Sequence[EpisodeSpec]] | None = None
    """With fresh roads: call k's episodes (module docstring); None: always ``episodes``."""
    measures: list[Measure] = field(default_factory=list)
    calls: int = 0

    def __post_init__(self) -> None:
        if self.scope not in SCOPES:
            raise ValueError(f"scope must be one of {SCOPES}, got {self.scope!r}")
        names = weight_names(self.agent)
        self.searched = [i for i, n in enumerate(names) if self.scope == "all" or n.startswith("out")]
        self.names = [names[i] for i in self.searched]
        self.base = weight_vector(self.agent)

    def theta(self, point: Mapping[str, float]) -> np.ndarray:
        """The model's full weight vector at an SPSA point (the weights not searched as trained)."""
        theta = self.base.copy()
        theta[self.searched] = [point[name] for name in self.names]
        return theta

    def measure(
        self,
        models: Sequence[HCSAgent],
        episodes: Sequence[EpisodeSpec] | None = None,
        reference: tuple[float, float] | None = None,
    ) -> list[Measure]:
        """Drive ``models`` on ``episodes`` (default: the training roads); one :class:`Measure` each
        (kept in ``measures``), y against ``reference`` = (J_0,k, v_0,k) there (default J_0, v_0)."""
        reference_J, reference_speed = reference or (self.reference_J, self.reference_speed_mps)
        scale = abs(self.reference_J) / abs(reference_J) if reference is not None else 1.0
        measures = []
        rows_of = drive_models(
            models, self.episodes if episodes is None else episodes, self.env_kwargs, use_ray=self.use_ray
        )
        for rows in rows_of:
            if rows is None:
                measures.append(Measure(math.nan, math.nan, math.nan, None))
                continue
            J, speed = self.index(rows), mean_speed(rows)
            shortfall = max(0.0, self.speed_ratio - speed / reference_speed)
            y = -(J * scale + abs(self.reference_J) * SPEED_PENALTY * shortfall)
            measures.append(Measure(J, speed, completion(rows), y if math.isfinite(y) else None))
        self.measures += measures
        return measures

    def __call__(self, points: Sequence[Mapping[str, float]]) -> list[float | None]:
        models = [with_weights(self.agent, self.theta(p)) for p in points]
        if self.fresh_episodes is None:
            return [m.objective for m in self.measure(models)]
        episodes = self.fresh_episodes(self.calls)
        self.calls += 1
        original = self.measure([self.agent], episodes)[0]
        if not (math.isfinite(original.J) and original.J != 0.0 and original.speed_mps > 0.0):
            return [None] * len(models)  # the roads cannot be judged: the iteration makes no step
        return [m.objective for m in self.measure(models, episodes, (original.J, original.speed_mps))]


@dataclass
class OptimisationResult:
    """The optimised model, its and the original's :class:`Measure` on the training roads, the SPSA
    run (every evaluation) and the objective's measures in evaluation order."""

    model: HCSAgent
    before: Measure
    after: Measure
    spsa: SPSAResult
    measures: list[Measure]


def optimise_skill(
    agent: HCSAgent,
    index: SkillIndex,
    *,
    iterations: int = DEFAULT_ITERATIONS,
    q: int = DEFAULT_Q,
    seed: int = 0,
    roads: Sequence[Any] | None = None,
    relative_step: float = RELATIVE_STEP,
    perturbation: float = PERTURBATION,
    first_step: float = FIRST_STEP,
    scope: str = DEFAULT_SCOPE,
    speed_ratio: float = SPEED_RATIO + SPEED_MARGIN,
    use_ray: bool = False,
    fresh_roads: bool = DEFAULT_FRESH_ROADS,
    origin: Mapping[str, Any] | None = None,
    on_iteration: Callable[[int, SPSAResult], None] | None = None,
) -> OptimisationResult:
    """Optimise ``agent``'s weights for ``index`` (module docstring); ``agent`` is not changed.

    ``roads``: the training roads (default :func:`training_roads`); ``fresh_roads``: each iteration on
    its own as many roads of the same length (module docstring); ``origin``: fields added to the
    result's ``training_["optimisation"]`` (the CLI puts the source file and its SHA-256 there).
    ValueError when the original model's J cannot be measured on the training roads."""
    road_list = training_roads() if roads is None else list(roads)
    episodes = episodes_on(road_list)
    fresh = None
    if fresh_roads:  # as many roads as the training roads, of the first one's length
        fresh = partial(_fresh_episodes, len(road_list), float(resolve_road(road_list[0]).length_m))
    objective = SkillObjective(
        agent, index, episodes, speed_ratio=speed_ratio, use_ray=use_ray, scope=scope, fresh_episodes=fresh
    )
    before = objective.measure([agent])[0]
    if not (math.isfinite(before.J) and before.speed_mps > 0):
        raise ValueError(
            f"the model's {index.name} index cannot be measured on the training roads (J = {before.J}, "
            f"mean speed {before.speed_mps} m/s)"
        )
    objective.reference_J, objective.reference_speed_mps = before.J, before.speed_mps
    before = Measure(before.J, before.speed_mps, before.completion, -before.J)
    theta0, steps, searched = objective.base, weight_steps(agent, relative_step), objective.searched
    parameters = [
        Parameter(name, w - BOUND_STEPS * s, w + BOUND_STEPS * s, step=s)
        for name, w, s in zip(objective.names, theta0[searched], steps[searched], strict=True)
    ]
    spsa = SPSA(
        iterations=iterations,
        q=q,
        c=perturbation,
        first_step=first_step,
        max_step=2 * first_step,
        seed=seed,
        evaluate_iterate=True,
    )
    start = dict(zip(objective.names, theta0[objective.searched], strict=True))
    run = spsa.maximise(objective, parameters, start, on_iteration)
    candidates = [(before, agent)]
    if run.best is not None and not fresh_roads:
        best = next(m for m in objective.measures if m.objective == run.best_value)
        candidates.append((best, with_weights(agent, objective.theta(run.best))))
    final = with_weights(agent, objective.theta(run.final))
    candidates.append((objective.measure([final])[0], final))
    after, model = max(candidates, key=lambda c: -math.inf if c[0].objective is None else c[0].objective)
    if model is agent:
        model = with_weights(agent, theta0)
    summary = dict(model.training_ or {})
    summary["optimisation"] = {
        **(origin or {}),
        "criterion": index.name,
        "unit": index.unit,
        "iterations": int(iterations),
        "q": int(q),
        "seed": int(seed),
        "relative_step": float(relative_step),
        "scope": scope,
        "perturbation_steps": float(perturbation),
        "fresh_roads": bool(fresh_roads),
        "speed_ratio": float(speed_ratio),
        "training_roads": [dict(e.road_spec.get("source") or {}) for e in episodes],
        "J_before": before.J,
        "J_after": after.J,
        "mean_speed_before_mps": before.speed_mps,
        "mean_speed_after_mps": after.speed_mps,
        "evaluations": run.n_evaluations,
        "failed_evaluations": run.n_failed,
    }
    model.training_ = summary
    return OptimisationResult(model, before, after, run, list(objective.measures))
