"""How alike a person's model drives: its rollouts on the person's roads and on unseen ones, and sigma.

* :func:`roll_out_model` - the model on the roads of every run the person drove (not excluded), from
  the same start, in the same env (:func:`hcs_gym.similarity_study.drives_like`, the recordings'
  road specs), and on ``n_unseen`` random roads from :data:`UNSEEN_ROAD_SEED` (the experiments'
  unseen roads), each as :class:`hcs_gym.similarity_study.Run`\\ s;
* :func:`personal_similarity` - one sigma matrix (eq. 14, the similarity study's settings,
  :func:`hcs_gym.similarity_study.study_similarity`) over the person's references and held-out runs
  (:mod:`agents.model_me.split`), the model's rollouts on the held-out roads, and each shipped
  preset's clean training and test recordings; one codebook fitted on all the recorded groups, so
  sigma(you, your model), the ceiling sigma(your references, your held-out runs) and sigma(you, a
  preset) are read off the same scale.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from hcs_gym.similarity import SimilarityMatrix, StochasticSimilarity
from hcs_gym.similarity_study import (
    Run,
    drives_like,
    load_driver_runs,
    model_label,
    random_drives,
    roll_out,
    similarity_table,
)
from hcs_gym.similarity_study.table3 import study_groups

UNSEEN_ROAD_SEED = 5000
"""First random road of the model's unseen roads."""


@dataclass(frozen=True)
class ModelRollouts:
    """The model's runs: on the person's roads (the person's own runs beside them, same order), on the
    held-out roads (a subset of those) and on unseen roads."""

    person: list[Run]
    driven: list[Run]
    held_out: list[Run]
    unseen: list[Run]


def runs_of(episodes: Sequence[Any]) -> list[Run]:
    """The similarity study's runs of recorded episodes."""
    return [Run.from_episode(episode) for episode in episodes]


def roll_out_model(
    model: Any,
    name: str,
    driven: Sequence[Any],
    held_out: Sequence[Any],
    n_unseen: int,
    road_length_m: float,
    progress: bool = False,
) -> ModelRollouts:
    """``model`` (SB3-style) on the roads of the episodes ``driven`` (``held_out`` among them) and on
    ``n_unseen`` random roads of ``road_length_m`` from :data:`UNSEEN_ROAD_SEED`, in the env of the
    person's runs."""
    person = runs_of(driven)
    label = model_label(name)
    on_driven = roll_out(model, drives_like(person), name, label, progress)
    held_out_ids = {id(episode) for episode in held_out}
    on_held_out = [run for run, e in zip(on_driven, driven, strict=True) if id(e) in held_out_ids]
    unseen = []
    if n_unseen:
        drives = random_drives(n_unseen, UNSEEN_ROAD_SEED, road_length_m, person[0].env_kwargs)
        unseen = roll_out(model, drives, name, label, progress)
    return ModelRollouts(person, on_driven, on_held_out, unseen)


def personal_similarity(
    name: str,
    references: Sequence[Any],
    held_out: Sequence[Any],
    model_runs: Sequence[Run],
    presets: Sequence[str] = (),
    similarity: StochasticSimilarity | None = None,
) -> SimilarityMatrix:
    """The sigma matrix of the module docstring: the person ``name`` (``references`` and ``held_out``
    episodes), their model's ``model_runs`` on the held-out roads, and the shipped ``presets``'
    training (references) and test (held-out) recordings."""
    from hcs_gym.recording.shipped import shipped_dataset

    if name in presets:
        raise ValueError(f"the person's name {name!r} is a preset's; choose another name")
    reference_groups: dict[str, list[Run]] = {name: runs_of(references)}
    held_out_groups: dict[str, list[Run]] = {name: runs_of(held_out)}
    if presets:
        reference_groups.update(load_driver_runs([shipped_dataset(p, "train") for p in presets]))
        held_out_groups.update(load_driver_runs([shipped_dataset(p, "test") for p in presets]))
    groups, recorded = study_groups(reference_groups, held_out_groups, {name: list(model_runs)})
    return similarity_table(groups, recorded, similarity)
