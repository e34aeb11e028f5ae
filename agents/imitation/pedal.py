"""The pedal output of an HCS model: a smooth force, or pedal levels read off the data.

A cascade network is a smooth map, so a driver who works the pedal in bands (full gas, coasting,
full brake - ``agents.scripted``'s on/off pedal) becomes a model whose force fades between them.
Snapping the network's force to the nearest level makes it chatter and brake or accelerate at the
wrong moments. :class:`PedalModes` instead models the pedal as a few *modes*; ``"modes"`` decides
the mode by a classifier with hysteresis and keeps a force inside it:

* **levels** (:func:`pedal_bands`): the training targets P_f (the intended forces, N) sorted and cut
  wherever two neighbouring values lie more than :data:`LEVEL_GAP_N` apart; clusters holding less
  than :data:`MIN_LEVEL_SHARE` of the samples are dropped (their samples go to the nearest band).
  Fewer than two clusters left: one band spanning every force - a *continuous* pedal, and the
  output is the network's force unchanged;
* **mode classifier**: multinomial logistic regression (L2 weight :data:`RIDGE`) on the network's
  standardised inputs and its P_f output, fitted by L-BFGS from zero weights (deterministic). The
  previous decision's mode is not an input: it predicts the next mode 99 % of the time on oliver's
  data, the classifier learns little else and its model never leaves a mode in time (0 of 10 roads);
* **hysteresis**: at each decision the mode of the previous decision (the band its force lies in,
  the nearest one otherwise) is kept unless another mode's probability exceeds its own by more than
  ``margin``;
* **force inside the mode**: the network's force clipped to the mode's band (coasting at exactly
  0 N stays 0 N, gas stays between the lowest and highest gas force seen).

``"pulses"`` needs no classifier: the levels are the modes' mean forces and the pedal switches
between the two levels around the network's force so that their time average follows it (a
sigma-delta modulator: the force error accumulates, in level gaps, and the pedal switches when it
passes +-dwell / 4). ``dwell`` is the :data:`DWELL_PERCENTILE` th percentile of the number of
decisions the driver keeps a mode in the training targets (his short holds), so that for a force
midway between two levels each is held ``dwell`` decisions. The car follows the average force as
it follows the network's, so the closed loop stays close to the continuous model's while the pedal
moves in the driver's bands.

How the constants were chosen and what each output measures: docs/hcs-agent.md ("Discontinuous
commands").
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from hcs_gym.files import check_array
from hcs_gym.layout import FORCE_MAX_N, FORCE_MIN_N

PEDAL_OUTPUTS = ("continuous", "modes", "pulses")
"""The pedal outputs of an HCS model (module docstring)."""
LEVEL_GAP_N = 1000.0
"""Neighbouring sorted forces further apart than this (N) belong to different pedal levels."""
MIN_LEVEL_SHARE = 0.01
"""A pedal level holds at least this share of the training samples."""
DEFAULT_MARGIN = 0.0
"""Probability by which another mode must beat the current one to switch to it (measured best of
0, 0.2, 0.5 on tuning roads: docs/hcs-agent.md, "Discontinuous commands")."""
DWELL_PERCENTILE = 5.0
"""The pulses' dwell: this percentile of the driver's mode holds in the training targets (his short
holds; measured against the median on tuning roads: docs/hcs-agent.md, "Discontinuous commands")."""
MAX_MODES = 100
"""Most pedal levels a model file may declare (at least MIN_LEVEL_SHARE of the samples each)."""
RIDGE = 1e-3
"""L2 weight of the mode classifier (per sample, on standardised inputs)."""
MAX_ITERATIONS = 200
"""L-BFGS iterations of the mode classifier."""
ARRAYS = ("bands", "levels", "weights", "input_mean", "input_scale")
"""Arrays of a stored :class:`PedalModes` (under the prefix ``pedal/`` of an HCS model file)."""


def check_pedal_output(value: Any, owner: str) -> str:
    """``value`` if it names a pedal output (:data:`PEDAL_OUTPUTS`), else ValueError naming ``owner``."""
    if not isinstance(value, str) or value not in PEDAL_OUTPUTS:
        raise ValueError(f"{owner} pedal_output must be one of {list(PEDAL_OUTPUTS)}, got {value!r}")
    return value


def pedal_bands(forces_n: np.ndarray) -> np.ndarray:
    """The pedal levels of training forces (N): bands (K, 2) [lowest, highest force] in increasing
    order (module docstring); one band [FORCE_MIN_N, FORCE_MAX_N] for a continuous pedal."""
    values = np.sort(np.asarray(forces_n, dtype=np.float64).ravel())
    if values.size == 0:
        raise ValueError("no training forces to read pedal levels off")
    cuts = np.flatnonzero(np.diff(values) > LEVEL_GAP_N) + 1
    clusters = [c for c in np.split(values, cuts) if c.size >= MIN_LEVEL_SHARE * values.size]
    if len(clusters) < 2:
        return np.array([[FORCE_MIN_N, FORCE_MAX_N]])
    return np.array([[c[0], c[-1]] for c in clusters])


def band_of(bands: np.ndarray, forces_n: np.ndarray) -> np.ndarray:
    """Index (m,) of the band each force lies in, the nearest band for a force between bands."""
    forces = np.asarray(forces_n, dtype=np.float64)[:, None]
    distance = np.maximum(bands[None, :, 0] - forces, 0.0) + np.maximum(forces - bands[None, :, 1], 0.0)
    return np.argmin(distance, axis=1)


def _softmax(logits: np.ndarray) -> np.ndarray:
    shifted = np.exp(logits - logits.max(axis=1, keepdims=True))
    return shifted / shifted.sum(axis=1, keepdims=True)


@dataclass
class PedalModes:
    """Pedal levels, mode classifier and hysteresis, or pulses (module docstring).

    ``bands`` (K, 2) N; ``levels`` (K,) mean force per mode, N; ``weights`` (K, n + 2) softmax
    weights over [standardised inputs, standardised network force, 1] (zeros unless ``output`` is
    "modes"); ``input_mean`` / ``input_scale`` (n + 1,) the standardisation; ``dwell`` the pulses'
    dwell, decisions (module docstring); ``output`` "modes" or "pulses"; ``margin`` the
    classifier's hysteresis, probability.
    """

    bands: np.ndarray
    levels: np.ndarray
    weights: np.ndarray
    input_mean: np.ndarray
    input_scale: np.ndarray
    dwell: float
    output: str = "modes"
    margin: float = DEFAULT_MARGIN

    @property
    def n_modes(self) -> int:
        return int(self.bands.shape[0])

    @property
    def continuous(self) -> bool:
        """One mode: the network's force is the output."""
        return self.n_modes == 1

    @classmethod
    def fit(
        cls, X: np.ndarray, targets_n: np.ndarray, network_n: np.ndarray, tau: int, output: str = "modes"
    ) -> PedalModes:
        """Levels and dwell from the target forces ``targets_n`` (m,) of consecutive steps (decisions
        every ``tau`` steps); for "modes" the classifier of the targets' modes from the inputs X (m, n)
        and the network's forces ``network_n`` (m,)."""
        bands = pedal_bands(targets_n)
        k, n_inputs = bands.shape[0], X.shape[1] + 1
        weights = np.zeros((k, n_inputs + 1))
        if k == 1:
            return cls(bands, np.zeros(1), weights, np.zeros(n_inputs), np.ones(n_inputs), 1.0, output)
        modes = band_of(bands, targets_n)
        levels = np.array([targets_n[modes == j].mean() for j in range(k)])
        runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[-1], modes, [-1]])) != 0))
        dwell = max(float(np.percentile(runs, DWELL_PERCENTILE)) / tau, 1.0)
        inputs = np.column_stack([X, network_n])
        mean, scale = inputs.mean(axis=0), inputs.std(axis=0)
        model = cls(bands, levels, weights, mean, np.where(scale > 0.0, scale, 1.0), dwell, output)
        if output == "modes":
            model.weights = model._fit_classifier(X, network_n, modes)
        return model

    def _fit_classifier(self, X: np.ndarray, network_n: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """Softmax weights (K, n + 2) of the modes from the inputs, by L-BFGS from zero (L2 :data:`RIDGE`)."""
        design = self._design(X, network_n)
        one_hot = np.eye(self.n_modes)[modes]
        m = design.shape[0]

        def loss(flat: np.ndarray) -> tuple[float, np.ndarray]:
            w = flat.reshape(self.weights.shape)
            logits = design @ w.T
            logits -= logits.max(axis=1, keepdims=True)
            log_p = logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))
            value = -np.sum(one_hot * log_p) / m + 0.5 * RIDGE * np.sum(w[:, :-1] ** 2)
            grad = (np.exp(log_p) - one_hot).T @ design / m
            grad[:, :-1] += RIDGE * w[:, :-1]
            return float(value), grad.ravel()

        start = np.zeros(self.weights.size)
        result = minimize(loss, start, jac=True, method="L-BFGS-B", options={"maxiter": MAX_ITERATIONS})
        return result.x.reshape(self.weights.shape)

    def _design(self, X: np.ndarray, network_n: np.ndarray) -> np.ndarray:
        inputs = (np.column_stack([X, network_n]) - self.input_mean) / self.input_scale
        return np.column_stack([inputs, np.ones(len(inputs))])

    def probabilities(self, X: np.ndarray, network_n: np.ndarray) -> np.ndarray:
        """Mode probabilities (m, K) of the decisions from inputs X (m, n) and network forces (m,)."""
        return _softmax(self._design(X, network_n) @ self.weights.T)

    def modes(self, X: np.ndarray, network_n: np.ndarray, previous_n: np.ndarray) -> np.ndarray:
        """The mode (m,) of each decision with hysteresis: the previous decision's mode unless another
        one's probability exceeds its own by more than ``margin``."""
        p = self.probabilities(X, network_n)
        current = band_of(self.bands, previous_n)
        best = np.argmax(p, axis=1)
        rows = np.arange(len(p))
        return np.where(p[rows, best] > p[rows, current] + self.margin, best, current)

    def pulses(
        self, network_n: np.ndarray, previous_n: np.ndarray, memory: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pulse output (module docstring): the level (m,) N of each decision between the two levels
        around the network's force, and the new accumulated error ``memory`` (m,), in level gaps."""
        levels = self.levels
        force = np.clip(network_n, levels[0], levels[-1])
        upper = np.clip(np.searchsorted(levels, force), 1, self.n_modes - 1)
        lower = upper - 1
        low, high = levels[lower], levels[upper]
        current = band_of(self.bands, previous_n)
        paired = (current == lower) | (current == upper)
        nearer = np.where(np.abs(previous_n - low) <= np.abs(previous_n - high), lower, upper)
        start = np.where(paired, current, nearer)
        error = np.where(paired, memory, 0.0) + (force - levels[start]) / (high - low)
        limit = self.dwell / 4.0  # dwell decisions in each level for a force midway between them
        mode = np.where((start == lower) & (error > limit), upper, start)
        mode = np.where((start == upper) & (error < -limit), lower, mode)
        return levels[mode], error

    def forces(
        self, X: np.ndarray, network_n: np.ndarray, previous_n: np.ndarray, memory: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The pedal force (m,) N of each decision - the network's for a continuous pedal, else the
        output's (module docstring) - and the cars' new output memory (m,)."""
        network = np.asarray(network_n, dtype=np.float64)
        if self.continuous:
            return network, memory
        if self.output == "pulses":
            return self.pulses(network, previous_n, memory)
        mode = self.modes(X, network, previous_n)
        return np.clip(network, self.bands[mode, 0], self.bands[mode, 1]), memory

    # -- persistence ------------------------------------------------------------------------------
    def to_arrays(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(header fields, arrays) for a model file (:data:`ARRAYS`)."""
        header = {"output": self.output, "margin": self.margin, "dwell": self.dwell, "n_modes": self.n_modes,
                  "n_inputs": int(self.input_mean.shape[0]) - 1}  # fmt: skip
        return header, {name: np.asarray(getattr(self, name), dtype=np.float64) for name in ARRAYS}

    @classmethod
    def from_arrays(
        cls,
        header: Mapping[str, Any],
        arrays: Mapping[str, np.ndarray],
        path: str | os.PathLike[str] | None = None,
        error: type[ValueError] = ValueError,
    ) -> PedalModes:
        """The model :meth:`to_arrays` stored; ``error`` naming ``path`` and the array for a shape that
        disagrees with the header, a non-finite value or bands that are not ordered force intervals."""
        output = header["output"]
        if output not in PEDAL_OUTPUTS[1:]:
            raise error(f"{path}: unknown pedal output {output!r}")
        margin, dwell = float(header["margin"]), float(header["dwell"])
        k, n = int(header["n_modes"]), int(header["n_inputs"])
        if not (0.0 <= margin < 1.0 and 1.0 <= dwell < np.inf) or not (1 <= k <= MAX_MODES) or n < 0:
            raise error(f"{path}: bad pedal header (margin {margin}, dwell {dwell}, {k} modes, {n} inputs)")
        why = f"the pedal header's {k} modes and {n} inputs"
        bands = check_array(arrays, "bands", (k, 2), path, error, why)
        flat = bands.ravel()
        if np.any(np.diff(flat) < 0.0) or flat[0] < FORCE_MIN_N or flat[-1] > FORCE_MAX_N:
            raise error(f"{path}: pedal bands {bands.tolist()} are not ordered intervals within the limits")
        return cls(
            bands,
            check_array(arrays, "levels", (k,), path, error, why),
            check_array(arrays, "weights", (k, n + 2), path, error, why),
            check_array(arrays, "input_mean", (n + 1,), path, error, why),
            check_array(arrays, "input_scale", (n + 1,), path, error, why, positive=True),
            dwell,
            output,
            margin,
        )
