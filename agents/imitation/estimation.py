"""A driver's control delay and steering deadband read off its recordings, for any driver.

:func:`estimate_delay` gives the eq. (11) ``delay`` of an input representation with tau = 1: the
number of steps D such that the command u_{k+D} is decided from the observation o_k (a
:class:`~agents.scripted.HumanLikeDriver`'s ``delay_steps``; docs, "Reading a driver's delay and
deadband off the data"), by the driver's answer to perturbation pulses.

In perturbed recordings (``intended_commands`` stored) the pulses p = applied - intended steering
are exogenous (except where the applied steering is clipped at the limit: those steps count as no
edge): no driver can see a pulse begun at step k before o_{k+1}, so a driver of delay D
first answers it at step k + 1 + D. The intended steering's change is regressed on its own last
:data:`AR_STEPS` changes and on the pulse edges (changes of p) 0 .. :data:`MAX_LAG_STEPS` steps
before - an ARX model: the AR terms whiten the driver's smooth steering, so the pulse terms'
t-statistics are honest - and the first lag j >= 1 whose |t| reaches :data:`Z_CRITICAL` is the
onset: D = j - 1. It reads only the steering (keyboard ramps and abrupt corrections alike), not the
first change after reset (for a person, the first key press).

A response that grows from its onset (a driver who steers on where the road lies ahead rather than
on the yaw rate, or whose hands lag) stays below :data:`Z_CRITICAL` for its first lags, so the first
strong lag j* comes late. For a driver who decides every step (T = 1) the onset is therefore
extrapolated back: ``b_j = c_1 [j > D] + c_2 (j - D)_+ + c_3 (j - D)_+^2`` (a step, a ramp and a
parabola from D + 1) is fitted to the pulse coefficients of lags 1 .. j* +
:data:`ONSET_WINDOW_STEPS`, weighted by their standard errors, over D = 0 .. j* - 1; the best D is
the delay and half the range of the D whose weighted squared error is within
:data:`ONSET_CHI2_MARGIN` of the best is its uncertainty (at least half a step). A sharp answer (the
presets') fits a step at D = j* - 1, the first strong lag's reading. On the tuning drivers
(:mod:`agents.tuning_drivers`) it shortens, but does not remove, the late reading of slowly growing
answers (docs, "Reading a driver's delay and deadband off the data").

A driver who holds each decision for T steps (:func:`hold_steps`: the commonest run of unchanged
commands) answers a pulse at the first decision after k + 1 + D, i.e. 0 .. T - 1 steps late: the
onset is corrected by (T - 1)/2. When the decisions fall on one phase of a T-step clock counted
from the episode's start (a driver who starts deciding once its first perception has passed, as
the scripted presets do), D is the value of that phase nearest the corrected onset.

Without a clear answer (no lag with |t| >= :data:`Z_CRITICAL`, or no perturbed episode) a
UserWarning says so and :data:`FALLBACK_DELAY_STEPS` is used. Unperturbed closed-loop recordings do
not pin the delay: a least-squares fit of the steering on the road ahead at each lag is nearly flat
on the presets' clean runs (docs), so the delay is not guessed from them.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from agents.imitation.demonstrations import EpisodeSource, load_episodes, steer_deadband
from hcs_gym.layout import STEER_LIMIT_RAD
from hcs_gym.representation import EpisodeLike

MAX_LAG_STEPS = 60
"""Longest delay looked for, steps (1.2 s at 50 Hz)."""
AR_STEPS = 10
"""Past steering changes in the perturbation-response model (0.2 s)."""
Z_CRITICAL = 4.0
"""|t| a response must reach to count (about 1 in 16,000 by chance for one lag)."""
FALLBACK_DELAY_STEPS = 0
"""The delay used when the recordings show no clear response (the representation's default)."""
PULSE_THRESHOLD_RAD = 1e-5
"""Smallest change of applied - intended steering taken as a pulse edge (below: float32 rounding)."""
ONSET_WINDOW_STEPS = 10
"""Lags past the first strong one on which the growing answer is extrapolated back to its onset."""
ONSET_CHI2_MARGIN = 4.0
"""Weighted squared error above the best onset's within which an onset is still plausible (about 2 sigma)."""
REGULAR_SHARE = 0.95
"""Share of decisions on one phase of the hold clock for it to count as a clock."""


@dataclass(frozen=True)
class DelayEstimate:
    """A driver's delay read off its recordings (module docstring).

    ``steps``: the representation's ``delay``; ``uncertainty_steps``: its standard uncertainty
    (onset resolution, the extrapolated onset's plausible range and, for a held driver without a
    clock, the spread over the hold);
    ``method``: "perturbation response", "least squares" or "fallback"; ``peak_quality``: the
    response's strength in standard errors (|t| of the onset, or the best lag's margin below the
    median residual) - at least :data:`Z_CRITICAL` unless the fallback was used; ``hold_steps``: the
    decision hold T; ``clocked``: whether the decisions fall on one phase of a T-step clock;
    ``warning``: why the fallback was used, else None.
    """

    steps: int
    uncertainty_steps: float
    method: str
    peak_quality: float
    hold_steps: int = 1
    clocked: bool = False
    warning: str | None = None

    def describe(self) -> str:
        """One line: ``delay 8 steps (+/- 0.5, perturbation response, |t| 35.8; decisions held 2 steps)``."""
        hold = f"; decisions held {self.hold_steps} steps" if self.hold_steps > 1 else ""
        if self.warning is not None:
            return f"delay {self.steps} steps (fallback: no clear answer to perturbations{hold})"
        return (
            f"delay {self.steps} steps (+/- {self.uncertainty_steps:.1f}, {self.method}, "
            f"quality {self.peak_quality:.1f}{hold})"
        )


def _steering(episode: EpisodeLike) -> tuple[np.ndarray, np.ndarray]:
    """(intended or applied commands (T, 2), applied commands (T, 2)), float64."""
    applied = np.asarray(episode.commands, dtype=np.float64)
    intended = getattr(episode, "intended_commands", None)
    return (applied if intended is None else np.asarray(intended, dtype=np.float64)), applied


def _decision_steps(commands: np.ndarray) -> np.ndarray:
    """Steps k >= 1 whose command differs from step k - 1's."""
    return np.flatnonzero(np.any(np.diff(commands, axis=0) != 0.0, axis=1)) + 1


def hold_steps(episodes: Sequence[EpisodeLike]) -> tuple[int, bool, int]:
    """(T, clocked, phase): the commonest number of steps between decisions (changes of the
    intended command), whether at least :data:`REGULAR_SHARE` of the decisions fall on one phase of
    a T-step clock counted from each episode's start, and that phase (0 .. T - 1)."""
    runs, steps = [], []
    for episode in episodes:
        decided = _decision_steps(_steering(episode)[0])
        runs.append(np.diff(decided))
        steps.append(decided)
    gaps = np.concatenate(runs) if runs else np.zeros(0, np.int64)
    if gaps.size == 0:
        return 1, False, 0
    hold = int(np.bincount(gaps).argmax())
    if hold <= 1:
        return 1, False, 0
    phases = np.bincount(np.concatenate(steps) % hold, minlength=hold)
    phase = int(phases.argmax())
    return hold, bool(phases[phase] >= REGULAR_SHARE * phases.sum()), phase


@dataclass(frozen=True)
class _Response:
    """The pulse coefficients b_j (lags 0 .. MAX_LAG_STEPS), their standard errors, the first lag
    whose |t| reaches Z_CRITICAL and that |t|."""

    coef: np.ndarray
    se: np.ndarray
    strong: int
    quality: float


def _pulse_response(episodes: Sequence[EpisodeLike]) -> _Response | None:
    """The intended steering's answer to the steering pulses (module docstring), or None when no
    episode is perturbed or no lag 1 .. MAX_LAG_STEPS reaches Z_CRITICAL."""
    first = max(MAX_LAG_STEPS, AR_STEPS)
    n_terms = MAX_LAG_STEPS + 1 + AR_STEPS
    gram, moment, total, count, pulsed = np.zeros((n_terms, n_terms)), np.zeros(n_terms), 0.0, 0, False
    for episode in episodes:
        if getattr(episode, "intended_commands", None) is None:
            continue
        intended, applied = _steering(episode)
        pulse = np.diff(applied[:, 0] - intended[:, 0], prepend=0.0)
        clipped = np.abs(applied[:, 0]) >= STEER_LIMIT_RAD - PULSE_THRESHOLD_RAD
        pulse[(np.abs(pulse) < PULSE_THRESHOLD_RAD) | clipped | np.r_[False, clipped[:-1]]] = 0.0
        change = np.diff(intended[:, 0], prepend=intended[0, 0])
        n = change.size
        if n <= first or not np.any(pulse):
            continue
        pulsed = True
        X = np.column_stack(
            [pulse[first - j : n - j] for j in range(MAX_LAG_STEPS + 1)]
            + [change[first - i : n - i] for i in range(1, AR_STEPS + 1)]
        )
        y = change[first:]
        gram += X.T @ X
        moment += X.T @ y
        total += float(y @ y)
        count += y.size
    if not pulsed or count <= n_terms:
        return None
    inverse = np.linalg.pinv(gram)
    coef = inverse @ moment
    residual = max(total - float(coef @ moment), 0.0) / (count - n_terms)
    se = np.sqrt(np.maximum(np.diag(inverse)[: MAX_LAG_STEPS + 1] * residual, 1e-300))
    t = np.abs(coef[: MAX_LAG_STEPS + 1]) / se
    t[0] = 0.0  # a pulse begun at step k is first seen in o_{k+1}
    strong = np.flatnonzero(t >= Z_CRITICAL)
    if not strong.size:
        return None
    return _Response(coef[: MAX_LAG_STEPS + 1], se, int(strong[0]), float(t[strong[0]]))


def extrapolated_onset(coef: np.ndarray, se: np.ndarray, strong: int) -> tuple[int, float]:
    """(D, uncertainty in steps): the last silent lag of an answer that grows from lag D + 1, by the
    hinge fit of the module docstring on lags 1 .. ``strong`` + ONSET_WINDOW_STEPS (``strong``: the
    first lag whose |t| reaches Z_CRITICAL; ``coef``, ``se``: the pulse coefficients by lag)."""
    lags = np.arange(1, min(strong + ONSET_WINDOW_STEPS, coef.size - 1) + 1)
    weight = 1.0 / se[lags]
    target = coef[lags] * weight
    errors = []
    for silent in range(strong):
        ramp = np.maximum(lags - silent, 0).astype(np.float64)
        design = np.column_stack([lags > silent, ramp, ramp**2]).astype(np.float64)
        design *= weight[:, None]
        fit, *_ = np.linalg.lstsq(design, target, rcond=None)
        errors.append(float(np.sum((target - design @ fit) ** 2)))
    error = np.asarray(errors)
    plausible = np.flatnonzero(error <= error.min() + ONSET_CHI2_MARGIN)
    return int(error.argmin()), max(0.5, (plausible.max() - plausible.min()) / 2.0)


def estimate_delay(episodes: EpisodeSource | Iterable[EpisodeSource]) -> DelayEstimate:
    """The representation's delay (steps, tau = 1) read off a driver's recordings, with its
    uncertainty (module docstring); episodes or dataset paths. Warns (UserWarning) and returns
    :data:`FALLBACK_DELAY_STEPS` when the recordings show no clear response."""
    loaded = load_episodes(episodes)
    hold, clocked, phase = hold_steps(loaded)
    response = _pulse_response(loaded)
    if response is None:
        message = (
            f"no clear delay in the recordings: the intended steering answers no perturbation pulse "
            f"(|t| < {Z_CRITICAL:g} at every lag, or no perturbed episode with intended commands); "
            f"using delay {FALLBACK_DELAY_STEPS} - record perturbed runs to measure it"
        )
        warnings.warn(message, UserWarning, stacklevel=2)
        return DelayEstimate(FALLBACK_DELAY_STEPS, float("nan"), "fallback", 0.0, hold, clocked, message)
    onset, quality = response.strong, response.quality
    centre = onset - 1 - (hold - 1) / 2.0
    if hold == 1:
        steps, uncertainty = extrapolated_onset(response.coef, response.se, onset)
    elif clocked:
        steps = phase + hold * int(np.round((centre - phase) / hold))
        uncertainty = 0.5
    else:
        steps = int(np.round(centre))
        uncertainty = float(np.sqrt(0.25 + (hold * hold - 1) / 12.0))  # onset step, uniform over the hold
    return DelayEstimate(max(steps, 0), uncertainty, "perturbation response", quality, hold, clocked)


def estimate_deadband(episodes: EpisodeSource | Iterable[EpisodeSource]) -> float:
    """The steering deadband (rad) read off a driver's recordings:
    :func:`agents.imitation.demonstrations.steer_deadband`."""
    return steer_deadband(episodes)
