"""Layered feedforward networks trained by batch quickprop: the article's Table 2 comparison
("comparably sized multi-layer feedforward neural networks (trained using quickprop)").

Architecture: n_x inputs, hidden layers of symmetric sigmoids (1/(1 + e^-s) - 1/2, the cascade's
"sigmoid"), one linear output layer, a bias into every unit, full connections between
consecutive layers only; 1-25-1 has 76 parameters, 1-10-5-1 has 81. Inputs and outputs are
standardised as in :class:`~agents.cascade.regressor.CascadeRegressor`.

Training: one quickprop step (:func:`~agents.cascade.quickprop.quickprop_step`) of every weight
per epoch on the summed squared error, epsilon = ``epsilon`` / N (cascor's output scaling),
mu = 1.75, decay 1e-4, initial weights uniform in [-1, 1]. It stops when the training error has
not improved by ``min_relative_change`` (relative) for ``patience`` epochs, or at ``max_epochs``;
the article does not state its rule, so ``n_epochs_`` is "epochs until this plateau".
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.cascade.plateau import Plateau
from agents.cascade.quickprop import QuickpropState, quickprop_step
from agents.cascade.scaling import Standardizer
from agents.cascade.validation import as_matrix, check_columns, check_same_rows
from hcs_gym.checks import NotFittedError


def mlp_n_params(n_inputs: int, hidden_layers: Sequence[int], n_outputs: int) -> int:
    """Free parameters (weights and biases) of a fully connected layered network."""
    sizes = [n_inputs, *hidden_layers, n_outputs]
    return sum((fan_in + 1) * fan_out for fan_in, fan_out in itertools.pairwise(sizes))


def _sigmoid(s: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(s, -40.0, 40.0))) - 0.5


@dataclass
class QuickpropMLP:
    """A layered network trained by quickprop; ``fit(X, y)`` / ``predict(X)``."""

    hidden_layers: tuple[int, ...] = (25,)
    epsilon: float = 0.35
    mu: float = 1.75
    decay: float = 1e-4
    weight_range: float = 1.0
    max_epochs: int = 20000
    patience: int = 1000
    min_relative_change: float = 0.01
    random_state: int | None = None

    def fit(self, X: Any, y: Any) -> QuickpropMLP:
        """Train on X (n, n_x) and y (n,) or (n, n_o); returns self."""
        x = as_matrix(X, "X")
        t = as_matrix(y, "y", allow_vector=True)
        check_same_rows(x, t, "X", "y")
        self._y_was_vector = t.ndim == 1
        t = t.reshape(t.shape[0], -1)
        rng = np.random.default_rng(self.random_state)
        self.input_scaler_, self.output_scaler_ = Standardizer.fit(x), Standardizer.fit(t)
        xs, ts = self.input_scaler_.transform(x), self.output_scaler_.transform(t)
        sizes = [x.shape[1], *self.hidden_layers, t.shape[1]]
        weights = [
            rng.uniform(-self.weight_range, self.weight_range, size=(fan_out, fan_in + 1))
            for fan_in, fan_out in itertools.pairwise(sizes)
        ]
        states = [QuickpropState.zeros_like(w) for w in weights]
        epsilon = self.epsilon / x.shape[0]
        plateau = Plateau(self.patience, self.min_relative_change, self.max_epochs)
        while not plateau.done:
            layers = _forward(weights, xs)
            error = layers[-1] - ts
            plateau.update(float(np.sum(error**2)))
            slopes = _backward(weights, layers, error)
            weights = [
                quickprop_step(w, g, state, epsilon, self.mu, self.decay)
                for w, g, state in zip(weights, slopes, states, strict=True)
            ]
        self.weights_ = weights
        self.n_epochs_ = plateau.epochs
        self.n_params_ = mlp_n_params(x.shape[1], self.hidden_layers, t.shape[1])
        self.n_features_in_ = x.shape[1]
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Outputs in target units, shaped like the y given to fit."""
        if not hasattr(self, "weights_"):
            raise NotFittedError("this QuickpropMLP is not fitted yet: call fit before predict")
        x = as_matrix(X, "X")
        check_columns(x, self.n_features_in_, "X", "features")
        out = self.output_scaler_.inverse(_forward(self.weights_, self.input_scaler_.transform(x))[-1])
        return out[:, 0] if self._y_was_vector else out


def _forward(weights: list[np.ndarray], x: np.ndarray) -> list[np.ndarray]:
    """Activations of every layer, input first; hidden layers sigmoid, last layer linear."""
    layers = [x]
    for index, w in enumerate(weights):
        net = layers[-1] @ w[:, :-1].T + w[:, -1]
        layers.append(net if index == len(weights) - 1 else _sigmoid(net))
    return layers


def _backward(weights: list[np.ndarray], layers: list[np.ndarray], error: np.ndarray) -> list[np.ndarray]:
    """dE/dW of E = 1/2 sum error^2 for every layer (backpropagation)."""
    slopes: list[np.ndarray] = [np.empty(0)] * len(weights)
    delta = error
    for index in range(len(weights) - 1, -1, -1):
        below = layers[index]
        slopes[index] = np.hstack([delta.T @ below, delta.sum(axis=0)[:, None]])
        if index > 0:
            delta = (delta @ weights[index][:, :-1]) * (0.25 - below**2)
    return slopes
