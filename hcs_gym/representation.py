"""The input representation of an HCS model: histories, granularity and delay (eq. 11, 32-35).

Eq. (11) writes a human's control strategy as a static map of time histories,

    u[(k+1) tau + delay] = Gamma(x[k tau], ..., x[(k-m) tau], u[k tau], ..., u[(k-n) tau]),

and eq. (32)-(35) fix the driving inputs: ``n_s`` samples of the state (v_xi, v_eta, theta_dot),
``n_c`` samples of the command (delta, P_f), each oldest first, then ``n_r`` body-frame road-median
points ``x(1..n_r), y(1..n_r)``; ``n_inputs = 3 n_s + 2 n_c + 2 n_r``. ``n_s`` and ``n_c`` count
samples with the current one included (eq. 35 counts them so; the article's index ``k - n_s`` in
(32) would make n_s + 1).

Indices (the env docstring, :mod:`hcs_gym.env`). Observation o_k of HCSDriving-v0 holds x_k and
u_{k-1}, the command that produced x_k: the article's "current command" u[k] is our u_{k-1}, so
the article's u[j] is our u_{j-1} and its output u[(k+1) tau + delay] is our command

    u_{k + tau + delay - 1}      (``target_offset`` = tau + delay - 1 steps after the sample)

- the command the env applies ``target_offset`` steps after the observation o_k it is computed
from. With tau = 1 and delay = 0 that is u_k, what a policy returns for o_k; with tau = 3 and
delay = 2 the sample at step k is labelled with u_{k+4}. Histories are spaced tau steps apart: the
sample at step k reads the states and commands of o_k, o_{k-tau}, ..., o_{k-(h-1) tau}, h = max(n_s,
n_c) (commands u_{k-1}, u_{k-1-tau}, ...).

Road points. With ``n_r`` < 15 the points are chosen from the 15 preview points (no interpolation:
they are the env's exact sensor values): point i = 1..n_r is preview point ``round(15 i / n_r)``
(halves rounded up), about i * 100/n_r m ahead, the farthest always the 100 m point; exactly
equally spaced when n_r divides 15 (1, 3, 5, 15), otherwise within half a preview spacing (3.3 m).

One implementation, two uses:

* offline, :meth:`InputRepresentation.features` / :meth:`~InputRepresentation.training_pairs` build
  every sample of a recorded episode at once (vectorised gathers);
* online, a :class:`HistoryBuffer` (ring of the last ``history_steps + 1`` observations' state and
  command, per car) is updated by :meth:`~InputRepresentation.push` and read by
  :meth:`~InputRepresentation.online_features`; it is small, copyable and batched, so a policy keeps
  it in Stable-Baselines3's ``state``.

Both gather the same rows and pass them to one assembly function, so they give identical vectors.
Bounds (:mod:`hcs_gym.limits`): ``n_s``, ``n_c``, ``tau``, ``delay``, the history span
``history_steps`` and the wait ``target_offset`` are at most one default episode (15,000 steps),
checked on construction - so also wherever a representation is read from a model file - and the
arrays of a batch (the offline gather, a buffer for n cars) are refused, with their estimated
size, when they would take more than half the machine's memory.
Before enough history exists (steps k < ``history_steps``) both repeat the episode's first
observation o_0 (the car waiting at the start); training uses only samples whose history lies
inside the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from hcs_gym import ENV_ID
from hcs_gym.checks import check_non_negative_int, check_positive_int
from hcs_gym.layout import (
    COMMAND_SLICE,
    DT_S,
    N_PREVIEW,
    OBS_SIZE,
    PREVIEW_SPACING_M,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
    STATE_SLICE,
)
from hcs_gym.limits import check_memory, check_steps

OBSERVED_STATE_NAMES = ("v_xi", "v_eta", "theta_dot")
COMMAND_NAMES = ("delta", "P_f")
_N_STATE = STATE_SLICE.stop - STATE_SLICE.start
_N_COMMAND = COMMAND_SLICE.stop - COMMAND_SLICE.start
_ROW = slice(STATE_SLICE.start, COMMAND_SLICE.stop)  # what a history keeps of an observation: x_k, u_{k-1}


class EpisodeLike(Protocol):
    """What the representation reads of an episode (``hcs_gym.recording.Episode`` is one):
    ``observations`` (T + 1, 35) o_0..o_T, ``commands`` (T, 2) u_0..u_{T-1}, and optionally
    ``intended_commands`` (T, 2) or None and ``metadata`` (with ``dt_s``, ``env_id``, ``env_version``)."""

    observations: np.ndarray
    commands: np.ndarray


def road_point_indices(n_r: int) -> np.ndarray:
    """The 0-based preview-point indices (of 15) used for ``n_r`` road points (module docstring)."""
    if not 1 <= n_r <= N_PREVIEW:
        raise ValueError(f"n_r must be in 1..{N_PREVIEW}, got {n_r}")
    return np.array([math.floor(N_PREVIEW * i / n_r + 0.5) - 1 for i in range(1, n_r + 1)], dtype=np.int64)


@dataclass
class HistoryBuffer:
    """Online history of a batch of cars: the last ``length`` observations' (x_k, u_{k-1}) rows.

    ``rows`` (n_cars, length, 5) float64 ring: the row of step s of a car's episode lives at slot
    ``s % length``; ``steps`` (n_cars,) int64: how many observations the car has pushed since its
    episode started (so the newest is step ``steps - 1``). Filled with o_0 at an episode's start.
    """

    rows: np.ndarray
    steps: np.ndarray

    @property
    def n_cars(self) -> int:
        return int(self.steps.shape[0])

    def copy(self) -> HistoryBuffer:
        return HistoryBuffer(self.rows.copy(), self.steps.copy())


@dataclass(frozen=True)
class InputRepresentation:
    """Eq. (11), (32)-(35): ``n_s`` state and ``n_c`` command samples (current included) spaced
    ``tau`` steps, ``n_r`` road points, target ``delay`` steps later still (see module docstring)."""

    n_s: int
    n_c: int
    n_r: int = N_PREVIEW
    tau: int = 1
    delay: int = 0

    def __post_init__(self) -> None:
        for name, low in (("n_s", 0), ("n_c", 0), ("n_r", 1), ("tau", 1), ("delay", 0)):
            check = check_positive_int if low == 1 else check_non_negative_int
            object.__setattr__(self, name, check(getattr(self, name), f"InputRepresentation {name}"))
        road_point_indices(self.n_r)  # checks n_r <= 15
        for name in ("n_s", "n_c", "tau", "delay"):
            check_steps(getattr(self, name), f"InputRepresentation {name}")
        check_steps(self.history_steps, "InputRepresentation history span (max(n_s, n_c) - 1) * tau")
        check_steps(self.target_offset, "InputRepresentation wait for the target tau + delay - 1")

    # -- sizes and timing -------------------------------------------------------------------------
    @property
    def n_inputs(self) -> int:
        """Eq. (35): 3 n_s + 2 n_c + 2 n_r."""
        return _N_STATE * self.n_s + _N_COMMAND * self.n_c + 2 * self.n_r

    @property
    def n_history(self) -> int:
        """Observations a sample reads: max(n_s, n_c), at least the current one."""
        return max(self.n_s, self.n_c, 1)

    @property
    def history_steps(self) -> int:
        """Steps from the oldest observation a sample reads to the newest: (n_history - 1) tau."""
        return (self.n_history - 1) * self.tau

    @property
    def target_offset(self) -> int:
        """The sample at step k is labelled with u_{k + target_offset}: tau + delay - 1 (eq. 11)."""
        return self.tau + self.delay - 1

    @property
    def road_indices(self) -> np.ndarray:
        """0-based indices of the preview points used as road inputs."""
        return road_point_indices(self.n_r)

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Name of every input in order, e.g. ``v_xi[k-2]``, ``delta[k]``, ``x(15)``, in the article's
        indices: ``delta[k]`` is the command held in o_k, our u_{k-1}; ``x(j)`` preview point j."""

        def lag(h: int) -> str:
            return "k" if h == 0 else f"k-{h * self.tau}"

        states = [f"{name}[{lag(h)}]" for name in OBSERVED_STATE_NAMES for h in range(self.n_s - 1, -1, -1)]
        commands = [f"{name}[{lag(h)}]" for name in COMMAND_NAMES for h in range(self.n_c - 1, -1, -1)]
        points = [int(j) + 1 for j in self.road_indices]
        road = [f"x({j})" for j in points] + [f"y({j})" for j in points]
        return tuple(states + commands + road)

    @property
    def road_distances_m(self) -> np.ndarray:
        """Arc length ahead of each road input point, m."""
        return (self.road_indices + 1) * PREVIEW_SPACING_M

    def to_dict(self) -> dict[str, int]:
        return {"n_s": self.n_s, "n_c": self.n_c, "n_r": self.n_r, "tau": self.tau, "delay": self.delay}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> InputRepresentation:
        names = {"n_s", "n_c", "n_r", "tau", "delay"}
        if set(values) != names:
            raise ValueError(
                f"an input representation needs exactly the keys {sorted(names)}, got {sorted(values)}"
            )
        return cls(**values)

    # -- the one assembly step both uses share ---------------------------------------------------
    def _assemble(self, history: np.ndarray, current: np.ndarray) -> np.ndarray:
        """Input vectors from ``history`` (n, n_history, 5) rows newest first (h = 0 is step k) and
        the current observations (n, 35) for the road points; eq. (32)-(34) order, oldest first."""
        states = history[:, np.arange(self.n_s)[::-1], STATE_SLICE]
        commands = history[:, np.arange(self.n_c)[::-1], COMMAND_SLICE]
        n = history.shape[0]
        road = self.road_indices
        return np.concatenate(
            [
                states.transpose(0, 2, 1).reshape(n, -1),  # per variable, oldest first
                commands.transpose(0, 2, 1).reshape(n, -1),
                current[:, PREVIEW_X_SLICE][:, road].astype(np.float64),
                current[:, PREVIEW_Y_SLICE][:, road].astype(np.float64),
            ],
            axis=1,
        )

    # -- offline ----------------------------------------------------------------------------------
    def features(self, observations: np.ndarray) -> np.ndarray:
        """Input vectors of every step of one episode: (T + 1, 35) observations -> (T + 1, n_inputs).

        Row k is the sample at step k; before ``history_steps`` the missing history repeats o_0.
        """
        obs = _check_observations(observations, "observations")
        # per sample: the gathered history (float64 rows and two int64 index arrays) and two copies of X
        per_sample = self.n_history * (8 * _ROW.stop + 16) + 16 * self.n_inputs
        check_memory(obs.shape[0] * per_sample, f"{obs.shape[0]} samples of {self}", "their input vectors")
        steps = np.arange(obs.shape[0])[:, None] - self.tau * np.arange(self.n_history)[None, :]
        history = obs[np.maximum(steps, 0)][:, :, _ROW].astype(np.float64)
        return self._assemble(history, obs)

    def sample_steps(self, n_steps: int) -> np.ndarray:
        """Steps k of a T-step episode that give complete training samples: history inside the
        episode (k >= history_steps) and target u_{k + target_offset} recorded (k + offset <= T - 1)."""
        return np.arange(self.history_steps, n_steps - self.target_offset)

    def training_pairs(self, episode: EpisodeLike, source: str = "episode") -> tuple[np.ndarray, np.ndarray]:
        """(X, y) of one episode: X (N, n_inputs) the complete samples, y (N, 2) their targets.

        The target is the driver's *intended* command when the episode has ``intended_commands``
        (perturbations were injected into the applied command; the inputs keep the applied ones
        the car really felt), else the applied command. ``source`` names the episode in errors:
        one whose metadata disagrees with HCSDriving-v0 (:func:`check_compatible`) or that is too
        short for this representation raises ValueError.
        """
        check_compatible(episode, source)
        observations = _check_observations(episode.observations, f"{source}: observations")
        commands = np.asarray(episode.commands)
        n_steps = commands.shape[0]
        if commands.shape != (n_steps, _N_COMMAND) or observations.shape[0] != n_steps + 1:
            raise ValueError(
                f"{source}: {observations.shape[0]} observations and commands of shape {commands.shape}; "
                f"an episode of T steps has T + 1 observations and (T, 2) commands"
            )
        intended = getattr(episode, "intended_commands", None)
        targets = commands if intended is None else np.asarray(intended)
        steps = self.sample_steps(n_steps)
        if steps.size == 0:
            raise ValueError(
                f"{source}: {n_steps} steps are too few for {self}: a sample needs {self.history_steps} "
                f"steps of history and its target {self.target_offset} steps later "
                f"(at least {self.history_steps + self.target_offset + 1} steps)"
            )
        X = self.features(observations[:n_steps])[steps]
        y = targets[steps + self.target_offset].astype(np.float64)
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
            raise ValueError(f"{source}: non-finite observations or commands")
        return X, y

    # -- online -----------------------------------------------------------------------------------
    def new_buffer(self, n_cars: int) -> HistoryBuffer:
        """An empty buffer for ``n_cars`` cars (every car starts an episode at its first push)."""
        if n_cars < 1:
            raise ValueError(f"n_cars must be >= 1, got {n_cars}")
        per_car = (self.history_steps + 1) * 8 * _ROW.stop + 8
        check_memory(int(n_cars) * per_car, f"n_cars={n_cars}", f"the history of {self}")
        rows = np.zeros((n_cars, self.history_steps + 1, _ROW.stop))
        return HistoryBuffer(rows, np.zeros(n_cars, np.int64))

    def push(
        self, buffer: HistoryBuffer, observations: np.ndarray, episode_start: np.ndarray | None = None
    ) -> HistoryBuffer:
        """A new buffer with observations (n, 35) appended; cars with ``episode_start`` (or with no
        observation yet) restart their episode, filling the whole ring with this observation."""
        obs = _check_observations(observations, "observations")
        if obs.shape[0] != buffer.n_cars or buffer.rows.shape[1] != self.history_steps + 1:
            raise ValueError(
                f"the history buffer holds {buffer.n_cars} cars x {buffer.rows.shape[1]} steps, but got "
                f"{obs.shape[0]} observations for a representation keeping {self.history_steps + 1} steps"
            )
        new = buffer.copy()
        restart = new.steps == 0
        if episode_start is not None:
            restart |= np.asarray(episode_start, dtype=bool).reshape(-1)
        rows = obs[:, _ROW].astype(np.float64)
        new.rows[restart] = rows[restart, None, :]
        new.steps[restart] = 0
        cars = np.arange(new.n_cars)
        new.rows[cars, new.steps % new.rows.shape[1]] = rows
        new.steps += 1
        return new

    def online_features(self, buffer: HistoryBuffer, observations: np.ndarray) -> np.ndarray:
        """Input vectors (n, n_inputs) of the newest step in ``buffer``; ``observations`` (n, 35) are
        the ones just pushed (they give the road points)."""
        obs = _check_observations(observations, "observations")
        newest = buffer.steps - 1
        if np.any(newest < 0):
            raise ValueError("online_features needs an observation pushed for every car first")
        steps = newest[:, None] - self.tau * np.arange(self.n_history)[None, :]
        slots = steps % buffer.rows.shape[1]  # before step 0 the ring still holds o_0
        history = buffer.rows[np.arange(buffer.n_cars)[:, None], slots]
        return self._assemble(history, obs)


def _check_observations(observations: Any, what: str) -> np.ndarray:
    obs = np.asarray(observations)
    if obs.ndim != 2 or obs.shape[1] != OBS_SIZE:
        raise ValueError(
            f"{what} must have shape (n, {OBS_SIZE}) (HCSDriving-v0's observation), got {obs.shape}"
        )
    return obs


def check_compatible(episode: EpisodeLike, source: str = "episode") -> None:
    """Raise ValueError unless a recorded episode has HCSDriving-v0's step and observation layout:
    ``metadata.dt_s`` = DT_S (an env made with ``action_repeat`` > 1 has another step), the env id
    and version of the registered env, and observations of width 35. Episodes without metadata
    (arrays from a live run) are checked on their shapes only."""
    obs = np.asarray(episode.observations)
    if obs.ndim != 2 or obs.shape[1] != OBS_SIZE:
        raise ValueError(
            f"{source}: observations of shape {obs.shape}, but {ENV_ID}'s observation layout has "
            f"{OBS_SIZE} values per step"
        )
    metadata = getattr(episode, "metadata", None)
    if metadata is None:
        return
    if not math.isclose(float(metadata.dt_s), DT_S, rel_tol=1e-9):
        raise ValueError(
            f"{source}: recorded with a step of {metadata.dt_s} s, but {ENV_ID} steps {DT_S} s "
            f"(was it recorded with action_repeat > 1?); histories, tau and delay count env steps"
        )
    version = gym.spec(ENV_ID).version
    if metadata.env_id != ENV_ID or (metadata.env_version is not None and metadata.env_version != version):
        raise ValueError(
            f"{source}: recorded in {metadata.env_id} (version {metadata.env_version}), whose observation "
            f"layout may differ from {ENV_ID} (version {version})"
        )
