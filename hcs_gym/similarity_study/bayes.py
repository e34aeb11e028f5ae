"""A Gaussian Bayes classifier: the "traditional Bayes optimal classifier" the article sets beside sigma.

The Bayes-optimal rule assigns x to the class of highest posterior; with equal priors (the article
gives none; every driver drove the same roads) that is the class of highest likelihood
p(x | class). The class-conditional densities are not known, so - as is usual (Duda & Hart 1973, the
article's ref. [35]) - each is a Gaussian fitted on the class's training samples:

* ``covariance="diagonal"`` (default): independent features, per-class variances (ddof = 1) - the
  choice that stays well-posed with few samples per class;
* ``covariance="full"``: the per-class sample covariance S shrunk towards its diagonal,
  ``(1 - shrinkage) S + shrinkage diag(S)``; plain S (``shrinkage=0``) is singular as soon as a
  class has no more samples than features (three runs per driver: ValueError), the shrunk matrix is
  positive definite whenever every variance is.

Every variance is floored at ``variance_floor`` times the feature's variance over all training
samples, so a feature that is constant within one class cannot give an infinite density. Samples
of one item (all windows of one run) are scored together by :meth:`GaussianBayesClassifier.
group_log_likelihood`: the sum of their log-likelihoods, i.e. the windows taken as independent draws
from the class.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from hcs_gym.checks import NotFittedError

Covariance = Literal["diagonal", "full"]
_LOG_2PI = float(np.log(2.0 * np.pi))


class GaussianBayesClassifier:
    """Equal-prior Bayes classifier with Gaussian class-conditional densities (module docstring).

    Args:
        covariance: ``"diagonal"`` or ``"full"`` (shrunk towards the diagonal).
        shrinkage: weight of the diagonal in the full covariance, in [0, 1].
        variance_floor: floor of every variance, relative to the feature's overall variance.

    Fitted attributes: ``classes_`` (names, in the order first seen), ``means_`` (K, d),
    ``covariances_`` (K, d, d; diagonal matrices for ``"diagonal"``), ``n_samples_`` (K,),
    ``cholesky_`` (each covariance's lower Cholesky factor, as ``scipy.linalg.cho_factor`` returns).
    """

    def __init__(
        self, covariance: Covariance = "diagonal", shrinkage: float = 0.1, variance_floor: float = 1e-6
    ) -> None:
        if covariance not in ("diagonal", "full"):
            raise ValueError(f"covariance must be 'diagonal' or 'full', got {covariance!r}")
        if not 0.0 <= shrinkage <= 1.0:
            raise ValueError(f"shrinkage must be in [0, 1], got {shrinkage}")
        if not variance_floor > 0.0:
            raise ValueError(f"variance_floor must be > 0, got {variance_floor}")
        self.covariance = covariance
        self.shrinkage = shrinkage
        self.variance_floor = variance_floor

    def describe(self) -> str:
        """The covariance model in a few words."""
        if self.covariance == "diagonal":
            return "Gaussian, diagonal covariance"
        return f"Gaussian, full covariance shrunk {self.shrinkage:g} towards its diagonal"

    def fit(self, X: np.ndarray, y: Sequence[str]) -> GaussianBayesClassifier:
        """Fit one Gaussian per class on samples X (n, d) labelled y (n,); every class needs >= 2."""
        X = np.asarray(X, dtype=np.float64)
        labels = np.asarray([str(label) for label in y], dtype=object)
        if X.ndim != 2 or X.shape[0] != labels.shape[0]:
            raise ValueError(
                f"X must be (n, d) with one label per row, got X {X.shape} and {labels.shape[0]} labels"
            )
        if not np.all(np.isfinite(X)):
            raise ValueError("training features hold NaN or inf")
        classes = list(dict.fromkeys(labels.tolist()))
        floor = self.variance_floor * np.maximum(X.var(axis=0), np.finfo(np.float64).tiny)
        means, covariances, counts, factors = [], [], [], []
        for name in classes:
            members = X[labels == name]
            if members.shape[0] < 2:
                raise ValueError(
                    f"class {name!r} has {members.shape[0]} training sample; a Gaussian needs >= 2"
                )
            sample = np.atleast_2d(np.cov(members, rowvar=False))
            variances = np.maximum(np.diag(sample), floor)
            if self.covariance == "diagonal":
                covariance = np.diag(variances)
            else:
                np.fill_diagonal(sample, variances)
                covariance = (1.0 - self.shrinkage) * sample + self.shrinkage * np.diag(variances)
            try:
                factors.append(cho_factor(covariance, lower=True))
            except LinAlgError:
                raise ValueError(
                    f"class {name!r}: the covariance of {members.shape[0]} samples of {X.shape[1]} features "
                    f"is singular; use shrinkage > 0 or covariance='diagonal'"
                ) from None
            means.append(members.mean(axis=0))
            covariances.append(covariance)
            counts.append(members.shape[0])
        self.classes_ = tuple(classes)
        self.means_ = np.array(means)
        self.covariances_ = np.array(covariances)
        self.n_samples_ = np.array(counts)
        self.cholesky_ = factors
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "means_"):
            raise NotFittedError("this GaussianBayesClassifier is not fitted: call fit(X, y) first")

    def log_likelihood(self, X: np.ndarray) -> np.ndarray:
        """(n, K) ``log p(x_i | class k)`` in nats."""
        self._check_fitted()
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.means_.shape[1]:
            raise ValueError(f"X must be (n, {self.means_.shape[1]}), got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("features to classify hold NaN or inf")
        columns = []
        for mean, factor in zip(self.means_, self.cholesky_, strict=True):
            centred = X - mean
            mahalanobis = np.einsum("ij,ji->i", centred, cho_solve(factor, centred.T))
            log_det = 2.0 * np.sum(np.log(np.diag(factor[0])))
            columns.append(-0.5 * (mahalanobis + log_det + X.shape[1] * _LOG_2PI))
        return np.column_stack(columns)

    def group_log_likelihood(self, groups: Sequence[np.ndarray]) -> np.ndarray:
        """(n_groups, K) summed log-likelihood of each group of samples (module docstring)."""
        return np.array([self.log_likelihood(group).sum(axis=0) for group in groups])

    def predict(self, X: np.ndarray) -> list[str]:
        """The class of highest likelihood (equal priors) of every sample."""
        return [self.classes_[k] for k in np.argmax(self.log_likelihood(X), axis=1)]
