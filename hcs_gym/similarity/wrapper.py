"""Score rollouts against a human reference: a Gymnasium wrapper and a batch scorer.

:class:`HMMSimilarity` records, per step k, the state ``x_k = o_k[0:3]`` the action was taken in and the
command actually applied ``u_k = o_{k+1}[3:5]`` (the env writes the clipped float32 command that
produced o_{k+1} there, see the observation table of ``HCSDriving-v0``), so the recorded trajectory
matches a recorded episode's ``states``/``commands`` exactly. At the episode's last step it adds

* ``info["hmm_similarity"]``: sigma (eq. 14) of the episode against the fitted reference, unclipped;
* ``info["hmm_similarity_reason"]``: only when sigma is ``nan`` — why (episode shorter than the
  minimum, non-finite samples, ...). Scoring never raises during training.

The wrapper records the columns the reference's channel roles ask for: states and commands for a
reference in the env's layout, the commands alone for a commands-only reference (an imported log), the
states alone for a states-only one; every sample ``DT_S`` times the env's ``action_repeat`` apart
(the measure resamples it to its own rate).

Wrap outside any time limit (``gym.make`` already puts its ``TimeLimit`` inside), so the wrapper sees
the episode's real end; it is a single-env wrapper (score vector-env rollouts with :func:`score_rollouts`).

The minimum episode length defaults to as many symbols as the HMM has states (an HMM with more states
than observations is not identifiable): ``frame + frame / 2 * (n_states - 1)`` steps, 72 for the
article's 16-sample frames and 8 states.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from hcs_gym.checks import is_integer
from hcs_gym.layout import COMMAND_SLICE, DT_S, STATE_SLICE
from hcs_gym.similarity.features import n_full_frames
from hcs_gym.similarity.measure import StochasticSimilarity
from hcs_gym.similarity.trajectories import COMMAND, STATE, SampledTrajectory

INFO_KEY = "hmm_similarity"
REASON_KEY = "hmm_similarity_reason"


def resolve_reference(reference: Any, **similarity_kwargs: Any) -> StochasticSimilarity:
    """A fitted :class:`StochasticSimilarity` from itself, a saved file, or reference trajectories."""
    if isinstance(reference, StochasticSimilarity):
        reference._check_fitted()
        if similarity_kwargs:
            raise ValueError(
                f"similarity options {sorted(similarity_kwargs)} given with an already fitted reference"
            )
        return reference
    if isinstance(reference, str | Path):
        return StochasticSimilarity.load(reference)
    return StochasticSimilarity(**similarity_kwargs).fit(reference)


def default_min_steps(similarity: StochasticSimilarity) -> int:
    """Fewest steps giving at least one symbol per HMM state."""
    return int(similarity.frame + (similarity.frame // 2) * (similarity.settings_.n_states - 1))


def check_min_steps(similarity: StochasticSimilarity, min_steps: Any) -> int:
    """``min_steps`` (samples of the shortest episode scored; None: :func:`default_min_steps`) as an
    int of at least one frame (one symbol), else ValueError naming ``min_steps``."""
    if min_steps is None:
        return default_min_steps(similarity)
    if not is_integer(min_steps) or min_steps < similarity.min_samples:
        raise ValueError(
            f"min_steps must be an integer >= one frame ({similarity.min_samples} samples: one symbol), "
            f"got {min_steps!r}"
        )
    return int(min_steps)


def score_or_reason(
    similarity: StochasticSimilarity, trajectory: Any, min_steps: int
) -> tuple[float, str | None]:
    """(sigma, None), or (nan, reason) when the trajectory (at the measure's rate, ``min_steps`` counted
    there) is too short or its data are unusable."""
    try:
        piece = similarity.symboliser_.sampled(trajectory, "episode")
    except ValueError as error:
        return float("nan"), str(error)
    if piece.n_steps < min_steps:
        return float("nan"), (
            f"episode of {piece.n_steps} steps is shorter than the minimum of {min_steps} steps "
            f"({n_full_frames(piece.n_steps, similarity.frame)} symbols; "
            f"{similarity.settings_.n_states} HMM states)"
        )
    try:
        return similarity.score(piece), None
    except ValueError as error:
        return float("nan"), str(error)


def recorded_columns(
    state_index: np.ndarray, command_index: np.ndarray, channels: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """(state columns, command columns) of the observation to record for a reference with roles
    ``channels``: all of them, the commands alone, or the states alone; ValueError if none fits."""
    options = [
        (state_index, command_index),
        (state_index[:0], command_index),
        (state_index, command_index[:0]),
    ]
    for states, commands in options:
        if (STATE,) * states.size + (COMMAND,) * commands.size == channels:
            return states, commands
    raise ValueError(
        f"observation slices give {state_index.size + command_index.size} dimensions per step, the reference "
        f"has {len(channels)} (observation: {state_index.size} states + {command_index.size} commands; "
        f"reference channels {channels})"
    )


class HMMSimilarity(gym.Wrapper):
    """Put sigma of each finished episode against a human reference into the final step's info.

    Args:
        env: an env with the ``HCSDriving-v0`` observation layout (states at ``state_slice``, the
            applied command at ``command_slice``).
        reference: a fitted :class:`StochasticSimilarity`, a file saved by it, or the human reference
            trajectories (fitted here with ``similarity_kwargs``).
        min_steps: shorter episodes get ``nan`` and a reason (default :func:`default_min_steps`).
        state_slice, command_slice: where the state and the applied command sit in the observation.
        **similarity_kwargs: options of :class:`StochasticSimilarity` when ``reference`` is trajectories.

    Attributes: ``similarity`` (the fitted reference), ``trajectory`` (the current episode so far, (k, d)
    in the reference's channel order), ``sample_period_s`` (the env's step, s).
    """

    def __init__(
        self,
        env: gym.Env,
        reference: Any,
        *,
        min_steps: int | None = None,
        state_slice: slice = STATE_SLICE,
        command_slice: slice = COMMAND_SLICE,
        **similarity_kwargs: Any,
    ) -> None:
        super().__init__(env)
        shape = getattr(env.observation_space, "shape", None)
        if shape is None or len(shape) != 1:
            raise ValueError(f"HMMSimilarity needs a flat Box observation, got {env.observation_space}")
        self.similarity = resolve_reference(reference, **similarity_kwargs)
        self._state_index, self._command_index = recorded_columns(
            np.arange(shape[0])[state_slice],
            np.arange(shape[0])[command_slice],
            self.similarity.symboliser_.channels_,
        )
        config = getattr(env.unwrapped, "config", None)
        self.sample_period_s = DT_S * int(getattr(config, "action_repeat", 1))
        self.min_steps = check_min_steps(self.similarity, min_steps)
        self._rows: list[np.ndarray] = []
        self._state: np.ndarray | None = None

    @property
    def trajectory(self) -> np.ndarray:
        """The episode's (states, applied commands) rows recorded so far: shape (k, d)."""
        width = self._state_index.size + self._command_index.size
        return np.array(self._rows, dtype=np.float64).reshape(-1, width)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and start a new trajectory."""
        observation, info = self.env.reset(**kwargs)
        self._rows = []
        self._state = np.asarray(observation, dtype=np.float64)[self._state_index]
        return observation, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env, record (x_k, u_k); on the last step add sigma to the info."""
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step() (HMMSimilarity)")
        observation, reward, terminated, truncated, info = self.env.step(action)
        current = np.asarray(observation, dtype=np.float64)
        self._rows.append(np.concatenate([self._state, current[self._command_index]]))
        self._state = current[self._state_index]
        if terminated or truncated:
            recorded = SampledTrajectory(
                self.trajectory, self.similarity.symboliser_.channels_, self.sample_period_s
            )
            sigma, reason = score_or_reason(self.similarity, recorded, self.min_steps)
            info = {**info, INFO_KEY: sigma}
            if reason is not None:
                info[REASON_KEY] = reason
            self._state = None
        return observation, reward, terminated, truncated, info


@dataclass(frozen=True)
class RolloutScores:
    """sigma of every rollout (nan where it could not be scored) and why not."""

    sigma: np.ndarray
    reasons: list[str | None]


def score_rollouts(
    reference: Any,
    rollouts: Iterable[Any],
    *,
    min_steps: int | None = None,
    progress: bool = True,
) -> RolloutScores:
    """Score many rollouts (trajectories or episodes) against one fitted reference.

    ``reference`` is anything :func:`resolve_reference` accepts; it is fitted (or loaded) once.
    """
    from tqdm.auto import tqdm

    similarity = resolve_reference(reference)
    minimum = check_min_steps(similarity, min_steps)
    results = [
        score_or_reason(similarity, rollout, minimum)
        for rollout in tqdm(rollouts, desc="sigma", unit="rollout", disable=not progress)
    ]
    return RolloutScores(np.array([r[0] for r in results], dtype=np.float64), [r[1] for r in results])
