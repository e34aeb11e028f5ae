"""LBG vector quantiser (Linde, Buzo & Gray 1980; the article's ref. [51]): codebooks of 2^m codewords.

Starting from the centroid of all training vectors, every level splits each codeword ``c`` into
``c + d`` and ``c - d`` and then runs Lloyd iterations (nearest-codeword assignment, centroid update)
until the mean squared distortion falls by less than ``tol`` (relative) or ``max_lloyd_iter`` passes.
``size`` chooses the level to stop at (any power of two).

Choices (also in the README):

* The split is taken in the limit of a small offset ``d``: every vector goes to the child on its side
  of the hyperplane through ``c`` normal to ``d = s_c * z``, with ``s_c`` the per-coordinate standard
  deviation of the cell and ``z ~ N(0, I)`` from ``random_state`` (the only random choice); the
  following centroid update places both children. This refines the old partition, so together with
  Lloyd's own monotonicity the recorded distortion never increases from one iteration or level to
  the next.
* After each level's Lloyd iterations, ELBG codeword migration (Patanè & Russo 2001) moves codewords
  of low-distortion cells into the worst cells while that strictly lowers the distortion, then Lloyd
  runs again; this makes the codebooks as good as or better than k-means++ (``kmeans2``) ones.
* An empty cell is moved onto the training vector farthest from its codeword (largest squared error),
  which can only lower the distortion.
* Codewords are distinct. Asking for at least as many codewords as there are distinct training vectors
  gives those vectors as the codebook (zero distortion), with a RuntimeWarning when they are fewer
  than asked for; splitting also stops early once the distortion is exactly zero, and a codeword
  equal to an earlier one (which could never be chosen) is dropped.
* The matrix products run with BLAS limited to one thread (:mod:`hcs_gym.similarity.threads`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numba as nb
import numpy as np

from hcs_gym.similarity.threads import single_blas_thread


def _check_vectors(vectors: np.ndarray, name: str) -> np.ndarray:
    vectors = np.asarray(vectors, dtype=np.float64)
    if vectors.ndim != 2 or vectors.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty (n, D) array, got shape {vectors.shape}")
    if not np.all(np.isfinite(vectors)):
        raise ValueError(f"{name} holds NaN/inf values")
    return vectors


@nb.njit(cache=True, nogil=True)
def _assign(vectors, codewords, cross):  # pragma: no cover
    """Nearest codeword from ``cross = vectors @ codewords.T`` (ranking ``||c||^2 - 2 x.c``), and the
    exact squared distance ``||x - c||^2`` to it."""
    n, n_codewords = cross.shape
    norms = np.empty(n_codewords)
    for k in range(n_codewords):
        norms[k] = np.sum(codewords[k] ** 2)
    labels = np.empty(n, dtype=np.int64)
    squared = np.empty(n)
    for i in range(n):
        best, arg = np.inf, 0
        for k in range(n_codewords):
            rank = norms[k] - 2.0 * cross[i, k]
            if rank < best:
                best, arg = rank, k
        labels[i] = arg
        total = 0.0
        for d in range(vectors.shape[1]):
            diff = vectors[i, d] - codewords[arg, d]
            total += diff * diff
        squared[i] = total
    return labels, squared


@nb.njit(cache=True, nogil=True)
def _cell_sums(vectors, labels, n_codewords):  # pragma: no cover
    """Sum of the vectors and number of vectors in every cell."""
    sums = np.zeros((n_codewords, vectors.shape[1]))
    counts = np.zeros(n_codewords, dtype=np.int64)
    for i in range(vectors.shape[0]):
        sums[labels[i]] += vectors[i]
        counts[labels[i]] += 1
    return sums, counts


def nearest_codeword(vectors: np.ndarray, codewords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest codeword (squared Euclidean) of each vector, and that squared distance.

    The search ranks ``||c||^2 - 2 x.c`` (one BLAS matrix product); ties go to the lower index. The
    returned distance is computed directly as ``||x - c||^2``, free of the expansion's cancellation.
    """
    codewords = np.ascontiguousarray(codewords, dtype=np.float64)
    return _assign(vectors, codewords, vectors @ codewords.T)


def _centroids(vectors: np.ndarray, labels: np.ndarray, n_codewords: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean vector and member count of every cell (empty cells get a zero vector)."""
    sums, counts = _cell_sums(vectors, labels, n_codewords)
    return sums / np.maximum(counts, 1)[:, None], counts


def _lloyd_update(vectors: np.ndarray, labels: np.ndarray, n_codewords: int) -> np.ndarray:
    """Centroid step; empty cells move onto the worst-represented vectors (farthest from their centroid)."""
    codewords, counts = _centroids(vectors, labels, n_codewords)
    empty = np.flatnonzero(counts == 0)
    if empty.size:
        squared = np.sum((vectors - codewords[labels]) ** 2, axis=1)
        worst = np.argsort(squared)[::-1][: empty.size]
        codewords[empty[: worst.size]] = vectors[worst]
    return codewords


def _split(
    vectors: np.ndarray, labels: np.ndarray, codewords: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """LBG split of every cell: labels after ``c -> (c + d, c - d)`` in the limit of a small offset d.

    The nearer child is decided by the side of the hyperplane through ``c`` normal to ``d``; ``d`` is
    the cell's per-coordinate standard deviation times a standard normal vector. Child ``i`` keeps
    index ``i``, child ``i + K`` is new; the following centroid update places both.
    """
    n_codewords = codewords.shape[0]
    means, _ = _centroids(vectors, labels, n_codewords)
    second, _ = _centroids(vectors**2, labels, n_codewords)
    direction = np.sqrt(np.maximum(second - means**2, 0.0)) * rng.standard_normal(codewords.shape)
    towards_minus = np.sum((vectors - codewords[labels]) * direction[labels], axis=1) <= 0.0
    return labels + n_codewords * towards_minus


def _two_means(members: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Split a cell's vectors by the hyperplane through their mean normal to the principal axis.

    The axis comes from 8 power iterations on the scatter matrix, started at the farthest vector.

    Returns both halves' centroids and the summed squared distance of each vector to the nearer one.
    """
    centred = members - members.mean(axis=0)
    scatter = centred.T @ centred
    axis = centred[np.argmax(np.sum(centred**2, axis=1))]  # start of the power iteration
    for _ in range(8):
        axis = scatter @ axis
        axis /= np.linalg.norm(axis) or 1.0
    side = centred @ axis > 0.0
    if side.all() or not side.any():  # identical vectors: nothing to split
        mean = members.mean(axis=0)
        return mean, mean, float(np.sum(centred**2))
    first, second = members[side].mean(axis=0), members[~side].mean(axis=0)
    cost = np.minimum(np.sum((members - first) ** 2, axis=1), np.sum((members - second) ** 2, axis=1))
    return first, second, float(cost.sum())


def _migrate(
    vectors: np.ndarray, labels: np.ndarray, codewords: np.ndarray, n_candidates: int = 4
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """ELBG codeword migration (Patanè & Russo 2001): move low-distortion codewords into the worst cells.

    A move retires the codeword of a low-distortion cell ``l`` (its vectors go to their nearest remaining
    codeword) and splits a high-distortion cell ``h`` in two along its principal axis, ``l``'s codeword
    taking one half. Among the ``n_candidates`` lowest and highest cells, the first pair whose move
    strictly lowers the total distortion is taken; the distortion after every move is returned (a
    decreasing list). Stops when no candidate pair helps, or after one move per codeword.
    """
    n_codewords = codewords.shape[0]
    codewords = codewords.copy()
    labels = labels.copy()
    squared = np.sum((vectors - codewords[labels]) ** 2, axis=1)
    history: list[float] = []
    for _ in range(n_codewords):
        cell = np.bincount(labels, weights=squared, minlength=n_codewords)
        order = np.argsort(cell)
        highs = [h for h in order[::-1][:n_candidates] if np.count_nonzero(labels == h) >= 2]
        halves: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}
        move = None
        for low in order[:n_candidates]:
            low_members = np.flatnonzero(labels == low)
            to_all = np.sum((vectors[low_members, None, :] - codewords[None, :, :]) ** 2, axis=2)
            to_all[:, low] = np.inf
            for high in highs:
                if high == low:
                    continue
                if high not in halves:
                    halves[high] = _two_means(vectors[labels == high])
                first, second, high_cost = halves[high]
                options = to_all.copy()
                options[:, high] = np.sum((vectors[low_members] - first) ** 2, axis=1)
                options[:, low] = np.sum((vectors[low_members] - second) ** 2, axis=1)
                if high_cost + options.min(axis=1).sum() < (cell[low] + cell[high]) * (1.0 - 1e-12):
                    move = (low, high, first, second)
                    break
            if move is not None:
                break
        if move is None:
            break
        low, high, first, second = move
        codewords[high], codewords[low] = first, second
        affected = np.flatnonzero((labels == low) | (labels == high))
        sub = vectors[affected]
        to_all = np.sum((sub[:, None, :] - codewords[None, :, :]) ** 2, axis=2)
        labels[affected] = np.argmin(to_all, axis=1)
        squared[affected] = to_all[np.arange(affected.size), labels[affected]]
        history.append(float(np.mean(squared)))
    return labels, codewords, history


@dataclass(frozen=True)
class Codebook:
    """A fitted vector-quantiser codebook.

    Attributes:
        codewords: (K, D) distinct codeword vectors, K = 2^m (fewer only if the data had fewer distinct
            vectors).
        distortion_history: mean squared distortion of the root, then after every Lloyd iteration and
            every codeword migration, in order (never increasing).
    """

    codewords: np.ndarray
    distortion_history: tuple[float, ...] = ()

    @property
    def size(self) -> int:
        """Number of codewords (the symbol alphabet's size)."""
        return int(self.codewords.shape[0])

    @single_blas_thread
    def quantise(self, vectors: np.ndarray) -> np.ndarray:
        """Symbol (index of the nearest codeword, int64 in [0, size)) of each (n, D) feature vector."""
        vectors = _check_vectors(vectors, "feature vectors")
        if vectors.shape[1] != self.codewords.shape[1]:
            raise ValueError(
                f"feature vectors have {vectors.shape[1]} components, the codebook's codewords "
                f"{self.codewords.shape[1]}"
            )
        return nearest_codeword(vectors, self.codewords)[0].astype(np.int64)

    def distortion(self, vectors: np.ndarray) -> float:
        """Mean squared Euclidean distance from each vector to its nearest codeword."""
        vectors = _check_vectors(vectors, "feature vectors")
        return float(np.mean(nearest_codeword(vectors, self.codewords)[1]))


def _lloyd(
    vectors: np.ndarray, labels: np.ndarray, n_codewords: int, tol: float, max_iter: int, history: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd iterations from a partition; appends each iteration's distortion to ``history``."""
    for _ in range(max_iter):
        codewords = _lloyd_update(vectors, labels, n_codewords)
        labels, squared = nearest_codeword(vectors, codewords)
        previous, current = history[-1], float(np.mean(squared))
        history.append(current)
        if previous - current <= tol * previous:
            break
    return codewords, labels


@single_blas_thread
def lbg(
    vectors: np.ndarray,
    size: int = 128,
    *,
    tol: float = 1e-3,
    max_lloyd_iter: int = 30,
    migrate: bool = True,
    random_state: int | np.random.Generator | None = None,
) -> Codebook:
    """Train an LBG codebook of ``size = 2^m`` codewords on (n, D) training vectors.

    Args:
        vectors: training feature vectors, finite.
        size: codebook size, a power of two (1 stops at the centroid).
        tol: Lloyd iterations stop when the distortion falls by less than ``tol`` (relative).
        max_lloyd_iter: cap on one run of Lloyd iterations.
        migrate: after each level, move low-distortion codewords into the worst cells (ELBG) and
            run Lloyd again.
        random_state: seed or Generator for the split directions.
    """
    vectors = _check_vectors(vectors, "training vectors")
    if int(size) != size or size < 1 or int(size) & (int(size) - 1):
        raise ValueError(f"codebook size must be a power of two 2^m >= 1, got {size!r}")
    if max_lloyd_iter < 1:
        raise ValueError(f"max_lloyd_iter must be >= 1, got {max_lloyd_iter}")
    distinct = distinct_rows(vectors)
    if distinct.shape[0] <= size:
        if distinct.shape[0] < size:
            warnings.warn(
                f"asked for {size} codewords, but the {vectors.shape[0]} training vectors hold only "
                f"{distinct.shape[0]} distinct ones: the codebook is those {distinct.shape[0]} vectors",
                RuntimeWarning,
                stacklevel=2,
            )
        return Codebook(codewords=distinct, distortion_history=(0.0,))
    rng = np.random.default_rng(random_state)
    labels = np.zeros(vectors.shape[0], dtype=np.int64)
    codewords = vectors.mean(axis=0, keepdims=True)
    history = [float(np.mean(np.sum((vectors - codewords) ** 2, axis=1)))]
    while codewords.shape[0] < size and history[-1] > 0.0:
        n_codewords = 2 * codewords.shape[0]
        labels = _split(vectors, labels, codewords, rng)
        codewords, labels = _lloyd(vectors, labels, n_codewords, tol, max_lloyd_iter, history)
        if migrate:
            labels, codewords, moves = _migrate(vectors, labels, codewords)
            history.extend(moves)
            if moves:
                codewords, labels = _lloyd(vectors, labels, n_codewords, tol, max_lloyd_iter, history)
    return Codebook(codewords=distinct_rows(codewords), distortion_history=tuple(history))


def distinct_rows(vectors: np.ndarray) -> np.ndarray:
    """The distinct rows of a 2-D array, each at its first occurrence, in order."""
    _, first = np.unique(vectors, axis=0, return_index=True)
    return vectors[np.sort(first)] if first.size < vectors.shape[0] else vectors
