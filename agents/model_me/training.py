"""Training a person's HCS model: their control delay and steering deadband read off their runs, then
the presets' recipe with those settings.

:func:`estimated_settings` is the one place that reads a driver's settings off recordings (delay in
steps, deadband in rad, and notes on how they were read); :func:`personal_agent` is the recipe of
:mod:`agents.compare.recipes` with them: n_s = n_c = 2, all n_r = 15 road points, tau = 1, at most
:data:`agents.compare.recipes.HIDDEN_UNITS` hidden units - no setting chosen per driver by hand.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

from agents.imitation.hcs import HCSAgent
from hcs_gym.layout import DT_S
from hcs_gym.representation import InputRepresentation

HISTORY = 2
"""n_s = n_c of the representation (eq. 11)."""
ROAD_POINTS = 15
"""n_r, the preview points in the representation."""
TAU = 1
"""tau: a decision every step."""


def estimated_settings(episodes: Sequence[Any]) -> tuple[int, float, list[str]]:
    """(delay_steps, steering deadband rad, notes) read off ``episodes`` (a driver's recordings):
    the delay by :func:`agents.imitation.estimation.estimate_delay` (its fallback, when the runs show no
    clear response, named in the notes), the deadband by
    :func:`~agents.imitation.estimation.estimate_deadband`."""
    from agents.imitation.estimation import estimate_deadband, estimate_delay

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the fallback is reported in the notes instead
        estimate = estimate_delay(list(episodes))
    deadband = estimate_deadband(list(episodes))
    notes = [f"control {estimate.describe()} ({estimate.steps * DT_S:.2f} s)"]
    if estimate.warning is not None:
        notes.append(f"warning: {estimate.warning}")
    notes.append(f"steering deadband {deadband:.4f} rad (read off the steering changes)")
    return estimate.steps, deadband, notes


def personal_representation(delay_steps: int) -> InputRepresentation:
    """The recipe's input representation with the driver's delay (module docstring)."""
    return InputRepresentation(n_s=HISTORY, n_c=HISTORY, n_r=ROAD_POINTS, tau=TAU, delay=delay_steps)


def personal_agent(
    delay_steps: int, deadband_rad: float, random_state: int = 0, hidden: int | None = None, **overrides: Any
) -> HCSAgent:
    """An unfitted HCS model by the recipe with these settings; ``hidden`` caps the hidden units
    (default :data:`agents.compare.recipes.HIDDEN_UNITS`); ``overrides`` are further
    :class:`~agents.imitation.hcs.HCSAgent` keyword arguments."""
    if hidden is None:
        from agents.compare.recipes import HIDDEN_UNITS  # imports the comparison's RL baselines too

        hidden = HIDDEN_UNITS
    return HCSAgent(
        personal_representation(delay_steps),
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
    delay, deadband, notes = estimated_settings([*training, *validation])
    agent = personal_agent(delay, deadband, random_state, hidden, verbose=progress)
    agent.fit(list(training), validation=list(validation))
    rms = agent.training_["validation_rms"]
    notes.append(
        f"model: {agent.describe()}; validation e_RMS {rms[0] * 1e3:.2f} mrad, {rms[1]:.0f} N "
        f"({agent.training_['n_samples']} training samples)"
    )
    return agent, notes
