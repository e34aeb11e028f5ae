"""The similarity study: the article's Table 3 for any drivers and models, the ceiling, and
the driver-classification experiment (sigma against a Bayes classifier on aggregate statistics).

* :mod:`~hcs_gym.similarity_study.runs` - :class:`Run` (one episode as the study sees it),
  :func:`load_driver_runs` (datasets grouped by driver, one step period checked).
* :mod:`~hcs_gym.similarity_study.rollouts` - :func:`roll_out` any SB3-style policy on the roads of
  recorded runs (:func:`drives_like`) or on seeded random roads (:func:`random_drives`);
  :func:`model_rollouts` rolls out each driver's model where :func:`model_drives` says.
* :mod:`~hcs_gym.similarity_study.table3` - :func:`similarity_table` (Table 3), :func:`ceiling_table`,
  :func:`fidelity_table`, :func:`similarity_ceiling`, :func:`rollouts_table`, :func:`study_similarity`
  (the settings), :func:`study_measure` (the matrix's measure, fitted, to save and reuse).
* :mod:`~hcs_gym.similarity_study.aggregate` - per-window aggregate statistics of driving.
* :mod:`~hcs_gym.similarity_study.bayes` - :class:`GaussianBayesClassifier` (equal priors).
* :mod:`~hcs_gym.similarity_study.classification` - :func:`classify_by_similarity`,
  :func:`classify_by_aggregates`, :class:`Classification` (accuracy, confusion), :func:`closest_pair`.
* :mod:`~hcs_gym.similarity_study.pipeline` - :func:`run_study` -> :class:`StudyResult`.
* :mod:`~hcs_gym.similarity_study.report` - :func:`format_study`, :func:`save_study` (CSV, PNG, Markdown).

Like the rest of ``hcs_gym`` it imports no agent: models come in as SB3-style policies.
"""

from hcs_gym.similarity_study.aggregate import AGGREGATE_FEATURES, DEFAULT_WINDOW_S, window_features
from hcs_gym.similarity_study.bayes import GaussianBayesClassifier
from hcs_gym.similarity_study.classification import (
    Classification,
    classify_by_aggregates,
    classify_by_similarity,
    closest_pair,
)
from hcs_gym.similarity_study.pipeline import StudyResult, default_bayes_classifiers, run_study
from hcs_gym.similarity_study.report import classification_markdown, format_study, save_study
from hcs_gym.similarity_study.rollouts import (
    Drive,
    drives_like,
    drives_on_new_roads,
    model_drives,
    model_rollouts,
    random_drives,
    roll_out,
)
from hcs_gym.similarity_study.runs import Run, check_same_step, group_by_driver, load_driver_runs, load_runs
from hcs_gym.similarity_study.table3 import (
    STUDY_CODEBOOK_SIZE,
    ceiling_table,
    fidelity_table,
    held_out_label,
    model_label,
    rollouts_table,
    similarity_ceiling,
    similarity_table,
    study_measure,
    study_similarity,
)

__all__ = [
    "AGGREGATE_FEATURES",
    "DEFAULT_WINDOW_S",
    "STUDY_CODEBOOK_SIZE",
    "Classification",
    "Drive",
    "GaussianBayesClassifier",
    "Run",
    "StudyResult",
    "ceiling_table",
    "check_same_step",
    "classification_markdown",
    "classify_by_aggregates",
    "classify_by_similarity",
    "closest_pair",
    "default_bayes_classifiers",
    "drives_like",
    "drives_on_new_roads",
    "fidelity_table",
    "format_study",
    "group_by_driver",
    "held_out_label",
    "load_driver_runs",
    "load_runs",
    "model_drives",
    "model_label",
    "model_rollouts",
    "random_drives",
    "roll_out",
    "rollouts_table",
    "run_study",
    "save_study",
    "similarity_ceiling",
    "similarity_table",
    "study_measure",
    "study_similarity",
    "window_features",
]
