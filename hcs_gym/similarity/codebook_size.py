"""The codebook size chosen from the reference data alone: ``codebook_size="auto"``.

How many LBG codewords (the HMMs' alphabet, eq. 12-14) tell drivers apart best depends on how much
data there is: too few and different styles share symbols, too many and every HMM's emission matrix
is estimated from a handful of frames per symbol, so sigma between two samples of one driver falls
toward sigma between different drivers. Held-out likelihood cannot choose it - it is not comparable
across alphabet sizes.

**The rule** (:data:`RULE`, :func:`choose_codebook_size`): the largest candidate size 2^m that keeps at
least :data:`MIN_FRAMES_PER_CODEWORD` reference frames per codeword, and never more codewords than
distinct reference frames (the smallest candidate when none qualifies). It needs no grouping, so one
reference group (one driver) is chosen for the same way.

**Split-half self-identification** (:func:`self_identification_scores`) was the first candidate rule:
cut each reference group into two halves, fit the codebook on all references and one HMM per half,
and count the halves whose most similar half is their own group's other half, and the groups whose
halves beat every other group's. On the tuning populations it rose with the codebook size up to the
largest candidate while the split-half protocol on the same logs peaked at 64-128 codewords; it is
kept as a diagnostic (``experiments/similarity_people.py`` prints it). The tuning populations that fixed
:data:`MIN_FRAMES_PER_CODEWORD` and the held-out ones that tested it are listed in docs/similarity.md
("Choosing the codebook size", "Test populations").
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
MIN_FRAMES_PER_CODEWORD = 12.0
"""Fewest reference frames per codeword of the chosen size (tuning: docs/similarity.md)."""
RULE = f"largest size with >= {MIN_FRAMES_PER_CODEWORD:g} reference frames per codeword"


@dataclass(frozen=True)
class CodebookChoice:
    """The chosen codebook size and why.

    Attributes:
        size: the chosen number of codewords.
        rule: the rule that chose it (:data:`RULE`).
        candidates: the sizes considered (at most the distinct frames, or the smallest candidate).
        scores: per candidate, reference frames per codeword (the rule's criterion).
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
    """(first half, second half) of a group's pieces by frames: whole pieces, each in time order to the
    half with fewer frames so far, so the halves share no stretch of driving; one piece is cut in two."""
    if len(pieces) == 1:
        middle = len(pieces[0]) // 2
        return [pieces[0][:middle]] if middle else [], [pieces[0][middle:]]
    halves: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    for piece in pieces:
        halves[int(sum(map(len, halves[1])) < sum(map(len, halves[0])))].append(piece)
    return halves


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


def _check_features(features: Sequence[Sequence[np.ndarray]]) -> list[list[np.ndarray]]:
    if not features or any(len(group) == 0 for group in features):
        raise ValueError("the codebook size needs at least one reference group, each with pieces")
    groups = [
        [group] if isinstance(group, np.ndarray) and group.ndim == 2 else list(group) for group in features
    ]
    groups = [[np.asarray(p, dtype=np.float64) for p in group] for group in groups]
    shapes = [p.shape for group in groups for p in group]
    if any(len(shape) != 2 or shape[1] != shapes[0][1] or shape[0] == 0 for shape in shapes):
        raise ValueError(f"feature pieces must be non-empty (n_frames, dim) arrays of one dim, got {shapes}")
    return groups


def choose_codebook_size(
    features: Sequence[Sequence[np.ndarray]],
    *,
    candidates: Sequence[int] = DEFAULT_CANDIDATES,
) -> CodebookChoice:
    """The codebook size for reference groups by :data:`RULE` (module docstring).

    Args:
        features: ``features[g][p]`` - the scaled PSD feature vectors (n_frames, dim) of piece p of
            reference group g (:meth:`hcs_gym.similarity.Symboliser.features`); a group may also be
            one (n_frames, dim) array.
        candidates: sizes to choose among, powers of two >= 2.
    """
    sizes = check_candidates(candidates)
    pooled = np.concatenate([p for group in _check_features(features) for p in group])
    n_frames = pooled.shape[0]
    distinct = np.unique(pooled, axis=0).shape[0]
    usable = tuple(s for s in sizes if s <= distinct) or sizes[:1]
    per_codeword = tuple(n_frames / s for s in usable)
    fitting = [s for s, f in zip(usable, per_codeword, strict=True) if f >= MIN_FRAMES_PER_CODEWORD]
    return CodebookChoice(max(fitting or usable[:1]), RULE, usable, per_codeword, n_frames)


def self_identification_scores(
    features: Sequence[Sequence[np.ndarray]],
    *,
    hmm_settings: HMMSettings,
    random_state: int,
    candidates: Sequence[int] = DEFAULT_CANDIDATES,
) -> dict[int, tuple[int, int]]:
    """Split-half self-identification of >= 2 reference groups (module docstring): candidate size ->
    (identified halves of 2G, winning groups of G); the codebook fitted on all reference frames."""
    groups = _check_features(features)
    halves = [split_group(group) for group in groups]
    if len(groups) < 2 or any(not a or not b for a, b in halves):
        raise ValueError("self-identification needs two or more reference groups of two frames or more")
    flat = [half for pair in halves for half in pair]
    pooled = np.concatenate([p for group in groups for p in group])
    out = {}
    for size in check_candidates(candidates):
        codebook = lbg(pooled, size, random_state=random_state)
        symbol_groups = []
        for half in flat:
            symbols = [codebook.quantise(piece) for piece in half]
            symbol_groups.append(
                (np.concatenate(symbols), np.array([len(s) for s in symbols], dtype=np.int64))
            )
        models = [hmm_settings.fit(group, codebook.size)[1] for group in symbol_groups]
        per_symbol = np.array(
            [
                [model.log_likelihood(*group) / group[0].shape[0] for model in models]
                for group in symbol_groups
            ]
        )
        with np.errstate(invalid="ignore"):
            out[size] = self_identification(log_sigma(per_symbol))
    return out
