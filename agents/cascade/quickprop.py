"""Quickprop (Fahlman 1988) and cascade-correlation training (Fahlman & Lebiere 1990), the
article's comparison trainer for Table 1 (and, through :mod:`agents.cascade.mlp`, Table 2).

Quickprop treats every weight separately: it fits a parabola through the current and previous
slope of the error with respect to that weight and jumps to its minimum, limited to ``mu`` times
the previous step, adding a plain gradient step ``-epsilon * slope`` when the slope still points
the same way (or the previous step was zero). :func:`quickprop_step` follows the public-domain
cascor reference code (Crowder's C port of Fahlman's Lisp), branch for branch.

Cascade-correlation trains, in turn:

* the output weights, minimising the summed squared error (batch, one update per epoch);
* a pool of candidate units, maximising S = sum_o |sum_p (V_p - mean V)(E_po - mean E_o)| / SSE,
  the covariance of the candidate value V with the residual errors E of each output (normalised
  by the residual sum of squares SSE, as cascor does). Candidates are ranked by S; the winner's
  output weights start at -correlation (Fahlman's initial guess).

Defaults (:class:`QuickpropTrainer`): mu = 1.75 (Fahlman 1988's recommended value); output
epsilon 0.35 / N and decay 1e-4; candidate epsilon 1.0 / (N m) and decay 0, with N the number of
patterns and m the candidate's fan-in (cascor 1.2's scaling); patience 8 epochs with change
thresholds 1 % (outputs) and 3 % (candidates) - all cascor's defaults except mu, which cascor
sets to 2.0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.cascade.activations import activate_columns
from agents.cascade.ndekf import CandidateResult
from agents.cascade.plateau import Plateau


@dataclass
class QuickpropState:
    """Per-weight quickprop memory: the previous step and the previous (decayed) slope."""

    deltas: np.ndarray
    prev_slopes: np.ndarray

    @classmethod
    def zeros_like(cls, weights: np.ndarray) -> QuickpropState:
        return cls(np.zeros_like(weights), np.zeros_like(weights))


def quickprop_step(
    weights: np.ndarray,
    slopes: np.ndarray,
    state: QuickpropState,
    epsilon: float,
    mu: float,
    decay: float,
) -> np.ndarray:
    """One quickprop update (Fahlman 1988). ``slopes`` are dE/dw of the error to *minimise*.

    Returns the new weights and updates ``state`` in place. With s = slope + decay w, p the
    previous s and d the previous step:

    * d = 0: step = -epsilon s;
    * d != 0: step = mu d if s has not shrunk below mu / (1 + mu) of p on d's side (the parabola
      would jump too far or the wrong way), else d s / (p - s); plus -epsilon s if s still has
      the sign that d descended along.
    """
    s = slopes + decay * weights
    d = state.deltas
    p = state.prev_slopes
    shrink = mu / (1.0 + mu)
    negative = d < 0.0
    positive = d > 0.0
    moved = negative | positive
    linear = ~moved | (negative & (s > 0.0)) | (positive & (s < 0.0))
    maximal = (negative & (s >= shrink * p)) | (positive & (s <= shrink * p))
    denominator = p - s
    parabolic = moved & ~maximal & (denominator != 0.0)
    maximal |= moved & ~maximal & (denominator == 0.0)
    step = np.where(linear, -epsilon * s, 0.0)
    step += np.where(maximal, mu * d, 0.0)
    ratio = np.divide(s, denominator, out=np.zeros_like(s), where=parabolic)
    step += np.where(parabolic, d * ratio, 0.0)
    state.deltas = step
    state.prev_slopes = s
    return weights + step


def correlation_scores(
    values: np.ndarray, slopes: np.ndarray, residuals: np.ndarray, features: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cascade-correlation objective of each candidate and its gradient.

    ``values``/``slopes`` (N, n_c): candidate values V and dV/dnet; ``residuals`` (N, n_o):
    E = output - target of the current network; ``features`` (N, m): the candidates' inputs.
    Returns (S (n_c,), correlations (n_c, n_o), dS/dw (n_c, m)).
    """
    centred = residuals - residuals.mean(axis=0)
    sse = float(np.sum(residuals**2))
    sse = sse if sse > 0.0 else 1.0
    correlations = (values - values.mean(axis=0)).T @ centred / sse
    scores = np.abs(correlations).sum(axis=1)
    direction = centred @ np.sign(correlations).T / sse  # (N, n_c)
    gradient = (direction * slopes).T @ features
    return scores, correlations, gradient


@dataclass
class QuickpropTrainer:
    """Cascade-correlation with quickprop (see the module docstring for the defaults' sources)."""

    mu: float = 1.75
    output_epsilon: float = 0.35
    output_decay: float = 1e-4
    candidate_epsilon: float = 1.0
    candidate_decay: float = 0.0
    weight_range: float = 1.0
    output_epochs: int = 200
    candidate_epochs: int = 200
    output_patience: int = 8
    candidate_patience: int = 8
    output_change: float = 0.01
    candidate_change: float = 0.03

    def initial_output_weights(self, n_outputs: int, n_features: int, rng: np.random.Generator) -> np.ndarray:
        """cascor: input-to-output weights start uniform in [-weight_range, weight_range]."""
        return rng.uniform(-self.weight_range, self.weight_range, size=(n_outputs, n_features))

    def train_outputs(
        self,
        features: np.ndarray,
        targets: np.ndarray,
        weights: np.ndarray,
        rng: np.random.Generator,
        where: str,
    ) -> tuple[np.ndarray, int]:
        """Batch quickprop on the output weights (n_o, m); return the final weights and epochs."""
        del rng, where  # batch training: no pattern order, nothing can diverge silently
        state = QuickpropState.zeros_like(weights)
        epsilon = self.output_epsilon / features.shape[0]
        plateau = Plateau(self.output_patience, self.output_change, self.output_epochs, rule="change")
        while not plateau.done:  # one pass: error and slopes at the current weights, then a step
            residuals = features @ weights.T - targets
            plateau.update(float(np.sum(residuals**2)))
            weights = quickprop_step(
                weights, residuals.T @ features, state, epsilon, self.mu, self.output_decay
            )
        return weights, plateau.epochs

    def train_candidates(
        self,
        features: np.ndarray,
        targets: np.ndarray,
        output_weights: np.ndarray,
        kinds: np.ndarray,
        frequencies: np.ndarray,
        rng: np.random.Generator,
        where: str,
    ) -> CandidateResult:
        """Maximise each candidate's correlation with the frozen network's residuals."""
        del where
        n_cand = kinds.shape[0]
        n_patterns, m0 = features.shape
        residuals = features @ output_weights.T - targets
        weights = rng.uniform(-self.weight_range, self.weight_range, size=(n_cand, m0))
        state = QuickpropState.zeros_like(weights)
        epsilon = self.candidate_epsilon / (n_patterns * m0)
        plateau = Plateau(
            self.candidate_patience,
            self.candidate_change,
            self.candidate_epochs,
            rule="change",
            wait_for_change=True,
        )
        # cascor's first pass only measures the correlations (it counts as an epoch); each later
        # pass steps the weights with the previous pass's slopes and measures the new ones
        scores, correlations, gradient = correlation_scores(
            *activate_columns(features @ weights.T, kinds, frequencies), residuals, features
        )
        while not plateau.done:
            weights = quickprop_step(weights, -gradient, state, epsilon, self.mu, self.candidate_decay)
            scores, correlations, gradient = correlation_scores(
                *activate_columns(features @ weights.T, kinds, frequencies), residuals, features
            )
            plateau.update(-float(scores.max()))
        winner = int(np.argmax(scores))
        return CandidateResult(
            index=winner,
            input_weights=weights[winner].copy(),
            output_weights=None,
            initial_output_weights=-correlations[winner],
            epochs=plateau.epochs + 1,
            scores=-scores,
        )
