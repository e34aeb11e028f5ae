"""CascadeRegressor: eq. (1), exact linear fits, trained (not random) hidden units, seeded
determinism, the article's f1 fit, stopping rules and bad input."""

import copy

import numpy as np
import pytest

from agents.cascade import CascadeRegressor, NDEKFTrainer, NotFittedError, QuickpropTrainer, n_weights


def f1(x: np.ndarray) -> np.ndarray:
    """Eq. (8)."""
    return x**3 + 0.3 * x**2 - 0.4 * x


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (300, 2))
    y = np.c_[np.sin(2 * x[:, 0]) * x[:, 1], np.cos(x[:, 0] + x[:, 1])]
    return x, y


def test_eq1_weight_count() -> None:
    assert n_weights(2, 10, 1) == 77  # the article's 1-input cascade with 10 units (Table 2)
    assert n_weights(61, 30, 2) == 61 * 2 + 30 * 63 + 29 * 30 // 2
    assert n_weights(3, 0, 2) == 6


def test_fitted_network_stores_exactly_eq1_weights(data: tuple) -> None:
    x, y = data
    model = CascadeRegressor(max_hidden_units=3, patience=None, random_state=0).fit(x, y)
    stored = sum(w.size for w in model.network_.hidden_weights) + model.network_.output_weights.size
    assert model.n_hidden_units_ == 3
    assert model.n_weights_ == stored == n_weights(1 + 2, 3, 2)
    assert [w.size for w in model.network_.hidden_weights] == [3, 4, 5]  # bias, inputs, earlier units


@pytest.mark.parametrize("trainer", ["ndekf", "quickprop"])
def test_linear_target_is_fitted_without_hidden_units_to_machine_precision(trainer: str) -> None:
    rng = np.random.default_rng(1)
    x = rng.standard_normal((400, 3)) * [1.0, 10.0, 0.01] + [0.0, 5.0, -2.0]
    y = x @ np.array([[1.5, -0.2], [0.3, 0.01], [40.0, 2.0]]) + [7.0, -1.0]
    settings = {  # quickprop without weight decay (decay biases the minimum) and run to convergence
        "ndekf": NDEKFTrainer(),
        "quickprop": QuickpropTrainer(
            output_decay=0.0, output_epochs=5000, output_change=0.0, output_patience=20
        ),
    }
    model = CascadeRegressor(max_hidden_units=0, trainer=settings[trainer], random_state=0).fit(x, y)
    assert model.n_hidden_units_ == 0
    scale = y.std(axis=0)
    assert np.max(np.abs(model.predict(x) - y) / scale) < 1e-10


@pytest.mark.parametrize("trainer", [NDEKFTrainer(), QuickpropTrainer()])
def test_installed_units_were_trained_away_from_their_initial_weights(trainer, data: tuple) -> None:
    """No frozen random features behind a fitted output layer: every installed unit's input
    weights differ clearly from the random draw they started from."""
    x, y = data
    initial: list[np.ndarray] = []
    original = type(trainer).train_candidates

    def spy(self, features, targets, output_weights, kinds, frequencies, rng, where):
        replay = copy.deepcopy(rng)  # the trainer's first draw is the candidates' initial weights
        draws = replay.uniform(
            -self.weight_range, self.weight_range, size=(kinds.shape[0], features.shape[1])
        )
        result = original(self, features, targets, output_weights, kinds, frequencies, rng, where)
        initial.append(draws[result.index])
        return result

    spying = type("Spying", (type(trainer),), {"train_candidates": spy})()
    model = CascadeRegressor(max_hidden_units=3, trainer=spying, patience=None, random_state=5).fit(x, y)
    assert len(initial) == model.n_hidden_units_ == 3
    for start, installed in zip(initial, model.network_.hidden_weights, strict=True):
        assert np.linalg.norm(installed - start) > 0.05 * np.linalg.norm(start)


def test_seeded_fits_are_identical_and_seeds_matter(data: tuple) -> None:
    x, y = data
    first = CascadeRegressor(max_hidden_units=3, random_state=7).fit(x, y)
    second = CascadeRegressor(max_hidden_units=3, random_state=7).fit(x, y)
    other = CascadeRegressor(max_hidden_units=3, random_state=8).fit(x, y)
    assert np.array_equal(first.predict(x), second.predict(x))
    assert first.history_ == second.history_ and first.n_epochs_ == second.n_epochs_
    assert not np.array_equal(first.predict(x), other.predict(x))


def test_small_f1_fit_reaches_the_article_precision() -> None:
    rng = np.random.default_rng(2)
    x, x_val = rng.uniform(-1, 1, (500, 1)), rng.uniform(-1, 1, (500, 1))
    model = CascadeRegressor(max_hidden_units=6, patience=None, random_state=0).fit(x, f1(x[:, 0]))
    prediction = model.predict(x_val)
    assert prediction.shape == (500,)
    assert np.sqrt(np.mean((prediction - f1(x_val[:, 0])) ** 2)) < 1e-3


def test_history_epochs_and_validation_records(data: tuple) -> None:
    x, y = data
    model = CascadeRegressor(max_hidden_units=2, patience=None, random_state=0).fit(
        x[:200], y[:200], x[200:], y[200:]
    )
    assert [h["n_hidden"] for h in model.history_] == [0, 1, 2]
    assert model.history_[0]["activation"] == "linear"
    assert model.n_epochs_ == sum(h["epochs"] for h in model.history_)
    assert all(len(h["val_rms"]) == 2 and len(h["train_rms"]) == 2 for h in model.history_)
    assert model.predict(x).shape == (300, 2)


def test_tolerance_and_patience_stop_growth() -> None:
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (300, 1))
    y = np.sin(3 * x[:, 0])
    loose = CascadeRegressor(max_hidden_units=8, tolerance=0.05, random_state=0).fit(x, y)
    assert loose.n_hidden_units_ < 8
    assert np.sqrt(np.mean((loose.predict(x) - y) ** 2)) / y.std() <= 0.05
    noise = rng.standard_normal(300)  # nothing to learn: validation error cannot keep improving
    x_val, noise_val = rng.uniform(-1, 1, (300, 1)), rng.standard_normal(300)
    stopped = CascadeRegressor(max_hidden_units=10, patience=2, random_state=0).fit(
        x, noise, x_val, noise_val
    )
    best = int(np.argmin([h["val_rms"][0] for h in stopped.history_]))
    assert stopped.n_hidden_units_ == stopped.history_[best]["n_hidden"]
    assert len(stopped.history_) - 1 - best == 2


@pytest.mark.parametrize(
    ("x", "y", "message"),
    [
        (np.array([[0.0], [np.nan]]), np.zeros(2), "X contains NaN"),
        (np.zeros((2, 1)), np.array([0.0, np.inf]), "y contains infinity"),
        (np.zeros((3, 1)), np.zeros(2), "X has 3 samples but y has 2"),
        (np.zeros(3), np.zeros(3), r"X must have shape \(n_samples, n_features\)"),
        (np.zeros((3, 1)), np.zeros((3, 1, 1)), "y must have shape"),
        (np.array([["a"], ["b"]]), np.zeros(2), "X must be numeric"),
    ],
)
def test_bad_training_input_is_named(x: np.ndarray, y: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        CascadeRegressor().fit(x, y)


def test_bad_validation_and_prediction_input(data: tuple) -> None:
    x, y = data
    with pytest.raises(ValueError, match="X_val and y_val must be given together"):
        CascadeRegressor().fit(x, y, X_val=x)
    with pytest.raises(ValueError, match="X_val has 1 features, but the model has 2"):
        CascadeRegressor().fit(x, y, x[:, :1], y)
    with pytest.raises(ValueError, match="y_val has 1 outputs, but the model has 2"):
        CascadeRegressor().fit(x, y, x, y[:, 0])
    with pytest.raises(ValueError, match="X_val contains NaN"):
        CascadeRegressor().fit(x, y, np.full_like(x, np.nan), y)
    model = CascadeRegressor(max_hidden_units=0).fit(x, y)
    with pytest.raises(ValueError, match="X has 3 features, but the model has 2"):
        model.predict(np.zeros((4, 3)))


def test_bad_parameters_are_named(data: tuple) -> None:
    x, y = data
    for params, message in [
        ({"trainer": "adam"}, "unknown trainer"),
        ({"activations": "tanh"}, "unknown activation pool"),
        ({"activations": ["sin2", "relu"]}, "unknown activation 'relu'"),
        ({"n_candidates": 0}, "n_candidates"),
        ({"max_hidden_units": -1}, "max_hidden_units"),
        ({"patience": 0}, "patience"),
        ({"tolerance": -1.0}, "tolerance"),
    ]:
        with pytest.raises(ValueError, match=message):
            CascadeRegressor(**params).fit(x, y)
    with pytest.raises(ValueError, match="no parameter 'hidden'"):
        CascadeRegressor().set_params(hidden=3)


def test_predict_before_fit_is_a_clear_error() -> None:
    with pytest.raises(NotFittedError, match="not fitted yet"):
        CascadeRegressor().predict(np.zeros((2, 1)))


def test_params_round_trip_like_scikit_learn() -> None:
    model = CascadeRegressor(max_hidden_units=4, activations=["sin1", "j0"], random_state=3)
    params = model.get_params()
    assert params["max_hidden_units"] == 4 and params["activations"] == ["sin1", "j0"]
    clone = CascadeRegressor(**params)
    assert clone.get_params() == params
    assert clone.set_params(n_candidates=2) is clone and clone.n_candidates == 2


def test_constant_and_duplicated_inputs_keep_the_filter_well_conditioned() -> None:
    """Driving data has constant and collinear columns; P must stay finite and predictions sane."""
    rng = np.random.default_rng(4)
    base = rng.standard_normal((400, 3))
    x = np.c_[base, base[:, :1], np.full(400, 7.0), 1e4 * base[:, 1]]  # duplicate, constant, huge scale
    y = np.c_[np.tanh(base[:, 0] - base[:, 1]), 4000.0 * base[:, 2] ** 2]
    model = CascadeRegressor(max_hidden_units=3, patience=None, random_state=0).fit(x, y)
    prediction = model.predict(x)
    assert np.all(np.isfinite(prediction))
    relative = np.sqrt(np.mean((prediction - y) ** 2, axis=0)) / y.std(axis=0)
    assert np.all(relative < 0.5)
