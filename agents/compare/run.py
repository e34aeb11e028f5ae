""":func:`compare`: every policy on the same unseen roads, one table, the thesis check, pictures.

Policies: each scripted preset (the "humans"), its HCS model (:class:`agents.imitation.hcs.HCSAgent`) and its
BC model (:class:`agents.imitation.bc.BCAgent`, same representation and demonstrations, sized to the HCS
network), and the RL baselines (:func:`agents.rl.train_rl`) - one row per seed. Every argument and
every given model is checked, and the human references are loaded, before anything is trained.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.compare.budget import Budget, budget_named
from agents.compare.jobs import runner
from agents.compare.recipes import check_preset
from agents.compare.report import Verdict, comparison_table, display_columns, save_report, thesis_verdicts
from agents.compare.scoring import (
    SimilarityScores,
    comparison_roads,
    criteria_tables,
    similarity_scores,
    stability_profiles,
)
from agents.compare.training import (
    Entry,
    ModelCache,
    ModelSource,
    given_imitation_models,
    given_rl_models,
    imitation_entries,
    rl_entries,
    scripted_entries,
)
from agents.rl.settings import check_algorithm
from agents.scripted import PRESETS
from hcs_gym.checks import check_positive_int, check_seeds
from hcs_gym.evaluation import EvaluationTable, StabilityProfile, Table
from hcs_gym.recording.shipped import shipped_recordings_dir

DEFAULT_ROAD_SEED = 5000
"""First unseen road (the HCS benchmark's block: no demonstration, reference or RL check uses it)."""


@dataclass(frozen=True, eq=False)
class ComparisonResult:
    """What :func:`compare` found: the table (:func:`agents.compare.report.comparison_table`), the
    thesis per driver, the policies, each one's per-episode criteria and stability map, the sigma
    scores and matrix, and the files written."""

    table: Table
    verdicts: tuple[Verdict, ...]
    entries: tuple[Entry, ...]
    criteria: Mapping[str, EvaluationTable]
    profiles: Mapping[str, StabilityProfile]
    similarity: SimilarityScores
    files: tuple[Path, ...]

    def format(self) -> str:
        """The table and the thesis lines, as printed by ``hcs-gym compare``."""
        lines = [self.table.to_markdown(display_columns(self.table), digits=3), ""]
        lines += [
            "thesis: the HCS models' sigma to their own human is higher than every RL and BC baseline's"
        ]
        lines += [f"  {v.line()}" for v in self.verdicts]
        return "\n".join(lines)


def _distinct(values: Sequence[Any], what: str) -> list[Any]:
    values = list(values)
    if len(set(values)) != len(values):
        raise ValueError(f"{what} are repeated: {values}")
    return values


def compare(
    presets: Sequence[str] = tuple(PRESETS),
    *,
    humans: Sequence[str] = tuple(PRESETS),
    budget: str | Budget = "full",
    out_dir: str | os.PathLike[str] = "runs/compare",
    n_roads: int | None = None,
    road_seed: int = DEFAULT_ROAD_SEED,
    road_length_m: float | None = None,
    seeds: Sequence[int] = (0,),
    rl_algos: Sequence[str] = ("ppo", "sac"),
    timesteps: int | None = None,
    hcs_models: Sequence[ModelSource] = (),
    bc_models: Sequence[ModelSource] = (),
    rl_models: Mapping[str, Sequence[ModelSource]] | None = None,
    recordings_dir: str | os.PathLike[str] | None = None,
    retrain: bool = False,
    trust_pickle: bool = False,
    progress: bool = True,
    command: str = "agents.compare.compare(...)",
    ray_address: str | None = None,
) -> ComparisonResult:
    """Train (or load) and score every policy; write the report under ``out_dir``.

    Parameters
    ----------
    presets : the scripted drivers whose own rows (driver, HCS model, BC model) are compared.
    humans : the human references - every preset by default, whatever ``presets`` are, so that the
        codebook (fitted on all their recordings) and every sigma do not depend on which rows are
        compared; each needs ``<preset>-train-v0`` (its references) and ``<preset>-test-v0`` (its
        held-out runs: the ceiling) under ``recordings_dir`` (default: the shipped recordings,
        :func:`hcs_gym.recording.shipped.shipped_recordings_dir`); must include ``presets``.
    budget : "tiny", "full" or a :class:`~agents.compare.budget.Budget`.
    n_roads, road_seed, road_length_m : the unseen roads of the skill criteria and completion
        (default the budget's count and length); sigma is scored on the roads of the held-out
        recordings, as in the similarity study (:mod:`agents.compare.scoring`).
    seeds : motor-noise seeds of the scripted drivers, training seeds of the models (one row each).
    rl_algos : RL baselines ("ppo", "sac", "td3"; empty: none).
    timesteps : RL samples per algorithm instead of the budget's (> 0).
    hcs_models, bc_models : given models instead of training: files (``DRIVER=PATH`` or ``PATH``,
        the driver read from the model) or loaded agents.
    rl_models : algo -> given policy files or directories (or loaded :class:`agents.rl.RLPolicy`).
    trust_pickle : also load given SB3 zips, which unpickle (run code) on load (trusted files only).
    retrain : train again even when the cache under ``out_dir`` holds a model.
    command : how the run was started, written into ``compare.md``.
    ray_address : None: every job in this process; else the HCS and BC trainings and every policy's
        criteria, stability map and similarity rollouts run as Ray tasks (:mod:`agents.compare.jobs`) -
        ``"local"``: a local instance (its files under ``out_dir/ray``), ``"auto"`` or ``"host:6379"``:
        that cluster. The results are the same.
    """
    presets = [check_preset(p) for p in _distinct(presets, "presets")]
    if not presets:
        raise ValueError("compare needs at least one preset")
    humans = [check_preset(h) for h in _distinct(humans, "human references")]
    absent = [p for p in presets if p not in humans]
    if absent:
        raise ValueError(f"presets {absent} are compared but not among the human references {humans}")
    seeds = check_seeds(_distinct(seeds, "seeds"))
    algos = [check_algorithm(a) for a in _distinct(rl_algos, "RL algorithms")]
    plan = budget_named(budget)
    if timesteps is not None:
        plan = plan.with_timesteps(timesteps)
    for algo in algos:
        plan.timesteps(algo)
    n_roads = check_positive_int(plan.n_roads if n_roads is None else n_roads, "the number of roads")
    length = plan.road_length_m if road_length_m is None else float(road_length_m)
    if not (math.isfinite(length) and length > 0.0):
        raise ValueError(f"road length must be finite and > 0 m, got {road_length_m!r}")
    rl_models = dict(rl_models or {})
    unknown = sorted(set(map(check_algorithm, rl_models)) - set(algos))
    if unknown:
        raise ValueError(f"models given for {unknown}, which are not among the RL algorithms {algos}")
    given_rl = {
        check_algorithm(a): given_rl_models(check_algorithm(a), specs, trust_pickle)
        for a, specs in rl_models.items()
    }

    from hcs_gym.similarity_study import load_driver_runs

    recordings = shipped_recordings_dir() if recordings_dir is None else Path(recordings_dir)
    references = load_driver_runs([recordings / f"{h}-train-v0" for h in humans])
    held_out = load_driver_runs([recordings / f"{h}-test-v0" for h in humans])
    for name, groups in (("references", references), ("held-out runs", held_out)):
        missing = [h for h in humans if h not in groups]
        if missing:
            raise ValueError(
                f"{recordings}: no {name} of {missing} (the datasets name drivers {list(groups)})"
            )
    given = {"hcs": given_imitation_models("hcs", hcs_models, presets)}
    given["bc"] = given_imitation_models("bc", bc_models, presets)

    out = Path(out_dir)
    cache = ModelCache(out, plan.name)
    env_kwargs = dict(plan.env_kwargs)
    stability_dir = out / "stability"
    with runner(ray_address, progress, temp_dir=out) as run:
        entries = [
            *scripted_entries(presets, seeds),
            *imitation_entries(presets, seeds, plan, cache, given, retrain, progress, run),
            *rl_entries(algos, seeds, plan, cache, given_rl, retrain, progress),
        ]
        roads = comparison_roads(n_roads, road_seed, length)
        criteria = criteria_tables(entries, roads, env_kwargs, progress, run)
        grid = (plan.stability_radii_m, plan.stability_speeds_mps)
        profiles = stability_profiles(entries, *grid, env_kwargs, stability_dir, progress, run)
        similarity = similarity_scores(
            entries,
            {h: references[h] for h in humans},
            {h: held_out[h] for h in humans},
            env_kwargs,
            progress,
            run,
        )
    table = comparison_table(entries, criteria, similarity, profiles)
    verdicts = thesis_verdicts(table, presets, similarity.ceiling)
    sigma_roads = sorted({str(run.road) for runs in held_out.values() for run in runs})
    notes = [
        f"Budget `{plan.name}`; seeds {seeds}. Criteria and completion: {n_roads} unseen random roads of "
        f"{length:g} m (seeds {road_seed}..{road_seed + n_roads - 1}), one episode each. sigma (eq. 14), "
        "as in the similarity study: every policy driven on the roads of the held-out recordings "
        f"`<preset>-test-v0` ({', '.join(sigma_roads)}), scored against each human's references "
        f"`<preset>-train-v0`, one codebook fitted on the train and test recordings of {', '.join(humans)}; "
        "ceiling = sigma(references, held-out recordings) of the same human.",
    ]
    files = save_report(
        out, table, verdicts, humans, similarity.ceiling, entries, stability_dir, command, notes
    )
    from hcs_gym.similarity_study.table3 import save_matrix

    files += save_matrix(similarity.matrix, out)
    return ComparisonResult(
        table, tuple(verdicts), tuple(entries), criteria, profiles, similarity, tuple(files)
    )
