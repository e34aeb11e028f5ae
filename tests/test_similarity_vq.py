"""LBG vector quantiser: monotone distortion, quality against scipy's k-means, seeding, bad input."""

import numpy as np
import pytest
from scipy.cluster.vq import kmeans2

from hcs_gym.similarity.symbolise import Symboliser
from hcs_gym.similarity.synthetic import AGGRESSIVE, CALM, synthetic_trajectory
from hcs_gym.similarity.vq import Codebook, lbg, nearest_codeword


@pytest.fixture(scope="module")
def driving_features() -> np.ndarray:
    """Scaled PSD features (about 1,250 x 45) of a driving-like trajectory."""
    symboliser = Symboliser(codebook_size=2, random_state=0).fit(synthetic_trajectory(10_000, CALM, 0))
    return symboliser.features(synthetic_trajectory(10_000, AGGRESSIVE, 1))


@pytest.fixture(scope="module")
def mixture() -> np.ndarray:
    """16 Gaussian clusters in 6 dimensions."""
    rng = np.random.default_rng(0)
    centres = rng.uniform(-5, 5, (16, 6))
    return np.concatenate([rng.normal(centre, 1.0, (100, 6)) for centre in centres])


def mean_distortion(vectors: np.ndarray, codewords: np.ndarray) -> float:
    return float(np.mean(np.min(np.sum((vectors[:, None] - codewords[None]) ** 2, axis=2), axis=1)))


@pytest.mark.parametrize("size", [1, 2, 8, 64])
def test_distortion_never_increases(driving_features, size):
    codebook = lbg(driving_features, size, random_state=3)
    history = np.array(codebook.distortion_history)
    assert codebook.size == size
    assert np.all(np.diff(history) <= 1e-12 * history[0])
    np.testing.assert_allclose(history[-1], mean_distortion(driving_features, codebook.codewords), rtol=1e-10)
    np.testing.assert_allclose(
        history[0], np.mean(np.sum((driving_features - driving_features.mean(0)) ** 2, 1))
    )


@pytest.mark.parametrize("data", ["driving_features", "mixture"])
@pytest.mark.parametrize("size", [8, 32, 128])
def test_no_worse_than_scipy_kmeans2(request, data, size):
    vectors = request.getfixturevalue(data)
    ours = [lbg(vectors, size, random_state=seed).distortion_history[-1] for seed in range(3)]
    theirs = []
    for seed in range(3):
        codewords, _ = kmeans2(vectors, size, minit="++", seed=seed)
        theirs.append(mean_distortion(vectors, codewords))
    assert np.mean(ours) <= np.mean(theirs)


def test_seeded_and_deterministic(driving_features):
    first = lbg(driving_features, 16, random_state=7)
    again = lbg(driving_features, 16, random_state=7)
    np.testing.assert_array_equal(first.codewords, again.codewords)
    assert first.distortion_history == again.distortion_history


def test_quantise_returns_nearest_codeword(driving_features):
    codebook = lbg(driving_features, 32, random_state=0)
    symbols = codebook.quantise(driving_features)
    brute = np.argmin(np.sum((driving_features[:, None] - codebook.codewords[None]) ** 2, axis=2), axis=1)
    np.testing.assert_array_equal(symbols, brute)
    assert symbols.dtype == np.int64 and symbols.min() >= 0 and symbols.max() < 32
    np.testing.assert_allclose(
        nearest_codeword(driving_features, codebook.codewords)[1].mean(),
        codebook.distortion(driving_features),
    )


def test_stops_splitting_when_every_vector_is_a_codeword():
    vectors = np.repeat(np.eye(3), 10, axis=0)
    with pytest.warns(RuntimeWarning, match="only 3 distinct"):
        codebook = lbg(vectors, 128, random_state=0)
    assert codebook.size == 3  # the 3 distinct vectors, each once: zero distortion
    assert codebook.distortion_history[-1] == 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="power of two"):
        lbg(np.zeros((10, 2)), 12)
    with pytest.raises(ValueError, match="NaN/inf"):
        lbg(np.full((10, 2), np.nan), 2)
    with pytest.raises(ValueError, match=r"\(n, D\)"):
        lbg(np.zeros(10), 2)
    with pytest.raises(ValueError, match="3 components"):
        Codebook(np.zeros((2, 2))).quantise(np.zeros((4, 3)))
