"""HMM-based stochastic similarity between trajectories (article eq. 12-26)."""
