"""Monitoring an apprentice's learning online (article eq. 39).

``p(t) = P(O_[t, t+w] | lambda_expert)``: the probability of the apprentice's last ``w`` symbols under
the expert's HMM. Normalised per symbol, ``p = P(O_window | lambda)^(1/w)`` (as eq. 12 normalises),
so values do not shrink with the window and compare across window lengths; rising p means the
apprentice's control looks more like the expert's.

Choices: the expert model is a fitted :class:`StochasticSimilarity` reference (its codebook, scaling
and smoothed HMM); a window cut out of a running trajectory starts from the expert chain's
stationary state distribution rather than its pi (which describes the start of an episode); p is
reported once the first ``w`` symbols exist, then after every new symbol (every ``frame / 2`` steps).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.checks import check_positive_int
from hcs_gym.similarity.measure import StochasticSimilarity
from hcs_gym.similarity.resample import same_period
from hcs_gym.similarity.trajectories import SampledTrajectory
from hcs_gym.similarity.wrapper import resolve_reference


def window_probabilities(expert: StochasticSimilarity, symbols: np.ndarray, window: int) -> np.ndarray:
    """Per-symbol p of every window of ``window`` symbols (offline; len(symbols) - window + 1 values)."""
    window = check_positive_int(window, "window")
    model = expert.reference_model_
    log_p = model.window_log_likelihoods(symbols, window, model.stationary_distribution())
    return np.exp(log_p / window)


class LearningMonitor:
    """Sliding-window p(t) of eq. (39) over an apprentice's running trajectory, for live plots.

    Args:
        expert: a fitted :class:`StochasticSimilarity` (or a saved file / expert trajectories).
        window_symbols: w, symbols per window (50 symbols span 16 + 8 * 49 = 408 samples, 8.2 s at 50 Hz).
        dt_s: duration of one sample, s (for the time axis); default and only accepted value: the
            expert measure's sample period (samples are framed online, at the measure's rate).

    Samples are (d,) rows in the expert's channel order (``expert.symboliser_.channels_``). Feed them
    with :meth:`update` (one step) or :meth:`extend` (many); read ``times_s`` and ``values`` (the p
    history) or draw :meth:`save_png`.
    """

    def __init__(self, expert: Any, window_symbols: int = 50, dt_s: float | None = None) -> None:
        self.expert = resolve_reference(expert)
        self.window_symbols = check_positive_int(window_symbols, "window_symbols")
        period = self.expert.symboliser_.sample_period_s_
        if dt_s is not None and not same_period(float(dt_s), period):
            raise ValueError(
                f"dt_s {dt_s} s differs from the expert measure's sample period {period} s; the monitor "
                "frames samples online at the measure's rate (resample them first)"
            )
        self.dt_s = period
        self._model = self.expert.reference_model_
        self._stationary = self._model.stationary_distribution()
        self.reset()

    def reset(self) -> None:
        """Forget the apprentice's trajectory and the p history."""
        self._samples: list[np.ndarray] = []
        self._n_samples = 0
        self._symbols: list[int] = []
        self.times_s: list[float] = []
        self.values: list[float] = []

    def update(self, sample: Any) -> float | None:
        """Add one (d,) sample (state then command); return the new p if a window just completed."""
        sample = np.asarray(sample, dtype=np.float64).reshape(-1)
        symboliser = self.expert.symboliser_
        if sample.size != symboliser.n_dims:
            raise ValueError(
                f"a sample of {sample.size} values, the expert has {symboliser.n_dims} channels "
                f"{symboliser.channels_}"
            )
        frame = self.expert.frame
        self._samples.append(sample)
        self._samples = self._samples[-frame:]
        self._n_samples += 1
        if self._n_samples < frame or (self._n_samples - frame) % (frame // 2):
            return None
        last_frame = SampledTrajectory(
            np.array(self._samples), symboliser.channels_, symboliser.sample_period_s_
        )
        self._symbols.append(int(symboliser.transform(last_frame)[0]))
        if len(self._symbols) < self.window_symbols:
            return None
        window = np.array(self._symbols[-self.window_symbols :], dtype=np.int64)
        log_p = self._model.window_log_likelihoods(window, self.window_symbols, self._stationary)[0]
        value = float(np.exp(log_p / self.window_symbols))
        self.times_s.append(self._n_samples * self.dt_s)
        self.values.append(value)
        return value

    def extend(self, samples: Any) -> np.ndarray:
        """Add a (n, d) block of samples; return the p values that completed in it."""
        samples = np.asarray(samples, dtype=np.float64)
        if samples.ndim != 2:
            raise ValueError(f"samples must be a (n, d) block, got shape {samples.shape}")
        new = [self.update(row) for row in samples]
        return np.array([value for value in new if value is not None], dtype=np.float64)

    def save_png(self, path: str | Path, title: str = "learning monitor p(t), eq. (39)") -> Path:
        """Plot the p history against time; returns the path."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(7, 3), dpi=100)
        ax.plot(self.times_s, self.values, lw=1.2)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"p per symbol (w = {self.window_symbols})")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return path
