"""Exceptions raised by :mod:`agents.cascade` (the not-fitted and model-file errors are
:class:`hcs_gym.checks.NotFittedError` and :class:`hcs_gym.files.ModelFileError`, shared by every model)."""

from __future__ import annotations


class KalmanDivergenceError(FloatingPointError):
    """The NDEKF error covariance P (eq. 5) stopped being finite, symmetric or positive on its diagonal.

    Raised instead of returning weights that would give NaN or meaningless predictions; the
    message names the training phase, the unit and the epoch, and suggests the usual remedies.
    """
