"""The baselines an HCS model is compared with (issue 7), in one import.

* reinforcement learning, :mod:`agents.rl`: :func:`train_rl` (PPO, SAC, TD3 of stable-baselines3 on
  the fast vector env) and :func:`load_rl_policy` (an SB3-style policy on raw observations);
* behaviour cloning, :mod:`agents.bc`: :class:`BCAgent` (an MLP on the HCS agent's input
  representation, sized after its cascade network by eq. (1), trained on the same recordings).

``hcs-gym compare`` (:mod:`agents.compare`) trains and scores them beside the HCS models.
"""

from agents.bc import BCAgent, BCModelFileError, cascade_weights, matched_hidden_layers
from agents.rl import ALGORITHMS, DEFAULTS, RLPolicy, TrainingResult, load_rl_policy, train_rl

__all__ = [
    "ALGORITHMS",
    "DEFAULTS",
    "BCAgent",
    "BCModelFileError",
    "RLPolicy",
    "TrainingResult",
    "cascade_weights",
    "load_rl_policy",
    "matched_hidden_layers",
    "train_rl",
]
