"""Simultaneous-perturbation stochastic approximation (SPSA; Spall 1992, the article's eq. 38).

SPSA maximises a noisy objective y(theta) that has no gradient - sigma(theta) of the input selection
(eq. 37), a skill index of a model's weights - from two evaluations per gradient estimate, whatever
the dimension p of theta:

    g_k,i = (y(theta_k + c_k Delta_k) - y(theta_k - c_k Delta_k)) / (2 c_k Delta_k,i),   i = 1..p
    theta_k+1 = theta_k + a_k g_k                                                    (ascent)

with Delta_k a vector of independent symmetric Bernoulli +-1 components and the gain sequences
a_k = a / (k + 1 + A)^alpha, c_k = c / (k + 1)^gamma. Defaults follow Spall's implementation guide
(Spall 1998, "Implementation of the simultaneous perturbation algorithm for stochastic
optimization"): alpha = 0.602, gamma = 0.101, A = 10 % of the iterations.

How this implementation fills in what the method leaves open:

* **coordinates** - each :class:`Parameter` is searched in its own units scaled by its ``step``
  (one unit of the iterate = one ``step`` of the parameter), so ``c`` and the step sizes mean the
  same for a delay in steps and for a weight;
* **integers and choices** - the iterate stays real; every evaluated point is rounded per integer
  component (halves up; choices are integer indices into ``choices``) and clipped to the bounds. An integer's
  perturbation is at least half a step, so the two sides of a pair round to different values; the
  gradient divides by the distance between the two points actually evaluated (zero where they
  coincide), not by 2 c_k Delta_k,i;
* **gain a** - ``a=None`` calibrates it at the first iteration as the guide recommends: a is chosen
  so that the largest component of the first step is ``first_step`` units (one step of each
  parameter by default), from the first gradient estimate. Every step is also clipped to
  ``max_step`` units per component (the guide's "blocking" of wild steps);
* **averaging** - ``q`` independent gradient estimates per iteration are averaged (2 q evaluations);
* **failures** - an evaluation may fail (None, NaN or infinite): the pairs it belongs to are
  dropped from the average; an iteration without a usable pair makes no step;
* **batches** - the 2 q points of an iteration go to ``evaluate`` in one call, so the caller can run
  them in parallel (Ray tasks); the run is seeded (the Delta draws) and keeps every evaluation in
  :attr:`SPSAResult.history`. The result's ``best`` is the highest evaluated point; ``final`` the
  rounded last iterate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hcs_gym.checks import check_finite_number, check_positive_int, check_seed

ALPHA = 0.602
"""Decay exponent of a_k (Spall 1998: the practical choice; 1.0 is the asymptotically optimal)."""
GAMMA = 0.101
"""Decay exponent of c_k (Spall 1998: the practical choice; 1/6 is the asymptotically optimal)."""
STABILITY_FRACTION = 0.1
"""A = this fraction of the iterations (Spall 1998: "10 % or less of the expected iterations")."""


@dataclass(frozen=True)
class Parameter:
    """One component of theta: its bounds, whether it is an integer, its ``step`` (the unit of the
    search, default 1) and, for a choice, the names its integer index selects."""

    name: str
    low: float
    high: float
    integer: bool = False
    step: float = 1.0
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("a parameter needs a name")
        low = check_finite_number(self.low, f"parameter {self.name!r} low")
        high = check_finite_number(self.high, f"parameter {self.name!r} high")
        if self.choices and (low != 0 or high != len(self.choices) - 1 or not self.integer):
            raise ValueError(
                f"parameter {self.name!r}: a choice is an integer index 0..{len(self.choices) - 1}"
            )
        if not low <= high:
            raise ValueError(f"parameter {self.name!r}: low {low} > high {high}")
        if self.integer and math.ceil(low) > math.floor(high):
            raise ValueError(f"parameter {self.name!r}: no integer lies in [{low}, {high}]")
        if not check_finite_number(self.step, f"parameter {self.name!r} step") > 0:
            raise ValueError(f"parameter {self.name!r}: step must be > 0, got {self.step}")

    @classmethod
    def choice(cls, name: str, choices: Sequence[str]) -> Parameter:
        """A choice among ``choices`` (searched as an integer index)."""
        if len(choices) < 1 or len(set(choices)) != len(choices):
            raise ValueError(f"parameter {name!r}: choices must be distinct and at least one, got {choices}")
        return cls(name, 0, len(choices) - 1, integer=True, choices=tuple(choices))

    def value(self, x: float) -> Any:
        """The parameter's value at real coordinate ``x`` (its own units): clipped, rounded, named."""
        clipped = min(max(float(x), self.low), self.high)
        if not self.integer:
            return clipped
        index = int(min(max(math.floor(clipped + 0.5), math.ceil(self.low)), math.floor(self.high)))
        return self.choices[index] if self.choices else index

    def coordinate(self, value: Any) -> float:
        """The real coordinate of ``value`` (a choice's name or index, a number)."""
        if self.choices and isinstance(value, str):
            if value not in self.choices:
                raise ValueError(f"parameter {self.name!r}: {value!r} is not one of {self.choices}")
            return float(self.choices.index(value))
        x = check_finite_number(value, f"parameter {self.name!r}")
        if not self.low <= x <= self.high:
            raise ValueError(f"parameter {self.name!r}: {value!r} is outside [{self.low}, {self.high}]")
        return x


Point = dict[str, Any]
"""One theta as evaluated: parameter name -> value (ints rounded, choices named)."""


@dataclass(frozen=True)
class Evaluation:
    """One evaluation: the iteration, which side of which pair (+1 / -1; 0 for a start or extra
    point), the point and its value (None when it failed)."""

    iteration: int
    pair: int
    side: int
    point: Point
    value: float | None


@dataclass
class SPSAResult:
    """What a run found: the best evaluated point and its value, the rounded final iterate, every
    evaluation in order, and the gain ``a`` used."""

    best: Point | None
    best_value: float | None
    final: Point
    history: list[Evaluation] = field(default_factory=list)
    a: float | None = None

    @property
    def n_evaluations(self) -> int:
        return len(self.history)

    @property
    def n_failed(self) -> int:
        return sum(e.value is None for e in self.history)

    def iterate_value(self, iteration: int) -> float | None:
        """The value of iteration ``iteration``'s iterate (its start point; None when it was not
        evaluated or failed)."""
        values = [e.value for e in self.history if e.iteration == iteration and e.side == 0]
        return values[-1] if values else None


Objective = Callable[[list[Point]], Sequence[float | None]]
"""Evaluates a batch of points; one value (higher is better) or None (failed) per point, in order."""


@dataclass(frozen=True)
class SPSA:
    """The optimiser's settings (module docstring): ``iterations``, gradient estimates ``q`` per
    iteration, gains ``a`` (None: calibrated), ``c`` (perturbation at k = 0, in parameter steps),
    ``A`` (None: :data:`STABILITY_FRACTION` of the iterations), ``alpha``, ``gamma``, the calibrated
    ``first_step`` and the per-component ``max_step`` (in parameter steps), the ``seed`` of the
    Delta draws, and ``evaluate_iterate``: evaluate every iterate theta_k beside its pairs (one more
    point per batch), so ``best`` can be an iterate - for a deterministic objective, where the
    perturbed points of a high-dimensional theta are mostly worse than the iterate between them."""

    iterations: int = 12
    q: int = 1
    a: float | None = None
    c: float = 1.0
    A: float | None = None
    alpha: float = ALPHA
    gamma: float = GAMMA
    first_step: float = 1.0
    max_step: float = 2.0
    seed: int = 0
    evaluate_iterate: bool = False

    def __post_init__(self) -> None:
        check_positive_int(self.iterations, "SPSA iterations")
        check_positive_int(self.q, "SPSA q")
        check_seed(self.seed, "SPSA seed")
        for name in ("c", "alpha", "gamma", "first_step", "max_step"):
            if not check_finite_number(getattr(self, name), f"SPSA {name}") > 0:
                raise ValueError(f"SPSA {name} must be > 0, got {getattr(self, name)}")
        for name in ("a", "A"):
            value = getattr(self, name)
            if value is not None and not check_finite_number(value, f"SPSA {name}") >= 0:
                raise ValueError(f"SPSA {name} must be >= 0 or None, got {value}")

    def gains(self, k: int, a: float) -> tuple[float, float]:
        """(a_k, c_k) of iteration ``k`` (0-based) for gain ``a``."""
        A = STABILITY_FRACTION * self.iterations if self.A is None else self.A
        return a / (k + 1 + A) ** self.alpha, self.c / (k + 1) ** self.gamma

    def maximise(
        self,
        objective: Objective,
        parameters: Sequence[Parameter],
        start: Mapping[str, Any],
        on_iteration: Callable[[int, SPSAResult], None] | None = None,
    ) -> SPSAResult:
        """Maximise ``objective`` over ``parameters`` from ``start`` (a value per parameter name).

        The start is evaluated first (with the first iteration's pairs, in one batch); then each
        iteration evaluates its 2 q points (and its iterate, with ``evaluate_iterate``) in one call.
        ``on_iteration(k, result)`` is called after each iteration (progress, writing results as they
        arrive)."""
        parameters = list(parameters)
        names = [p.name for p in parameters]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"parameters must have distinct names and be at least one, got {names}")
        missing = [n for n in names if n not in start]
        if missing or set(start) - set(names):
            raise ValueError(
                f"start must give exactly the parameters {names}; missing {missing}, "
                f"unknown {sorted(set(start) - set(names))}"
            )
        steps = np.array([p.step for p in parameters])
        integer = np.array([p.integer for p in parameters])
        low = np.array([p.low for p in parameters]) / steps
        high = np.array([p.high for p in parameters]) / steps
        theta = np.array([p.coordinate(start[p.name]) for p in parameters]) / steps
        rng = np.random.default_rng(self.seed)

        def point(units: np.ndarray) -> Point:
            return {p.name: p.value(x * p.step) for p, x in zip(parameters, units, strict=True)}

        def evaluated_units(units: np.ndarray) -> np.ndarray:
            """Where ``units`` is actually evaluated: clipped, integers rounded (in units)."""
            values = point(units)
            return np.array([p.coordinate(values[p.name]) / p.step for p in parameters])

        result = SPSAResult(best=None, best_value=None, final=point(theta))
        a = self.a
        for k in range(self.iterations):
            a_k, c_k = self.gains(k, 1.0 if a is None else a)
            perturbation = np.where(integer, np.maximum(c_k, 0.5 / steps), c_k)
            deltas = rng.choice([-1.0, 1.0], size=(self.q, len(parameters)))
            plus = [evaluated_units(np.clip(theta + perturbation * d, low, high)) for d in deltas]
            minus = [evaluated_units(np.clip(theta - perturbation * d, low, high)) for d in deltas]
            batch = [point(u) for pair in zip(plus, minus, strict=True) for u in pair]
            with_start = k == 0 or self.evaluate_iterate
            if with_start:
                batch = [point(theta), *batch]
            values = [_usable(v) for v in objective(batch)]
            if len(values) != len(batch):
                raise ValueError(f"objective returned {len(values)} values for {len(batch)} points")
            if with_start:
                self._record(result, Evaluation(k, 0, 0, batch[0], values[0]))
                batch, values = batch[1:], values[1:]
            gradients = []
            for j in range(self.q):
                y_plus, y_minus = values[2 * j], values[2 * j + 1]
                self._record(result, Evaluation(k, j, +1, batch[2 * j], y_plus))
                self._record(result, Evaluation(k, j, -1, batch[2 * j + 1], y_minus))
                if y_plus is None or y_minus is None:
                    continue
                distance = plus[j] - minus[j]
                with np.errstate(divide="ignore", invalid="ignore"):
                    gradients.append(np.where(distance != 0, (y_plus - y_minus) / distance, 0.0))
            if gradients:
                gradient = np.mean(gradients, axis=0)
                if a is None:
                    largest = float(np.max(np.abs(gradient)))
                    a = self.first_step / (a_k * largest) if largest > 0 else None
                    a_k = 0.0 if a is None else a_k * a
                else:
                    a_k = self.gains(k, a)[0]
                step = np.clip(a_k * gradient, -self.max_step, self.max_step)
                theta = np.clip(theta + step, low, high)
            result.final, result.a = point(theta), a
            if on_iteration is not None:
                on_iteration(k, result)
        return result

    @staticmethod
    def _record(result: SPSAResult, evaluation: Evaluation) -> None:
        result.history.append(evaluation)
        value = evaluation.value
        if value is not None and (result.best_value is None or value > result.best_value):
            result.best, result.best_value = evaluation.point, value


def _usable(value: float | None) -> float | None:
    """``value`` as a float, or None when it is missing, NaN or infinite (a failed evaluation)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None
