"""Skill criteria and stability profiles for any SB3-style policy (the article's "Future Work", Fig. 9).

* :mod:`~hcs_gym.evaluation.trajectory` - :class:`Trajectory`: what an episode leaves to score.
* :mod:`~hcs_gym.evaluation.criteria` - :func:`skill_criteria` of one trajectory, :data:`CRITERIA`.
* :mod:`~hcs_gym.evaluation.table` - :class:`EvaluationTable`: per-episode rows, summary, CSV, Markdown.
* :mod:`~hcs_gym.evaluation.batch` - driving a batch of episodes side by side in the vector env.
* :mod:`~hcs_gym.evaluation.parallel` - batches across joblib workers (loky, Ray, Dask).
* :mod:`~hcs_gym.evaluation.policy_runs` - :func:`evaluate` (the table), :func:`rollout` (trajectories).
* :mod:`~hcs_gym.evaluation.stability` - :func:`stability_profile`: s-curve success maps.
"""

from hcs_gym.evaluation.batch import EpisodeSpec, drive_batch
from hcs_gym.evaluation.criteria import CRITERIA, CRITERION_NAMES, CriteriaSettings, Criterion, skill_criteria
from hcs_gym.evaluation.policy_runs import evaluate, road_label, rollout
from hcs_gym.evaluation.stability import StabilityProfile, stability_profile
from hcs_gym.evaluation.table import EvaluationTable, Table
from hcs_gym.evaluation.trajectory import COMPLETED, INVALID_ACTION, Trajectory

__all__ = [
    "COMPLETED",
    "CRITERIA",
    "CRITERION_NAMES",
    "INVALID_ACTION",
    "CriteriaSettings",
    "Criterion",
    "EpisodeSpec",
    "EvaluationTable",
    "StabilityProfile",
    "Table",
    "Trajectory",
    "drive_batch",
    "evaluate",
    "road_label",
    "rollout",
    "skill_criteria",
    "stability_profile",
]
