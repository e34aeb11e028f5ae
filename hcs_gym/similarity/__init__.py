"""HMM-based stochastic similarity between trajectories (article eq. 12-26, 39; Fig. 2-3; Table 3).

Trajectories carry a role per channel (state -> FFT, command -> FWT) and a sample period
(:class:`SampledTrajectory`; episodes supply theirs, bare arrays only in the env's 5-column layout).

Pipeline: 16-sample frames (50 % overlap) -> Hamming+FFT PSD (states) / sequency FWT PSD (commands)
-> per-dimension scaling from the reference -> LBG codebook (128) -> discrete HMMs (8 states,
Baum-Welch) -> ``sigma = sqrt(P_12 P_21 / (P_11 P_22))``.

Main entry points: :class:`StochasticSimilarity` (fit on a human reference, score trajectories,
Table-3-style matrices), :func:`hmm_similarity` (two symbol sequences), :class:`HMMSimilarity` (a
Gymnasium wrapper adding ``info["hmm_similarity"]``), :func:`score_rollouts`, :class:`LearningMonitor`.
"""

from hcs_gym.similarity.features import fft_psd, frames, fwt, fwt_psd, ifwt, n_full_frames, psd_features
from hcs_gym.similarity.hmm import DiscreteHMM, HMMFit, baum_welch, fit_hmm
from hcs_gym.similarity.measure import (
    HMMSettings,
    StochasticSimilarity,
    hmm_similarity,
    sigma_from_log_likelihoods,
    single_state_sigma,
)
from hcs_gym.similarity.monitor import LearningMonitor, window_probabilities
from hcs_gym.similarity.symbolise import Symboliser
from hcs_gym.similarity.table import SimilarityMatrix
from hcs_gym.similarity.trajectories import SampledTrajectory
from hcs_gym.similarity.vq import Codebook, lbg
from hcs_gym.similarity.wrapper import HMMSimilarity, RolloutScores, score_rollouts

__all__ = [
    "Codebook",
    "DiscreteHMM",
    "HMMFit",
    "HMMSettings",
    "HMMSimilarity",
    "LearningMonitor",
    "RolloutScores",
    "SampledTrajectory",
    "SimilarityMatrix",
    "StochasticSimilarity",
    "Symboliser",
    "baum_welch",
    "fft_psd",
    "fit_hmm",
    "frames",
    "fwt",
    "fwt_psd",
    "hmm_similarity",
    "ifwt",
    "lbg",
    "n_full_frames",
    "psd_features",
    "score_rollouts",
    "sigma_from_log_likelihoods",
    "single_state_sigma",
    "window_probabilities",
]
