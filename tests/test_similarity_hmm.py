"""Discrete HMMs: likelihoods against independent forward algorithms, Baum–Welch against hmmlearn."""

import itertools

import numpy as np
import pytest
from hmmlearn.hmm import CategoricalHMM

from hcs_gym.similarity.hmm import DiscreteHMM, baum_welch, fit_hmm, random_start
from hcs_gym.similarity.measure import hmm_similarity


def brute_force_likelihood(model: DiscreteHMM, symbols: np.ndarray) -> float:
    """P(O | lambda) by summing over every state path (n^T terms)."""
    total = 0.0
    for path in itertools.product(range(model.n_states), repeat=len(symbols)):
        p = model.startprob[path[0]] * model.emissionprob[path[0], symbols[0]]
        for t in range(1, len(symbols)):
            p *= model.transmat[path[t - 1], path[t]] * model.emissionprob[path[t], symbols[t]]
        total += p
    return total


def unscaled_forward(model: DiscreteHMM, symbols: np.ndarray) -> float:
    """P(O | lambda) by the textbook unscaled forward recursion (Rabiner eq. 19-21)."""
    alpha = model.startprob * model.emissionprob[:, symbols[0]]
    for symbol in symbols[1:]:
        alpha = (alpha @ model.transmat) * model.emissionprob[:, symbol]
    return float(alpha.sum())


@pytest.mark.parametrize("seed", range(4))
def test_log_likelihood_matches_brute_force_and_unscaled_forward(seed):
    rng = np.random.default_rng(seed)
    model = random_start(3, 4, rng)
    symbols = rng.integers(0, 4, 6)
    expected = brute_force_likelihood(model, symbols)
    np.testing.assert_allclose(np.exp(model.log_likelihood(symbols)), expected, rtol=1e-12)
    longer = rng.integers(0, 4, 200)
    np.testing.assert_allclose(
        model.log_likelihood(longer), np.log(unscaled_forward(model, longer)), rtol=1e-12
    )


def test_several_sequences_are_independent_and_start_from_pi():
    rng = np.random.default_rng(5)
    model = random_start(3, 4, rng)
    first, second = rng.integers(0, 4, 30), rng.integers(0, 4, 45)
    joint = model.log_likelihood(np.concatenate([first, second]), lengths=[30, 45])
    np.testing.assert_allclose(joint, model.log_likelihood(first) + model.log_likelihood(second), rtol=1e-13)


def test_eq22_models_are_equivalent_for_every_sequence():
    coin = DiscreteHMM(np.array([1.0]), np.array([[1.0]]), np.array([[0.5, 0.5]]))
    switching = DiscreteHMM(np.array([0.5, 0.5]), np.full((2, 2), 0.5), np.eye(2))
    for length in range(1, 11):
        for symbols in itertools.product((0, 1), repeat=length):
            o = np.array(symbols)
            assert coin.log_likelihood(o) == pytest.approx(switching.log_likelihood(o), rel=1e-13)
            assert coin.log_likelihood(o) == pytest.approx(length * np.log(0.5), rel=1e-13)
    long = np.random.default_rng(0).integers(0, 2, 50_000)
    assert coin.log_likelihood(long) == pytest.approx(switching.log_likelihood(long), rel=1e-12)


def test_baum_welch_agrees_with_hmmlearn_from_the_same_start():
    rng = np.random.default_rng(1)
    truth = random_start(4, 16, rng)
    symbols = truth.sample(3_000, 2)
    start = random_start(4, 16, np.random.default_rng(3))
    ours, log_likelihood, n_iter, converged = baum_welch(start, symbols, tol=-np.inf, max_iter=25)
    assert n_iter == 25 and not converged
    reference = CategoricalHMM(
        4, n_features=16, init_params="", n_iter=25, tol=-np.inf, implementation="scaling"
    )
    reference.startprob_, reference.transmat_ = start.startprob.copy(), start.transmat.copy()
    reference.emissionprob_ = start.emissionprob.copy()
    reference.fit(symbols[:, None])
    np.testing.assert_allclose(ours.transmat, reference.transmat_, atol=1e-10)
    np.testing.assert_allclose(ours.emissionprob, reference.emissionprob_, atol=1e-10)
    np.testing.assert_allclose(ours.startprob, reference.startprob_, atol=1e-10)
    np.testing.assert_allclose(log_likelihood, reference.score(symbols[:, None]), rtol=1e-12)


def test_em_never_decreases_the_likelihood_and_stops_on_the_tolerance():
    rng = np.random.default_rng(2)
    symbols = random_start(3, 8, rng).sample(2_000, 0)
    start = random_start(3, 8, rng)
    path = [baum_welch(start, symbols, tol=-np.inf, max_iter=k)[1] for k in range(12)]
    assert np.all(np.diff(path) >= -1e-9)
    model, log_likelihood, n_iter, converged = baum_welch(start, symbols, tol=1e-4, max_iter=10_000)
    assert converged
    previous = baum_welch(start, symbols, tol=-np.inf, max_iter=n_iter - 1)[1]
    assert (log_likelihood - previous) / len(symbols) < 1e-4
    assert log_likelihood == pytest.approx(model.log_likelihood(symbols), rel=1e-12)


def test_fit_keeps_the_best_restart_and_is_seeded():
    symbols = random_start(4, 6, np.random.default_rng(4)).sample(1_500, 1)
    best = fit_hmm(symbols, 4, 6, n_restarts=3, random_state=9)
    threaded = fit_hmm(symbols, 4, 6, n_restarts=3, random_state=9, n_jobs=2)
    assert best.log_likelihood == threaded.log_likelihood
    np.testing.assert_array_equal(best.model.emissionprob, threaded.model.emissionprob)
    rng = np.random.default_rng(9)  # the same starts, run one by one
    restart_lls = [baum_welch(random_start(4, 6, rng), symbols)[1] for _ in range(3)]
    assert len(set(restart_lls)) == 3  # the restarts really differ
    assert best.log_likelihood == max(restart_lls)
    assert best.restart == int(np.argmax(restart_lls))


def test_single_state_fit_is_the_symbol_histogram():
    symbols = np.repeat([0, 1, 2, 4], [10, 30, 50, 10])
    fit = fit_hmm(symbols, 1, 6)
    np.testing.assert_allclose(fit.model.emissionprob[0], [0.1, 0.3, 0.5, 0.0, 0.1, 0.0], atol=1e-15)


def test_smoothing_floors_then_renormalises():
    model = DiscreteHMM(
        np.array([1.0, 0.0]), np.array([[1.0, 0.0], [0.5, 0.5]]), np.array([[1.0, 0.0, 0.0]] * 2)
    )
    smoothed = model.smoothed(1e-4)
    for matrix in (smoothed.startprob, smoothed.transmat, smoothed.emissionprob):
        np.testing.assert_allclose(np.sum(matrix, axis=-1), 1.0)
    np.testing.assert_allclose(smoothed.emissionprob[0], np.array([1.0, 1e-4, 1e-4]) / 1.0002)
    assert np.isneginf(model.log_likelihood(np.array([1])))
    assert np.isfinite(smoothed.log_likelihood(np.array([1, 2, 0])))


def test_hundred_thousand_symbols_give_finite_results():
    rng = np.random.default_rng(6)
    symbols = random_start(8, 128, rng).sample(100_000, 7)
    fit = fit_hmm(symbols, 8, 128, max_iter=3, n_restarts=1, random_state=0)
    assert np.isfinite(fit.log_likelihood) and fit.log_likelihood < 0
    per_symbol = fit.model.smoothed().log_likelihood(symbols) / symbols.size
    assert np.isfinite(per_symbol) and -np.log(128) - 1 < per_symbol < 0
    other = random_start(8, 128, rng).sample(100_000, 8)
    sigma = hmm_similarity(symbols, other, 8, 128, max_iter=3, n_restarts=1)
    assert np.isfinite(sigma) and 0.0 < sigma < 1.0


def test_sampling_is_seeded_and_follows_the_model():
    model = DiscreteHMM(
        np.array([1.0, 0.0]), np.array([[0.9, 0.1], [0.2, 0.8]]), np.array([[1.0, 0.0], [0.0, 1.0]])
    )
    first, again = model.sample(20_000, 3), model.sample(20_000, 3)
    np.testing.assert_array_equal(first, again)
    assert first[0] == 0
    np.testing.assert_allclose(np.mean(first), model.stationary_distribution()[1], atol=0.02)
    np.testing.assert_allclose(model.stationary_distribution(), [2 / 3, 1 / 3])


def test_window_log_likelihoods_equal_separate_evaluations():
    rng = np.random.default_rng(8)
    model = random_start(3, 5, rng)
    symbols = rng.integers(0, 5, 40)
    start = model.stationary_distribution()
    windows = model.window_log_likelihoods(symbols, 10, start)
    shifted = DiscreteHMM(start, model.transmat, model.emissionprob)
    expected = [shifted.log_likelihood(symbols[t : t + 10]) for t in range(31)]
    np.testing.assert_allclose(windows, expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("symbols", "message"),
    [
        (np.array([0, 1, 4]), r"\[0, 4\)"),
        (np.array([0, -1]), r"\[0, 4\)"),
        (np.array([0.5, 1.0]), "integer symbols"),
        (np.array([]), "non-empty"),
        (np.zeros((3, 2), dtype=int), "1-D"),
    ],
)
def test_symbols_outside_the_alphabet_raise(symbols, message):
    model = random_start(2, 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match=message):
        model.log_likelihood(symbols)
    with pytest.raises(ValueError, match=message):
        fit_hmm(symbols, 2, 4)


def test_malformed_models_and_lengths_raise():
    with pytest.raises(ValueError, match="rows of transmat must sum to 1"):
        DiscreteHMM(np.array([1.0, 0.0]), np.array([[0.5, 0.4], [0.5, 0.5]]), np.full((2, 2), 0.5))
    with pytest.raises(ValueError, match="shape"):
        DiscreteHMM(np.array([1.0]), np.array([[1.0]]), np.full((2, 2), 0.5))
    model = random_start(2, 3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="lengths"):
        model.log_likelihood(np.array([0, 1, 2]), lengths=[2, 2])
