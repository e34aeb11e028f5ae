"""Node-decoupled extended Kalman filtering (NDEKF) of cascade networks, the article's eq. (2)-(5).

The weights are split into groups, one per unit whose input-side weights are trained (the
current hidden unit, group 0, and each of the n_o linear output units). Per training pattern k,
with zeta_i the input vector of group i's unit, psi_i the n_o derivatives of the network outputs
with respect to that unit's net input, and xi the n_o output errors (target - output)::

    phi_i = P_i zeta_i                                              (3)
    A     = [ I + sum_i (zeta_i^T phi_i) psi_i psi_i^T ]^-1  (n_o x n_o)  (4)
    w_i  += (psi_i^T A xi) phi_i                                    (2)
    P_i  -= (psi_i^T A psi_i) phi_i phi_i^T ;  P_i += eta I          (5)

(the article prints xi where the unit input zeta is meant in (3)-(5)). The unit
matrix in (4) is the measurement-noise covariance R = I, so the scale of the targets sets the step
size; :class:`agents.cascade.regressor.CascadeRegressor` standardises targets for this reason.

The per-pattern recursion is sequential, so it is compiled with numba. Candidates of one unit are
independent of each other and run in parallel threads (``numba.prange``).

Every epoch the covariances are checked (:func:`check_covariances`); a non-finite, non-symmetric
or non-positive-diagonal P raises :class:`~agents.cascade.errors.KalmanDivergenceError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from agents.cascade.activations import activate, activate_columns
from agents.cascade.errors import KalmanDivergenceError
from agents.cascade.plateau import Plateau

STATUS_OK = 0
STATUS_NOT_POSITIVE = 1  # the n_o x n_o matrix of eq. (4) lost positive definiteness


@numba.njit(cache=True)
def _spd_inverse(matrix: np.ndarray, inverse: np.ndarray, lower: np.ndarray) -> bool:
    """Invert a small symmetric positive-definite matrix by Cholesky; False if it is not SPD."""
    n = matrix.shape[0]
    for a in range(n):
        for b in range(a + 1):
            acc = matrix[a, b]
            for c in range(b):
                acc -= lower[a, c] * lower[b, c]
            if a == b:
                if not acc > 0.0:  # also catches NaN
                    return False
                lower[a, a] = np.sqrt(acc)
            else:
                lower[a, b] = acc / lower[b, b]
    # inverse = L^-T L^-1, column by column: solve L y = e_j, then L^T x = y
    for j in range(n):
        for a in range(n):
            acc = 1.0 if a == j else 0.0
            for c in range(a):
                acc -= lower[a, c] * inverse[c, j]
            inverse[a, j] = acc / lower[a, a]
        for a in range(n - 1, -1, -1):
            acc = inverse[a, j]
            for c in range(a + 1, n):
                acc -= lower[c, a] * inverse[c, j]
            inverse[a, j] = acc / lower[a, a]
    return True


@numba.njit(cache=True)
def ndekf_step(
    weights: np.ndarray,
    covariances: np.ndarray,
    zetas: np.ndarray,
    sizes: np.ndarray,
    psi: np.ndarray,
    xi: np.ndarray,
    eta: float,
    phi: np.ndarray,
    work: np.ndarray,
) -> bool:
    """One NDEKF update, eq. (2)-(5), of ``n_g`` weight groups in place.

    Arrays are padded to the largest group, group i using its first ``sizes[i]`` entries:
    ``weights`` (n_g, m), ``covariances`` (n_g, m, m) symmetric, ``zetas`` (n_g, m) the unit input
    vectors, ``psi`` (n_g, n_o), ``xi`` (n_o,) errors target - output, ``phi`` (n_g, m) and
    ``work`` (4, n_o, n_o) scratch. Returns False (and changes nothing) if the matrix inverted in
    eq. (4) is not positive definite.
    """
    n_groups, n_out = psi.shape
    gram = work[0]
    gain = work[1]  # A of eq. (4)
    for a in range(n_out):
        for b in range(n_out):
            gram[a, b] = 1.0 if a == b else 0.0
    for i in range(n_groups):
        m = sizes[i]
        P = covariances[i]
        z = zetas[i]
        ph = phi[i]
        for a in range(m):
            ph[a] = 0.0
        for b in range(m):  # phi = P z as a sum of rows (P is symmetric): vectorises without reordering
            zb = z[b]
            for a in range(m):
                ph[a] += zb * P[b, a]
        s = 0.0
        for a in range(m):
            s += z[a] * ph[a]
        for a in range(n_out):
            spa = s * psi[i, a]
            for b in range(n_out):
                gram[a, b] += spa * psi[i, b]
    if not _spd_inverse(gram, gain, work[2]):
        return False
    a_xi = work[3, 0]
    for a in range(n_out):
        acc = 0.0
        for b in range(n_out):
            acc += gain[a, b] * xi[b]
        a_xi[a] = acc
    for i in range(n_groups):
        m = sizes[i]
        step = 0.0  # psi_i^T A xi
        shrink = 0.0  # psi_i^T A psi_i
        for a in range(n_out):
            step += psi[i, a] * a_xi[a]
            acc = 0.0
            for b in range(n_out):
                acc += gain[a, b] * psi[i, b]
            shrink += psi[i, a] * acc
        w = weights[i]
        P = covariances[i]
        ph = phi[i]
        for a in range(m):
            w[a] += step * ph[a]
        for a in range(m):
            pa = ph[a]
            for b in range(m):
                P[a, b] -= shrink * (pa * ph[b])  # pa*ph[b] == ph[b]*pa exactly: P stays symmetric
            P[a, a] += eta
    return True


@numba.njit(cache=True)
def _candidate_pass(
    features: np.ndarray,
    targets: np.ndarray,
    order: np.ndarray,
    kind: int,
    frequency: float,
    weights: np.ndarray,
    covariances: np.ndarray,
    eta: float,
) -> int:
    """One epoch of one candidate: group 0 = candidate unit (m0 weights), groups 1..n_o = outputs."""
    m0 = features.shape[1]
    n_out = targets.shape[1]
    n_groups = n_out + 1
    sizes = np.full(n_groups, m0 + 1, dtype=np.int64)
    sizes[0] = m0
    zetas = np.zeros((n_groups, m0 + 1))
    phi = np.zeros((n_groups, m0 + 1))
    psi = np.zeros((n_groups, n_out))
    for j in range(n_out):
        psi[j + 1, j] = 1.0  # linear output unit j: d y_j / d net_j = 1
    xi = np.zeros(n_out)
    work = np.zeros((4, n_out, n_out))
    for k in order:
        row = features[k]
        net = 0.0
        for a in range(m0):
            net += weights[0, a] * row[a]
        value, slope = activate(kind, frequency, net)
        for g in range(n_groups):
            zetas[g, :m0] = row
        for j in range(n_out):
            zetas[j + 1, m0] = value
            out = 0.0
            wj = weights[j + 1]
            for a in range(m0):
                out += wj[a] * row[a]
            out += wj[m0] * value
            xi[j] = targets[k, j] - out
            psi[0, j] = wj[m0] * slope
        if not ndekf_step(weights, covariances, zetas, sizes, psi, xi, eta, phi, work):
            return STATUS_NOT_POSITIVE
    return STATUS_OK


@numba.njit(cache=True, parallel=True)
def ndekf_candidate_epoch(
    features: np.ndarray,
    targets: np.ndarray,
    order: np.ndarray,
    kinds: np.ndarray,
    frequencies: np.ndarray,
    weights: np.ndarray,
    covariances: np.ndarray,
    eta: float,
) -> np.ndarray:
    """One epoch over ``order`` for every candidate at once (threads over candidates).

    ``features`` (N, m0): bias, inputs and installed hidden units, the candidate's input vector;
    ``targets`` (N, n_o); ``weights`` (n_c, 1 + n_o, m0 + 1): row 0 the candidate's input weights
    (first m0 entries), rows 1..n_o the output units' weights (features, then the candidate);
    ``covariances`` (n_c, 1 + n_o, m0 + 1, m0 + 1). Returns a status per candidate.
    """
    n_candidates = weights.shape[0]
    status = np.zeros(n_candidates, dtype=np.int64)
    for c in numba.prange(n_candidates):
        status[c] = _candidate_pass(
            features, targets, order, kinds[c], frequencies[c], weights[c], covariances[c], eta
        )
    return status


@numba.njit(cache=True)
def ndekf_output_epoch(
    features: np.ndarray,
    targets: np.ndarray,
    order: np.ndarray,
    weights: np.ndarray,
    covariances: np.ndarray,
    eta: float,
) -> int:
    """One epoch training only the linear output units (n_o groups, psi_j = e_j).

    ``weights`` (n_o, m), ``covariances`` (n_o, m, m) with m = features.shape[1].
    """
    m = features.shape[1]
    n_out = targets.shape[1]
    sizes = np.full(n_out, m, dtype=np.int64)
    zetas = np.zeros((n_out, m))
    phi = np.zeros((n_out, m))
    psi = np.eye(n_out)
    xi = np.zeros(n_out)
    work = np.zeros((4, n_out, n_out))
    for k in order:
        row = features[k]
        for j in range(n_out):
            zetas[j] = row
            out = 0.0
            for a in range(m):
                out += weights[j, a] * row[a]
            xi[j] = targets[k, j] - out
        if not ndekf_step(weights, covariances, zetas, sizes, psi, xi, eta, phi, work):
            return STATUS_NOT_POSITIVE
    return STATUS_OK


def check_covariances(covariances: np.ndarray, where: str) -> None:
    """Raise KalmanDivergenceError unless every P (last two axes) is finite, symmetric, diag > 0."""
    remedy = (
        "; the Kalman recursion diverged - check for extreme or duplicated inputs, or lower "
        "initial_covariance"
    )
    if not np.all(np.isfinite(covariances)):
        raise KalmanDivergenceError(f"NDEKF covariance P became non-finite in {where}{remedy}")
    asymmetry = np.abs(covariances - np.swapaxes(covariances, -1, -2)).max(initial=0.0)
    scale = np.abs(covariances).max(initial=0.0)
    if asymmetry > 1e-9 * max(scale, 1.0):
        raise KalmanDivergenceError(
            f"NDEKF covariance P became non-symmetric in {where} (max |P - P^T| = {asymmetry:.3g}){remedy}"
        )
    diagonals = np.diagonal(covariances, axis1=-2, axis2=-1)
    if not np.all(diagonals > 0.0):
        raise KalmanDivergenceError(
            f"NDEKF covariance P lost positive definiteness in {where} "
            f"(min diagonal {diagonals.min():.3g}){remedy}"
        )


def _raise_on_status(status: np.ndarray, where: str) -> None:
    if np.any(status != STATUS_OK):
        raise KalmanDivergenceError(
            f"NDEKF: the matrix inverted in eq. (4) is not positive definite in {where}; the Kalman "
            "recursion diverged - check for extreme inputs, or lower initial_covariance"
        )


def candidate_outputs(
    features: np.ndarray, kinds: np.ndarray, frequencies: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Network outputs (n_c, N, n_o) of every candidate in the candidate layout of the kernel."""
    m0 = features.shape[1]
    values, _ = activate_columns(features @ weights[:, 0, :m0].T, kinds, frequencies)
    outputs = np.einsum("nm,cjm->cnj", features, weights[:, 1:, :m0])
    return outputs + values.T[:, :, None] * weights[:, None, 1:, m0]


@dataclass
class CandidateResult:
    """The winning candidate of one unit's candidate phase."""

    index: int  # slot in the pool
    input_weights: np.ndarray  # (m0,)
    output_weights: np.ndarray | None  # (n_o, m0 + 1) trained jointly (NDEKF), or None
    initial_output_weights: np.ndarray  # (n_o,) for the new unit's column, if output_weights is None
    epochs: int
    scores: np.ndarray  # per-candidate ranking score (lower is better)


@dataclass
class NDEKFTrainer:
    """Cascade training by NDEKF: candidate phases train each candidate's input weights together
    with its own copy of the output weights (groups: candidate + each output unit); the candidate
    with the lowest training mean squared error is installed with its output weights. Output
    phases (the initial linear network, and the retraining after each installation) run the same
    recursion on the output groups only.

    Every phase restarts P_i = p0 I (``initial_covariance_hidden`` for the candidate unit,
    ``initial_covariance_output`` for output units), shuffles the patterns every epoch (one order
    shared by all candidates), keeps the weights of its best epoch (lowest training error), and
    ends after ``patience`` epochs without a relative improvement of ``min_relative_change`` of
    the mean squared error, or at ``candidate_epochs`` / ``output_epochs``. Candidate input weights
    start uniform in [-``weight_range``, ``weight_range``], the candidate's output weights at 0 and
    the other output weights at the current network's.

    Step size. R = I in eq. (4) makes the error scale part of the step size: the outputs'
    contribution to A is scale-free (psi_j = e_j), but the candidate's psi_0 = w_out g'(net) grows
    with the residual it is fitting, so with fixed p0 a unit fitting a 1e-3 residual would learn
    1e6 times more slowly than one fitting a residual of 1. With ``normalise_residual`` (default)
    each candidate phase divides the targets and output weights by the current RMS residual eps
    (in standardised units) and multiplies them back afterwards: exactly R = eps^2 I in the
    original scale, i.e. "measurement noise = what the network cannot explain yet", so
    ``initial_covariance_hidden`` means the same for the first unit and the tenth. Output-only
    phases are unchanged by such a scaling (their recursion is equivariant), so they use the
    standardised targets as they are.

    Defaults (tuned on f1-f3 with seeds other than the benchmark's, then checked at driving size):
    p0 = 1 (hidden) and 10 (outputs), patience 2 epochs at 1 %, at most 30 candidate and 10
    output epochs per phase.
    """

    eta: float = 1e-4
    initial_covariance_hidden: float = 1.0
    initial_covariance_output: float = 10.0
    weight_range: float = 1.0
    candidate_epochs: int = 30
    output_epochs: int = 10
    patience: int = 2
    min_relative_change: float = 0.01
    normalise_residual: bool = True

    def initial_output_weights(self, n_outputs: int, n_features: int, rng: np.random.Generator) -> np.ndarray:
        """The linear network starts at zero (the Kalman filter needs no symmetry breaking)."""
        del rng
        return np.zeros((n_outputs, n_features))

    def train_outputs(
        self,
        features: np.ndarray,
        targets: np.ndarray,
        weights: np.ndarray,
        rng: np.random.Generator,
        where: str,
    ) -> tuple[np.ndarray, int]:
        """Train the output weights (n_o, m) alone; return the best weights and epochs used."""
        n_out, m = weights.shape
        weights = weights.copy()
        covariances = np.broadcast_to(np.eye(m) * self.initial_covariance_output, (n_out, m, m)).copy()
        plateau = Plateau(self.patience, self.min_relative_change, self.output_epochs)
        best = weights.copy()
        plateau.start_from(_mse(features @ weights.T, targets))
        while not plateau.done:
            order = rng.permutation(features.shape[0])
            status = ndekf_output_epoch(features, targets, order, weights, covariances, self.eta)
            epoch_where = f"{where}, output epoch {plateau.epochs + 1}"
            _raise_on_status(np.array([status]), epoch_where)
            check_covariances(covariances, epoch_where)
            if plateau.update(_mse(features @ weights.T, targets)):
                best = weights.copy()
        return best, plateau.epochs

    def train_candidates(
        self,
        features: np.ndarray,
        targets: np.ndarray,
        output_weights: np.ndarray,
        kinds: np.ndarray,
        frequencies: np.ndarray,
        rng: np.random.Generator,
        where: str,
    ) -> CandidateResult:
        """Train the candidate pool jointly with output weights; return the lowest-error candidate."""
        n_cand = kinds.shape[0]
        n_out, m0 = output_weights.shape
        residual_scale = 1.0
        if self.normalise_residual:
            residual_scale = max(np.sqrt(_mse(features @ output_weights.T, targets)), 1e-12)
        targets = targets / residual_scale
        weights = np.zeros((n_cand, 1 + n_out, m0 + 1))
        weights[:, 0, :m0] = rng.uniform(-self.weight_range, self.weight_range, size=(n_cand, m0))
        weights[:, 1:, :m0] = output_weights / residual_scale
        eye = np.eye(m0 + 1)
        covariances = np.empty((n_cand, 1 + n_out, m0 + 1, m0 + 1))
        covariances[:, 0] = eye * self.initial_covariance_hidden
        covariances[:, 1:] = eye * self.initial_covariance_output
        plateau = Plateau(self.patience, self.min_relative_change, self.candidate_epochs)
        best_scores = np.full(n_cand, np.inf)
        best_weights = weights.copy()
        threads = _threads_for(features.shape[0] * n_cand * (1 + n_out) * (m0 + 1) ** 2)
        while not plateau.done:
            order = rng.permutation(features.shape[0])
            status = _run_with_threads(
                threads,
                ndekf_candidate_epoch,
                features,
                targets,
                order,
                kinds,
                frequencies,
                weights,
                covariances,
                self.eta,
            )
            epoch_where = f"{where}, candidate epoch {plateau.epochs + 1}"
            _raise_on_status(status, epoch_where)
            check_covariances(covariances, epoch_where)
            outputs = candidate_outputs(features, kinds, frequencies, weights)
            scores = np.mean((outputs - targets[None]) ** 2, axis=(1, 2))
            improved = scores < best_scores
            best_scores[improved] = scores[improved]
            best_weights[improved] = weights[improved]
            plateau.update(float(best_scores.min()))
        winner = int(np.argmin(best_scores))
        return CandidateResult(
            index=winner,
            input_weights=best_weights[winner, 0, :m0].copy(),
            output_weights=best_weights[winner, 1:, :] * residual_scale,
            initial_output_weights=best_weights[winner, 1:, m0] * residual_scale,
            epochs=plateau.epochs,
            scores=best_scores * residual_scale**2,
        )


#: Below this many multiply-adds per candidate epoch the candidates run in one thread: a parallel
#: region of a few milliseconds gains little and, on a busy machine, waits for a descheduled
#: thread at its barrier (measured: 2 ms alone, up to 25 ms with another process on the cores).
PARALLEL_WORK_THRESHOLD = 5.0e7


def _threads_for(work: float) -> int:
    """Threads for a candidate epoch of ``work`` multiply-adds, within numba's current limit."""
    return numba.get_num_threads() if work >= PARALLEL_WORK_THRESHOLD else 1


def _run_with_threads(threads: int, kernel: Any, *args: Any) -> Any:
    previous = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return kernel(*args)
    finally:
        numba.set_num_threads(previous)


def _mse(outputs: np.ndarray, targets: np.ndarray) -> float:
    return float(np.mean((outputs - targets) ** 2))
