"""The codebook size chosen from the reference data alone: ``codebook_size="auto"``.

How many LBG codewords (the HMMs' alphabet, eq. 12-14) tell drivers apart best depends on how much
data each driver has: too few and different styles share symbols, too many and every HMM's emission
matrix is estimated from a handful of frames per symbol, so sigma between two samples of the same
driver falls toward sigma between different drivers. Held-out likelihood cannot choose it - it is not
comparable across alphabet sizes - so the rule asks the question sigma is used for, on the references:

**Split-half self-identification** (:func:`choose_codebook_size`). Each reference group's pieces are cut
into two halves by frames. For every candidate size 2^m the codebook is fitted on all reference
frames (seed ``random_state``), one HMM on every half (the measure's settings), and sigma (eq. 14)
between every two halves. A half is *identified* when its most similar other half is its own group's
other half; a group *wins* when sigma between its halves exceeds sigma between either of them and any
other group's half. The score of a size is identified halves + wins (out of 3 x groups).

**The choice** (:data:`RULE`): the largest candidate whose score is within :data:`PLATEAU` of the best
score - the halves see half the data per group that the final measure sees, and the best size grows
with the data per group, so the plateau is left toward its larger end - and which keeps at least
:data:`MIN_FRAMES_PER_CODEWORD` reference frames per codeword. Never more codewords than distinct
frames. A single reference group cannot identify itself: the fallback (:data:`FALLBACK_RULE`) is the
largest candidate with :data:`FALLBACK_FRAMES_PER_CODEWORD` frames per codeword.

The tuning populations that fixed these constants and the held-out ones that tested them are listed
in docs/similarity.md ("Choosing the codebook size", "Test populations").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hcs_gym.similarity.vq import lbg

if TYPE_CHECKING:
    from hcs_gym.similarity.measure import HMMSettings

DEFAULT_CANDIDATES = (16, 32, 64, 128, 256, 512)
"""Codebook sizes the rule chooses among."""
PLATEAU = 1
"""Scores this close to the best (in identified halves + wins) count as the best."""
MIN_FRAMES_PER_CODEWORD = 8.0
"""Fewest reference frames per codeword of a chosen size."""
FALLBACK_FRAMES_PER_CODEWORD = 16.0
"""Frames per codeword of the one-group fallback."""
RULE = "split-half self-identification"
FALLBACK_RULE = "frames per codeword (one reference group)"


@dataclass(frozen=True)
class CodebookChoice:
    """The chosen codebook size and why.

    Attributes:
        size: the chosen number of codewords.
        rule: the rule that chose it (:data:`RULE` or :data:`FALLBACK_RULE`).
        candidates: the sizes considered (at most the distinct frames).
        scores: per candidate, identified halves + wins (NaN under the fallback).
        n_frames: reference frames the codebook is fitted on.
    """

    size: int
    rule: str
    candidates: tuple[int, ...]
    scores: tuple[float, ...]
    n_frames: int


def check_candidates(candidates: Sequence[int]) -> tuple[int, ...]:
    """Sorted distinct candidate sizes, each a power of two >= 2; ValueError otherwise."""
    values = tuple(sorted(set(int(c) for c in candidates)))
    bad = [c for c in candidates if int(c) != c or c < 2 or int(c) & (int(c) - 1)]
    if not values or bad:
        raise ValueError(f"codebook size candidates must be powers of two >= 2, got {list(candidates)}")
    return values


def split_group(pieces: Sequence[np.ndarray]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(first half, second half) of a group's pieces, cut by frames (a piece may be cut); empty parts go."""
    middle = sum(len(p) for p in pieces) // 2
    first, second, seen = [], [], 0
    for piece in pieces:
        cut = int(np.clip(middle - seen, 0, len(piece)))
        first.append(piece[:cut])
        second.append(piece[cut:])
        seen += len(piece)
    return [p for p in first if len(p)], [p for p in second if len(p)]


def log_sigma(per_symbol: np.ndarray) -> np.ndarray:
    """log sigma_ij = (L_ij + L_ji - L_ii - L_jj) / 2 from per-symbol log-likelihoods (eq. 14 in logs)."""
    diagonal = np.diag(per_symbol)
    return 0.5 * ((per_symbol + per_symbol.T) - (diagonal[:, None] + diagonal[None, :]))


def self_identification(log_sig: np.ndarray) -> tuple[int, int]:
    """(identified halves, winning groups) of a (2G, 2G) log-sigma matrix ordered g0a, g0b, g1a, ..."""
    scores = np.where(np.isnan(log_sig), -np.inf, log_sig)
    np.fill_diagonal(scores, -np.inf)
    n = scores.shape[0]
    identified = int(np.sum(np.argmax(scores, axis=1) // 2 == np.arange(n) // 2))
    wins = 0
    for g in range(n // 2):
        own = [2 * g, 2 * g + 1]
        others = [j for j in range(n) if j not in own]
        wins += bool(scores[own[0], own[1]] > scores[np.ix_(own, others)].max())
    return identified, wins


def _score(halves: list[list[np.ndarray]], pooled: np.ndarray, size: int, settings: HMMSettings, seed: int) -> int:
    """Identified halves + wins with a ``size``-word codebook fitted on ``pooled``."""
    codebook = lbg(pooled, size, random_state=seed)
    groups = []
    for half in halves:
        symbols = [codebook.quantise(piece) for piece in half]
        groups.append((np.concatenate(symbols), np.array([len(s) for s in symbols], dtype=np.int64)))
    models = [settings.fit(group, codebook.size)[1] for group in groups]
    per_symbol = np.array(
        [[model.log_likelihood(*group) / group[0].shape[0] for model in models] for group in groups]
    )
    with np.errstate(invalid="ignore"):
        identified, wins = self_identification(log_sigma(per_symbol))
    return identified + wins


def choose_codebook_size(
    features: Sequence[Sequence[np.ndarray]],
    *,
    hmm_settings: HMMSettings,
    random_state: int,
    candidates: Sequence[int] = DEFAULT_CANDIDATES,
) -> CodebookChoice:
    """The codebook size for reference groups by the rule of the module docstring.

    Args:
        features: ``features[g][p]`` - the scaled PSD feature vectors (n_frames, dim) of piece p of
            reference group g (:meth:`hcs_gym.similarity.Symboliser.features`).
        hmm_settings: how the HMMs of the measure are fitted (:class:`~hcs_gym.similarity.HMMSettings`).
        random_state: seed of the LBG splits (the measure's).
        candidates: sizes to choose among, powers of two.
    """
    sizes = check_candidates(candidates)
    if not features or any(not group for group in features):
        raise ValueError("choose_codebook_size needs at least one reference group, each with pieces")
    pieces = [np.asarray(p, dtype=np.float64) for group in features for p in group]
    if any(p.ndim != 2 or p.shape[1] != pieces[0].shape[1] for p in pieces):
        raise ValueError(f"feature pieces must be (n_frames, dim) arrays of one dim, got {[p.shape for p in pieces]}")
    pooled = np.concatenate(pieces)
    n_frames = pooled.shape[0]
    distinct = np.unique(pooled, axis=0).shape[0]
    usable = tuple(s for s in sizes if s <= distinct) or (max(1 << (distinct.bit_length() - 1), 1),)
    halves = [split_group(group) for group in features]
    if len(features) < 2 or any(not a or not b for a, b in halves):
        fitting = [s for s in usable if n_frames / s >= FALLBACK_FRAMES_PER_CODEWORD] or [usable[0]]
        return CodebookChoice(max(fitting), FALLBACK_RULE, usable, (float("nan"),) * len(usable), n_frames)
    flat = [half for pair in halves for half in pair]
    scores = tuple(float(_score(flat, pooled, size, hmm_settings, random_state)) for size in usable)
    best = max(scores)
    near = [s for s, score in zip(usable, scores, strict=True) if score >= best - PLATEAU]
    dense = [s for s in near if n_frames / s >= MIN_FRAMES_PER_CODEWORD] or [min(near)]
    return CodebookChoice(max(dense), RULE, usable, scores, n_frames)
