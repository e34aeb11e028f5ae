"""Bring a trajectory to the measure's sample period: 16-sample frames only compare at one rate.

The ratio of the two rates is approximated by a fraction ``up / down`` with ``down <= 1000``
(exact for the usual rates: 50 Hz against 100, 60, 25 or 10 Hz); T samples become
``ceil(T * up / down)``:

* **command** channels by zero-order hold: output sample n holds input sample
  ``floor(n * down / up)``, so bang-bang commands stay sharp (no ringing, no values in between);
* **state** channels by polyphase filtering with an anti-alias FIR (``scipy.signal.resample_poly``,
  its default Kaiser window, edges extended by a straight line so a signal far from zero, a speed,
  does not dip at the ends).

Trajectories whose period equals the target (relative tolerance 1e-9) are returned unchanged.
"""

from __future__ import annotations

from fractions import Fraction
from math import ceil

import numpy as np
from scipy.signal import resample_poly

from hcs_gym.similarity.trajectories import STATE, SampledTrajectory, check_sample_period

MAX_DENOMINATOR = 1000
"""Largest ``down`` of the rational approximation of the rate ratio."""


def rate_ratio(from_period_s: float, to_period_s: float) -> tuple[int, int]:
    """(up, down): the new rate over the old, ``from_period_s / to_period_s``, as a small fraction."""
    ratio = Fraction(from_period_s / to_period_s).limit_denominator(MAX_DENOMINATOR)
    if ratio <= 0:
        raise ValueError(
            f"cannot resample from {from_period_s} s to {to_period_s} s: the ratio rounds to {ratio}"
        )
    return ratio.numerator, ratio.denominator


def same_period(first_s: float, second_s: float) -> bool:
    """Whether two sample periods are equal (relative tolerance 1e-9)."""
    return bool(np.isclose(first_s, second_s, rtol=1e-9, atol=0.0))


def resample(trajectory: SampledTrajectory, sample_period_s: float) -> SampledTrajectory:
    """``trajectory`` at ``sample_period_s`` (module docstring)."""
    sample_period_s = check_sample_period(sample_period_s)
    if same_period(trajectory.sample_period_s, sample_period_s):
        return trajectory
    up, down = rate_ratio(trajectory.sample_period_s, sample_period_s)
    values = trajectory.values
    n_out = ceil(values.shape[0] * up / down)
    out = np.empty((n_out, values.shape[1]))
    states = np.array([role == STATE for role in trajectory.channels])
    if states.any():
        out[:, states] = resample_poly(values[:, states], up, down, axis=0, padtype="line")[:n_out]
    if not states.all():
        held = np.minimum((np.arange(n_out) * down) // up, values.shape[0] - 1)
        out[:, ~states] = values[held][:, ~states]
    return SampledTrajectory(out, trajectory.channels, sample_period_s)
