"""The Table-3 analogue: sigma between named groups of runs, the ceiling, and model fidelity.

:func:`similarity_table` is the article's Table 3 for any groups - each driver's recordings, its
held-out recordings, its HCS model's rollouts, other drivers': one scaling + codebook fitted on all
runs of the *recorded* groups together and used for every cell, one HMM per group (its runs jointly,
:meth:`hcs_gym.similarity.StochasticSimilarity.similarity_matrix`). Labels follow
:func:`held_out_label` and :func:`model_label`, which :func:`ceiling_table` and
:func:`fidelity_table` read back:

* the *ceiling* of a driver: sigma between two independent recorded sets of the same driver (the
  references and the held-out runs: other roads, another noise seed) - what a perfect model of the
  driver could reach;
* *fidelity*: sigma(driver, its own model) against the ceiling, and the highest sigma of the driver
  with another driver's model (the fidelity targets: own >= 0.9 x ceiling, other <= 0.1).

Study settings (:func:`study_similarity`): the article's method - 16-sample frames, 50 % overlap,
FFT for the states and FWT for the commands, eps = 1e-4, 8-state HMMs, 3 restarts - with the codebook
size chosen from the references (``codebook_size="auto"``, :mod:`hcs_gym.similarity.codebook_size`:
the largest size with >= 12 reference frames per codeword) instead of the article's 128. On the
shipped presets it chooses 512. The article's Table 3 quantised two drivers (and their models)
with 128 codewords, about 64 per driver; pooling five drivers leaves 26 each, too few to keep apart
the matched pair tom/tim, whose speed, steering and force distributions agree and whose difference
lies in the timing and granularity of their corrections. Classifying the 15 held-out shipped runs
was 100 % correct for 22 of 30 random seeds with 128 codewords, 59 of 60 with 256 and 60 of 60 with
512 (smallest margin 0.014 in sigma); at 128 codewords, 1 or 4 HMM states (22 and 26 of 30) or
10 restarts did not fix it (README, "Similarity study and driver classification").
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.evaluation.table import Table
from hcs_gym.similarity import SimilarityMatrix, StochasticSimilarity, n_full_frames
from hcs_gym.similarity_study.runs import Run, RunGroups, check_same_step

STUDY_CODEBOOK_SIZE = "auto"
"""Codewords of the study's quantiser: chosen from the references at fit time (module docstring)."""
STUDY_RANDOM_STATE = 0
"""Seed of the study's LBG splits and HMM starts."""


def study_similarity(**overrides: Any) -> StochasticSimilarity:
    """An unfitted :class:`StochasticSimilarity` with the study's settings (module docstring);
    ``overrides`` are its keyword arguments (e.g. ``codebook_size=128`` for the article's)."""
    settings: dict[str, Any] = {"codebook_size": STUDY_CODEBOOK_SIZE, "random_state": STUDY_RANDOM_STATE}
    return StochasticSimilarity(**{**settings, **overrides})


def held_out_label(driver: str) -> str:
    """Group label of a driver's held-out recordings."""
    return f"{driver} (held-out)"


def model_label(driver: str) -> str:
    """Group label of the rollouts of a driver's HCS model (the article's "Stan's HCS model")."""
    return f"{driver}'s HCS model"


def similarity_table(
    groups: RunGroups,
    reference_groups: Sequence[str],
    similarity: StochasticSimilarity | None = None,
) -> SimilarityMatrix:
    """sigma between every pair of ``groups`` (module docstring); ``reference_groups`` name the recorded
    groups whose runs fit the scaling and codebook - unless ``similarity`` is already fitted (a saved
    measure): then its scaling, codebook and settings serve every cell. All runs must share one step
    period."""
    empty = [name for name, runs in groups.items() if not runs]
    if empty:
        raise ValueError(f"groups without runs: {empty}")
    check_same_step(run for runs in groups.values() for run in runs)
    similarity = study_similarity() if similarity is None else similarity
    return similarity.similarity_matrix(
        {name: list(runs) for name, runs in groups.items()},
        reference_groups=None if similarity.fitted else list(reference_groups),
        verbose=False,
    )


def study_measure(
    references: RunGroups, held_out: RunGroups | None = None, similarity: StochasticSimilarity | None = None
) -> StochasticSimilarity:
    """The measure behind the Table-3 matrix, fitted: scaling and codebook (and a reference HMM) on
    every recorded group, as :func:`similarity_table` fits them - saved, it keeps sigma fixed across
    studies (``hcs-gym similarity --save-measure`` / ``--measure``). ``similarity``: the settings
    (default :func:`study_similarity`); a fitted one is returned as it is."""
    similarity = study_similarity() if similarity is None else similarity
    if similarity.fitted:
        return similarity
    groups, recorded = study_groups(references, held_out)
    return similarity.fit({name: groups[name] for name in recorded})


def matrix_table(matrix: SimilarityMatrix) -> Table:
    """The sigma matrix as a table: column ``group``, then one column of sigma per group."""
    sigma = np.asarray(matrix.sigma)
    return Table(
        {"group": list(matrix.labels), **{label: sigma[:, j] for j, label in enumerate(matrix.labels)}}
    )


def _sigma(matrix: SimilarityMatrix, row: str, column: str) -> float:
    labels = list(matrix.labels)
    if row not in labels or column not in labels:
        return float("nan")
    return float(np.asarray(matrix.sigma)[labels.index(row), labels.index(column)])


def ceiling_table(matrix: SimilarityMatrix, drivers: Sequence[str]) -> Table:
    """Per driver: sigma(driver's recordings, driver's held-out recordings) - NaN where absent."""
    return Table(
        {
            "driver": list(drivers),
            "ceiling_sigma": [_sigma(matrix, d, held_out_label(d)) for d in drivers],
        }
    )


def fidelity_table(matrix: SimilarityMatrix, drivers: Sequence[str]) -> Table:
    """Per driver: the ceiling, sigma(driver, own model), its ratio to the ceiling, and the highest
    sigma(driver, another driver's model) with that model's driver (NaN / "" where absent)."""
    rows = []
    for driver in drivers:
        others = {d: _sigma(matrix, driver, model_label(d)) for d in drivers if d != driver}
        others = {d: s for d, s in others.items() if np.isfinite(s)}
        closest = max(others, key=others.__getitem__) if others else ""
        ceiling = _sigma(matrix, driver, held_out_label(driver))
        own = _sigma(matrix, driver, model_label(driver))
        rows.append(
            {
                "driver": driver,
                "ceiling_sigma": ceiling,
                "own_model_sigma": own,
                "own_over_ceiling": own / ceiling if ceiling > 0.0 else float("nan"),
                "max_other_model_sigma": others[closest] if closest else float("nan"),
                "closest_other_model": model_label(closest) if closest else "",
            }
        )
    return Table.from_rows(rows)


def similarity_ceiling(
    references: RunGroups, held_out: RunGroups, similarity: StochasticSimilarity | None = None
) -> tuple[Table, SimilarityMatrix]:
    """The ceiling of every driver with both recorded sets, and the matrix it was read from.

    The matrix holds each driver's references and held-out runs (:func:`held_out_label`), with the
    codebook fitted on all of them: the same cells a full study with models gives, so a benchmark can
    set sigma(driver, own model) from its own matrix beside these ceilings.
    """
    drivers = [d for d in references if d in held_out]
    if not drivers:
        raise ValueError(
            f"no driver has both reference and held-out runs (references {list(references)}, "
            f"held-out {list(held_out)})"
        )
    groups, recorded = study_groups(references, held_out)
    matrix = similarity_table(groups, recorded, similarity)
    return ceiling_table(matrix, drivers), matrix


def study_groups(
    references: RunGroups, held_out: RunGroups | None = None, models: RunGroups | None = None
) -> tuple[dict[str, list[Any]], list[str]]:
    """(every group in matrix order, the labels of the recorded ones): per driver (in order of first
    appearance) its references, its held-out runs (:func:`held_out_label`) and its model's rollouts
    (:func:`model_label`), where present."""
    sources = (
        (references, lambda driver: driver, True),
        (held_out or {}, held_out_label, True),
        (models or {}, model_label, False),
    )
    groups: dict[str, list[Any]] = {}
    recorded: list[str] = []
    for driver in dict.fromkeys(d for source, _, _ in sources for d in source):
        for source, label_of, is_recorded in sources:
            if driver in source:
                label = label_of(driver)
                groups[label] = list(source[driver])
                if is_recorded:
                    recorded.append(label)
    return groups, recorded


def scorable(run: Run, similarity: StochasticSimilarity) -> bool:
    """Whether a run gives at least one symbol per HMM state (shorter ones cannot train an HMM)."""
    return n_full_frames(run.n_steps, similarity.frame) >= similarity.n_states


def rollouts_table(models: RunGroups, similarity: StochasticSimilarity) -> Table:
    """One row per model rollout: the model, road, end reason, steps, duration (s), mean v_eta (m/s),
    and whether it is long enough to be scored (:func:`scorable`)."""
    runs = [run for driver_runs in models.values() for run in driver_runs]
    return Table(
        {
            "model": [run.source for run in runs],
            "road": [run.road for run in runs],
            "end_reason": [run.end_reason for run in runs],
            "steps": [run.n_steps for run in runs],
            "time_s": [run.n_steps * run.dt_s for run in runs],
            "mean_v_eta_mps": [float(run.states[:, 1].mean()) if run.n_steps else np.nan for run in runs],
            "scored": [scorable(run, similarity) for run in runs],
        }
    )


def save_matrix(matrix: SimilarityMatrix, out_dir: str | Path, stem: str = "similarity_matrix") -> list[Path]:
    """Write ``<stem>.csv`` (:func:`matrix_table`), ``<stem>.json`` (sigma and the per-symbol
    log-likelihoods) and the heatmap ``<stem>.png`` under ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        matrix_table(matrix).to_csv(out / f"{stem}.csv"),
        matrix.save_json(out / f"{stem}.json"),
        matrix.save_png(out / f"{stem}.png", title="similarity sigma (eq. 14) between drivers and models"),
    ]
