"""The cascade network itself (article Fig. 1): weight layout, forward pass and eq. (1).

Layout, on standardised inputs x (n_x values) and outputs:

* the feature vector of a pattern is ``[1, x_1..x_nx, h_1..h_nh]`` - bias, inputs, then hidden
  units in installation order; its first ``n_i = 1 + n_x`` entries are the article's n_i input
  units "including the bias unit";
* hidden unit h (0-based) has input weights over the first ``n_i + h`` features (bias, inputs and
  every earlier hidden unit) and an activation g_h: ``feature[n_i + h] = g_h(w_h . feature[:n_i + h])``;
* output j is linear: ``y_j = W[j] . feature`` (n_i + n_h weights).

So the network has ``n_o n_i + n_h (n_i + n_o) + n_h (n_h - 1) / 2`` weights, eq. (1).

Stored (:meth:`CascadeNetwork.to_arrays`) as ``hidden_weights`` (every hidden unit's input weights,
concatenated in installation order), ``hidden_sizes`` (each unit's fan-in) and ``output_weights``
(n_o, n_i + n_h); the activations are names, kept in the model file's JSON header.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agents.cascade.activations import activate_array, activation_code
from hcs_gym.checks import check_positive_int
from hcs_gym.files import check_array


def n_weights(n_inputs_with_bias: int, n_hidden: int, n_outputs: int) -> int:
    """Eq. (1): connections of a cascade network with n_i inputs (bias included), n_h hidden, n_o outputs."""
    n_i, n_h, n_o = n_inputs_with_bias, n_hidden, n_outputs
    return n_i * n_o + n_h * (n_i + n_o) + (n_h - 1) * n_h // 2


def bias_and_inputs(x: np.ndarray) -> np.ndarray:
    """The first n_i features of every pattern: a column of ones, then the inputs."""
    return np.hstack([np.ones((x.shape[0], 1)), x])


@dataclass
class CascadeNetwork:
    """Weights and activations of a cascade network on standardised inputs and outputs."""

    n_inputs: int  # n_x, without the bias
    n_outputs: int
    hidden_weights: list[np.ndarray] = field(default_factory=list)  # unit h: (n_i + h,)
    hidden_activations: list[str] = field(default_factory=list)
    output_weights: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (n_o, n_i + n_h)

    def __post_init__(self) -> None:
        if self.output_weights.size == 0:
            self.output_weights = np.zeros((self.n_outputs, 1 + self.n_inputs))

    @property
    def n_hidden(self) -> int:
        return len(self.hidden_weights)

    @property
    def n_weights(self) -> int:
        """Eq. (1), and also the number of free parameters actually stored."""
        return n_weights(1 + self.n_inputs, self.n_hidden, self.n_outputs)

    def add_unit(self, input_weights: np.ndarray, activation: str, features: np.ndarray) -> np.ndarray:
        """Install (freeze) a hidden unit; return ``features`` with the unit's column appended."""
        expected = 1 + self.n_inputs + self.n_hidden
        if input_weights.shape != (expected,):
            raise ValueError(
                f"hidden unit {self.n_hidden}: needs {expected} input weights, got {input_weights.shape}"
            )
        self.hidden_weights.append(np.array(input_weights, dtype=np.float64))
        self.hidden_activations.append(activation)
        column = unit_values(input_weights, activation, features)
        return np.hstack([features, column[:, None]])

    def truncate(self, n_hidden: int, output_weights: np.ndarray) -> None:
        """Keep the first ``n_hidden`` units with the given output weights (early-stopping rollback)."""
        del self.hidden_weights[n_hidden:]
        del self.hidden_activations[n_hidden:]
        self.output_weights = output_weights.copy()

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The weights as named arrays (module docstring), for :mod:`hcs_gym.files`."""
        weights = self.hidden_weights
        return {
            "hidden_weights": np.concatenate(weights) if weights else np.zeros(0),
            "hidden_sizes": np.array([w.shape[0] for w in weights], dtype=np.int64),
            "output_weights": self.output_weights,
        }

    @classmethod
    def from_arrays(
        cls, n_inputs: int, n_outputs: int, activations: list[str], arrays: dict[str, np.ndarray]
    ) -> CascadeNetwork:
        """The network :meth:`to_arrays` stored; ValueError (naming the array, the expected and the
        found shape or the first non-finite value) when the arrays or activations do not fit a
        cascade of ``n_inputs`` inputs, ``n_outputs`` outputs and one hidden unit per activation."""
        n_inputs = check_positive_int(n_inputs, "n_features_in")
        n_outputs = check_positive_int(n_outputs, "n_outputs")
        for name in activations:
            activation_code(name)
        n_hidden = len(activations)
        units = f"one per hidden unit: the header lists {n_hidden} activations"
        sizes = check_array(arrays, "hidden_sizes", (n_hidden,), why=units).astype(np.int64)
        layout = 1 + n_inputs + np.arange(n_hidden)
        if not np.array_equal(sizes, layout):
            raise ValueError(
                f"array 'hidden_sizes' is {sizes.tolist()}, expected {layout.tolist()} (each unit sees the "
                f"bias, the {n_inputs} inputs and every earlier unit)"
            )
        hidden = check_array(arrays, "hidden_weights", (int(layout.sum()),), why="the sum of hidden_sizes")
        shape = (n_outputs, 1 + n_inputs + n_hidden)
        output = check_array(arrays, "output_weights", shape, why="outputs x (bias, inputs, hidden units)")
        split = np.split(hidden.astype(np.float64), np.cumsum(sizes)[:-1]) if sizes.shape[0] else []
        return cls(n_inputs, n_outputs, list(split), list(activations), output.astype(np.float64))

    def features(self, x: np.ndarray) -> np.ndarray:
        """Feature matrix (N, n_i + n_h) of standardised inputs x (N, n_x)."""
        features = np.empty((x.shape[0], 1 + self.n_inputs + self.n_hidden))
        features[:, : 1 + self.n_inputs] = bias_and_inputs(x)
        for h, (w, name) in enumerate(zip(self.hidden_weights, self.hidden_activations, strict=True)):
            m = w.shape[0]
            features[:, 1 + self.n_inputs + h] = unit_values(w, name, features[:, :m])
        return features

    def forward(self, x: np.ndarray) -> np.ndarray:
        """Standardised outputs (N, n_o) for standardised inputs (N, n_x)."""
        return self.features(x) @ self.output_weights.T


def unit_values(input_weights: np.ndarray, activation: str, features: np.ndarray) -> np.ndarray:
    """Values g(w . feature) of one hidden unit over the rows of ``features`` (first len(w) columns)."""
    kind, frequency = activation_code(activation)
    nets = features[:, : input_weights.shape[0]] @ input_weights
    return activate_array(kind, frequency, np.ascontiguousarray(nets))[0]
