"""The similarity measure sigma (eq. 12-19, 23-26), StochasticSimilarity, matrices, saved files."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hcs_gym.similarity import DiscreteHMM, StochasticSimilarity, hmm_similarity, single_state_sigma
from hcs_gym.similarity.hmm import random_start
from hcs_gym.similarity.measure import (
    HMMSettings,
    cross_log_likelihoods,
    sigma_from_log_likelihoods,
    similarity_of_groups,
    symbol_group,
)
from hcs_gym.similarity.synthetic import AGGRESSIVE, CALM, synthetic_trajectory

N_SAMPLES = 8_000  # 999 symbols per trajectory


def exact_sequence(distribution: np.ndarray, length: int, seed: int) -> np.ndarray:
    """A shuffled sequence whose symbol counts are round(distribution * length)."""
    counts = np.round(np.asarray(distribution) * length).astype(int)
    symbols = np.repeat(np.arange(counts.size), counts)
    return np.random.default_rng(seed).permutation(symbols)


def alpha_model(alpha: float) -> DiscreteHMM:
    """lambda(alpha) of eq. (23)."""
    matrix = np.array([[1 + alpha, 1 - alpha], [1 - alpha, 1 + alpha]]) / 2
    return DiscreteHMM(np.array([0.5, 0.5]), matrix, matrix)


@pytest.fixture(scope="module")
def drives() -> dict[str, np.ndarray]:
    return {
        "calm": synthetic_trajectory(N_SAMPLES, CALM, 1),
        "calm again": synthetic_trajectory(N_SAMPLES, CALM, 2),
        "aggressive": synthetic_trajectory(N_SAMPLES, AGGRESSIVE, 3),
    }


@pytest.fixture(scope="module")
def fitted(drives) -> StochasticSimilarity:
    return StochasticSimilarity(codebook_size=32, random_state=0).fit(drives["calm"])


def test_sigma_of_a_sequence_with_itself_is_one_and_sigma_is_symmetric():
    rng = np.random.default_rng(0)
    first = random_start(3, 6, rng).sample(800, 1)
    second = random_start(3, 6, rng).sample(600, 2)
    assert hmm_similarity(first, first, 4, 6) == 1.0
    forward, backward = hmm_similarity(first, second, 4, 6), hmm_similarity(second, first, 4, 6)
    assert forward == backward
    assert 0.0 < forward < 1.0


distributions = st.integers(2, 6).flatmap(
    lambda n: st.tuples(*[st.lists(st.floats(0.05, 1.0), min_size=n, max_size=n)] * 2)
)


@settings(max_examples=40, deadline=None)
@given(pair=distributions, seed=st.integers(0, 1_000))
def test_single_state_models_follow_eq17_and_stay_in_0_1(pair, seed):
    b1, b2 = (np.array(p) / np.sum(p) for p in pair)
    length = 20_000
    o1, o2 = exact_sequence(b1, length, seed), exact_sequence(b2, length, seed + 1)
    f1 = np.bincount(o1, minlength=b1.size) / o1.size  # the ML single-state models are these histograms
    f2 = np.bincount(o2, minlength=b2.size) / o2.size
    sigma = hmm_similarity(o1, o2, n_states=1, n_symbols=b1.size)
    assert 0.0 <= sigma <= 1.0 + 1e-12  # eq. (18), up to round-off
    assert sigma == pytest.approx(single_state_sigma(f1, f2), abs=1e-3)
    assert single_state_sigma(b1, b2) == pytest.approx(single_state_sigma(f1, f2), abs=2e-3)


def test_eq17_special_values():
    b = np.array([0.2, 0.3, 0.5])
    assert single_state_sigma(b, b) == 1.0
    assert single_state_sigma(np.array([1.0, 0.0]), np.array([0.5, 0.5])) == 0.0
    p1, p2 = 0.2, 0.7  # eq. (20)
    closed = (p1 / p2) ** ((p2 - p1) / 2) * ((1 - p1) / (1 - p2)) ** ((p1 - p2) / 2)
    assert single_state_sigma(np.array([p1, 1 - p1]), np.array([p2, 1 - p2])) == pytest.approx(closed)


def test_sigma_is_never_clipped():
    assert sigma_from_log_likelihoods(np.array([[-2.0, -1.0], [-1.5, -1.5]]))[0, 1] == pytest.approx(
        np.exp(0.5)
    )
    # the same path from models to sigma, with a poor model lambda_1 for O_1 (uniform; its fit would be
    # [1, 0, 0]) and O_1 = all zeros, more probable under lambda_2 than O_2 itself: sigma > 1, reported
    o1 = np.zeros(2_000, dtype=np.int64)
    o2 = exact_sequence(np.array([0.5, 0.25, 0.25]), 2_000, 0)
    groups = [symbol_group(o1, 3, "O1"), symbol_group(o2, 3, "O2")]
    poor = DiscreteHMM(np.ones(1), np.ones((1, 1)), np.full((1, 3), 1 / 3))
    good = HMMSettings(n_states=1).fit(groups[1], 3)[1]
    sigma = sigma_from_log_likelihoods(cross_log_likelihoods(groups, [poor, good]))
    expected = np.exp(0.5 * (np.log(0.5) - (0.5 * np.log(0.5) + 0.5 * np.log(0.25))))
    assert sigma[0, 1] == pytest.approx(expected, rel=1e-3)
    assert sigma[0, 1] > 1.15


def test_alpha_experiment_independent_draws_are_most_similar_on_the_diagonal():
    alphas = [-0.9, -0.5, 0.0, 0.5, 0.9]
    first = [alpha_model(a).sample(10_000, 10 + i) for i, a in enumerate(alphas)]
    second = [alpha_model(a).sample(10_000, 50 + i) for i, a in enumerate(alphas)]  # never the same draw
    groups = [symbol_group(o, 2, "O") for o in first + second]
    sigma, _ = similarity_of_groups(groups, 2, HMMSettings(n_states=2, seed=0))
    cross = sigma[:5, 5:]
    assert all(np.argmax(cross[i]) == i for i in range(5))
    assert all(np.argmax(cross[:, j]) == j for j in range(5))
    assert cross[4, 0] < 0.5 and cross[0, 4] < 0.5  # alpha -> 1 against alpha -> -1: most dissimilar
    assert cross[2, 2] > 0.99


def test_stochastic_similarity_separates_styles(fitted, drives):
    same = fitted.score(drives["calm again"])
    other = fitted.score(drives["aggressive"])
    assert 0.0 < other < same
    assert other < 0.3 < same
    assert fitted.score(drives["calm"]) == 1.0
    assert fitted.n_symbols == 32
    assert fitted.reference_symbols_[0].size == 999


def test_stochastic_similarity_is_deterministic(drives):
    scores = [
        StochasticSimilarity(codebook_size=32, random_state=4).fit(drives["calm"]).score(drives["aggressive"])
        for _ in range(2)
    ]
    assert scores[0] == scores[1]


def test_episode_objects_and_groups_are_trajectories(fitted, drives):
    class Episode:
        def __init__(self, trajectory: np.ndarray) -> None:
            self.states, self.commands = trajectory[:, :3], trajectory[:, 3:]

    episode = Episode(drives["calm again"])
    assert fitted.score(episode) == fitted.score(drives["calm again"])
    halves = [drives["calm again"][:4_000], drives["calm again"][4_000:]]
    assert 0.0 < fitted.score(halves) <= 1.5
    assert fitted.symbols(halves)[1].tolist() == [499, 499]


def test_similarity_matrix_like_table3(drives, tmp_path, capsys):
    similarity = StochasticSimilarity(codebook_size=32, random_state=0)
    groups = {"Calm": drives["calm"], "Calm model": drives["calm again"], "Aggressive": drives["aggressive"]}
    png = tmp_path / "matrix.png"
    matrix = similarity.similarity_matrix(groups, reference_groups=["Calm", "Aggressive"], path=png)
    printed = capsys.readouterr().out
    assert "Calm model" in printed and "1.000" in printed
    assert png.stat().st_size > 5_000
    np.testing.assert_array_equal(matrix.sigma, matrix.sigma.T)
    np.testing.assert_array_equal(np.diag(matrix.sigma), 1.0)
    assert matrix.sigma[0, 1] > matrix.sigma[0, 2]
    assert json.loads(json.dumps(matrix.to_dict()))["labels"] == list(groups)
    with pytest.raises(ValueError, match="reference_groups"):
        similarity.similarity_matrix(groups, reference_groups=["Nobody"], path=None)
    with pytest.raises(ValueError, match="not fitted"):
        similarity.similarity_matrix(groups, path=None)


def test_save_and_load_round_trip(fitted, drives, tmp_path):
    path = fitted.save(tmp_path / "reference")
    assert path.suffix == ".npz"
    loaded = StochasticSimilarity.load(path)
    assert loaded.score(drives["aggressive"]) == fitted.score(drives["aggressive"])
    assert loaded.reference_log_likelihood_ == fitted.reference_log_likelihood_
    (tmp_path / "broken.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match=r"broken\.npz"):
        StochasticSimilarity.load(tmp_path / "broken.npz")
    np.savez(tmp_path / "other.npz", data=np.zeros(3))
    with pytest.raises(ValueError, match=r"other\.npz.*missing"):
        StochasticSimilarity.load(tmp_path / "other.npz")


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda t: t[:15], "shorter than one frame"),
        (lambda t: np.where(np.arange(len(t))[:, None] == 100, np.nan, t), "NaN/inf"),
        (lambda t: t[:, :4], "4 dimensions.*has 5"),
        (lambda t: t[:, 0], r"\(T, d\)"),
    ],
)
def test_bad_trajectories_raise(fitted, drives, make, message):
    with pytest.raises(ValueError, match=message):
        fitted.score(make(drives["aggressive"]))


def test_constant_signals_score_finite(drives):
    reference = drives["calm"].copy()
    reference[:, 4] = 0.0  # the force never used: all-zero PSD in that dimension
    with pytest.warns(RuntimeWarning, match="identically zero"):
        similarity = StochasticSimilarity(codebook_size=16, random_state=0).fit(reference)
    constant = np.tile([0.0, 20.0, 0.0, 0.0, 500.0], (2_000, 1))
    sigma = similarity.score(constant)
    assert np.isfinite(sigma) and 0.0 <= sigma < 0.5
    assert np.isfinite(similarity.score(drives["calm again"]))


def test_symbols_outside_the_codebook_raise(fitted):
    with pytest.raises(ValueError, match=r"\[0, 32\)"):
        fitted.score_symbols((np.array([0, 5, 40]), np.array([3])))
    with pytest.raises(ValueError, match=r"\[0, 4\)"):
        hmm_similarity(np.array([0, 1, 2]), np.array([0, 4]), 2, n_symbols=4)
    with pytest.raises(ValueError, match="not fitted"):
        StochasticSimilarity().score(np.zeros((100, 5)))
