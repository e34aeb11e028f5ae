"""Aggregate statistics of driving: what a "traditional" classifier sees of a run (article, end of
"Model Validation": the Bayes classifier the similarity measure is compared with).

Per sample k = 0 .. T-2 of a run the study takes four signals: the longitudinal velocity v_eta (m/s),
the steering command delta (rad), the force command P_f (N), and the body-frame lateral acceleration
over step k (m/s^2) from the kinematic identity ``a_y = dv_xi/dt + v_eta * r``::

    a_y[k] = (v_xi[k+1] - v_xi[k]) / dt + (v_eta[k] r[k] + v_eta[k+1] r[k+1]) / 2

(the step's mean of dv_xi/dt is exact, the product term is the trapezoid rule; the env's
``info["lat_accel_mps2"]`` is the same quantity from the tyre forces; the RMS difference is within
1 % of its standard deviation on the shipped recordings). Aggregate statistics of a stretch of
samples (:data:`AGGREGATE_FEATURES`): mean and standard deviation of each signal, and the mean
absolute value of the three signed ones (steering, force, lateral acceleration; |v_eta| is v_eta).

:func:`window_features` cuts a run into consecutive non-overlapping windows (20 s = 1000 samples by
default) and gives each window's statistics, so a driver's three 2 km training runs give 9-15
samples instead of three; the remainder after the last full window is dropped, and a run shorter than
one window is one (short) window of its own, so every run can be classified.
"""

from __future__ import annotations

import numpy as np

from hcs_gym.similarity_study.runs import Run

SIGNALS = ("v_eta_mps", "steer_rad", "force_n", "lat_accel_mps2")
"""The per-sample signals the statistics summarise, in column order."""
SIGNED_SIGNALS = ("steer_rad", "force_n", "lat_accel_mps2")
"""Signals whose mean absolute value is a statistic of its own."""
AGGREGATE_FEATURES: tuple[str, ...] = (
    *(f"{s}_{stat}" for s in SIGNALS for stat in ("mean", "std")),
    *(f"{s}_abs_mean" for s in SIGNED_SIGNALS),
)
"""Names of the aggregate features, in the column order of :func:`aggregate_features`."""
DEFAULT_WINDOW_S = 20.0
"""Window length of :func:`window_features`, s."""

_V_XI, _V_ETA, _YAW_RATE, _STEER, _FORCE = range(5)
_SIGNED_COLUMNS = [SIGNALS.index(s) for s in SIGNED_SIGNALS]


def lateral_acceleration(states: np.ndarray, dt_s: float) -> np.ndarray:
    """(T - 1,) body-frame lateral acceleration (m/s^2) over each step, from (T, 3) states (module
    docstring)."""
    states = np.asarray(states, dtype=np.float64)
    v_xi, v_eta, r = states[:, _V_XI], states[:, _V_ETA], states[:, _YAW_RATE]
    centripetal = v_eta * r
    return np.diff(v_xi) / dt_s + 0.5 * (centripetal[:-1] + centripetal[1:])


def signals(trajectory: np.ndarray, dt_s: float) -> np.ndarray:
    """(T - 1, 4) samples of :data:`SIGNALS` of a (T, 5) trajectory (sample k: step k)."""
    trajectory = np.asarray(trajectory, dtype=np.float64)
    if trajectory.ndim != 2 or trajectory.shape[1] != 5 or trajectory.shape[0] < 2:
        raise ValueError(f"aggregate statistics need a (T >= 2, 5) trajectory, got shape {trajectory.shape}")
    rows = trajectory[:-1]
    return np.column_stack(
        [rows[:, _V_ETA], rows[:, _STEER], rows[:, _FORCE], lateral_acceleration(trajectory[:, :3], dt_s)]
    )


def aggregate_features(samples: np.ndarray) -> np.ndarray:
    """(..., n_features) statistics of (..., n, 4) signal samples over their second-last axis."""
    means = samples.mean(axis=-2)
    stds = samples.std(axis=-2)
    paired = np.stack([means, stds], axis=-1).reshape(*means.shape[:-1], 2 * len(SIGNALS))
    absolute = np.abs(samples[..., _SIGNED_COLUMNS]).mean(axis=-2)
    return np.concatenate([paired, absolute], axis=-1)


def window_steps(dt_s: float, window_s: float) -> int:
    """Samples per window: ``round(window_s / dt_s)``, at least 2."""
    if not (np.isfinite(window_s) and window_s > 0.0):
        raise ValueError(f"window length must be finite and > 0 s, got {window_s}")
    return max(2, round(window_s / dt_s))


def window_features(run: Run, window_s: float = DEFAULT_WINDOW_S) -> np.ndarray:
    """(n_windows, n_features) aggregate statistics of a run's consecutive windows (module docstring)."""
    samples = signals(run.trajectory, run.dt_s)
    width = window_steps(run.dt_s, window_s)
    n_windows = samples.shape[0] // width
    if n_windows == 0:
        return aggregate_features(samples)[None, :]
    return aggregate_features(samples[: n_windows * width].reshape(n_windows, width, len(SIGNALS)))
