"""Training a person's HCS model: their control delay and steering deadband read off their runs, then
the presets' recipe with those settings, its command history checked in closed loop.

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

An uncertain reading can also be wrong, and the fallback is only a guess, so those settings are
checked in closed loop (:func:`choose_settings`; a delay read to the step is kept unchecked): the
estimate's (delay, n_s) and the windows of
:data:`CANDIDATE_DELAYS_STEPS` (each delay d with n_s = :data:`CANDIDATE_HISTORY`, together covering
0 .. 25 steps back, 0.5 s) are each trained with the final model's size (at most 10 hidden units)
and the input selection's other search settings, and driven on :data:`CHECK_ROADS` new roads under
the conditions of the driver's clean runs (their start speeds, env and road lengths; never the roads
trained on); the value is the selection's penalised objective (sigma against the clean runs minus
the share of roads not completed, :func:`agents.selection.evaluation.penalised`). The estimate
stands unless a window beats it by more than :data:`CHOICE_MARGIN` - a margin only for a real
reading; the fallback has none. Chosen on the presets and the tuning drivers (docs, "Model
yourself").

The command history n_c = 2 can be a shortcut: for a driver whose commands change smoothly, the
best open-loop fit is "repeat the last command" (causal confusion, de Haan et al. 2019), and in
closed loop such a model brakes to a standstill or lets its steering run away. So every model is
checked (:func:`choose_command_history`): n_c = 2 and n_c = 0 at the settings chosen above, trained
and driven the same way; n_c = 0 replaces 2 only if better by more than :data:`CHOICE_MARGIN`. The
choices and the margin (the delay check's) were set before any run; the check first drove the roads
trained on, then new roads, and its models had 5 hidden units (the search's), then the final
model's size - the docs ("Model yourself") tell what each showed, and on which drivers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from functools import partial
from typing import TYPE_CHECKING, Any, NamedTuple

from agents.imitation.hcs import HCSAgent
from agents.model_me.split import is_perturbed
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
EXACT_UNCERTAINTY_STEPS = 0.5
"""A delay read with at most this uncertainty (the onset's resolution) is read to the step: the
recipe keeps it and n_s = 2 and does not check it in closed loop."""
FALLBACK_SPAN_STEPS = 15
"""Without a delay reading the state history reaches this much further back (0.3 s at 50 Hz)."""
CANDIDATE_DELAYS_STEPS = (0, 5, 10, 15, 20)
"""Delays of the windows :func:`choose_settings` checks beside the estimate (0 .. 0.4 s)."""
CANDIDATE_HISTORY = 6
"""n_s of each window: delay d covers d .. d + 5 steps back, so the windows tile 0 .. 25 steps."""
COMMAND_HISTORY_CHOICES = (HISTORY, 0)
"""n_c values :func:`choose_command_history` checks: the recipe's first, then none."""
CHECK_ROADS = 5
"""How many new roads a checked model drives (a road not completed costs 0.2 of the value)."""
CHECK_ROAD_SEED = 8000
"""The checks' random roads start here: apart from the recordings' (100 .. 302, a person's 300 on),
the unseen roads (5000 on), the skill optimisation's training (6000 on) and selection roads (7000 on)."""
CHOICE_MARGIN = 0.1
"""How much better (in the penalised objective) a window must be to replace a real delay reading:
about two training seeds' spread of sigma, under a third of one road of three not completed."""

MapValues = Callable[[Callable[[Any], Any], Sequence[Any]], Sequence[Any]]
"""``map_values(fn, items) -> [fn(item) ...]`` in item order (e.g. :func:`hcs_gym.distributed.map_tasks`)."""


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
    delay_uncertainty_steps: float = 0.5
    """The reading's standard uncertainty, steps; NaN when the estimator fell back (no clear answer
    to the perturbations)."""
    command_history: int = HISTORY
    """n_c, the command samples (:func:`choose_command_history`)."""

    @property
    def delay_read(self) -> bool:
        """Whether the delay was read at all (not the fallback)."""
        return not math.isnan(self.delay_uncertainty_steps)

    @property
    def delay_exact(self) -> bool:
        """Whether the delay was read to the step (uncertainty at most :data:`EXACT_UNCERTAINTY_STEPS`)."""
        return self.delay_read and self.delay_uncertainty_steps <= EXACT_UNCERTAINTY_STEPS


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
    uncertainty = estimate.uncertainty_steps if estimate.warning is None else math.nan
    return PersonalSettings(delay, history, deadband, notes, uncertainty)


class Candidate(NamedTuple):
    """One (delay, n_s, n_c) that :func:`choose_settings` or :func:`choose_command_history` checked,
    and what its model did."""

    delay_steps: int
    state_history: int
    value: float
    sigma: float
    completion: float
    command_history: int = HISTORY

    def describe(self) -> str:
        """'delay D n_s S n_c C: value (sigma, completion)'."""
        return (
            f"delay {self.delay_steps} n_s {self.state_history} n_c {self.command_history}: "
            f"{self.value:.3f} (sigma {self.sigma:.3f}, completion {self.completion:.0%})"
        )


Window = tuple[int, int, int]
"""(delay steps, n_s, n_c) of a representation to check."""


def candidate_windows(estimated: tuple[int, int]) -> list[Window]:
    """(delay, n_s, n_c) to check: the ``estimated`` (delay, n_s) first, then the windows not equal
    to it, all with n_c = :data:`HISTORY`."""
    windows = [(delay, CANDIDATE_HISTORY) for delay in CANDIDATE_DELAYS_STEPS]
    return [(*window, HISTORY) for window in [estimated, *[w for w in windows if w != estimated]]]


def _evaluate_window(problem: Any, window: Window) -> Any:
    from agents.selection.evaluation import evaluate_point

    delay, state_history, command_history = window
    point = {
        "n_s": state_history,
        "n_c": command_history,
        "tau": TAU,
        "delay": delay,
        "pedal_output": "continuous",
    }
    return evaluate_point(problem, point)


def checked_candidates(
    training: Sequence[Any],
    clean_runs: Sequence[Any],
    windows: Sequence[Window],
    hidden: int | None,
    map_values: MapValues | None,
) -> list[Candidate]:
    """Each window trained on ``training`` as the final model will be - at most the recipe's hidden
    units (:data:`agents.compare.recipes.HIDDEN_UNITS`, or ``hidden``), the input selection's other
    search settings - driven on :data:`CHECK_ROADS` new roads under the conditions of ``clean_runs``
    and scored against those runs by the selection's penalised objective; ``map_values`` runs them
    (default: one after another)."""
    from agents.selection.evaluation import SearchSettings, make_problem, penalised

    if not clean_runs:
        raise ValueError("the closed-loop check needs at least one clean run (without perturbation)")
    search = SearchSettings(piece_m=None, hidden_units=recipe_hidden_units(hidden))
    problem = make_problem(list(training), list(clean_runs), search, (CHECK_ROADS, CHECK_ROAD_SEED))
    evaluate = partial(_evaluate_window, problem)
    results = (map_values or (lambda fn, items: [fn(item) for item in items]))(evaluate, list(windows))
    return [
        Candidate(delay, state_history, penalised(result), result.sigma, result.completion, command_history)
        for (delay, state_history, command_history), result in zip(windows, results, strict=True)
    ]


def choose_settings(
    training: Sequence[Any],
    clean_runs: Sequence[Any],
    settings: PersonalSettings,
    hidden: int | None = None,
    map_values: MapValues | None = None,
) -> tuple[PersonalSettings, list[Candidate]]:
    """``settings`` (from :func:`estimated_settings`) checked in closed loop against the windows
    (module docstring): models trained on ``training`` are driven on new roads like ``clean_runs``
    (recorded episodes without perturbation) and scored against them.
    ``hidden`` caps the hidden units (default: the recipe's); ``map_values`` runs the evaluations
    (default: one after another in this process). Returns the settings to train with - ``settings``
    or a window, with a note - and every candidate's figures (none when the delay was read to the
    step: such a reading is kept unchecked)."""
    if settings.delay_exact:
        note = "the delay was read to the step: not checked in closed loop"
        return settings._replace(notes=[*settings.notes, note]), []
    windows = candidate_windows((settings.delay_steps, settings.state_history))
    candidates = checked_candidates(training, clean_runs, windows, hidden, map_values)
    figures = "; ".join(candidate.describe() for candidate in candidates)
    notes = [*settings.notes, f"checked in closed loop on {CHECK_ROADS} new roads: {figures}"]
    chosen = pick_candidate(candidates, settings.delay_read)
    if chosen is candidates[0]:
        notes.append(f"kept the estimate (no window better by more than {margin_of(settings.delay_read)})")
        return settings._replace(notes=notes), candidates
    notes.append(
        f"chosen: delay {chosen.delay_steps} steps, {chosen.state_history} state samples "
        f"({chosen.value - candidates[0].value:+.3f} over the estimate)"
    )
    picked = settings._replace(
        delay_steps=chosen.delay_steps, state_history=chosen.state_history, notes=notes
    )
    return picked, candidates


def choose_command_history(
    training: Sequence[Any],
    clean_runs: Sequence[Any],
    settings: PersonalSettings,
    hidden: int | None = None,
    map_values: MapValues | None = None,
    checked: Sequence[Candidate] = (),
) -> tuple[PersonalSettings, list[Candidate]]:
    """n_c of :data:`COMMAND_HISTORY_CHOICES` checked in closed loop at ``settings``' delay and n_s
    (module docstring; trained, driven and scored as :func:`checked_candidates`): n_c = 0 replaces
    the recipe's n_c = 2 only if better by more than :data:`CHOICE_MARGIN`. ``checked``: candidates
    already checked on the same runs (:func:`choose_settings`'), not evaluated again. Returns the
    settings with the chosen n_c and a note, and both candidates."""
    windows = [(settings.delay_steps, settings.state_history, n_c) for n_c in COMMAND_HISTORY_CHOICES]
    known = {(c.delay_steps, c.state_history, c.command_history): c for c in checked}
    missing = [window for window in windows if window not in known]
    evaluated = iter(checked_candidates(training, clean_runs, missing, hidden, map_values) if missing else [])
    candidates = [known[window] if window in known else next(evaluated) for window in windows]
    chosen = pick_candidate(candidates, delay_read=True)
    figures = "; ".join(candidate.describe() for candidate in candidates)
    verdict = (
        f"kept n_c {chosen.command_history}"
        if chosen is candidates[0]
        else f"chosen n_c {chosen.command_history} ({chosen.value - candidates[0].value:+.3f})"
    )
    note = f"command history checked in closed loop on {CHECK_ROADS} new roads: {figures}; {verdict}"
    picked = settings._replace(command_history=chosen.command_history, notes=[*settings.notes, note])
    return picked, candidates


def margin_of(delay_read: bool) -> float:
    """The margin a window must beat the estimate by: :data:`CHOICE_MARGIN` for a real reading, 0
    for the fallback."""
    return CHOICE_MARGIN if delay_read else 0.0


def pick_candidate(candidates: Sequence[Candidate], delay_read: bool) -> Candidate:
    """The estimate (``candidates[0]``) unless the best window's value beats it by more than
    :func:`margin_of` (module docstring); the first of equal bests."""
    best = max(candidates, key=lambda c: c.value)
    return best if best.value > candidates[0].value + margin_of(delay_read) else candidates[0]


def recipe_hidden_units(hidden: int | None) -> int:
    """``hidden``, or the recipe's :data:`agents.compare.recipes.HIDDEN_UNITS` when None."""
    if hidden is not None:
        return hidden
    from agents.compare.recipes import HIDDEN_UNITS  # imports the comparison's RL baselines too

    return HIDDEN_UNITS


def personal_representation(
    delay_steps: int, state_history: int = HISTORY, command_history: int = HISTORY
) -> InputRepresentation:
    """The recipe's input representation with the driver's delay, n_s and n_c (module docstring)."""
    return InputRepresentation(
        n_s=state_history, n_c=command_history, n_r=ROAD_POINTS, tau=TAU, delay=delay_steps
    )


def personal_agent(
    delay_steps: int,
    deadband_rad: float,
    random_state: int = 0,
    hidden: int | None = None,
    state_history: int = HISTORY,
    command_history: int = HISTORY,
    **overrides: Any,
) -> HCSAgent:
    """An unfitted HCS model by the recipe with these settings; ``hidden`` caps the hidden units
    (default :data:`agents.compare.recipes.HIDDEN_UNITS`); ``overrides`` are further
    :class:`~agents.imitation.hcs.HCSAgent` keyword arguments."""
    return HCSAgent(
        personal_representation(delay_steps, state_history, command_history),
        max_hidden_units=recipe_hidden_units(hidden),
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
    choose: bool = False,
) -> tuple[HCSAgent, list[str]]:
    """The person's model fitted on ``training`` with ``validation`` for its stopping rules, the
    settings estimated on both (:func:`estimated_settings`), with ``choose`` the delay checked in
    closed loop on new roads like their clean runs (:func:`choose_settings`), then the command history
    (:func:`choose_command_history`; unchecked without a clean run); and the notes."""
    runs = [*training, *validation]
    settings = estimated_settings(runs)
    clean = [episode for episode in runs if not is_perturbed(episode)]
    checked: list[Candidate] = []
    if choose:
        settings, checked = choose_settings(training, clean, settings, hidden)
    if clean:
        settings, _ = choose_command_history(training, clean, settings, hidden, checked=checked)
    else:
        note = "no clean run: the command history is not checked"
        settings = settings._replace(notes=[*settings.notes, note])
    agent = personal_agent(
        settings.delay_steps,
        settings.deadband_rad,
        random_state,
        hidden,
        settings.state_history,
        settings.command_history,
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
