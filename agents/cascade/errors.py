"""Exceptions raised by :mod:`agents.cascade`."""

from __future__ import annotations


class NotFittedError(RuntimeError):
    """A model was used (``predict``, ``save``, ...) before ``fit`` or ``load``."""


class KalmanDivergenceError(FloatingPointError):
    """The NDEKF error covariance P (eq. 5) stopped being finite, symmetric or positive on its diagonal.

    Raised instead of returning weights that would give NaN or meaningless predictions; the
    message names the training phase, the unit and the epoch, and suggests the usual remedies.
    """


class ModelFileError(ValueError):
    """A saved model file is missing, damaged, or of another format version."""
