"""HCSAgent: a driver's control strategy as a cascade network over the eq. (11) input representation.

The article's pipeline ("Mapping Dynamic Systems into Static Cascade Networks", "Experiment"):
recorded episodes -> (X, y) samples of :class:`hcs_gym.representation.InputRepresentation` ->
:class:`agents.cascade.CascadeRegressor` (NDEKF, variable activations) -> a policy that drives
HCSDriving-v0 through Stable-Baselines3's ``predict``.

Timing (eq. 11, the same as the training targets; :class:`agents.imitation.policy.DecisionSchedule`,
shared with behaviour cloning). The agent decides at steps k = 0, tau, 2 tau, ... of an episode,
from the sample of o_k; the decision is the command of step k + tau + delay - 1 and is held for tau
steps, so decisions follow each other without gap or overlap. Before the first decision takes
effect (steps 0 .. tau + delay - 2) the agent holds the command it started with, the observation's
previous command (0 at reset) - as the scripted drivers do. Commands are clipped to the article's
limits (eq. 30-31: |delta| <= 0.2 rad, -8000 <= P_f <= 4000 N).

Steering deadband. A cascade network is a smooth map: a driver who holds his steering until a
correction is worth making (steps of at least some size, none smaller) becomes a model that corrects
continuously. With ``steer_deadband_rad`` > 0 the agent keeps the previous steering (the
observation's u_{k-1}) unless the new command differs from it by more than the deadband, as such a
driver does; ``"auto"`` reads the deadband off the training episodes (:func:`steer_deadband`: 0 for
a continuous steerer, so nothing changes for one). Measured on the abrupt presets (README, "Fidelity
benchmark"): it raises sigma(driver, own model) from 0.37 to 0.55 of the ceiling for oliver and
from 0.59 to 0.83 for tim (training seed 0); tim's completion is unchanged, oliver's falls on two
of three training seeds (100 / 85 / 80 % against 95 / 100 / 100 %).

Closed-loop drift. A model that sees its own past commands can reach a low training error by
learning u(k+1) ~ u(k) and ignoring the road; in closed loop it then drifts into states the driver
never visited. Two remedies, usable together:

* perturbed demonstrations (DART, Laskey et al. 2017): recordings made with
  ``hcs_gym.recording.record(..., perturbation=Perturbation(...))`` store the driver's *intended*
  command beside the perturbed applied one; training pairs then take the applied commands as inputs
  and the intended command as the target (:meth:`InputRepresentation.training_pairs`), so the model
  learns how the driver recovers rather than to repeat the command it sees;
* expert relabelling of model-visited states (DAgger, Ross et al. 2011) for scripted drivers:
  :mod:`agents.imitation.dagger`.

Model files are one ``.npz`` read with ``allow_pickle=False`` (:mod:`agents.model_files`): a JSON
``header`` (format ``hcs-gym/hcs-agent`` and its version, the representation, the regressor's
parameters, a training summary) and the ``cascade`` network's own model file as bytes
(``agents.cascade`` format, with its own version; it reads from a path, hence a temporary file).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import hcs_gym
from agents.cascade import CascadeRegressor, ModelFileError
from agents.imitation.policy import (
    DecisionSchedule,
    DecisionState,
    check_deadband_setting,
    hold_small_steering,
    open_loop_rms,
)
from agents.model_files import read_model_file, write_model_file
from hcs_gym.layout import COMMAND_SLICE
from hcs_gym.representation import EpisodeLike, InputRepresentation

FORMAT_NAME = "hcs-gym/hcs-agent"
FORMAT_VERSION = 1

EpisodeSource = EpisodeLike | str | os.PathLike[str]


class HCSModelFileError(ModelFileError):
    """An HCS model file is missing, damaged, or of another format version (names the file)."""


def load_episodes(sources: EpisodeSource | Iterable[EpisodeSource]) -> list[EpisodeLike]:
    """Episodes from dataset paths (``hcs_gym.recording.load``) and/or episode objects."""
    from hcs_gym.recording import load

    if isinstance(sources, str | os.PathLike) or hasattr(sources, "observations"):
        sources = [sources]  # type: ignore[list-item]
    episodes: list[EpisodeLike] = []
    for source in sources:  # type: ignore[union-attr]
        if isinstance(source, str | os.PathLike):
            episodes.extend(load(source))
        elif hasattr(source, "observations") and hasattr(source, "commands"):
            episodes.append(source)
        else:
            raise ValueError(f"expected a dataset path or an episode, got {type(source).__name__}")
    if not episodes:
        raise ValueError("no episodes to train on")
    return episodes


def reaction_delay(episodes: EpisodeSource | Iterable[EpisodeSource]) -> int:
    """A driver's control delay (steps) read off its recordings - the article's "determined
    experimentally": the median over episodes of the first step whose command (the intended one of
    a perturbed recording) differs from the reset's, i.e. how long the driver took to react once the
    road appeared. For the scripted presets it is exactly their ``delay_steps`` (they hold the reset
    command until their first perception has passed); for a person it is the first reaction time.
    ValueError if no episode shows a change of command."""
    lags = []
    for episode in load_episodes(episodes):
        intended = getattr(episode, "intended_commands", None)
        commands = np.asarray(episode.commands if intended is None else intended)
        reset = np.asarray(episode.observations)[0, COMMAND_SLICE]
        changed = np.flatnonzero(np.any(commands != reset, axis=1))
        if changed.size:
            lags.append(int(changed[0]))
    if not lags:
        raise ValueError("no episode changes its command: the driver's reaction delay cannot be read")
    return int(np.median(lags))


HELD_SHARE = 0.1
"""Share of steering changes that must be exactly zero before :func:`steer_deadband` reads one."""


def steer_deadband(episodes: EpisodeSource | Iterable[EpisodeSource]) -> float:
    """A driver's steering deadband (rad) read off its recordings: the 1st percentile of the non-zero
    steering changes at the steps where the command changes (the driver's decisions; the intended
    commands of a perturbed recording), when at least :data:`HELD_SHARE` of those decisions leave
    the steering exactly unchanged - corrections below the deadband are not made, so the smallest
    ones made mark it; else 0 (continuous steering). On the presets it reads 0.0120 rad for oliver
    (true 0.012), 0.0061 for tim (true 0.006) and 0 for the others. ValueError without commands."""
    changes = []
    for episode in load_episodes(episodes):
        intended = getattr(episode, "intended_commands", None)
        commands = np.asarray(episode.commands if intended is None else intended, dtype=np.float64)
        steps = np.diff(commands, axis=0)
        deciding = np.any(steps != 0.0, axis=1)
        changes.append(np.abs(steps[deciding, 0]))
    steer = np.concatenate(changes) if changes else np.zeros(0)
    if steer.size == 0:
        raise ValueError("no episode changes its command: the driver's steering deadband cannot be read")
    moved = steer[steer > 0.0]
    if moved.size == 0 or np.mean(steer == 0.0) < HELD_SHARE:
        return 0.0
    return float(np.percentile(moved, 1))


def _source_name(episode: EpisodeLike, position: int) -> str:
    source = getattr(episode, "source", None)
    index = getattr(episode, "index", position)
    return f"{source} episode {index}" if source is not None else f"episode {position}"


def training_set(
    representation: InputRepresentation, episodes: Sequence[EpisodeLike]
) -> tuple[np.ndarray, np.ndarray]:
    """(X, y) of many episodes, concatenated (every episode checked, see ``training_pairs``)."""
    pairs = [
        representation.training_pairs(episode, _source_name(episode, i)) for i, episode in enumerate(episodes)
    ]
    return np.concatenate([x for x, _ in pairs]), np.concatenate([y for _, y in pairs])


class RepresentationPolicy:
    """What an imitation model on an :class:`InputRepresentation` does once it can map input vectors
    to commands (``predict_commands``, in subclasses): its open-loop e_RMS on recordings and SB3-style
    driving with the representation's running buffer and the steering deadband
    (``steer_deadband_rad_``). Shared by :class:`HCSAgent` and :class:`agents.imitation.bc.BCAgent`."""

    representation: InputRepresentation

    def predict_commands(self, X: np.ndarray) -> np.ndarray:
        """The network's commands (m, 2) [delta_rad, P_f_N] for input vectors X (m, n_inputs)."""
        raise NotImplementedError

    def _check_fitted(self) -> Any:
        """The fitted network; ValueError naming the class when it is not fitted."""
        raise NotImplementedError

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
        (:meth:`agents.imitation.policy.DecisionSchedule.predict`: history buffer and pending decisions).

        ``state`` None starts every car's episode; ``episode_start`` (n,) restarts the cars marked
        True. ``deterministic`` is accepted for SB3 compatibility (the network is deterministic).
        """
        del deterministic
        self._check_fitted()
        action, state = DecisionSchedule(self.representation).predict(
            self.predict_commands, observation, state, episode_start
        )
        return hold_small_steering(action, observation, getattr(self, "steer_deadband_rad_", 0.0)), state


class HCSAgent(RepresentationPolicy):
    """Representation + cascade network; fit on recordings, drive through SB3's ``predict``.

    Parameters
    ----------
    representation : the input representation (eq. 11, 32-35).
    max_hidden_units, activations, trainer, n_candidates, patience, tolerance : passed to
        :class:`~agents.cascade.CascadeRegressor` (defaults: 10 hidden units as in the article's
        tables, the variable-activation menu, NDEKF, 8 candidates, patience 3).
    random_state : seed of every random choice in training.
    n_jobs : threads for NDEKF's candidate kernels (None: all cores).
    verbose : progress bar over hidden units while fitting.
    steer_deadband_rad : steering changes up to this (rad) are not made (module docstring);
        ``"auto"``: read off the training episodes by :func:`steer_deadband`.

    Attributes after fit/load: ``regressor_``, ``training_`` (a JSON-able summary: samples, episodes,
    per-output training and validation e_RMS in physical units), ``steer_deadband_rad_`` (the
    deadband in use, rad).
    """

    def __init__(
        self,
        representation: InputRepresentation,
        max_hidden_units: int = 10,
        activations: str | Sequence[str] = "variable",
        trainer: str = "ndekf",
        n_candidates: int = 8,
        patience: int | None = 3,
        tolerance: float = 0.0,
        random_state: int | None = 0,
        n_jobs: int | None = None,
        verbose: bool = False,
        steer_deadband_rad: float | str = 0.0,
    ) -> None:
        if not isinstance(representation, InputRepresentation):
            raise ValueError(
                f"representation must be an InputRepresentation, got {type(representation).__name__}"
            )
        if not isinstance(trainer, str):
            raise ValueError(f"trainer must be 'ndekf' or 'quickprop' (saved by name), got {trainer!r}")
        self.steer_deadband_rad = check_deadband_setting(steer_deadband_rad, "HCSAgent")
        self.representation = representation
        self.max_hidden_units = max_hidden_units
        self.activations = activations
        self.trainer = trainer
        self.n_candidates = n_candidates
        self.patience = patience
        self.tolerance = tolerance
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.verbose = verbose

    def regressor_params(self) -> dict[str, Any]:
        """The CascadeRegressor's constructor parameters."""
        activations = self.activations if isinstance(self.activations, str) else list(self.activations)
        return {
            "max_hidden_units": self.max_hidden_units,
            "activations": activations,
            "trainer": self.trainer,
            "n_candidates": self.n_candidates,
            "patience": self.patience,
            "tolerance": self.tolerance,
            "random_state": self.random_state,
            "n_jobs": self.n_jobs,
            "verbose": self.verbose,
        }

    # -- training ---------------------------------------------------------------------------------
    def fit(
        self,
        episodes: EpisodeSource | Iterable[EpisodeSource],
        validation: EpisodeSource | Iterable[EpisodeSource] | None = None,
    ) -> HCSAgent:
        """Train on episodes or dataset paths; ``validation`` episodes (if given) drive the cascade's
        stopping rules and give the held-out e_RMS. Every episode is checked (step, layout, length)
        before any training starts. Returns self."""
        train = load_episodes(episodes)
        held_out = None if validation is None else load_episodes(validation)
        X, y = training_set(self.representation, train)
        val = None if held_out is None else training_set(self.representation, held_out)
        regressor = CascadeRegressor(**self.regressor_params())
        if val is None:
            regressor.fit(X, y)
        else:
            regressor.fit(X, y, val[0], val[1])
        self.regressor_ = regressor
        self.steer_deadband_rad_ = (
            steer_deadband(train) if self.steer_deadband_rad == "auto" else float(self.steer_deadband_rad)
        )
        self.training_ = {
            "n_samples": int(X.shape[0]),
            "n_episodes": len(train),
            "n_validation_samples": 0 if val is None else int(val[0].shape[0]),
            "drivers": sorted({_driver(e) for e in train}),
            "intended_targets": sum(getattr(e, "intended_commands", None) is not None for e in train),
            "n_hidden_units": int(regressor.n_hidden_units_),
            "n_epochs": int(regressor.n_epochs_),
            "train_rms": self.open_loop_rms_of(X, y).tolist(),
            "validation_rms": None if val is None else self.open_loop_rms_of(*val).tolist(),
            "steer_deadband_rad": self.steer_deadband_rad_,
        }
        return self

    def _check_fitted(self) -> CascadeRegressor:
        regressor = getattr(self, "regressor_", None)
        if regressor is None:
            raise ValueError("this HCSAgent is not fitted: call fit or HCSAgent.load first")
        return regressor

    def predict_commands(self, X: np.ndarray) -> np.ndarray:
        """The network's commands (m, 2) [delta_rad, P_f_N] for input vectors X (m, n_inputs), unclipped."""
        return self._check_fitted().predict(X)

    # -- persistence ------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted agent to ``path`` (.npz, no pickle; written beside and renamed, so a
        failed save leaves an existing file intact). Returns the path."""
        regressor = self._check_fitted()
        with tempfile.TemporaryDirectory() as scratch:
            network_file = Path(scratch) / "cascade.npz"
            regressor.save(network_file)
            network_bytes = np.frombuffer(network_file.read_bytes(), dtype=np.uint8)
        header = {
            "package_version": hcs_gym.__version__,
            "representation": self.representation.to_dict(),
            "params": {k: v for k, v in self.regressor_params().items() if k != "verbose"},
            "training": getattr(self, "training_", None),
            "steer_deadband": {
                "setting": self.steer_deadband_rad,
                "rad": float(getattr(self, "steer_deadband_rad_", 0.0)),
            },
        }
        return write_model_file(path, FORMAT_NAME, FORMAT_VERSION, header, {"cascade": network_bytes})

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HCSAgent:
        """Read an agent written by :meth:`save`; HCSModelFileError (a ValueError) names the file."""
        path = Path(path)
        header, arrays = read_model_file(path, FORMAT_NAME, FORMAT_VERSION, HCSModelFileError, "HCS model")
        if "cascade" not in arrays:
            raise HCSModelFileError(f"{path}: damaged HCS model file (no 'cascade' entry)")
        try:
            representation = InputRepresentation.from_dict(header["representation"])
            deadband = header.get("steer_deadband", {"setting": 0.0, "rad": 0.0})  # absent before it existed
            agent = cls(representation, steer_deadband_rad=deadband["setting"], **header["params"])
            agent.steer_deadband_rad_ = float(deadband["rad"])
        except (KeyError, TypeError, ValueError) as error:
            raise HCSModelFileError(f"{path}: damaged HCS model header ({error})") from error
        with tempfile.TemporaryDirectory() as scratch:
            network_file = Path(scratch) / "cascade.npz"
            network_file.write_bytes(arrays["cascade"].astype(np.uint8).tobytes())
            try:
                regressor = CascadeRegressor.load(network_file)
            except ModelFileError as error:
                raise HCSModelFileError(f"{path}: damaged network inside the HCS model ({error})") from error
        if regressor.n_features_in_ != representation.n_inputs or regressor.n_outputs_ != 2:
            raise HCSModelFileError(
                f"{path}: the network has {regressor.n_features_in_} inputs and {regressor.n_outputs_} "
                f"outputs, but its representation needs {representation.n_inputs} inputs and 2 outputs"
            )
        regressor.verbose = False
        agent.regressor_ = regressor
        agent.training_ = header.get("training")
        return agent

    def describe(self) -> str:
        """One line about the fitted agent: representation and network size."""
        regressor = self._check_fitted()
        rep = self.representation
        return (
            f"n_s={rep.n_s} n_c={rep.n_c} n_r={rep.n_r} tau={rep.tau} delay={rep.delay}: {rep.n_inputs} "
            f"inputs, {regressor.n_hidden_units_} hidden units ({regressor.n_weights_} weights)"
            + (f", steering deadband {self.steer_deadband_rad_:.4g} rad" if self.steer_deadband_rad_ else "")
        )

    def __repr__(self) -> str:
        return f"HCSAgent({self.representation}, max_hidden_units={self.max_hidden_units})"


def _driver(episode: EpisodeLike) -> str:
    metadata = getattr(episode, "metadata", None)
    return "unknown" if metadata is None else str(metadata.driver)


__all__ = [
    "FORMAT_VERSION",
    "HCSAgent",
    "HCSModelFileError",
    "RepresentationPolicy",
    "load_episodes",
    "reaction_delay",
    "steer_deadband",
    "training_set",
]
