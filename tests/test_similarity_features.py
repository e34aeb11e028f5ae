"""Spectral features of hcs_gym.similarity: frames, Hamming FFT PSD, sequency FWT PSD, scaling."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from hcs_gym.similarity.features import (
    fft_psd,
    frames,
    fwt,
    fwt_psd,
    ifwt,
    n_full_frames,
    psd_features,
    psd_scale,
    scaled_features,
    sequency_permutation,
)
from hcs_gym.similarity.trajectories import ENV_CHANNELS, transforms_of


def sequency_ordered_hadamard(k: int) -> np.ndarray:
    """scipy's Sylvester Hadamard matrix, rows sorted by their number of sign changes."""
    hadamard = scipy.linalg.hadamard(k)
    sign_changes = np.count_nonzero(np.diff(hadamard, axis=1), axis=1)
    assert sorted(sign_changes) == list(range(k))
    return hadamard[np.argsort(sign_changes)]


def test_full_frames_only_with_half_overlap():
    assert n_full_frames(20_000, 16) == 2_499  # the article's int(2t/k) = 2,500 counts a partial frame
    assert n_full_frames(16, 16) == 1
    assert n_full_frames(23, 16) == 1
    assert n_full_frames(24, 16) == 2
    assert n_full_frames(15, 16) == 0
    signal = np.arange(40.0)
    cut = frames(signal, 16)
    assert cut.shape == (n_full_frames(40, 16), 16)
    np.testing.assert_array_equal(cut[:, 0], np.arange(0, 25, 8))
    np.testing.assert_array_equal(cut[1], signal[8:24])


@pytest.mark.parametrize("k", [2, 4, 8, 16, 32, 64])
def test_fwt_matches_sequency_ordered_hadamard_and_inverts(k):
    rng = np.random.default_rng(k)
    x = rng.normal(size=(7, k))
    expected = x @ sequency_ordered_hadamard(k).T / np.sqrt(k)
    np.testing.assert_allclose(fwt(x), expected, atol=1e-12)
    np.testing.assert_allclose(ifwt(fwt(x)), x, atol=1e-12)
    np.testing.assert_allclose(fwt(ifwt(x)), x, atol=1e-12)
    hadamard = scipy.linalg.hadamard(k)
    np.testing.assert_array_equal(hadamard[sequency_permutation(k)], sequency_ordered_hadamard(k))


def test_walsh_psd_bins_pair_cal_and_sal_and_keep_the_energy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 16))
    coefficients = fwt(x)
    psd = fwt_psd(x)
    assert psd.shape == (50, 9)
    np.testing.assert_allclose(psd.sum(axis=1), np.sum(x**2, axis=1))  # Parseval
    np.testing.assert_allclose(psd[:, 0], coefficients[:, 0] ** 2)
    np.testing.assert_allclose(psd[:, 3], coefficients[:, 5] ** 2 + coefficients[:, 6] ** 2)
    np.testing.assert_allclose(psd[:, 8], coefficients[:, 15] ** 2)
    # a square wave of sequency 2 (two full periods in the frame) puts all its power in bin 2
    square = np.tile(np.repeat([1.0, -1.0], 4), 2)[None, :]
    np.testing.assert_allclose(fwt_psd(square)[0], np.eye(9)[2] * 16.0, atol=1e-12)


def test_fft_psd_equals_scipy_spectrogram():
    rng = np.random.default_rng(1)
    signal = rng.normal(size=1_000) + 3.0
    _, _, expected = scipy.signal.spectrogram(
        signal, fs=1.0, window="hamming", nperseg=16, noverlap=8, detrend=False, scaling="density", mode="psd"
    )
    np.testing.assert_allclose(fft_psd(frames(signal, 16)), expected.T, rtol=1e-12, atol=1e-14)


def test_transforms_follow_the_channel_roles_fft_for_states_fwt_for_commands():
    assert transforms_of(ENV_CHANNELS) == ("fft", "fft", "fft", "fwt", "fwt")
    assert transforms_of(("command", "command")) == ("fwt", "fwt")


def test_constant_signals_never_divide_by_zero():
    trajectory = np.column_stack([np.full(200, 2.0), np.zeros(200), np.full(200, -3.0)])
    psd = psd_features(trajectory, ("fft", "fwt", "fwt"))
    assert psd.shape == (n_full_frames(200), 3, 9)
    # a non-zero constant keeps its level: the Walsh PSD only in bin 0, the Hamming-windowed FFT PSD in
    # bins 0 and 1 (the periodic Hamming window's spectrum is confined to bins 0 and +-1)
    assert np.all(psd[:, 2, 1:] < 1e-20) and np.allclose(psd[:, 2, 0], 16 * 9.0)
    assert np.all(psd[:, 0, 2:] < 1e-20) and np.all(psd[:, 0, :2] > 0)
    with pytest.warns(RuntimeWarning, match="identically zero in dimension"):
        scale = psd_scale(psd)
    assert scale[1] == 1.0 and np.all(np.isfinite(scale)) and np.all(scale > 0)
    features = scaled_features(psd, scale)
    assert np.all(np.isfinite(features))
    np.testing.assert_allclose(np.mean(np.sum(features[:, :9] ** 2, axis=1)), 1.0)  # unit mean square norm


@pytest.mark.parametrize(
    ("trajectory", "transforms", "message"),
    [
        (np.zeros((15, 2)), ("fft", "fwt"), "shorter than one frame"),
        (np.zeros(100), ("fft",), r"\(T, d\) array"),
        (np.zeros((100, 2)), ("fft",), "transforms names 1 dimensions"),
        (np.zeros((100, 2)), ("fft", "dct"), "unknown transform"),
        (np.where(np.arange(200)[:, None] == 57, np.nan, 1.0) * np.ones((200, 2)), ("fft", "fwt"), "step 57"),
        (np.full((100, 1), np.inf), ("fft",), "NaN/inf"),
    ],
)
def test_bad_trajectories_raise_clear_errors(trajectory, transforms, message):
    with pytest.raises(ValueError, match=message):
        psd_features(trajectory, transforms)


def test_frame_must_be_a_power_of_two():
    with pytest.raises(ValueError, match="power of two"):
        frames(np.zeros(100), 12)
