"""A log's timing made regular: episodes split at time gaps, resampled by zero-order hold.

A log is cut into episodes wherever two consecutive samples are more than ``max_gap_s`` apart. Its
sample period is the median of the intervals inside the episodes (one period for the whole log, so
its episodes compare). Each episode is resampled onto the grid ``t_0 + k * period``, k = 0..K,
K = floor((t_last - t_0) / period): grid point k takes the last sample at or before it (zero-order
hold: a command holds until the next one). Commands u_0..u_{K-1} are held over the K periods the
episode spans; the K + 1 grid points carry the per-sample channels (speed, the source row), as an
env recording's T + 1 infos do. An episode shorter than one period (a lone sample) has no command.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from hcs_gym.recording.manifest import MAX_EPISODE_STEPS

_TOLERANCE = 1e-6
"""Share of a period by which a sample may miss its grid point (float rounding of the timestamps)."""


@dataclass(frozen=True)
class Resampled:
    """One episode on the regular grid: ``samples`` (K + 1,) the index into the log's samples each
    grid point holds (ascending), ``end_reason`` ``"time_gap"`` or ``"log_ended"``."""

    samples: np.ndarray
    end_reason: str

    @property
    def n_steps(self) -> int:
        """K, the number of commands."""
        return len(self.samples) - 1


def split_at_gaps(time_s: np.ndarray, max_gap_s: float) -> list[slice]:
    """The runs of samples with no interval over ``max_gap_s`` (strictly increasing ``time_s``)."""
    cuts = np.flatnonzero(np.diff(time_s) > max_gap_s) + 1
    bounds = [0, *cuts.tolist(), len(time_s)]
    return [slice(start, stop) for start, stop in itertools.pairwise(bounds)]


def median_period_s(time_s: np.ndarray, runs: list[slice]) -> float | None:
    """The median interval inside the runs, s; None when no run has two samples."""
    intervals = [np.diff(time_s[run]) for run in runs]
    joined = np.concatenate(intervals) if intervals else np.zeros(0)
    return float(np.median(joined)) if joined.size else None


def grid_steps(time_s: np.ndarray, run: slice, period_s: float) -> int:
    """K of one run: the whole periods between its first and last sample."""
    duration = time_s[run.stop - 1] - time_s[run.start]
    return int(np.floor(duration / period_s + _TOLERANCE))


def resample(time_s: np.ndarray, run: slice, period_s: float, end_reason: str) -> Resampled:
    """One run on the grid of ``period_s`` (zero-order hold); K checked against
    :data:`MAX_EPISODE_STEPS` (ValueError) before the grid is made."""
    n_steps = grid_steps(time_s, run, period_s)
    if n_steps > MAX_EPISODE_STEPS:
        raise ValueError(
            f"an episode of {n_steps} steps of {period_s:g} s is longer than {MAX_EPISODE_STEPS} steps"
        )
    local = time_s[run] - time_s[run.start]
    grid = np.arange(n_steps + 1) * period_s + _TOLERANCE * period_s
    held = np.searchsorted(local, grid, side="right") - 1
    return Resampled(held + run.start, end_reason)
