"""The codebook size rule (``codebook_size="auto"``): within the candidates, never more codewords than
distinct frames, deterministic, one reference group, and its hook into the measure."""

from __future__ import annotations

import numpy as np
import pytest

from hcs_gym.similarity import StochasticSimilarity, Symboliser
from hcs_gym.similarity.codebook_size import (
    DEFAULT_CANDIDATES,
    MIN_FRAMES_PER_CODEWORD,
    choose_codebook_size,
    self_identification_scores,
    split_group,
)
from hcs_gym.similarity.measure import HMMSettings

SETTINGS = HMMSettings(n_states=2, n_restarts=1)


def groups_of(n_groups: int, frames: int, seed: int = 0) -> list[list[np.ndarray]]:
    """Groups of two pieces of 4-D features, each group around its own mean."""
    rng = np.random.default_rng(seed)
    return [
        [g + rng.normal(size=(frames // 2, 4)), g + rng.normal(size=(frames - frames // 2, 4))]
        for g in range(n_groups)
    ]


@pytest.mark.parametrize("frames", [50, 400, 1600, 7000])
def test_the_size_is_a_candidate_with_enough_frames_per_codeword(frames: int) -> None:
    choice = choose_codebook_size(groups_of(3, frames))
    assert choice.size in DEFAULT_CANDIDATES
    assert choice.n_frames == 3 * frames
    larger = [s for s in DEFAULT_CANDIDATES if s > choice.size]
    assert choice.n_frames / choice.size >= MIN_FRAMES_PER_CODEWORD or choice.size == DEFAULT_CANDIDATES[0]
    assert all(choice.n_frames / s < MIN_FRAMES_PER_CODEWORD for s in larger)
    assert len(choice.scores) == len(choice.candidates)


def test_never_more_codewords_than_distinct_frames() -> None:
    rows = np.repeat(np.arange(20.0)[:, None], 4, axis=1)
    features = [[np.tile(rows, (300, 1))], [np.tile(rows[::-1], (300, 1))]]  # 12,000 frames, 20 distinct
    choice = choose_codebook_size(features)
    assert choice.size == 16 and max(choice.candidates) <= 20


def test_deterministic_and_one_group_falls_back_to_the_same_rule() -> None:
    features = groups_of(2, 900)
    first = choose_codebook_size(features)
    assert first == choose_codebook_size(features)
    one = choose_codebook_size([[p for g in features for p in g]])
    assert one.size == first.size == 128
    assert choose_codebook_size([np.concatenate(g) for g in features]) == first  # a group as one array


def test_bad_candidates_and_features_are_named() -> None:
    with pytest.raises(ValueError, match="powers of two"):
        choose_codebook_size(groups_of(2, 100), candidates=[24])
    with pytest.raises(ValueError, match="at least one reference group"):
        choose_codebook_size([])
    with pytest.raises(ValueError, match="one dim"):
        choose_codebook_size([[np.zeros((5, 3)), np.zeros((5, 4))]])


def test_split_group_keeps_whole_pieces_and_cuts_a_single_one() -> None:
    pieces = [np.zeros((n, 1)) for n in (10, 10, 30)]
    first, second = split_group(pieces)
    assert [len(p) for p in first] == [10, 30] and [len(p) for p in second] == [10]
    first, second = split_group([np.zeros((9, 1))])
    assert [len(p) for p in first] == [4] and [len(p) for p in second] == [5]


def test_self_identification_of_distinct_groups() -> None:
    features = [[10.0 * g + np.random.default_rng(g).normal(size=(200, 4))] for g in range(3)]
    scores = self_identification_scores(features, hmm_settings=SETTINGS, random_state=0, candidates=[4, 8])
    assert scores == {4: (6, 3), 8: (6, 3)}
    with pytest.raises(ValueError, match="two or more reference groups"):
        self_identification_scores(features[:1], hmm_settings=SETTINGS, random_state=0)


def test_auto_in_the_measure_reports_the_size_it_chose() -> None:
    rng = np.random.default_rng(0)
    runs = [np.column_stack([np.sin(np.arange(800) * f), rng.normal(size=800)]) for f in (0.1, 0.3, 0.7)]
    similarity = StochasticSimilarity(
        codebook_size="auto", n_states=2, transforms=("fwt", "fwt"), random_state=0
    )
    similarity.fit(runs)
    choice = similarity.symboliser_.codebook_choice_
    assert choice.size == similarity.n_symbols == 16  # 297 frames: 16 words keep >= 12 frames each
    matrix = similarity.similarity_matrix({"a": runs[:2], "b": runs[2]}, ["a", "b"], path=None, verbose=False)
    assert similarity.matrix_symboliser_.codebook_choice_.n_frames == choice.n_frames
    assert matrix.sigma.shape == (2, 2)
    assert (
        StochasticSimilarity(codebook_size=8, transforms=("fwt", "fwt"), random_state=0)
        .fit(runs[0])
        .symboliser_.codebook_choice_
        is None
    )
    symboliser = Symboliser(codebook_size="auto", transforms=("fwt", "fwt")).fit(runs)
    assert symboliser.codebook_choice_ == choice
