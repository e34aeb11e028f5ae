"""Which of a driver's runs train the selection's models and which judge them.

With validation runs given, every recording trains and the validation runs judge. Without, the
person's split rule of ``hcs-gym model-me`` (:func:`agents.model_me.split.split_runs`) chooses: its
*training* runs train, its *validation* run judges, and its held-out (ceiling) runs are used for
nothing here - they stay unseen for the final figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from agents.model_me.split import split_runs


def selection_runs(
    recordings: Sequence[Any], validation: Sequence[Any] | None = None
) -> tuple[list[Any], list[Any], list[str]]:
    """(training, validation, notes) of a selection on ``recordings`` (episodes in recording order;
    module docstring); NotEnoughDrivingError (a ValueError) when the split rule finds too few runs."""
    if validation:
        return list(recordings), list(validation), []
    split = split_runs(recordings)
    notes = [*split.notes, "runs split by the model-me rule:", *split.describe().splitlines()]
    return split.training, split.validation, notes
