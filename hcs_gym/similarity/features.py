"""Spectral pre-processing of trajectories: frames, Hamming+FFT PSD, sequency-ordered FWT PSD.

The article's signal-to-symbol conversion ("Signal-to-Symbol Conversion", before eq. 27) cuts every
dimension of a trajectory into frames of ``k = 16`` samples with 50 % overlap, takes a short-time FFT
(through a Hamming window) of state dimensions and a fast Walsh transform of command dimensions,
turns the coefficients into power spectral densities (PSD), scales each dimension's PSD vectors and
concatenates them into one feature vector per frame.

Choices where the article is silent (also in the README):

* **Full frames only.** A trajectory of ``t`` samples gives ``n = (t - k) // (k // 2) + 1`` frames
  (``t >= k``); the article's ``int(2t/k)`` also counts one partial frame at the end (20,000 samples
  give 2,499 frames here, 2,500 there).
* **FFT PSD**: periodic Hamming window (``scipy.signal.get_window("hamming", k)``), one-sided density
  ``|X_j|^2 / sum(w^2)`` with the interior bins doubled: ``k // 2 + 1 = 9`` bins for ``k = 16``, exactly
  ``scipy.signal.spectrogram(..., detrend=False, scaling="density", mode="psd")`` at ``fs = 1``. The
  frame mean is **not** removed: the DC bin carries the signal's level (speed, steady steering),
  which is part of a driving style.
* **Walsh PSD**: orthonormal sequency-ordered transform ``X = W x / sqrt(k)``; sequency ``j`` pairs
  ``cal(j)`` and ``sal(j)`` as in the Fourier case, giving ``k // 2 + 1 = 9`` bins for ``k = 16``:
  ``P_0 = X_0^2``, ``P_j = X_{2j-1}^2 + X_{2j}^2`` (``j = 1 .. k/2 - 1``), ``P_{k/2} = X_{k-1}^2``;
  they sum to the frame's energy (Parseval). No window.
* **Scaling**: one constant per dimension, ``c_d = sqrt(mean_frames ||PSD_d||^2)`` over the reference
  frames, so every dimension's scaled PSD vectors have unit mean squared norm on the reference and
  weigh equally in the quantiser's squared distance. A dimension whose reference PSD is identically
  zero gets ``c_d = 1`` (nothing to divide by) and a warning; its codewords are then all zero in that
  dimension, so it cannot change which codeword is nearest.
* PSDs square the signal, so they are blind to its sign (left and right turns, brake and throttle of
  equal size look alike) — a property of the article's method, kept.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.signal import get_window

Transform = Literal["fft", "fwt"]
TRANSFORMS: tuple[str, ...] = ("fft", "fwt")


def n_full_frames(n_samples: int, frame: int = 16) -> int:
    """Number of full ``frame``-sample frames with 50 % overlap in ``n_samples`` samples (0 if too short)."""
    hop = frame // 2
    return 0 if n_samples < frame else (n_samples - frame) // hop + 1


def check_frame(frame: int) -> int:
    """Validate a frame length: a power of two >= 2 (the Walsh transform needs it), returned as int."""
    if int(frame) != frame or frame < 2 or int(frame) & (int(frame) - 1):
        raise ValueError(f"frame must be a power of two >= 2 (the Walsh transform needs it), got {frame!r}")
    return int(frame)


def frames(signal: np.ndarray, frame: int = 16) -> np.ndarray:
    """Cut a 1-D signal into full frames of ``frame`` samples with 50 % overlap: shape (n_frames, frame).

    A read-only view, no copy. Raises ValueError when the signal is shorter than one frame.
    """
    frame = check_frame(frame)
    signal = np.asarray(signal, dtype=np.float64)
    if signal.ndim != 1:
        raise ValueError(f"frames() expects a 1-D signal, got shape {signal.shape}")
    if signal.shape[0] < frame:
        raise ValueError(f"signal of {signal.shape[0]} samples is shorter than one frame of {frame} samples")
    return sliding_window_view(signal, frame)[:: frame // 2]


def fft_psd(frames_: np.ndarray) -> np.ndarray:
    """One-sided Hamming-window PSD of each row of ``frames_`` (n, k): shape (n, k // 2 + 1).

    Equal to ``scipy.signal.spectrogram(x, fs=1, window="hamming", nperseg=k, noverlap=k // 2,
    detrend=False, scaling="density", mode="psd")`` (transposed), in units of signal^2 per cycle/sample.
    """
    k = frames_.shape[-1]
    window = get_window("hamming", k)
    spectrum = np.fft.rfft(frames_ * window, axis=-1)
    psd = (spectrum.real**2 + spectrum.imag**2) / np.sum(window**2)
    psd[..., 1 : (k + 1) // 2] *= 2.0  # one-sided: fold the negative frequencies (not DC, not Nyquist)
    return psd


def sequency_permutation(k: int) -> np.ndarray:
    """Indices ``p`` such that row ``p[s]`` of the natural-order (Sylvester) Hadamard matrix has sequency s.

    Row ``s`` in sequency order is natural row ``bit_reverse(gray(s))`` with ``gray(s) = s ^ (s >> 1)``.
    """
    k = check_frame(k)
    n_bits = k.bit_length() - 1
    s = np.arange(k)
    gray = s ^ (s >> 1)
    reversed_ = np.zeros_like(gray)
    for bit in range(n_bits):
        reversed_ |= ((gray >> bit) & 1) << (n_bits - 1 - bit)
    return reversed_


def _hadamard_butterfly(x: np.ndarray) -> np.ndarray:
    """Unnormalised fast Walsh–Hadamard transform along the last axis, natural (Sylvester) order."""
    k = x.shape[-1]
    lead = x.shape[:-1]
    y = np.array(x, dtype=np.float64, copy=True)
    h = 1
    while h < k:
        y = y.reshape(*lead, k // (2 * h), 2, h)
        a, b = y[..., 0, :], y[..., 1, :]
        y = np.stack((a + b, a - b), axis=-2)
        h *= 2
    return y.reshape(*lead, k)


def fwt(frames_: np.ndarray) -> np.ndarray:
    """Orthonormal fast Walsh transform of each row, sequency order: ``X = W x / sqrt(k)``, shape (n, k).

    ``W`` is ``scipy.linalg.hadamard(k)`` with its rows sorted by sequency (number of sign changes);
    the butterfly costs O(k log k) per frame.
    """
    k = check_frame(frames_.shape[-1])
    return _hadamard_butterfly(frames_)[..., sequency_permutation(k)] / np.sqrt(k)


def ifwt(coefficients: np.ndarray) -> np.ndarray:
    """Inverse of :func:`fwt`: ``x = W^T X / sqrt(k)`` (the Hadamard matrix is symmetric, ``H H = k I``)."""
    k = check_frame(coefficients.shape[-1])
    natural = np.empty_like(np.asarray(coefficients, dtype=np.float64))
    natural[..., sequency_permutation(k)] = coefficients
    return _hadamard_butterfly(natural) / np.sqrt(k)


def fwt_psd(frames_: np.ndarray) -> np.ndarray:
    """Sequency PSD of each row's Walsh transform: shape (n, k // 2 + 1), rows sum to the frame energy.

    Bin 0 is ``X_0^2``; bin j (1 <= j < k/2) joins ``cal(j)`` and ``sal(j)``: ``X_{2j-1}^2 + X_{2j}^2``;
    bin k/2 is ``X_{k-1}^2`` (``sal(k/2)``).
    """
    power = fwt(frames_) ** 2
    k = power.shape[-1]
    psd = np.empty((*power.shape[:-1], k // 2 + 1))
    psd[..., 0] = power[..., 0]
    psd[..., 1 : k // 2] = power[..., 1 : k - 1 : 2] + power[..., 2 : k - 1 : 2]
    psd[..., k // 2] = power[..., k - 1]
    return psd


_PSD = {"fft": fft_psd, "fwt": fwt_psd}


def check_transforms(transforms: Sequence[str], n_dims: int) -> tuple[str, ...]:
    """Validate one transform name ("fft" or "fwt") per trajectory dimension."""
    transforms = tuple(transforms)
    if len(transforms) != n_dims:
        raise ValueError(f"transforms names {len(transforms)} dimensions, the trajectory has {n_dims}")
    bad = [t for t in transforms if t not in TRANSFORMS]
    if bad:
        raise ValueError(f"transforms: unknown transform(s) {bad}; each dimension uses one of {TRANSFORMS}")
    return transforms


def psd_features(trajectory: np.ndarray, transforms: Sequence[str], frame: int = 16) -> np.ndarray:
    """Unscaled PSD features of a (T, d) trajectory: shape (n_frames, d, frame // 2 + 1).

    Dimension i uses ``transforms[i]`` ("fft" or "fwt"). Raises ValueError for non-finite samples,
    a wrong number of transforms or a trajectory shorter than one frame.
    """
    trajectory = np.asarray(trajectory, dtype=np.float64)
    if trajectory.ndim != 2:
        raise ValueError(f"a trajectory must be a (T, d) array, got shape {trajectory.shape}")
    transforms = check_transforms(transforms, trajectory.shape[1])
    if not np.all(np.isfinite(trajectory)):
        bad = np.argwhere(~np.isfinite(trajectory))[0]
        raise ValueError(f"trajectory holds NaN/inf samples (first at step {bad[0]}, dimension {bad[1]})")
    per_dim = [_PSD[name](frames(trajectory[:, i], frame)) for i, name in enumerate(transforms)]
    return np.stack(per_dim, axis=1)


def psd_scale(reference_psd: np.ndarray) -> np.ndarray:
    """One scale constant per dimension from reference PSD features (n_frames, d, bins): shape (d,).

    ``c_d = sqrt(mean over frames of ||PSD_d||^2)``; a dimension with an all-zero reference PSD gets 1.0
    (with a RuntimeWarning) instead of a division by zero.
    """
    scale = np.sqrt(np.mean(np.sum(reference_psd**2, axis=2), axis=0))
    silent = scale == 0.0
    if np.any(silent):
        warnings.warn(
            f"reference PSD is identically zero in dimension(s) {np.flatnonzero(silent).tolist()} "
            "(an all-zero signal); using scale 1.0 there, so those dimensions cannot affect the symbols",
            RuntimeWarning,
            stacklevel=2,
        )
        scale = np.where(silent, 1.0, scale)
    return scale


def scaled_features(psd: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Divide each dimension's PSD by its constant and concatenate per frame: shape (n_frames, d * bins)."""
    if psd.shape[1] != scale.shape[0]:
        raise ValueError(
            f"features have {psd.shape[1]} dimensions, the scaling was fitted on {scale.shape[0]}"
        )
    return (psd / scale[None, :, None]).reshape(psd.shape[0], -1)
