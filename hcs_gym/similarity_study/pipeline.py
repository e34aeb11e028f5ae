"""One call for the whole study: the Table-3 matrix, the ceiling and fidelity, the classification.

:func:`run_study` takes each driver's reference runs (its training recordings), optionally its
held-out runs (other roads) and its model's rollouts, and returns a :class:`StudyResult`;
:mod:`~hcs_gym.similarity_study.report` prints and saves it (``hcs-gym similarity`` does both).
Without held-out runs there is nothing to classify and no ceiling: the result holds the matrix and
the models' sigma only. With one driver it holds the matrix (sigma between the driver's runs, its
held-out runs and its model's runs) and the ceiling; classification, which needs two drivers, is
skipped with a note.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hcs_gym.evaluation.table import Table
from hcs_gym.similarity import SimilarityMatrix, StochasticSimilarity
from hcs_gym.similarity_study.aggregate import DEFAULT_WINDOW_S
from hcs_gym.similarity_study.bayes import GaussianBayesClassifier
from hcs_gym.similarity_study.classification import (
    Classification,
    classify_by_aggregates,
    classify_by_similarity,
    closest_pair,
)
from hcs_gym.similarity_study.runs import RunGroups
from hcs_gym.similarity_study.table3 import (
    fidelity_table,
    rollouts_table,
    scorable,
    similarity_table,
    study_groups,
    study_similarity,
)


def default_bayes_classifiers() -> tuple[GaussianBayesClassifier, ...]:
    """The two Bayes classifiers reported: diagonal covariance, and full covariance shrunk 0.1 to its
    diagonal."""
    return GaussianBayesClassifier("diagonal"), GaussianBayesClassifier("full", shrinkage=0.1)


@dataclass(frozen=True, eq=False)
class StudyResult:
    """Everything the study found.

    Attributes:
        drivers: the drivers with references, in order.
        matrix: sigma between every group (:func:`~hcs_gym.similarity_study.table3.similarity_table`).
        fidelity: per driver ceiling, own-model sigma and the best other model
            (:func:`~hcs_gym.similarity_study.table3.fidelity_table`).
        rollouts: per model rollout its road, end reason and speed
            (:func:`~hcs_gym.similarity_study.table3.rollouts_table`; None without models).
        classifications: similarity first, then each Bayes classifier (empty without held-out runs).
        pair: the matched pair the classifications are also restricted to (None without held-out runs).
        notes: what was skipped and why, one line each.
    """

    drivers: tuple[str, ...]
    matrix: SimilarityMatrix
    fidelity: Table
    rollouts: Table | None = None
    classifications: tuple[Classification, ...] = ()
    pair: tuple[str, str] | None = None
    notes: tuple[str, ...] = ()

    @property
    def pair_classifications(self) -> tuple[Classification, ...]:
        """Each classification with only the matched pair as candidates, over that pair's runs."""
        if self.pair is None:
            return ()
        return tuple(c.restricted(self.pair) for c in self.classifications)


def run_study(
    references: RunGroups,
    held_out: RunGroups | None = None,
    models: RunGroups | None = None,
    *,
    similarity: StochasticSimilarity | None = None,
    bayes: Sequence[GaussianBayesClassifier] | None = None,
    window_s: float = DEFAULT_WINDOW_S,
    pair: Sequence[str] | None = None,
) -> StudyResult:
    """Run the study (module docstring).

    Args:
        references: driver -> reference runs (>= 2 drivers to classify).
        held_out: driver -> held-out runs to classify and to measure the ceiling with.
        models: driver -> rollouts of that driver's model (``"<driver>'s HCS model"`` in the matrix);
            rollouts too short to train an HMM (a model that left the road at once) are listed in
            ``rollouts`` but not scored, and a model without a scorable rollout is not in the matrix.
        similarity: settings of sigma (default :func:`~hcs_gym.similarity_study.table3.study_similarity`).
        bayes: the Bayes classifiers to report (default :func:`default_bayes_classifiers`).
        window_s: window of the aggregate statistics, s.
        pair: two drivers to restrict the classification to (default: :func:`closest_pair`).
    """
    similarity = study_similarity() if similarity is None else similarity
    drivers = tuple(references)
    unknown = [d for d in [*(held_out or {}), *(models or {})] if d not in references]
    if unknown:
        raise ValueError(f"held-out runs or models of drivers without reference recordings: {unknown}")
    if pair is not None and (len(pair) != 2 or pair[0] == pair[1] or any(d not in references for d in pair)):
        raise ValueError(f"the pair must be two different drivers among {list(drivers)}, got {list(pair)}")
    scored = {d: [r for r in runs if scorable(r, similarity)] for d, runs in (models or {}).items()}
    groups, recorded = study_groups(references, held_out, {d: runs for d, runs in scored.items() if runs})
    matrix = similarity_table(groups, recorded, similarity)
    fidelity = fidelity_table(matrix, drivers)
    rollouts = rollouts_table(models, similarity) if models else None
    notes = []
    if similarity.fitted:
        notes.append("codebook and scaling of the given fitted measure, not fitted on these runs")
    if not held_out:
        notes.append("no held-out runs: nothing to classify, no ceiling")
    elif len(drivers) < 2:
        notes.append(f"one driver ({drivers[0]}): classification needs two drivers' references, skipped")
    if not held_out or len(drivers) < 2:
        return StudyResult(drivers, matrix, fidelity, rollouts, notes=tuple(notes))
    runs = [run for driver_runs in held_out.values() for run in driver_runs]
    classifications = [classify_by_similarity(references, runs, similarity)]
    for classifier in default_bayes_classifiers() if bayes is None else bayes:
        classifications.append(classify_by_aggregates(references, runs, classifier, window_s))
    first, second = closest_pair(references, window_s) if pair is None else pair
    return StudyResult(
        drivers, matrix, fidelity, rollouts, tuple(classifications), (first, second), tuple(notes)
    )
