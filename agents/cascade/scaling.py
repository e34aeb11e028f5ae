"""Per-column standardisation, used for inputs and outputs inside CascadeRegressor.

Inputs are standardised so that the candidates' random initial weights (uniform in [-1, 1]) and
the sinusoid frequencies mean the same thing for every input column. Outputs are standardised
because the Kalman filter's implicit measurement noise is R = I (eq. 4): with unit-variance
targets, R = I says "each pattern's error is worth one unit of target variance", the same for
every output and every problem. A constant column gets scale 1 (it is only centred).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Standardizer:
    """x -> (x - mean) / scale, column by column."""

    mean: np.ndarray
    scale: np.ndarray

    @classmethod
    def fit(cls, values: np.ndarray, norm_per_row: bool = False) -> Standardizer:
        """Scale to unit variance per column, or, with ``norm_per_row``, to total variance 1 over
        the columns (each column's scale multiplied by sqrt(n_columns))."""
        mean = values.mean(axis=0)
        scale = values.std(axis=0)
        scale = np.where(scale > 1e-12 * np.maximum(np.abs(mean), 1.0), scale, 1.0)
        if norm_per_row:
            scale = scale * np.sqrt(values.shape[1])
        return cls(mean, scale)

    def transform(self, values: np.ndarray) -> np.ndarray:
        return (values - self.mean) / self.scale

    def inverse(self, values: np.ndarray) -> np.ndarray:
        return values * self.scale + self.mean
