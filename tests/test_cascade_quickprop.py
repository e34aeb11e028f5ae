"""Quickprop (Fahlman 1988) against hand-computed steps; the cascade-correlation objective's
gradient against central differences; the quickprop MLP of Table 2."""

import numpy as np
import pytest

from agents.cascade import CascadeRegressor, NotFittedError
from agents.cascade.activations import activate_array, pool_codes
from agents.cascade.mlp import QuickpropMLP, mlp_n_params
from agents.cascade.quickprop import QuickpropState, correlation_scores, quickprop_step


def test_quickprop_step_matches_hand_computation() -> None:
    # epsilon 0.5, mu 1.75 (shrink = 1.75 / 2.75 = 0.63636), no decay; one weight per branch
    weights = np.array([1.0, 1.0, 1.0, 1.0])
    slopes = np.array([2.0, 1.0, -0.8, -0.2])
    state = QuickpropState(
        deltas=np.array([0.0, -0.5, 0.2, -0.1]), prev_slopes=np.array([9.0, 3.0, -1.0, 0.5])
    )
    new = quickprop_step(weights, slopes, state, epsilon=0.5, mu=1.75, decay=0.0)
    expected_steps = [
        -0.5 * 2.0,  # previous step 0: gradient term only
        -0.5 * 1.0 + (-0.5) * 1.0 / (3.0 - 1.0),  # parabola (1 < 0.636*3) plus gradient (slope still > 0)
        1.75 * 0.2 + 0.5 * 0.8,  # -0.8 <= 0.636*(-1): maximal step mu*d, plus gradient (slope still < 0)
        (-0.1) * (-0.2) / (0.5 - (-0.2)),  # slope changed sign: parabola only, a small step back
    ]
    np.testing.assert_allclose(new - weights, expected_steps)
    np.testing.assert_allclose(state.deltas, expected_steps)
    np.testing.assert_allclose(state.prev_slopes, slopes)


def test_quickprop_decay_enters_the_slope() -> None:
    state = QuickpropState.zeros_like(np.array([2.0]))
    new = quickprop_step(np.array([2.0]), np.array([0.5]), state, epsilon=0.1, mu=1.75, decay=0.25)
    assert new[0] == pytest.approx(2.0 - 0.1 * (0.5 + 0.25 * 2.0))


def test_quickprop_solves_a_separable_quadratic_where_gradient_descent_crawls() -> None:
    # E = sum a_i (w_i - c_i)^2: the parabola through two slopes is E itself, so once the
    # mu-limited growth phase ends the secant step lands on the minimum
    a, c = np.array([1.0, 3.0, 0.2]), np.array([0.5, -1.0, 2.0])
    w, state = np.zeros(3), QuickpropState.zeros_like(np.zeros(3))
    descent = np.zeros(3)
    for _ in range(10):
        w = quickprop_step(w, 2 * a * (w - c), state, epsilon=0.1, mu=1.75, decay=0.0)
        descent -= 0.1 * 2 * a * (descent - c)
    np.testing.assert_allclose(w, c, atol=1e-12)
    assert np.abs(descent - c).max() > 0.5


def test_correlation_gradient_matches_central_differences() -> None:
    rng = np.random.default_rng(0)
    features = np.c_[np.ones(50), rng.standard_normal((50, 2))]
    residuals = rng.standard_normal((50, 2))
    kinds, frequencies = pool_codes(["sin2", "sigmoid"])
    weights = rng.standard_normal((2, 3))

    def scores_of(w: np.ndarray) -> tuple:
        values = np.empty((50, 2))
        slopes = np.empty((50, 2))
        for c in range(2):
            values[:, c], slopes[:, c] = activate_array(int(kinds[c]), float(frequencies[c]), features @ w[c])
        return correlation_scores(values, slopes, residuals, features)

    scores, correlations, gradient = scores_of(weights)
    centred = residuals - residuals.mean(0)
    values0 = activate_array(int(kinds[0]), float(frequencies[0]), features @ weights[0])[0]
    assert scores[0] == pytest.approx(
        np.abs((values0 - values0.mean()) @ centred).sum() / np.sum(residuals**2)
    )
    h = 1e-6
    for c in range(2):
        for i in range(3):
            step = np.zeros_like(weights)
            step[c, i] = h
            numeric = (scores_of(weights + step)[0][c] - scores_of(weights - step)[0][c]) / (2 * h)
            assert gradient[c, i] == pytest.approx(numeric, rel=1e-5, abs=1e-9)
    assert correlations.shape == (2, 2)


def test_quickprop_cascade_fits_and_counts_epochs() -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (300, 1))
    y = np.sin(2 * x[:, 0])
    model = CascadeRegressor(max_hidden_units=3, trainer="quickprop", patience=None, random_state=0).fit(x, y)
    assert model.n_hidden_units_ == 3
    assert model.n_epochs_ == sum(h["epochs"] for h in model.history_)
    assert all(h["candidate_epochs"] >= 1 for h in model.history_[1:])
    errors = [h["train_rms"][0] for h in model.history_]
    assert errors[-1] < 0.3 * errors[0]


def test_mlp_parameter_counts_of_table_2() -> None:
    assert mlp_n_params(1, (25,), 1) == 76
    assert mlp_n_params(1, (10, 5), 1) == 81


def test_quickprop_mlp_learns_and_rejects_unfitted_use() -> None:
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (200, 1))
    y = x[:, 0] ** 3
    with pytest.raises(NotFittedError):
        QuickpropMLP().predict(x)
    model = QuickpropMLP(hidden_layers=(5,), max_epochs=400, random_state=0).fit(x, y)
    assert model.n_params_ == 16 and model.n_epochs_ <= 400
    assert np.sqrt(np.mean((model.predict(x) - y) ** 2)) < 0.1 * y.std()
