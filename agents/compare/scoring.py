"""Scoring every policy of a comparison the same way: skill criteria, stability map, sigma to each human.

* Criteria (:func:`criteria_tables`): :func:`hcs_gym.evaluation.evaluate` on the comparison's unseen
  roads, one episode per road; :func:`summary_criteria` keeps the completion rate and the means over
  *all* episodes (failed ones included - an episode that leaves the road still has a speed, an
  offset and accelerations) of the average speed, RMS offset, energy per km, the per-episode maximum
  lateral acceleration and the smoothness (RMS steering and force rates).
* Stability (:func:`stability_profiles`): :func:`hcs_gym.evaluation.stability_profile` on the budget's
  s-curve grid; ``stability_completed`` is the share of cells completed.
* Similarity (:func:`similarity_scores`), exactly as the similarity study scores a model: each
  policy is driven where the study drives a driver's model (:func:`similarity_drives`) - the roads,
  start speeds and env of the held-out recordings (``<preset>-test-v0``; for the shipped sets the
  same three unseen 2 km roads 200-202 for every preset, so every policy, RL included, drives the
  same three roads) - by :func:`hcs_gym.similarity_study.roll_out` (the recorder's loop, so a
  rollout is built exactly like a recording), and its runs enter
  :func:`hcs_gym.similarity_study.similarity_table` as one group beside every preset's references
  (``<preset>-train-v0``) and held-out runs. One scaling and codebook is fitted on all the recorded
  groups and used for every cell, so the sigma of a policy to a human is the study's and compares
  with the ceiling, sigma(references, held-out runs) of the same human. Both sides of every sigma
  are then three 2 km runs: sigma is not comparable across amounts of data (an HMM fitted on one run
  is sharper than one fitted on three; a scripted driver's single run scores about a third of the
  ceiling against its own three-run references), which is why the similarity rollouts do not use the
  comparison's criteria roads. Rollouts too short to train an HMM (a policy that left the road at
  once) are not scored; a policy with none scorable gets NaN.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.compare.jobs import Runner, in_process
from agents.compare.training import Entry
from hcs_gym.evaluation import EvaluationTable, StabilityProfile, evaluate, stability_profile
from hcs_gym.similarity import SimilarityMatrix
from hcs_gym.similarity_study import (
    Drive,
    Run,
    held_out_label,
    model_drives,
    roll_out,
    similarity_table,
)
from hcs_gym.similarity_study.table3 import scorable, study_groups, study_similarity

MEAN_CRITERIA = (
    "average_speed_mps",
    "rms_offset_m",
    "energy_kJ_per_km",
    "max_abs_lat_accel_mps2",
    "rms_steer_rate_radps",
    "rms_force_rate_Nps",
)
"""Criteria averaged over a policy's episodes (:mod:`hcs_gym.evaluation.criteria` names and units)."""


def comparison_roads(n_roads: int, road_seed: int, road_length_m: float) -> list[dict[str, Any]]:
    """The unseen roads: random roads ``road_seed .. road_seed + n_roads - 1`` (as ``hcs-gym record``)."""
    return [
        {"generator": "random_road", "seed": road_seed + k, "length_m": float(road_length_m)}
        for k in range(n_roads)
    ]


def criteria_tables(
    entries: Sequence[Entry],
    roads: Sequence[Mapping[str, Any]],
    env_kwargs: Mapping[str, Any],
    progress: bool,
    run: Runner | None = None,
) -> dict[str, EvaluationTable]:
    """label -> the per-episode skill criteria of that policy on ``roads`` (one job per policy through
    ``run``, :mod:`agents.compare.jobs`; default in this process)."""
    run = run or in_process(progress)
    job = functools.partial(
        evaluate, roads=list(roads), seeds=(0,), env_kwargs=dict(env_kwargs), progress=False
    )
    tables = run(job, [entry.policy for entry in entries], "criteria")
    return {entry.label: table for entry, table in zip(entries, tables, strict=True)}


def summary_criteria(table: EvaluationTable) -> dict[str, float]:
    """Completion rate and the means of :data:`MEAN_CRITERIA` over all episodes (module docstring)."""
    return {
        "completion_rate": table.completion_rate,
        **{name: table.statistic(name, "mean") for name in MEAN_CRITERIA},
    }


def stability_profiles(
    entries: Sequence[Entry],
    radii_m: Sequence[float],
    speeds_mps: Sequence[float],
    env_kwargs: Mapping[str, Any],
    png_dir: Path | None,
    progress: bool,
    run: Runner | None = None,
) -> dict[str, StabilityProfile]:
    """label -> the policy's s-curve success map (one job per policy through ``run``; the PNG
    ``<png_dir>/<label>.png`` drawn here when given)."""
    run = run or in_process(progress)
    job = functools.partial(
        stability_profile,
        radii_m=list(radii_m),
        speeds_mps=list(speeds_mps),
        env_kwargs=dict(env_kwargs),
        progress=False,
    )
    maps = run(job, [entry.policy for entry in entries], "stability")
    profiles = {entry.label: profile for entry, profile in zip(entries, maps, strict=True)}
    if png_dir is not None:
        for entry in entries:
            profiles[entry.label].plot(png_dir / f"{file_stem(entry.label)}.png", entry.name)
    return profiles


def file_stem(label: str) -> str:
    """A file name for a policy label: ``HCS stan seed 0`` -> ``hcs_stan_seed_0``."""
    stem = "".join(c if c.isalnum() else "_" for c in label.lower())
    return "_".join(part for part in stem.split("_") if part)


@dataclass(frozen=True, eq=False)
class SimilarityScores:
    """``sigma[label][driver]``: sigma of each policy's rollouts to each human's references (NaN when
    none of its rollouts is scorable); ``ceiling[driver]``: sigma(references, held-out runs);
    ``rollouts[label]``: the runs; ``matrix``: every cell."""

    sigma: Mapping[str, Mapping[str, float]]
    ceiling: Mapping[str, float]
    rollouts: Mapping[str, Sequence[Run]]
    matrix: SimilarityMatrix


def similarity_drives(
    entry: Entry,
    references: Mapping[str, Sequence[Run]],
    held_out: Mapping[str, Sequence[Run]],
    env_kwargs: Mapping[str, Any],
) -> list[Drive]:
    """Where ``entry`` is driven to be scored: the study's model drives
    (:func:`hcs_gym.similarity_study.model_drives`) of its driver - for an RL policy of the first
    human - with the scoring options ``env_kwargs`` (e.g. a shorter time limit) over the recorded env's."""
    driver = entry.driver or next(iter(held_out))
    return [
        replace(drive, env_kwargs={**drive.env_kwargs, **env_kwargs})
        for drive in model_drives(driver, references, held_out)
    ]


def _roll_out(job: tuple[Any, list[Drive], str, str]) -> list[Run]:
    policy, drives, driver, label = job
    return roll_out(policy, drives, driver, label, False)


def similarity_scores(
    entries: Sequence[Entry],
    references: Mapping[str, Sequence[Run]],
    held_out: Mapping[str, Sequence[Run]],
    env_kwargs: Mapping[str, Any],
    progress: bool,
    run: Runner | None = None,
) -> SimilarityScores:
    """Roll every policy out where the study rolls out models (one job per policy through ``run``) and
    score it against every human (module docstring)."""
    similarity = study_similarity()
    run = run or in_process(progress)
    jobs = [
        (
            entry.policy,
            similarity_drives(entry, references, held_out, env_kwargs),
            entry.driver or entry.kind,
            entry.label,
        )
        for entry in entries
    ]
    runs = run(_roll_out, jobs, "similarity rollouts")
    rollouts = {entry.label: policy_runs for entry, policy_runs in zip(entries, runs, strict=True)}
    groups, recorded = study_groups(references, held_out)
    policy_groups = {
        label: [run for run in runs if scorable(run, similarity)] for label, runs in rollouts.items()
    }
    groups.update({label: runs for label, runs in policy_groups.items() if runs})
    matrix = similarity_table(groups, recorded, similarity)
    names = list(matrix.labels)
    sigma_matrix = np.asarray(matrix.sigma)

    def cell(row: str, column: str) -> float:
        if row not in names or column not in names:
            return float("nan")
        return float(sigma_matrix[names.index(row), names.index(column)])

    sigma = {label: {driver: cell(label, driver) for driver in references} for label in rollouts}
    ceiling = {driver: cell(driver, held_out_label(driver)) for driver in references}
    return SimilarityScores(sigma, ceiling, rollouts, matrix)
