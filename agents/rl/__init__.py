"""RL baselines: PPO, SAC and TD3 of stable-baselines3 trained on HCSDriving-v0's fast vector env.

* :func:`train_rl` (:mod:`agents.rl.training`) trains one algorithm with its tuned defaults
  (:data:`DEFAULTS`), checks it on held-out roads as it learns, writes checkpoints and the final
  policy directory;
* :func:`load_rl_policy` / :class:`RLPolicy` (:mod:`agents.rl.policy`): a saved policy whose
  ``predict`` takes raw observations in physical units and returns physical actions, normalising,
  rescaling and holding actions itself, so it plugs into :mod:`hcs_gym.evaluation` like any policy;
* :mod:`agents.rl.policy_file` and :mod:`agents.rl.network`: the pickle-free policy file
  (``policy.npz``: the acting network's weights, its description, spaces, rescaling, normalisation);
* :mod:`agents.rl.sb3_zip`: SB3-zip policy directories of earlier versions, loaded only when trusted;
* :mod:`agents.rl.normalization`: the observation normalisation saved with it;
* :mod:`agents.rl.held_out`: the held-out roads and the quick completion/speed check;
* :mod:`agents.rl.curves`: the learning curve (CSV, PNG).

Loading a policy file never runs its content; SB3 zips (pickle) load only with ``trust_pickle=True``.
"""

from agents.rl.curves import EvalPoint, plot_curves, read_curve_csv
from agents.rl.held_out import RoadScores, drive_roads, held_out_roads
from agents.rl.normalization import NormalizationState, physical_scales
from agents.rl.policy import HoldState, RLPolicy, load_rl_policy
from agents.rl.settings import ALGORITHMS, DEFAULTS, AlgoSettings
from agents.rl.training import TrainingResult, train_rl

__all__ = [
    "ALGORITHMS",
    "DEFAULTS",
    "AlgoSettings",
    "EvalPoint",
    "HoldState",
    "NormalizationState",
    "RLPolicy",
    "RoadScores",
    "TrainingResult",
    "drive_roads",
    "held_out_roads",
    "load_rl_policy",
    "physical_scales",
    "plot_curves",
    "read_curve_csv",
    "train_rl",
]
