"""Input checks with errors that say which array is wrong and how."""

from __future__ import annotations

import numpy as np


def as_matrix(values: object, name: str, allow_vector: bool = False) -> np.ndarray:
    """``values`` as a finite float64 array of shape (n, k) (or (n,) if ``allow_vector``)."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric: {error}") from error
    allowed = (1, 2) if allow_vector else (2,)
    if array.ndim not in allowed:
        hint = " (use .reshape(-1, 1) for a single feature)" if array.ndim == 1 else ""
        shape = "(n_samples,) or (n_samples, n_outputs)" if allow_vector else "(n_samples, n_features)"
        raise ValueError(f"{name} must have shape {shape}; got shape {array.shape}{hint}")
    if array.shape[0] == 0 or array.size == 0:
        raise ValueError(f"{name} is empty (shape {array.shape})")
    finite = np.isfinite(array)
    if not finite.all():
        where = np.argwhere(~finite)[0]
        kind = "NaN" if np.isnan(array[tuple(where)]) else "infinity"
        raise ValueError(f"{name} contains {kind} (first at index {tuple(int(i) for i in where)})")
    return array


def check_same_rows(x: np.ndarray, y: np.ndarray, x_name: str, y_name: str) -> None:
    """Raise unless x and y have the same number of samples."""
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"{x_name} has {x.shape[0]} samples but {y_name} has {y.shape[0]}")


def check_columns(array: np.ndarray, expected: int, name: str, what: str) -> None:
    """Raise unless ``array`` has ``expected`` columns."""
    if array.shape[1] != expected:
        raise ValueError(f"{name} has {array.shape[1]} {what}, but the model has {expected}")
