"""Driving with an eq. (11) model: the online history, decisions every tau steps, the delay, SB3's state.

Any policy that maps the input vector of an :class:`~hcs_gym.representation.InputRepresentation` to
a command - the HCS cascade network, the behaviour-cloning MLP - drives HCSDriving-v0 the same way,
so that it is trained and driven on the same timing (eq. 11; ``hcs_gym.representation`` module
docstring):

* every observation o_k is pushed into the representation's :class:`~hcs_gym.representation.HistoryBuffer`
  (restarted at ``episode_start`` or for a car's first observation);
* at steps k = 0, tau, 2 tau, ... of a car's episode the model decides from the sample of o_k; the
  decision is the command of step k + tau + delay - 1 (its training target) and is held for tau
  steps, so decisions follow each other without gap or overlap;
* before the first decision takes effect (steps 0 .. tau + delay - 2) the car holds the command it
  started with, the observation's previous command (0 at reset), as the scripted drivers do;
* decided commands are clipped to the action space (eq. 30-31: |delta| <= 0.2 rad,
  -8000 <= P_f <= 4000 N).

The per-car memory (:class:`DecisionState`: the history buffer and the last few decisions) travels in
Stable-Baselines3's ``state``, so batched observations (n, 35) work and car i of a batch drives
exactly as it would alone. :class:`RepresentationPolicy` is the base of such policies: SB3's
``predict`` on this schedule, with the steering deadband, and the open-loop e_RMS on recordings.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.imitation.demonstrations import EpisodeSource, load_episodes, training_set
from hcs_gym.layout import COMMAND_SLICE, FORCE_MAX_N, FORCE_MIN_N, OBS_SIZE, STEER_LIMIT_RAD
from hcs_gym.representation import HistoryBuffer, InputRepresentation

COMMAND_LOW = np.array([-STEER_LIMIT_RAD, FORCE_MIN_N])
"""Lower command limits [delta_rad, P_f_N] (eq. 30-31)."""
COMMAND_HIGH = np.array([STEER_LIMIT_RAD, FORCE_MAX_N])
"""Upper command limits [delta_rad, P_f_N]."""

Decide = Callable[[np.ndarray], np.ndarray]
"""A model: input vectors (m, n_inputs) -> commands (m, 2) [delta_rad, P_f_N] in physical units."""
Revise = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""An output model: (input vectors (m, n_inputs), the model's commands (m, 2), each car's previous
decision (m, 2), each car's output memory (m,)) -> the commands decided (m, 2) [delta_rad, P_f_N]
and the new memory (m,)."""


@dataclass(frozen=True)
class DecisionState:
    """Per-car memory carried in SB3's ``state``.

    ``history``: the representation's :class:`~hcs_gym.representation.HistoryBuffer` (its ``steps``
    count this episode's observations); ``decisions`` (n_cars, n_slots, 2) float64: the last
    ``n_slots`` decided commands, decision j (made at step j tau) in slot ``j % n_slots``;
    ``memory`` (n_cars,) float64: the output model's per-car memory (0 at an episode's start).
    """

    history: HistoryBuffer
    decisions: np.ndarray
    memory: np.ndarray

    @property
    def n_cars(self) -> int:
        return self.history.n_cars


@dataclass(frozen=True)
class DecisionSchedule:
    """When an eq. (11) model decides and which decision applies at each step (module docstring)."""

    representation: InputRepresentation

    @property
    def n_slots(self) -> int:
        """Decisions kept per car: enough to cover the tau + delay - 1 steps they wait."""
        return self.representation.target_offset // self.representation.tau + 2

    def initial_state(self, n_cars: int) -> DecisionState:
        """Fresh memory for ``n_cars`` cars (each starts an episode at its next observation)."""
        return DecisionState(
            self.representation.new_buffer(n_cars), np.zeros((n_cars, self.n_slots, 2)), np.zeros(n_cars)
        )

    def predict(
        self,
        decide: Decide,
        observation: np.ndarray,
        state: DecisionState | None = None,
        episode_start: np.ndarray | None = None,
        revise: Revise | None = None,
    ) -> tuple[np.ndarray, DecisionState]:
        """SB3-style step: observation (35,) -> command (2,) or (n, 35) -> (n, 2) float32, new state.

        ``decide`` is called once per step on the input vectors of the cars that decide now;
        ``revise`` (if given) then turns its commands into the decisions, knowing each car's previous
        decision (the observation's previous command before the first one).
        ``state`` None starts every car's episode; ``episode_start`` (n,) restarts the cars marked
        True. ValueError for an observation of another shape, NaN/inf values, or a state of another
        number of cars.
        """
        try:
            obs = np.asarray(observation, dtype=np.float32)
        except (TypeError, ValueError):  # strings, ragged nesting, objects
            raise ValueError(f"observation must be numbers, got {observation!r:.80}") from None
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[1] != OBS_SIZE:
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (n, {OBS_SIZE}), got {obs.shape}")
        if not np.all(np.isfinite(batch)):
            raise ValueError("observation contains NaN or inf")
        n = batch.shape[0]
        if state is None:
            state = self.initial_state(n)
        elif not isinstance(state, DecisionState) or state.n_cars != n:
            cars = state.n_cars if isinstance(state, DecisionState) else type(state).__name__
            raise ValueError(f"state is for {cars} cars, the observation for {n}")
        rep = self.representation
        history = rep.push(state.history, batch, episode_start)
        decisions = state.decisions.copy()
        step = history.steps - 1  # this observation's step in each car's episode
        memory = np.where(step == 0, 0.0, state.memory)
        deciding = np.flatnonzero(step % rep.tau == 0)
        if deciding.size:
            features = rep.online_features(history, batch)[deciding]
            decided = np.asarray(decide(features), dtype=np.float64)
            if revise is not None:
                count = step[deciding] // rep.tau
                previous = np.where(
                    (count > 0)[:, None],
                    decisions[deciding, (count - 1) % self.n_slots],
                    batch[deciding, COMMAND_SLICE].astype(np.float64),
                )
                decided, memory[deciding] = revise(features, decided, previous, memory[deciding])
            decided = np.clip(decided, COMMAND_LOW, COMMAND_HIGH)
            decisions[deciding, (step[deciding] // rep.tau) % self.n_slots] = decided
        source = step - rep.target_offset  # the decision step whose command applies now, if >= 0
        waiting = source < 0
        slot = (np.maximum(source, 0) // rep.tau) % self.n_slots
        command = np.where(
            waiting[:, None], batch[:, COMMAND_SLICE].astype(np.float64), decisions[np.arange(n), slot]
        )
        action = command.astype(np.float32)
        return (action[0] if single else action), DecisionState(history, decisions, memory)


def open_loop_rms(decide: Decide, X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per-output e_RMS (delta rad, P_f N) of a model on samples (X, y), its commands clipped as
    :meth:`DecisionSchedule.predict` applies them: the open-loop error the article's tables report."""
    predicted = np.clip(np.asarray(decide(X), dtype=np.float64), COMMAND_LOW, COMMAND_HIGH)
    return np.sqrt(np.mean((predicted - y) ** 2, axis=0))


def check_deadband_setting(value: float | str, owner: str) -> float | str:
    """``value`` if it is a valid ``steer_deadband_rad`` setting of ``owner`` ('auto' or a finite
    number of radians >= 0), else ValueError naming both."""
    if value != "auto" and not (
        isinstance(value, int | float) and not isinstance(value, bool) and 0.0 <= value < np.inf
    ):
        raise ValueError(f"{owner} steer_deadband_rad must be 'auto' or a finite value >= 0, got {value!r}")
    return value


def hold_small_steering(action: np.ndarray, observation: np.ndarray, deadband_rad: float) -> np.ndarray:
    """The steering deadband of a driver who corrects only when it is worth it (:mod:`agents.imitation.hcs`):
    commands (2,) / (n, 2) whose steering differs from the observation's previous steering u_{k-1}
    by at most ``deadband_rad`` keep that steering; a copy, or ``action`` itself when the deadband is 0."""
    if deadband_rad <= 0.0:
        return action
    previous = np.asarray(observation, dtype=np.float32)[..., COMMAND_SLICE.start]
    held = np.array(action, copy=True)
    held[..., 0] = np.where(np.abs(held[..., 0] - previous) <= deadband_rad, previous, held[..., 0])
    return held


class RepresentationPolicy:
    """What an imitation model on an :class:`InputRepresentation` does once it can map input vectors
    to commands (``predict_commands``, in subclasses): its open-loop e_RMS on recordings and SB3-style
    driving with the representation's running buffer and the steering deadband
    (``steer_deadband_rad_``). Shared by :class:`agents.imitation.hcs.HCSAgent` and
    :class:`agents.imitation.bc.BCAgent`."""

    representation: InputRepresentation

    def predict_commands(self, X: np.ndarray) -> np.ndarray:
        """The network's commands (m, 2) [delta_rad, P_f_N] for input vectors X (m, n_inputs)."""
        raise NotImplementedError

    def _check_fitted(self) -> Any:
        """The fitted network; :class:`hcs_gym.checks.NotFittedError` naming the class if not fitted."""
        raise NotImplementedError

    def revise_commands(
        self, X: np.ndarray, commands: np.ndarray, previous: np.ndarray, memory: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The decisions (m, 2) from the network's commands for inputs X, each car's previous decision
        and output memory (:data:`Revise`): the network's commands themselves and the memory unchanged,
        unless a subclass has an output model."""
        del X, previous
        return commands, memory

    def open_loop_rms_of(self, X: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Per-output e_RMS (rad, N) of the network on samples (X, y), commands clipped as applied."""
        return open_loop_rms(self.predict_commands, X, y)

    def open_loop_rms(self, episodes: EpisodeSource | Iterable[EpisodeSource]) -> np.ndarray:
        """Open-loop e_RMS (delta rad, P_f N) on recorded episodes: the network fed the recorded
        inputs, compared with the recorded (intended) targets."""
        return self.open_loop_rms_of(*training_set(self.representation, load_episodes(episodes)))

    def initial_state(self, n_cars: int) -> DecisionState:
        """Fresh memory for ``n_cars`` cars (each starts an episode at its next observation)."""
        return DecisionSchedule(self.representation).initial_state(n_cars)

    def predict(
        self,
        observation: np.ndarray,
        state: DecisionState | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, DecisionState]:
        """SB3-style: observation (35,) -> command (2,) or (n, 35) -> (n, 2) float32, and the new state
        (:meth:`DecisionSchedule.predict`: history buffer and pending decisions).

        ``state`` None starts every car's episode; ``episode_start`` (n,) restarts the cars marked
        True. ``deterministic`` is accepted for SB3 compatibility (the network is deterministic).
        """
        del deterministic
        self._check_fitted()
        action, state = DecisionSchedule(self.representation).predict(
            self.predict_commands, observation, state, episode_start, self.revise_commands
        )
        return hold_small_steering(action, observation, getattr(self, "steer_deadband_rad_", 0.0)), state
