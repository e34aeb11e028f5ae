"""SPSA (agents.spsa): convergence on closed-form objectives, integers and choices, failures, seeding."""

from __future__ import annotations

import functools
import math
import operator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.spsa import SPSA, Parameter


def quadratic(
    optimum: dict[str, float], noise: float = 0.0, seed: int = 0, scale: dict[str, float] | None = None
):
    """-sum(((x - optimum) / scale)^2) plus Gaussian noise; ``objective.calls`` counts each batch."""
    scale = scale or {}
    rng = np.random.default_rng(seed)
    calls: list[int] = []

    def objective(points):
        calls.append(len(points))
        return [
            -sum(((point[name] - value) / scale.get(name, 1.0)) ** 2 for name, value in optimum.items())
            + noise * rng.standard_normal()
            for point in points
        ]

    objective.calls = calls
    return objective


def test_a_noisy_concave_objective_is_maximised_in_real_and_integer_components() -> None:
    parameters = [Parameter("delay", 0, 30, integer=True), Parameter("gain", -5.0, 5.0, step=0.5)]
    objective = quadratic({"delay": 12, "gain": 1.5}, noise=0.5, scale={"gain": 0.5})
    result = SPSA(iterations=40, q=2, first_step=3.0, max_step=3.0, seed=5).maximise(
        objective, parameters, {"delay": 2, "gain": -4.0}
    )
    assert abs(result.final["delay"] - 12) <= 1 and abs(result.final["gain"] - 1.5) <= 0.75
    assert isinstance(result.final["delay"], int) and isinstance(result.final["gain"], float)
    # one batch per iteration: the start with the first iteration's 2 q points, then 2 q points each
    assert objective.calls == [1 + 4] + [4] * 39
    assert result.n_evaluations == 1 + 40 * 4 and result.n_failed == 0
    assert result.best_value == max(e.value for e in result.history)


def test_the_same_seed_gives_the_same_run_and_another_seed_another() -> None:
    parameters = [Parameter("x", 0, 20, integer=True), Parameter("y", 0, 20, integer=True)]

    def run(seed: int):
        return SPSA(iterations=6, seed=seed).maximise(
            quadratic({"x": 7, "y": 3}), parameters, {"x": 15, "y": 15}
        )

    first, again, other = run(1), run(1), run(2)
    assert [e.point for e in first.history] == [e.point for e in again.history]
    assert [e.point for e in first.history] != [e.point for e in other.history]


def test_integer_pairs_always_differ_and_stay_in_bounds() -> None:
    parameters = [Parameter("n", 1, 4, integer=True, step=1.0)]
    result = SPSA(iterations=20, c=0.01, seed=0).maximise(quadratic({"n": 9}), parameters, {"n": 1})
    pairs = {}
    for e in result.history:
        if e.side:
            pairs.setdefault((e.iteration, e.pair), []).append(e.point["n"])
    assert all(1 <= v <= 4 for v in functools.reduce(operator.iadd, pairs.values(), []))
    # the first pair, away from the upper bound, differs although c is tiny: integers move by >= 1/2
    assert pairs[(0, 0)][0] != pairs[(0, 0)][1]
    assert result.final["n"] == 4  # the optimum outside the bounds: the bound


def test_a_choice_is_searched_by_index_and_reported_by_name() -> None:
    parameters = [Parameter.choice("output", ["continuous", "modes"]), Parameter("d", 0, 10, integer=True)]

    def objective(points):
        return [(1.0 if p["output"] == "modes" else 0.0) - 0.01 * (p["d"] - 5) ** 2 for p in points]

    result = SPSA(iterations=10, seed=0).maximise(objective, parameters, {"output": "continuous", "d": 5})
    assert result.best["output"] == "modes" and result.final["output"] == "modes"
    assert {e.point["output"] for e in result.history} <= {"continuous", "modes"}


def test_failed_evaluations_are_kept_and_skipped() -> None:
    parameters = [Parameter("x", -10, 10)]

    def objective(points):
        return [None if p["x"] > 3 else (math.nan if p["x"] < -3 else -((p["x"] - 1) ** 2)) for p in points]

    result = SPSA(iterations=15, seed=0).maximise(objective, parameters, {"x": 0.0})
    assert result.n_failed == sum(e.value is None for e in result.history)
    assert all(e.value is None or math.isfinite(e.value) for e in result.history)
    assert -3 <= result.best["x"] <= 3


def test_nothing_usable_makes_no_step() -> None:
    result = SPSA(iterations=3).maximise(lambda ps: [None] * len(ps), [Parameter("x", 0, 1)], {"x": 0.5})
    assert result.final == {"x": 0.5} and result.best is None and result.n_failed == 7 and result.a is None


def test_the_calibrated_first_step_is_first_step_units() -> None:
    parameters = [Parameter("x", -100, 100, step=2.0), Parameter("y", -100, 100, step=2.0)]
    spsa = SPSA(iterations=5, first_step=1.5, max_step=10.0, seed=0)
    seen = []
    spsa.maximise(
        quadratic({"x": 50.0, "y": -30.0}),
        parameters,
        {"x": 0.0, "y": 0.0},
        on_iteration=lambda k, r: seen.append(dict(r.final)),
    )
    first = seen[0]
    assert max(abs(first["x"]), abs(first["y"])) == pytest.approx(1.5 * 2.0)


@settings(max_examples=60, deadline=None)
@given(low=st.integers(-50, 50), span=st.integers(0, 40), x=st.floats(-200, 200, allow_nan=False))
def test_an_integer_value_is_the_nearest_integer_inside_the_bounds(low: int, span: int, x: float) -> None:
    parameter = Parameter("n", low, low + span, integer=True)
    value = parameter.value(x)
    assert isinstance(value, int) and low <= value <= low + span
    assert value == min(max(math.floor(x + 0.5), low), low + span)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Parameter("d", 5, 2, integer=True), "low 5.0 > high 2.0"),
        (lambda: Parameter("d", 0.2, 0.8, integer=True), "no integer lies in"),
        (lambda: Parameter("g", 0, 1, step=0), "step must be > 0"),
        (lambda: Parameter("g", 0, math.inf), "must be a finite real number"),
        (lambda: Parameter.choice("o", ["a", "a"]), "distinct"),
        (lambda: SPSA(iterations=0), "SPSA iterations"),
        (lambda: SPSA(c=-1.0), "SPSA c must be > 0"),
    ],
)
def test_bad_settings_are_refused_by_name(make, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()


def test_a_bad_start_is_refused_before_any_evaluation() -> None:
    calls = []
    parameters = [Parameter("d", 0, 10, integer=True), Parameter.choice("o", ["a", "b"])]
    for start, message in [
        ({"d": 3}, "missing \\['o'\\]"),
        ({"d": 11, "o": "a"}, "outside"),
        ({"d": 1, "o": "c"}, "not one of"),
        ({"d": 1, "o": "a", "z": 1}, "unknown \\['z'\\]"),
    ]:
        with pytest.raises(ValueError, match=message):
            SPSA().maximise(lambda ps: calls.append(ps) or [0.0] * len(ps), parameters, start)
    assert calls == []
