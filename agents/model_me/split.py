"""Which of a person's runs train their model, stop its training, and set the ceiling it is judged by.

The rule (``hcs-gym model-me``; docs, "Model yourself"), applied to the runs of the person's dataset
in the order they were recorded:

1. **excluded** - a run that ended off the road within its first :data:`EARLY_OFF_ROAD_S` seconds
   stays in the dataset but is used for nothing (a false start teaches no strategy); a note says so;
2. a run *counts* when it covered at least :data:`MIN_RUN_M` metres along the road;
3. **held out** (the ceiling's second set) - the last half (rounded down) of the counting *clean*
   runs (no perturbation): never trained on; the model is rolled out on their roads and compared
   with the references;
4. **references** - the other counting clean runs: sigma(references, held-out runs) is the ceiling,
   what a perfect model of the person could reach, and sigma(references, the model's rollouts on
   the held-out roads) the model's figure - both sides of both sigmas are the person's own sets;
5. **validation** - the last counting run that is not held out (clean or perturbed), kept from
   training for the cascade's stopping rules (early stopping);
6. **training** - every other run that is not excluded or held out: the references, the perturbed
   runs (their intended commands are the targets) and runs shorter than :data:`MIN_RUN_M`.

It needs two counting clean runs (one reference, one held out) and two counting runs outside the
held-out set (validation and training); with fewer, :class:`NotEnoughDrivingError` says how many more
runs of at least :data:`MIN_RUN_M` to drive, counting the perturbation schedule of the runs to come.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

EARLY_OFF_ROAD_S = 10.0
"""A run that left the road within this many seconds is excluded (kept in the dataset)."""
MIN_RUN_M = 400.0
"""Distance along the road (m) a run must cover to count for the ceiling and validation."""
OFF_ROAD = "off_road"


class NotEnoughDrivingError(ValueError):
    """Too few runs to split; the message says how many more to drive."""


def is_perturbed(episode: Any) -> bool:
    """Whether perturbations were injected into the run's applied commands."""
    return episode.metadata.perturbation is not None or episode.intended_commands is not None


def driven_m(episode: Any) -> float:
    """Distance (m) along the road the run covered (the ``arc_length_m`` info, last minus first)."""
    arc = episode.infos["arc_length_m"]
    return float(arc[-1] - arc[0]) if len(arc) else 0.0


def duration_s(episode: Any) -> float:
    """The run's length, s."""
    return episode.n_steps * episode.sample_period_s


def ended_off_road_early(episode: Any) -> bool:
    """Whether the run left the road within its first :data:`EARLY_OFF_ROAD_S` seconds."""
    return episode.metadata.end_reason == OFF_ROAD and duration_s(episode) < EARLY_OFF_ROAD_S


def run_name(episode: Any) -> str:
    """``run <index>`` (the episode's index in the dataset)."""
    return f"run {episode.index}"


@dataclass
class PersonalSplit:
    """A person's runs by role (module docstring); ``notes`` say what was excluded and why."""

    training: list[Any] = field(default_factory=list)
    validation: list[Any] = field(default_factory=list)
    references: list[Any] = field(default_factory=list)
    held_out: list[Any] = field(default_factory=list)
    excluded: list[Any] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def describe(self) -> str:
        """One line per role: the runs in it."""

        def names(runs: Sequence[Any]) -> str:
            return ", ".join(str(run.index) for run in runs) or "-"

        return "\n".join(
            [
                f"training runs:   {names(self.training)}",
                f"validation run:  {names(self.validation)}",
                f"ceiling runs:    references {names(self.references)} | held out {names(self.held_out)}",
                f"excluded runs:   {names(self.excluded)}",
            ]
        )


def _roles(counting_clean: int, counting_other: int) -> tuple[int, int]:
    """(held out, counting runs outside the held-out set) for these counts of counting runs."""
    held_out = counting_clean // 2
    return held_out, counting_clean - held_out + counting_other


def _enough(counting_clean: int, counting_other: int) -> bool:
    held_out, outside = _roles(counting_clean, counting_other)
    return held_out >= 1 and counting_clean - held_out >= 1 and outside >= 2


def runs_missing(counting_clean: int, counting_perturbed: int, perturbed_next: Callable[[int], bool]) -> int:
    """How many more counting runs the split needs; run ``k`` from now is perturbed when
    ``perturbed_next(k)`` (the recording schedule of the runs to come)."""
    more = 0
    while not _enough(counting_clean, counting_perturbed):
        if perturbed_next(more):
            counting_perturbed += 1
        else:
            counting_clean += 1
        more += 1
    return more


def split_runs(
    episodes: Sequence[Any], perturbed_next: Callable[[int], bool] = lambda k: False
) -> PersonalSplit:
    """The person's runs (recording order) split by the module's rule; NotEnoughDrivingError (a
    ValueError) saying how much more to drive when they are too few. ``perturbed_next`` as in
    :func:`runs_missing`."""
    split = PersonalSplit()
    usable = []
    for episode in episodes:
        if ended_off_road_early(episode):
            split.excluded.append(episode)
            split.notes.append(
                f"{run_name(episode)} left the road after {duration_s(episode):.1f} s (within the first "
                f"{EARLY_OFF_ROAD_S:g} s): kept in the dataset, excluded from training and the ceiling"
            )
        else:
            usable.append(episode)
    counting = [e for e in usable if driven_m(e) >= MIN_RUN_M]
    clean = [e for e in counting if not is_perturbed(e)]
    n_other = len(counting) - len(clean)
    if not _enough(len(clean), n_other):
        more = runs_missing(len(clean), n_other, perturbed_next)
        raise NotEnoughDrivingError(
            f"not enough driving to model you: {len(episodes)} run(s) recorded, {len(counting)} of at least "
            f"{MIN_RUN_M:g} m ({len(clean)} without perturbation); the split needs 2 clean runs for the "
            f"ceiling and 2 more for validation and training - drive {more} more run(s) of at least "
            f"{MIN_RUN_M:g} m (staying on the road for the first {EARLY_OFF_ROAD_S:g} s)"
            + "".join(f"\nnote: {note}" for note in split.notes)
        )
    n_held_out, _ = _roles(len(clean), n_other)
    split.held_out = clean[len(clean) - n_held_out :]
    split.references = clean[: len(clean) - n_held_out]
    held_out = {id(e) for e in split.held_out}
    outside = [e for e in usable if id(e) not in held_out]
    split.validation = [next(e for e in reversed(outside) if driven_m(e) >= MIN_RUN_M)]
    split.training = [e for e in outside if e is not split.validation[0]]
    for episode in split.training:
        if driven_m(episode) < MIN_RUN_M:
            split.notes.append(
                f"{run_name(episode)} covered {driven_m(episode):.0f} m (< {MIN_RUN_M:g} m): "
                "used for training only"
            )
    return split
