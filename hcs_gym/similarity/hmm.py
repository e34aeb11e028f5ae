"""Discrete hidden Markov models: scaled forward–backward, Baum–Welch, log P(O | lambda) (Rabiner 1989).

A model ``lambda = {A, B, pi}`` (article, before eq. 12) holds ``transmat`` A (n x n),
``emissionprob`` B and ``startprob`` pi. B is stored here as (n_states, n_symbols), one row per state,
as hmmlearn does (the article writes it L x n).

Implementation: numba-compiled scaled forward–backward and M-step (own code, chosen over hmmlearn's
``CategoricalHMM`` by ``benchmarks/similarity_speed.py``: see the README for the numbers). The scaled
recursion normalises the forward variable at every step and sums ``log c_t``, so sequences of any
length (10^5 symbols and more) give finite log-likelihoods without underflow. Logarithms are natural;
eq. (13)'s base-10 form gives the same ``P_ij``.

Fitting rule (:func:`fit_hmm`): each of ``n_restarts`` seeded random starts (pi uniform, rows of A and B
uniform random numbers normalised — hmmlearn's default for B) runs Baum–Welch until the per-symbol
log-likelihood gains less than ``tol`` nats in one iteration, or ``max_iter`` iterations; the restart
with the highest log-likelihood is kept. Several sequences (``lengths``) are fitted jointly, each with
its own start; no transition is counted across their borders.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from hcs_gym.checks import check_positive_int, check_seed, is_integer

DEFAULT_TOL = 1e-4
DEFAULT_MAX_ITER = 200
DEFAULT_RESTARTS = 3
MAX_STATES = 1000
"""Bound of the hidden states n: lambda's A matrix is n x n (8 MB of float64 at n = 1000, eq. 13's
forward pass costs n^2 per symbol); the article uses n = 8."""


# ---------------------------------------------------------------------------------------------------
# compiled kernels (emission matrix passed transposed, (n_symbols, n_states), for contiguous rows)


# fast-math without the no-NaN/no-inf assumptions: -inf marks an impossible sequence
_FASTMATH = {"reassoc", "contract", "arcp", "nsz"}


@nb.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _forward(startprob, transmat, emission_t, symbols, first, stop, alpha, scale):  # pragma: no cover
    """Scaled forward pass over symbols[first:stop]: fills alpha (normalised) and the scales c_t.

    Returns False if the sequence is impossible under the model (some c_t = 0).
    """
    n = startprob.shape[0]
    row = emission_t[symbols[first]]
    c = 0.0
    for i in range(n):
        alpha[first, i] = startprob[i] * row[i]
        c += alpha[first, i]
    if c <= 0.0:
        return False
    scale[first] = c
    for i in range(n):
        alpha[first, i] /= c
    for t in range(first + 1, stop):
        row = emission_t[symbols[t]]
        for j in range(n):
            alpha[t, j] = 0.0
        for i in range(n):
            a = alpha[t - 1, i]
            for j in range(n):
                alpha[t, j] += a * transmat[i, j]
        c = 0.0
        for j in range(n):
            alpha[t, j] *= row[j]
            c += alpha[t, j]
        if c <= 0.0:
            return False
        scale[t] = c
        for j in range(n):
            alpha[t, j] /= c
    return True


@nb.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _forward_log_likelihood(startprob, transmat, emission_t, symbols, starts, stops):  # pragma: no cover
    """Sum over sequences of log P(O | lambda) = sum_t log c_t of the scaled forward recursion."""
    alpha = np.empty((symbols.shape[0], startprob.shape[0]))
    scale = np.empty(symbols.shape[0])
    for s in range(starts.shape[0]):
        if not _forward(startprob, transmat, emission_t, symbols, starts[s], stops[s], alpha, scale):
            return -np.inf
    return np.sum(np.log(scale))


@nb.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _window_log_likelihoods(startprob, transmat, emission_t, symbols, window):  # pragma: no cover
    """log P(symbols[t:t+window] | lambda) for every window start t, each from ``startprob``."""
    n_windows = symbols.shape[0] - window + 1
    out = np.empty(n_windows)
    alpha = np.empty((symbols.shape[0], startprob.shape[0]))
    scale = np.empty(symbols.shape[0])
    for t in range(n_windows):
        if _forward(startprob, transmat, emission_t, symbols, t, t + window, alpha, scale):
            out[t] = np.sum(np.log(scale[t : t + window]))
        else:
            out[t] = -np.inf
    return out


@nb.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _expectation(
    startprob, transmat, emission_t, symbols, starts, stops, pi_acc, a_acc, b_acc
):  # pragma: no cover
    """One E-step: add expected counts (gamma_0, sum xi_t, sum gamma_t per symbol) to the accumulators.

    Returns the total log-likelihood of the current parameters. The transition counts are
    accumulated as sum_t alpha_t(i) w_t+1(j) and multiplied by A_ij once at the end.
    """
    n = startprob.shape[0]
    alpha = np.empty((symbols.shape[0], n))
    scale = np.empty(symbols.shape[0])
    beta = np.empty(n)
    beta_prev = np.empty(n)
    weighted = np.empty(n)
    outer = np.zeros((n, n))
    for s in range(starts.shape[0]):
        first, last = starts[s], stops[s] - 1
        if not _forward(startprob, transmat, emission_t, symbols, first, last + 1, alpha, scale):
            return -np.inf
        o = symbols[last]
        for i in range(n):
            beta[i] = 1.0
            b_acc[o, i] += alpha[last, i]
        for t in range(last - 1, first - 1, -1):
            row = emission_t[symbols[t + 1]]
            for j in range(n):
                weighted[j] = row[j] * beta[j] / scale[t + 1]
            o = symbols[t]
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += transmat[i, j] * weighted[j]
                beta_prev[i] = acc
            for i in range(n):
                a = alpha[t, i]
                for j in range(n):
                    outer[i, j] += a * weighted[j]
                b_acc[o, i] += a * beta_prev[i]
                beta[i] = beta_prev[i]
        for i in range(n):
            pi_acc[i] += alpha[first, i] * beta[i]
    for i in range(n):
        for j in range(n):
            a_acc[i, j] += transmat[i, j] * outer[i, j]
    return np.sum(np.log(scale))


@nb.njit(cache=True, nogil=True)
def _normalise_columns_into(counts, out):  # pragma: no cover
    """out[:, j] = counts[:, j] / sum(counts[:, j]); columns with no counts keep their previous value.

    Applied to transposed matrices (one column per state), a state that is never visited keeps its row.
    """
    for j in range(counts.shape[1]):
        total = 0.0
        for i in range(counts.shape[0]):
            total += counts[i, j]
        if total > 0.0:
            for i in range(counts.shape[0]):
                out[i, j] = counts[i, j] / total


@nb.njit(cache=True, nogil=True)
def _baum_welch(
    startprob, transmat, emission_t, symbols, starts, stops, tol_total, max_iter
):  # pragma: no cover
    """Baum–Welch in place on (startprob, transmat, emission_t).

    Returns (log-likelihood of the returned parameters, EM iterations done, converged flag). Stops
    when an iteration gains less than ``tol_total`` nats, or after ``max_iter`` iterations.
    """
    n = startprob.shape[0]
    n_symbols = emission_t.shape[0]
    pi_acc = np.empty(n)
    a_acc = np.empty((n, n))
    b_acc = np.empty((n_symbols, n))
    previous = -np.inf
    it = 0
    while True:
        pi_acc[:] = 0.0
        a_acc[:] = 0.0
        b_acc[:] = 0.0
        current = _expectation(startprob, transmat, emission_t, symbols, starts, stops, pi_acc, a_acc, b_acc)
        if current == -np.inf:  # the starting model cannot produce the symbols
            return current, it, False
        if it > 0 and current - previous < tol_total:
            return current, it, True
        if it == max_iter:
            return current, it, False
        previous = current
        total = 0.0
        for i in range(n):
            total += pi_acc[i]
        for i in range(n):
            startprob[i] = pi_acc[i] / total
        _normalise_columns_into(a_acc.T, transmat.T)
        _normalise_columns_into(b_acc, emission_t)
        it += 1


@nb.njit(cache=True, nogil=True)
def _sample(startprob, transmat, emission, state_draws, symbol_draws):  # pragma: no cover
    """Sample a symbol sequence by inverse-CDF from pre-drawn uniforms (one pair per step)."""
    n_steps = state_draws.shape[0]
    symbols = np.empty(n_steps, dtype=np.int64)
    state_cdf = np.cumsum(startprob)
    transition_cdf = np.empty_like(transmat)
    for i in range(transmat.shape[0]):
        transition_cdf[i] = np.cumsum(transmat[i])
    emission_cdf = np.empty_like(emission)
    for i in range(emission.shape[0]):
        emission_cdf[i] = np.cumsum(emission[i])
    state = min(np.searchsorted(state_cdf, state_draws[0], side="right"), startprob.shape[0] - 1)
    for t in range(n_steps):
        if t > 0:
            state = min(
                np.searchsorted(transition_cdf[state], state_draws[t], side="right"), transmat.shape[0] - 1
            )
        symbols[t] = min(
            np.searchsorted(emission_cdf[state], symbol_draws[t], side="right"), emission.shape[1] - 1
        )
    return symbols


# ---------------------------------------------------------------------------------------------------
# validation helpers


def check_symbols(symbols: np.ndarray, n_symbols: int, name: str = "symbols") -> np.ndarray:
    """Validate a 1-D sequence of integer symbols in [0, n_symbols); return it as contiguous int64."""
    array = np.asarray(symbols)
    if array.ndim != 1 or array.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got shape {array.shape}")
    integral = array.dtype.kind in "iu" or (
        array.dtype.kind == "f" and np.all(np.isfinite(array)) and np.all(array == np.round(array))
    )
    if not integral:
        raise ValueError(f"{name} must be integer symbols, got dtype {array.dtype} with non-integer values")
    low, high = array.min(), array.max()
    if low < 0 or high >= n_symbols:
        raise ValueError(
            f"{name} must lie in [0, {n_symbols}) (the alphabet), found values in [{low}, {high}]"
        )
    return np.ascontiguousarray(array, dtype=np.int64)


def sequence_bounds(n_total: int, lengths: np.ndarray | list[int] | None) -> tuple[np.ndarray, np.ndarray]:
    """(starts, stops) of the sequences concatenated in a symbol array of ``n_total`` symbols."""
    if lengths is None:
        return np.array([0], dtype=np.int64), np.array([n_total], dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.int64)
    if lengths.ndim != 1 or lengths.size == 0 or np.any(lengths < 1) or lengths.sum() != n_total:
        raise ValueError(
            f"lengths must be positive and sum to the {n_total} symbols given, got {lengths.tolist()}"
        )
    stops = np.cumsum(lengths)
    return stops - lengths, stops


def _check_stochastic(array: np.ndarray, name: str, shape: tuple[int, ...]) -> np.ndarray:
    array = np.ascontiguousarray(array, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array < 0.0):
        raise ValueError(f"{name} must hold finite non-negative probabilities")
    if not np.allclose(array.sum(axis=-1), 1.0, atol=1e-8):
        raise ValueError(f"the rows of {name} must sum to 1")
    return array


# ---------------------------------------------------------------------------------------------------
# public API


@dataclass(frozen=True)
class DiscreteHMM:
    """A discrete-output HMM ``lambda = {A, B, pi}``.

    Attributes:
        startprob: (n_states,) initial state distribution pi.
        transmat: (n_states, n_states) transition matrix A, rows sum to 1.
        emissionprob: (n_states, n_symbols) output distribution B, one row per state.
    """

    startprob: np.ndarray
    transmat: np.ndarray
    emissionprob: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.startprob)[0] if np.ndim(self.startprob) == 1 else -1
        if n < 1:
            raise ValueError(f"startprob must be a non-empty vector, got shape {np.shape(self.startprob)}")
        object.__setattr__(self, "startprob", _check_stochastic(self.startprob, "startprob", (n,)))
        object.__setattr__(self, "transmat", _check_stochastic(self.transmat, "transmat", (n, n)))
        n_symbols = np.shape(self.emissionprob)[-1] if np.ndim(self.emissionprob) == 2 else 0
        emission = _check_stochastic(self.emissionprob, "emissionprob", (n, max(n_symbols, 1)))
        object.__setattr__(self, "emissionprob", emission)

    @property
    def n_states(self) -> int:
        """Number of hidden states n."""
        return int(self.startprob.shape[0])

    @property
    def n_symbols(self) -> int:
        """Size L of the output alphabet."""
        return int(self.emissionprob.shape[1])

    def smoothed(self, eps: float = 1e-4) -> DiscreteHMM:
        """lambda-hat: entries of A, B and pi floored at ``eps``, rows renormalised (text after eq. 14)."""
        if not 0.0 <= eps < 1.0:
            raise ValueError(f"smoothing eps must be in [0, 1), got {eps}")

        def floor(p: np.ndarray) -> np.ndarray:
            q = np.maximum(p, eps)
            return q / q.sum(axis=-1, keepdims=True)

        return DiscreteHMM(floor(self.startprob), floor(self.transmat), floor(self.emissionprob))

    def log_likelihood(self, symbols: np.ndarray, lengths: np.ndarray | list[int] | None = None) -> float:
        """Natural log P(O | lambda), summed over the sequences in ``lengths`` (-inf if impossible)."""
        symbols = check_symbols(symbols, self.n_symbols)
        starts, stops = sequence_bounds(symbols.shape[0], lengths)
        emission_t = np.ascontiguousarray(self.emissionprob.T)
        return float(
            _forward_log_likelihood(self.startprob, self.transmat, emission_t, symbols, starts, stops)
        )

    def stationary_distribution(self) -> np.ndarray:
        """The stationary state distribution of A (left eigenvector for eigenvalue 1), normalised.

        Unique when A is irreducible, as every smoothed model's A is (all entries >= eps).
        """
        values, vectors = np.linalg.eig(self.transmat.T)
        vector = np.abs(np.real(vectors[:, np.argmin(np.abs(values - 1.0))]))
        return vector / vector.sum()

    def window_log_likelihoods(
        self, symbols: np.ndarray, window: int, startprob: np.ndarray | None = None
    ) -> np.ndarray:
        """log P(O[t : t + window] | lambda) for every start t = 0 .. T - window (natural log).

        Each window starts from ``startprob`` (default: the model's own pi).
        """
        symbols = check_symbols(symbols, self.n_symbols)
        if int(window) != window or not 1 <= window <= symbols.shape[0]:
            raise ValueError(f"window must be an integer in [1, {symbols.shape[0]}], got {window!r}")
        start = (
            self.startprob
            if startprob is None
            else _check_stochastic(startprob, "startprob", (self.n_states,))
        )
        emission_t = np.ascontiguousarray(self.emissionprob.T)
        return _window_log_likelihoods(start, self.transmat, emission_t, symbols, int(window))

    def sample(self, n_steps: int, random_state: int | np.random.Generator | None = None) -> np.ndarray:
        """Draw a symbol sequence of ``n_steps`` symbols (int64) from the model."""
        if n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        rng = np.random.default_rng(random_state)
        draws = rng.random((2, n_steps))
        return _sample(self.startprob, self.transmat, self.emissionprob, draws[0], draws[1])


@dataclass(frozen=True)
class HMMFit:
    """Result of :func:`fit_hmm`: the best model and how its Baum–Welch run ended.

    Attributes:
        model: the fitted (unsmoothed) lambda.
        log_likelihood: natural log P(O | model) on the training symbols.
        n_iter: EM iterations of the kept restart.
        converged: whether it stopped on the tolerance (False: hit ``max_iter``).
        restart: index of the kept restart.
    """

    model: DiscreteHMM
    log_likelihood: float
    n_iter: int
    converged: bool
    restart: int


def random_start(n_states: int, n_symbols: int, rng: np.random.Generator) -> DiscreteHMM:
    """A random starting model: pi uniform, rows of A and B uniform random numbers, normalised."""
    transmat = rng.random((n_states, n_states))
    emission = rng.random((n_states, n_symbols))
    return DiscreteHMM(
        np.full(n_states, 1.0 / n_states),
        transmat / transmat.sum(axis=1, keepdims=True),
        emission / emission.sum(axis=1, keepdims=True),
    )


def baum_welch(
    start: DiscreteHMM,
    symbols: np.ndarray,
    lengths: np.ndarray | list[int] | None = None,
    *,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
) -> tuple[DiscreteHMM, float, int, bool]:
    """Baum–Welch from one starting model: (model, log-likelihood, iterations, converged).

    Stops when an iteration improves the log-likelihood by less than ``tol`` nats per symbol, or after
    ``max_iter`` iterations (``tol = -inf`` runs exactly ``max_iter``).
    """
    symbols = check_symbols(symbols, start.n_symbols)
    starts, stops = sequence_bounds(symbols.shape[0], lengths)
    if max_iter < 0:
        raise ValueError(f"max_iter must be >= 0, got {max_iter}")
    startprob = start.startprob.copy()
    transmat = start.transmat.copy()
    emission_t = np.ascontiguousarray(start.emissionprob.T)
    log_likelihood, n_iter, converged = _baum_welch(
        startprob, transmat, emission_t, symbols, starts, stops, tol * symbols.shape[0], max_iter
    )
    model = DiscreteHMM(startprob, transmat, np.ascontiguousarray(emission_t.T))
    return model, float(log_likelihood), int(n_iter), bool(converged)


def check_hmm_counts(n_states: Any, max_iter: Any, n_restarts: Any) -> tuple[int, int]:
    """(n_states, n_restarts) as ints once ``n_states`` is in [1, :data:`MAX_STATES`] and
    ``max_iter`` and ``n_restarts`` are integers >= 1, else ValueError naming the argument."""
    n_states = check_positive_int(n_states, "n_states")
    if n_states > MAX_STATES:
        raise ValueError(
            f"n_states must be at most {MAX_STATES} (the HMM's transition matrix is n_states^2), "
            f"got {n_states}"
        )
    check_positive_int(max_iter, "max_iter")
    return n_states, check_positive_int(n_restarts, "n_restarts")


def fit_hmm(
    symbols: np.ndarray,
    n_states: int = 8,
    n_symbols: int | None = None,
    *,
    lengths: np.ndarray | list[int] | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    n_restarts: int = DEFAULT_RESTARTS,
    random_state: int | np.random.Generator | None = None,
    n_jobs: int = 1,
) -> HMMFit:
    """Fit a discrete HMM to symbol sequence(s) by Baum–Welch with seeded restarts, keeping the best.

    Args:
        symbols: 1-D integer symbols; several sequences concatenated, with ``lengths``.
        n_states: number of hidden states n.
        n_symbols: alphabet size L (default: largest symbol + 1); symbols outside [0, L) raise.
        tol: stop when an iteration gains less than this many nats per symbol.
        max_iter: EM iteration cap per restart.
        n_restarts: random starts; the one with the highest log-likelihood is kept.
        random_state: seed or Generator for the starts (all drawn before any restart runs, so the
            result does not depend on ``n_jobs``).
        n_jobs: threads running restarts at once (the compiled kernels release the GIL).
    """
    n_states, n_restarts = check_hmm_counts(n_states, max_iter, n_restarts)
    symbols = np.asarray(symbols)
    if n_symbols is None:
        n_symbols = int(check_symbols(symbols, np.iinfo(np.int64).max).max()) + 1
    if n_jobs < 1:
        raise ValueError(f"n_jobs must be >= 1, got {n_jobs}")
    rng = np.random.default_rng(
        check_seed(random_state, "random_state") if is_integer(random_state) else random_state
    )
    starts = [random_start(int(n_states), int(n_symbols), rng) for _ in range(n_restarts)]

    def run(start: DiscreteHMM) -> tuple[DiscreteHMM, float, int, bool]:
        return baum_welch(start, symbols, lengths, tol=tol, max_iter=max_iter)

    if n_jobs == 1 or n_restarts == 1:
        results = [run(start) for start in starts]
    else:
        with ThreadPoolExecutor(max_workers=min(n_jobs, n_restarts)) as pool:
            results = list(pool.map(run, starts))
    best = max(range(n_restarts), key=lambda r: (results[r][1], -r))  # first of equal log-likelihoods
    return HMMFit(*results[best], restart=best)
