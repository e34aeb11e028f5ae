"""CascadeRegressor: a scikit-learn-style estimator for cascade networks with variable activation
functions, trained by NDEKF (eq. 2-5) or by quickprop/cascade-correlation.

Training (article "Cascade Neural Network Architecture"; Fahlman & Lebiere 1990):

1. standardise inputs and outputs (:mod:`agents.cascade.scaling`);
2. train the direct input-to-output weights (the linear network);
3. for each new hidden unit: draw the candidates' activations from the menu, train the candidate
   pool (NDEKF: each candidate with its own copy of the output weights, ranked by training error;
   quickprop: correlation with the residual, ranked by correlation), install the winner - its
   input weights are frozen from then on - and retrain the output weights;
4. stop at ``max_hidden_units``, when the monitored e_RMS (validation if given, else training)
   reaches ``tolerance``, or when it has not improved for ``patience`` units; with ``patience``
   set, the network is finally rolled back to the size with the lowest monitored e_RMS.

e_RMS: root of the mean squared error over patterns, per output, in the target's own units
(``history_``); the rules above monitor the standardised e_RMS (root mean over outputs of the
squared e_RMS / target standard deviation), which does not depend on the outputs' units.

An epoch is one pass over the training patterns, however many candidates train during it;
``n_epochs_`` counts every pass of the linear phase, every candidate phase and every output
retraining (the article's Table 1 count), including those of units a patience stop discarded.

Model files (:mod:`hcs_gym.files`, format ``hcs-gym/cascade-regressor`` version 1): the JSON header
holds the constructor parameters, the fitted trainer, the activations and the training history; the
arrays are the network's (:meth:`CascadeNetwork.to_arrays`) and the standardisers' ``input_mean``,
``input_scale``, ``output_mean``, ``output_scale``. :meth:`CascadeRegressor.to_arrays` gives both, so
another model's file can hold a cascade too.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numba
import numpy as np
from tqdm.auto import tqdm

from agents.cascade.activations import candidate_activations, pool_codes, resolve_menu
from agents.cascade.ndekf import NDEKFTrainer
from agents.cascade.network import CascadeNetwork, bias_and_inputs, unit_values
from agents.cascade.quickprop import QuickpropTrainer
from agents.cascade.scaling import Standardizer
from agents.cascade.validation import as_matrix, check_columns, check_same_rows
from hcs_gym.checks import NotFittedError, check_non_negative_int, check_positive_int, is_integer
from hcs_gym.files import ModelFileError, check_array, read_model_file, write_model_file
from hcs_gym.limits import check_memory

Trainer = NDEKFTrainer | QuickpropTrainer
_TRAINERS: dict[str, type[NDEKFTrainer] | type[QuickpropTrainer]] = {
    "ndekf": NDEKFTrainer,
    "quickprop": QuickpropTrainer,
}
FORMAT_NAME = "hcs-gym/cascade-regressor"
FORMAT_VERSION = 1
_SCALER_ARRAYS = ("input_mean", "input_scale", "output_mean", "output_scale")
ARRAYS = ("hidden_weights", "hidden_sizes", "output_weights", *_SCALER_ARRAYS)
"""The arrays of a cascade model file (module docstring)."""


def _trainer_to_json(trainer: str | Trainer) -> str | dict[str, Any]:
    if isinstance(trainer, str):
        return trainer
    name = "ndekf" if isinstance(trainer, NDEKFTrainer) else "quickprop"
    return {"name": name, **asdict(trainer)}


def _trainer_from_json(value: str | dict[str, Any]) -> str | Trainer:
    if isinstance(value, str):
        return value
    fields = dict(value)
    name = fields.pop("name")
    if name not in _TRAINERS:
        raise ValueError(f"unknown trainer {name!r}")
    return _TRAINERS[name](**fields)


def _training_bytes(
    regressor: CascadeRegressor, trainer: Trainer, n_samples: int, n_features: int, n_outputs: int
) -> int:
    """About the bytes training takes at the largest network: the feature matrices (twice, while a
    unit's column is appended) and, for NDEKF, every candidate's covariance matrices (eq. 5)."""
    m = 2 + n_features + int(regressor.max_hidden_units)  # features per pattern at the largest size, + 1
    features = 2 * 8 * n_samples * m
    kalman = 8 * int(regressor.n_candidates) * (1 + n_outputs) * m * m
    return features + (kalman if isinstance(trainer, NDEKFTrainer) else 0)


@dataclass
class _Monitor:
    """Best monitored e_RMS so far, for the tolerance and patience rules."""

    best: float = np.inf
    best_units: int = 0
    units_since_best: int = 0

    def update(self, score: float, n_units: int) -> None:
        if score < self.best:
            self.best, self.best_units, self.units_since_best = score, n_units, 0
        else:
            self.units_since_best += 1


class CascadeRegressor:
    """Cascade neural network regressor (article Fig. 1, eq. 1-7).

    Parameters
    ----------
    max_hidden_units : hidden units to grow at most (the article's tables use exactly 10).
    activations : candidate menu: ``"variable"`` (sigmoid, Gaussian, Bessel J0, sines and cosines
        of frequencies 1-6), ``"sinusoidal"``, ``"sigmoidal"``, or a list of activation names
        (see :mod:`agents.cascade.activations`).
    trainer : ``"ndekf"`` or ``"quickprop"`` with their defaults, or a configured
        :class:`~agents.cascade.ndekf.NDEKFTrainer` / :class:`~agents.cascade.quickprop.QuickpropTrainer`.
    n_candidates : candidate units trained in parallel for each new hidden unit.
    patience : stop after this many units without a lower monitored e_RMS (None: never).
    tolerance : stop once the monitored standardised e_RMS is <= tolerance (0: never).
    random_state : seed (or None) of every random choice: initial weights, pattern order, menus.
    n_jobs : threads for the NDEKF candidate kernels (None: numba's default, all cores).
    verbose : show a progress bar over hidden units.

    Attributes (after fit): ``network_`` (weights on standardised data), ``n_hidden_units_``,
    ``n_epochs_``, ``n_weights_`` (eq. 1), ``history_`` (one dict per phase: ``n_hidden``,
    ``activation``, ``epochs``, ``candidate_epochs``, ``output_epochs``, ``train_rms``,
    ``val_rms`` - per output, target units), ``n_features_in_``, ``n_outputs_``,
    ``input_scaler_``, ``output_scaler_``.
    """

    def __init__(
        self,
        max_hidden_units: int = 10,
        activations: str | Sequence[str] = "variable",
        trainer: str | Trainer = "ndekf",
        n_candidates: int = 8,
        patience: int | None = 3,
        tolerance: float = 0.0,
        random_state: int | None = None,
        n_jobs: int | None = None,
        verbose: bool = False,
    ) -> None:
        self.max_hidden_units = max_hidden_units
        self.activations = activations
        self.trainer = trainer
        self.n_candidates = n_candidates
        self.patience = patience
        self.tolerance = tolerance
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.verbose = verbose

    # scikit-learn habits ------------------------------------------------------------------
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor parameters (``deep`` is accepted for scikit-learn compatibility)."""
        del deep
        return {
            name: getattr(self, name)
            for name in inspect.signature(type(self).__init__).parameters
            if name != "self"
        }

    def set_params(self, **params: Any) -> CascadeRegressor:
        """Set constructor parameters; unknown names raise ValueError."""
        valid = self.get_params()
        for name, value in params.items():
            if name not in valid:
                raise ValueError(f"CascadeRegressor has no parameter {name!r}; valid: {sorted(valid)}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"CascadeRegressor({params})"

    # fitting --------------------------------------------------------------------------------
    def _check_params(self) -> tuple[tuple[str, ...], Trainer]:
        check_non_negative_int(self.max_hidden_units, "max_hidden_units")
        check_positive_int(self.n_candidates, "n_candidates")
        if self.patience is not None and (not is_integer(self.patience) or self.patience < 1):
            raise ValueError(f"patience must be None or an integer >= 1, got {self.patience!r}")
        if not np.isfinite(self.tolerance) or self.tolerance < 0.0:
            raise ValueError(f"tolerance must be a finite number >= 0, got {self.tolerance!r}")
        menu = resolve_menu(self.activations)
        if isinstance(self.trainer, str):
            if self.trainer not in _TRAINERS:
                raise ValueError(
                    f"unknown trainer {self.trainer!r}: use one of {sorted(_TRAINERS)} or a trainer object"
                )
            return menu, _TRAINERS[self.trainer]()
        if not isinstance(self.trainer, NDEKFTrainer | QuickpropTrainer):
            raise ValueError(
                f"trainer must be 'ndekf', 'quickprop' or a trainer object, got {self.trainer!r}"
            )
        return menu, replace(self.trainer)  # a private copy: later edits of the object change nothing

    def fit(self, X: Any, y: Any, X_val: Any = None, y_val: Any = None) -> CascadeRegressor:
        """Grow and train the network on (X, y); (X_val, y_val), if given, drive the stopping rules.

        X: (n_samples, n_features); y: (n_samples,) or (n_samples, n_outputs). Returns self.
        A failed fit leaves an earlier fitted state untouched.
        """
        menu, trainer = self._check_params()
        x = as_matrix(X, "X")
        t = as_matrix(y, "y", allow_vector=True)
        check_same_rows(x, t, "X", "y")
        t = t.reshape(t.shape[0], -1)
        validation = None
        if (X_val is None) != (y_val is None):
            raise ValueError("X_val and y_val must be given together")
        if X_val is not None:
            x_val = as_matrix(X_val, "X_val")
            t_val = as_matrix(y_val, "y_val", allow_vector=True)
            check_same_rows(x_val, t_val, "X_val", "y_val")
            t_val = t_val.reshape(t_val.shape[0], -1)
            check_columns(x_val, x.shape[1], "X_val", "features")
            check_columns(t_val, t.shape[1], "y_val", "outputs")
            validation = (x_val, t_val)
        n_val = 0 if validation is None else validation[0].shape[0]
        check_memory(
            _training_bytes(self, trainer, x.shape[0] + n_val, x.shape[1], t.shape[1]),
            f"n_candidates={self.n_candidates}, max_hidden_units={self.max_hidden_units}",
            f"training on {x.shape[0] + n_val} samples of {x.shape[1]} features",
        )
        threads = numba.get_num_threads()
        if self.n_jobs is not None:
            numba.set_num_threads(max(1, min(int(self.n_jobs), numba.config.NUMBA_NUM_THREADS)))
        try:
            state = self._grow(x, t, validation, menu, trainer)
        finally:
            numba.set_num_threads(threads)
        for name, value in state.items():
            setattr(self, name, value)
        self._y_was_vector = np.ndim(y) == 1
        return self

    def _grow(
        self,
        x: np.ndarray,
        t: np.ndarray,
        validation: tuple[np.ndarray, np.ndarray] | None,
        menu: tuple[str, ...],
        trainer: Trainer,
    ) -> dict[str, Any]:
        rng = np.random.default_rng(self.random_state)
        x_scaler, t_scaler = Standardizer.fit(x, norm_per_row=True), Standardizer.fit(t)
        targets = t_scaler.transform(t)
        network = CascadeNetwork(x.shape[1], t.shape[1])
        features = bias_and_inputs(x_scaler.transform(x))
        if validation is not None:
            val_features = bias_and_inputs(x_scaler.transform(validation[0]))
            val_targets = t_scaler.transform(validation[1])
        start = trainer.initial_output_weights(t.shape[1], features.shape[1], rng)
        weights, epochs = trainer.train_outputs(features, targets, start, rng, "the linear phase")
        network.output_weights = weights
        history: list[dict[str, Any]] = []
        snapshots = [weights.copy()]
        monitor = _Monitor()

        def record(activation: str, candidate_epochs: int, output_epochs: int) -> float:
            train = np.sqrt(np.mean((features @ network.output_weights.T - targets) ** 2, axis=0))
            entry: dict[str, Any] = {
                "n_hidden": network.n_hidden,
                "activation": activation,
                "epochs": candidate_epochs + output_epochs,
                "candidate_epochs": candidate_epochs,
                "output_epochs": output_epochs,
                "train_rms": (train * t_scaler.scale).tolist(),
                "val_rms": None,
            }
            monitored = train
            if validation is not None:
                val = np.sqrt(np.mean((val_features @ network.output_weights.T - val_targets) ** 2, axis=0))
                entry["val_rms"] = (val * t_scaler.scale).tolist()
                monitored = val
            history.append(entry)
            return float(np.sqrt(np.mean(monitored**2)))

        score = record("linear", 0, epochs)
        monitor.update(score, 0)
        units = tqdm(range(self.max_hidden_units), desc="hidden units", disable=not self.verbose, leave=False)
        for h in units:
            if score <= self.tolerance or (
                self.patience is not None and monitor.units_since_best >= self.patience
            ):
                break
            names = candidate_activations(menu, self.n_candidates, rng)
            kinds, frequencies = pool_codes(names)
            where = f"hidden unit {h + 1}"
            winner = trainer.train_candidates(
                features, targets, network.output_weights, kinds, frequencies, rng, where
            )
            activation = names[winner.index]
            features = network.add_unit(winner.input_weights, activation, features)
            if validation is not None:
                column = unit_values(winner.input_weights, activation, val_features)
                val_features = np.hstack([val_features, column[:, None]])
            start = (
                winner.output_weights
                if winner.output_weights is not None
                else np.hstack([network.output_weights, winner.initial_output_weights[:, None]])
            )
            weights, output_epochs = trainer.train_outputs(features, targets, start, rng, where)
            network.output_weights = weights
            snapshots.append(weights.copy())
            epochs += winner.epochs + output_epochs
            score = record(activation, winner.epochs, output_epochs)
            monitor.update(score, network.n_hidden)
            units.set_postfix(e_rms=f"{score:.3g}")
        if self.patience is not None and monitor.best_units != network.n_hidden:
            network.truncate(monitor.best_units, snapshots[monitor.best_units])
        return {
            "network_": network,
            "input_scaler_": x_scaler,
            "output_scaler_": t_scaler,
            "history_": history,
            "n_epochs_": int(epochs),
            "n_hidden_units_": network.n_hidden,
            "n_weights_": network.n_weights,
            "n_features_in_": x.shape[1],
            "n_outputs_": t.shape[1],
            "trainer_": trainer,
        }

    # prediction -----------------------------------------------------------------------------
    def _check_fitted(self, what: str) -> None:
        if not hasattr(self, "network_"):
            raise NotFittedError(f"this CascadeRegressor is not fitted yet: call fit (or load) before {what}")

    def predict(self, X: Any) -> np.ndarray:
        """Predicted outputs, (n_samples,) if fitted on a vector y, else (n_samples, n_outputs)."""
        self._check_fitted("predict")
        x = as_matrix(X, "X")
        check_columns(x, self.n_features_in_, "X", "features")
        outputs = self.output_scaler_.inverse(self.network_.forward(self.input_scaler_.transform(x)))
        return outputs[:, 0] if self._y_was_vector else outputs

    # persistence ----------------------------------------------------------------------------
    def to_arrays(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(JSON-able header fields, named arrays) of the fitted model (module docstring)."""
        self._check_fitted("save")
        params = self.get_params()
        params["trainer"] = _trainer_to_json(params["trainer"])
        if not isinstance(params["activations"], str):
            params["activations"] = list(params["activations"])
        if params["random_state"] is not None:
            params["random_state"] = int(params["random_state"])
        header = {
            "params": params,
            "trainer_fitted": _trainer_to_json(self.trainer_),
            "n_features_in": int(self.n_features_in_),
            "n_outputs": int(self.n_outputs_),
            "y_was_vector": bool(self._y_was_vector),
            "hidden_activations": list(self.network_.hidden_activations),
            "n_epochs": int(self.n_epochs_),
            "history": self.history_,
        }
        arrays = {
            **self.network_.to_arrays(),
            "input_mean": self.input_scaler_.mean,
            "input_scale": self.input_scaler_.scale,
            "output_mean": self.output_scaler_.mean,
            "output_scale": self.output_scaler_.scale,
        }
        return header, arrays

    @classmethod
    def from_arrays(cls, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> CascadeRegressor:
        """The fitted model :meth:`to_arrays` described; KeyError, TypeError or ValueError when the
        header or the arrays are incomplete or do not fit together (every array's shape is checked
        against the header's counts, its values for NaN and infinity, the scales for being > 0)."""
        params = dict(header["params"])
        params["trainer"] = _trainer_from_json(params["trainer"])
        model = cls(**params)
        n_inputs, n_outputs = int(header["n_features_in"]), int(header["n_outputs"])
        activations = [str(name) for name in header["hidden_activations"]]
        network = CascadeNetwork.from_arrays(n_inputs, n_outputs, activations, dict(arrays))
        scalers = {}
        for name in _SCALER_ARRAYS:
            count, why = (n_inputs, "n_features_in") if name.startswith("input") else (n_outputs, "n_outputs")
            why = f"the header's {why}"
            scalers[name] = check_array(arrays, name, (count,), why=why, positive="scale" in name)
        model.network_ = network
        model.input_scaler_ = Standardizer(scalers["input_mean"], scalers["input_scale"])
        model.output_scaler_ = Standardizer(scalers["output_mean"], scalers["output_scale"])
        model.history_ = header["history"]
        model.n_epochs_ = int(header["n_epochs"])
        model.n_hidden_units_ = network.n_hidden
        model.n_weights_ = network.n_weights
        model.n_features_in_ = n_inputs
        model.n_outputs_ = n_outputs
        model.trainer_ = _trainer_from_json(header["trainer_fitted"])
        model._y_was_vector = bool(header["y_was_vector"])
        return model

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the fitted model to ``path`` (:mod:`hcs_gym.files`: .npz with a JSON header, no pickle,
        written beside and renamed, so a failed save leaves an existing file intact)."""
        header, arrays = self.to_arrays()
        write_model_file(path, FORMAT_NAME, FORMAT_VERSION, header, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> CascadeRegressor:
        """Read a model written by :meth:`save`; a wrong or damaged file raises ModelFileError naming it."""
        header, arrays = read_model_file(
            path, FORMAT_NAME, FORMAT_VERSION, ModelFileError, "cascade model", required=ARRAYS
        )
        try:
            return cls.from_arrays(header, arrays)
        except (KeyError, TypeError, ValueError) as error:
            raise ModelFileError(f"{path}: damaged cascade model file ({error!r})") from error
