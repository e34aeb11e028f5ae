"""Save and load fitted CascadeRegressor models: one ``.npz`` file (numpy arrays, read with
``allow_pickle=False``) whose ``header`` entry is a JSON document carrying the format name and
version, the constructor parameters, the activations and the training history.

Format version 1 arrays: ``hidden_weights`` (all hidden units' input weights, concatenated in
installation order), ``hidden_sizes`` (each unit's fan-in), ``output_weights`` (n_o, n_i + n_h),
``input_mean``/``input_scale``, ``output_mean``/``output_scale`` (the standardisers).

Saving writes a temporary file beside the target and renames it, so a failed save never damages
a file that was already there.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.cascade.activations import activation_code
from agents.cascade.errors import ModelFileError
from agents.cascade.ndekf import NDEKFTrainer
from agents.cascade.network import CascadeNetwork
from agents.cascade.quickprop import QuickpropTrainer
from agents.cascade.scaling import Standardizer

if TYPE_CHECKING:
    from agents.cascade.regressor import CascadeRegressor

FORMAT_NAME = "hcs-gym/cascade-regressor"
FORMAT_VERSION = 1
_ARRAYS = (
    "hidden_weights",
    "hidden_sizes",
    "output_weights",
    "input_mean",
    "input_scale",
    "output_mean",
    "output_scale",
)


def _trainer_to_json(trainer: str | NDEKFTrainer | QuickpropTrainer) -> str | dict[str, Any]:
    if isinstance(trainer, str):
        return trainer
    name = "ndekf" if isinstance(trainer, NDEKFTrainer) else "quickprop"
    return {"name": name, **asdict(trainer)}


def _trainer_from_json(value: str | dict[str, Any]) -> str | NDEKFTrainer | QuickpropTrainer:
    if isinstance(value, str):
        return value
    fields = dict(value)
    name = fields.pop("name")
    trainers = {"ndekf": NDEKFTrainer, "quickprop": QuickpropTrainer}
    if name not in trainers:
        raise ValueError(f"unknown trainer {name!r}")
    return trainers[name](**fields)


def save_model(model: CascadeRegressor, path: str | os.PathLike[str]) -> None:
    """Write a fitted model to ``path`` (the name is used as given; ``.npz`` is conventional)."""
    path = Path(path)
    network: CascadeNetwork = model.network_
    params = model.get_params()
    params["trainer"] = _trainer_to_json(params["trainer"])
    if not isinstance(params["activations"], str):
        params["activations"] = list(params["activations"])
    if params["random_state"] is not None:
        params["random_state"] = int(params["random_state"])
    header = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "params": params,
        "trainer_fitted": _trainer_to_json(model.trainer_),
        "n_features_in": int(model.n_features_in_),
        "n_outputs": int(model.n_outputs_),
        "y_was_vector": bool(model._y_was_vector),
        "hidden_activations": list(network.hidden_activations),
        "n_epochs": int(model.n_epochs_),
        "history": model.history_,
    }
    weights = network.hidden_weights
    arrays = {
        "header": np.array(json.dumps(header)),
        "hidden_weights": np.concatenate(weights) if weights else np.zeros(0),
        "hidden_sizes": np.array([w.shape[0] for w in weights], dtype=np.int64),
        "output_weights": network.output_weights,
        "input_mean": model.input_scaler_.mean,
        "input_scale": model.input_scaler_.scale,
        "output_mean": model.output_scaler_.mean,
        "output_scale": model.output_scaler_.scale,
    }
    for name, array in arrays.items():
        if not isinstance(array, np.ndarray) or array.dtype.kind not in "fiU":
            raise ValueError(f"cannot save {path}: {name} is not a numeric array ({type(array).__name__})")
    directory = path.parent if str(path.parent) else Path(".")
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as error:
        raise ModelFileError(f"{path}: cannot write there ({error})") from error
    try:
        with os.fdopen(descriptor, "wb") as handle:
            np.savez_compressed(handle, allow_pickle=False, **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def load_model(path: str | os.PathLike[str]) -> CascadeRegressor:
    """Read a model written by :func:`save_model`; ModelFileError names the file and the problem."""
    from agents.cascade.regressor import CascadeRegressor

    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    try:
        with np.load(path, allow_pickle=False) as data:
            if "header" not in data.files:
                raise ModelFileError(f"{path}: not a cascade model file (no 'header' entry)")
            header = json.loads(str(data["header"]))
            if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
                raise ModelFileError(f"{path}: not a cascade model file (format {header.get('format')!r})")
            version = header.get("format_version")
            if version != FORMAT_VERSION:
                raise ModelFileError(
                    f"{path}: cascade model format version {version!r}, but this version of "
                    f"agents.cascade reads format version {FORMAT_VERSION}"
                )
            missing = [name for name in _ARRAYS if name not in data.files]
            if missing:
                raise ModelFileError(f"{path}: damaged cascade model file, missing {missing}")
            arrays = {name: np.array(data[name]) for name in _ARRAYS}
    except ModelFileError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError, EOFError) as error:
        raise ModelFileError(f"{path}: not a readable cascade model file ({error})") from error
    try:
        return _rebuild(header, arrays, CascadeRegressor)
    except (KeyError, TypeError, ValueError) as error:
        raise ModelFileError(f"{path}: damaged cascade model file ({error!r})") from error


def _rebuild(
    header: dict[str, Any], arrays: dict[str, np.ndarray], cls: type[CascadeRegressor]
) -> CascadeRegressor:
    params = dict(header["params"])
    params["trainer"] = _trainer_from_json(params["trainer"])
    model = cls(**params)
    n_inputs, n_outputs = int(header["n_features_in"]), int(header["n_outputs"])
    sizes = arrays["hidden_sizes"].astype(np.int64)
    expected_sizes = 1 + n_inputs + np.arange(sizes.shape[0])
    if not np.array_equal(sizes, expected_sizes) or arrays["hidden_weights"].shape != (int(sizes.sum()),):
        raise ValueError("hidden unit weights do not match the cascade layout")
    activations = [str(name) for name in header["hidden_activations"]]
    if len(activations) != sizes.shape[0]:
        raise ValueError("one activation per hidden unit expected")
    for name in activations:
        activation_code(name)
    if arrays["output_weights"].shape != (n_outputs, 1 + n_inputs + sizes.shape[0]):
        raise ValueError(f"output weights have shape {arrays['output_weights'].shape}")
    split = np.split(arrays["hidden_weights"], np.cumsum(sizes)[:-1]) if sizes.shape[0] else []
    network = CascadeNetwork(
        n_inputs, n_outputs, list(split), activations, arrays["output_weights"].astype(np.float64)
    )
    model.network_ = network
    model.input_scaler_ = Standardizer(arrays["input_mean"], arrays["input_scale"])
    model.output_scaler_ = Standardizer(arrays["output_mean"], arrays["output_scale"])
    model.history_ = header["history"]
    model.n_epochs_ = int(header["n_epochs"])
    model.n_hidden_units_ = network.n_hidden
    model.n_weights_ = network.n_weights
    model.n_features_in_ = n_inputs
    model.n_outputs_ = n_outputs
    model.trainer_ = _trainer_from_json(header["trainer_fitted"])
    model._y_was_vector = bool(header["y_was_vector"])
    return model
