"""One evaluation of theta (eq. 37): train an HCS model with theta, drive it, score it against the driver.

An evaluation (:func:`evaluate_point`) trains an :class:`~agents.imitation.hcs.HCSAgent` with the
representation and pedal output of theta on the driver's training runs (the search's settings,
:class:`SearchSettings`: at most 5 hidden units, one training seed, one thread), rolls it out on the
roads of the driver's validation runs - the first :attr:`SearchSettings.piece_m` metres of each
(1 km; :func:`cut_road`), same start speed and env - and scores

* **sigma** (eq. 12): :meth:`hcs_gym.similarity.StochasticSimilarity.score` of the rollouts against
  ONE measure fitted once per driver on its validation runs (the similarity study's settings,
  :func:`hcs_gym.similarity_study.study_similarity`: scaling, codebook and the reference HMM), so
  every theta is judged by the same codebook and reference. Rollouts too short for an HMM
  (:func:`hcs_gym.similarity_study.table3.scorable`) are left out; none left: sigma 0;
* **completion**: the share of the rollouts that reached the road's end. A model that leaves the
  road gives the sigma of what it drove and a lower completion - never an error.

The objective (:data:`OBJECTIVES`) turns the two into the value SPSA maximises:
``"penalised"`` (the default) = sigma - :data:`COMPLETION_PENALTY` x (1 - completion), so a theta
whose model leaves one of three roads loses a third in value - more than any sigma difference
between models that stay on the road, i.e. completing models always win; ``"sigma"`` = sigma alone.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from agents.imitation.hcs import HCSAgent
from agents.selection.space import PEDAL, representation_of
from agents.spsa import Point
from hcs_gym.similarity import StochasticSimilarity
from hcs_gym.similarity_study import Drive, Run, drives_like, drives_on_new_roads, roll_out, study_similarity
from hcs_gym.similarity_study.table3 import scorable

COMPLETION_PENALTY = 1.0
"""Value lost per unit of missing completion in the ``"penalised"`` objective (module docstring)."""
COMPLETED = "road_end"


@dataclass(frozen=True)
class SearchSettings:
    """How an evaluation trains and drives: ``hidden_units`` at most, training ``seed``, the
    cascade's ``n_candidates`` and ``patience``, the steering deadband setting, and ``piece_m``,
    how much of each validation road the model drives (m; None: all of it)."""

    hidden_units: int = 5
    seed: int = 0
    n_candidates: int = 8
    patience: int | None = 3
    steer_deadband: float | str = "auto"
    piece_m: float | None = 1000.0

    def __post_init__(self) -> None:
        if not isinstance(self.hidden_units, int) or self.hidden_units < 0:
            raise ValueError(f"search hidden units must be an integer >= 0, got {self.hidden_units!r}")
        if self.piece_m is not None and not self.piece_m > 0:
            raise ValueError(f"search road piece must be > 0 m, got {self.piece_m!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class EvaluationResult:
    """What one evaluation measured: sigma, completion (0..1), rollouts, hidden units, seconds."""

    sigma: float
    completion: float
    n_rollouts: int
    n_hidden_units: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> EvaluationResult:
        return cls(**{name: values[name] for name in cls.__dataclass_fields__})


def penalised(result: EvaluationResult) -> float:
    """sigma - :data:`COMPLETION_PENALTY` x (1 - completion)."""
    return result.sigma - COMPLETION_PENALTY * (1.0 - result.completion)


def sigma_only(result: EvaluationResult) -> float:
    """sigma alone."""
    return result.sigma


OBJECTIVES: Mapping[str, Callable[[EvaluationResult], float]] = {"penalised": penalised, "sigma": sigma_only}
"""The objectives by name (module docstring); the default is ``"penalised"``."""


def objective_of(objective: str | Callable[[EvaluationResult], float]) -> Callable[[EvaluationResult], float]:
    """The objective function named ``objective`` (or ``objective`` itself, a callable)."""
    if callable(objective):
        return objective
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; objectives: {list(OBJECTIVES)}")
    return OBJECTIVES[objective]


def cut_road(spec: Mapping[str, Any], length_m: float) -> dict[str, Any]:
    """A road spec (:attr:`hcs_gym.road.Road.spec`) cut to its first ``length_m`` metres: whole
    segments ([length_m, curvature_1pm] rows) up to there, the last one shortened."""
    segments, covered = [], 0.0
    for length, curvature in spec["segments"]:
        if covered >= length_m:
            break
        segments.append([min(float(length), length_m - covered), float(curvature)])
        covered += float(length)
    source = {"cut_from": spec.get("source"), "length_m": float(length_m)}
    return {**spec, "segments": segments, "source": source}


def pieces(drives: Sequence[Drive], piece_m: float | None) -> list[Drive]:
    """``drives`` with each road cut to its first ``piece_m`` metres (None: unchanged)."""
    if piece_m is None:
        return list(drives)
    return [
        Drive(
            {**d.reset_options, "road": cut_road(d.reset_options["road"], piece_m)},
            d.reset_seed,
            d.env_kwargs,
        )
        for d in drives
    ]


@dataclass(frozen=True)
class Problem:
    """One driver's selection problem: its training episodes, the drives of its validation roads,
    the sigma measure fitted on its validation runs, its name, and the search settings."""

    training: Sequence[Any]
    drives: Sequence[Drive]
    measure: StochasticSimilarity
    driver: str
    settings: SearchSettings


def make_problem(
    training: Sequence[Any],
    validation: Sequence[Any],
    settings: SearchSettings,
    new_roads: tuple[int, int] | None = None,
) -> Problem:
    """The problem of a driver from its training and validation episodes (recorded episodes with
    states; the measure is fitted here, once). The models drive the validation runs' roads, or with
    ``new_roads = (n, seed)`` n new random roads from ``seed`` under the runs' conditions
    (:func:`hcs_gym.similarity_study.drives_on_new_roads`)."""
    if not training or not validation:
        raise ValueError(
            f"the selection needs training and validation runs, got {len(training)} and {len(validation)}"
        )
    runs = [Run.from_episode(episode) for episode in validation]
    measure = study_similarity().fit(runs)
    drives = drives_like(runs) if new_roads is None else drives_on_new_roads(drives_like(runs), *new_roads)
    return Problem(list(training), pieces(drives, settings.piece_m), measure, runs[0].driver, settings)


def train_model(point: Point, training: Sequence[Any], settings: SearchSettings) -> HCSAgent:
    """An HCS model with theta ``point`` fitted on ``training`` with the search's settings."""
    agent = HCSAgent(
        representation_of(point),
        max_hidden_units=settings.hidden_units,
        n_candidates=settings.n_candidates,
        patience=settings.patience,
        random_state=settings.seed,
        n_jobs=1,
        steer_deadband_rad=settings.steer_deadband,
        pedal_output=point[PEDAL],
    )
    return agent.fit(list(training))


def score_rollouts(runs: Sequence[Run], measure: StochasticSimilarity) -> tuple[float, float]:
    """(sigma of the scorable ``runs`` against ``measure``, 0 when none is; the share completed)."""
    completion = sum(run.end_reason == COMPLETED for run in runs) / len(runs)
    usable = [run for run in runs if scorable(run, measure)]
    sigma = measure.score(usable) if usable else 0.0
    return float(sigma), float(completion)


def evaluate_point(problem: Problem, point: Point) -> EvaluationResult:
    """One evaluation of theta ``point`` (module docstring)."""
    start = time.perf_counter()
    agent = train_model(point, problem.training, problem.settings)
    name = f"{problem.driver}'s model {dict(point)}"
    runs = roll_out(agent, problem.drives, problem.driver, name, progress=False)
    sigma, completion = score_rollouts(runs, problem.measure)
    seconds = time.perf_counter() - start
    return EvaluationResult(sigma, completion, len(runs), int(agent.regressor_.n_hidden_units_), seconds)
