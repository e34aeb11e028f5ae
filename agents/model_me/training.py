"""Training a person's HCS model: their control delay and steering deadband read off their runs, then
the presets' recipe with those settings.

:func:`estimated_settings` is the one place that reads a driver's settings off recordings (delay in
steps, the state history that covers it, deadband in rad, and notes on how they were read);
:func:`personal_agent` is the recipe of :mod:`agents.compare.recipes` with them: n_s = n_c = 2, all
n_r = 15 road points, tau = 1, at most :data:`agents.compare.recipes.HIDDEN_UNITS` hidden units - no
setting chosen per driver by hand.

An uncertain delay is covered rather than guessed (:func:`covering_history`): a delay read as D +/- u
steps gives the representation the delay D - m and n_s = 2 + 2 m state samples, m = ceil(2 u) - 1,
so that the states the driver may have acted on (D - m .. D + m steps back, and the sample before)
are all inputs; a delay read to the step (u = 0.5, every preset) keeps n_s = 2 and D. Without a
reading (the estimator's fallback) the delay is 0 and the history reaches :data:`FALLBACK_SPAN_STEPS`
further back. On the tuning drivers (:mod:`agents.tuning_drivers`) a model given delay 0 and n_s = 2
for a driver of delay 9 who decides every 4 steps braked to a standstill on 2 of 5 unseen roads; with
n_s = 12 it completed all 5 (docs, "Model yourself").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

from agents.imitation.hcs import HCSAgent
from hcs_gym.layout import DT_S
from hcs_gym.representation import InputRepresentation

if TYPE_CHECKING:
    from agents.imitation.estimation import DelayEstimate

HISTORY = 2
"""n_s = n_c of the representation (eq. 11) when the delay is read to the step."""
ROAD_POINTS = 15
"""n_r, the preview points in the representation."""
TAU = 1
"""tau: a decision every step."""
SPAN_UNCERTAINTIES = 2.0
"""An uncertain delay D +/- u is covered over D +/- (ceil(SPAN_UNCERTAINTIES u) - 1) steps."""
FALLBACK_SPAN_STEPS = 15
"""Without a delay reading the state history reaches this much further back (0.3 s at 50 Hz)."""


class PersonalSettings(NamedTuple):
    """What the recipe reads off a driver's recordings (:func:`estimated_settings`)."""

    delay_steps: int
    """The representation's delay."""
    state_history: int
    """n_s, the state samples (:func:`covering_history`)."""
    deadband_rad: float
    """The steering deadband."""
    notes: list[str]
    """How they were read."""


def covering_history(estimate: DelayEstimate) -> tuple[int, int]:
    """(delay steps, n_s) of a representation that covers the delay read as ``estimate`` (module
    docstring): (D, 2) for a delay read to the step, (0, 2 + FALLBACK_SPAN_STEPS) for the fallback."""
    if estimate.warning is not None:
        return 0, HISTORY + FALLBACK_SPAN_STEPS
    margin = max(math.ceil(SPAN_UNCERTAINTIES * estimate.uncertainty_steps) - 1, 0)
    low = max(estimate.steps - margin, 0)
    return low, HISTORY + estimate.steps + margin - low


def estimated_settings(episodes: Sequence[Any]) -> PersonalSettings:
    """The settings read off ``episodes`` (a driver's recordings): the delay by
    :func:`agents.imitation.estimation.estimate_delay` (its fallback, when the runs show no clear
    response, named in the notes) and the state history covering it (:func:`covering_history`), the
    deadband by :func:`~agents.imitation.estimation.estimate_deadband`."""
    from agents.imitation.estimation import estimate_deadband, estimate_delay

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the fallback is reported in the notes instead
        estimate = estimate_delay(list(episodes))
    deadband = estimate_deadband(list(episodes))
    delay, history = covering_history(estimate)
    notes = [f"control {estimate.describe()} ({estimate.steps * DT_S:.2f} s)"]
    if estimate.warning is not None:
        notes.append(f"warning: {estimate.warning}")
    if (delay, history) != (estimate.steps, HISTORY):
        notes.append(
            f"the model's inputs cover it: delay {delay} steps, {history} state samples "
            f"({delay}..{delay + history - 1} steps back)"
        )
    notes.append(f"steering deadband {deadband:.4f} rad (read off the steering changes)")
    return PersonalSettings(delay, history, deadband, notes)


def personal_representation(delay_steps: int, state_history: int = HISTORY) -> InputRepresentation:
    """The recipe's input representation with the driver's delay and n_s (module docstring)."""
    return InputRepresentation(n_s=state_history, n_c=HISTORY, n_r=ROAD_POINTS, tau=TAU, delay=delay_steps)


def personal_agent(
    delay_steps: int,
    deadband_rad: float,
    random_state: int = 0,
    hidden: int | None = None,
    state_history: int = HISTORY,
    **overrides: Any,
) -> HCSAgent:
    """An unfitted HCS model by the recipe with these settings; ``hidden`` caps the hidden units
    (default :data:`agents.compare.recipes.HIDDEN_UNITS`); ``overrides`` are further
    :class:`~agents.imitation.hcs.HCSAgent` keyword arguments."""
    if hidden is None:
        from agents.compare.recipes import HIDDEN_UNITS  # imports the comparison's RL baselines too

        hidden = HIDDEN_UNITS
    return HCSAgent(
        personal_representation(delay_steps, state_history),
        max_hidden_units=hidden,
        steer_deadband_rad=deadband_rad,
        random_state=random_state,
        **overrides,
    )


def train_personal_model(
    training: Sequence[Any],
    validation: Sequence[Any],
    random_state: int = 0,
    hidden: int | None = None,
    progress: bool = False,
) -> tuple[HCSAgent, list[str]]:
    """The person's model fitted on ``training`` with ``validation`` for its stopping rules, the
    settings estimated on both (:func:`estimated_settings`); and the notes."""
    settings = estimated_settings([*training, *validation])
    agent = personal_agent(
        settings.delay_steps,
        settings.deadband_rad,
        random_state,
        hidden,
        settings.state_history,
        verbose=progress,
    )
    agent.fit(list(training), validation=list(validation))
    rms = agent.training_["validation_rms"]
    notes = [
        *settings.notes,
        f"model: {agent.describe()}; validation e_RMS {rms[0] * 1e3:.2f} mrad, {rms[1]:.0f} N "
        f"({agent.training_['n_samples']} training samples)",
    ]
    return agent, notes
