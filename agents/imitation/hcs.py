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
driver does; ``"auto"`` reads the deadband off the training episodes
(:func:`agents.imitation.demonstrations.steer_deadband`: 0 for a continuous steerer, so nothing
changes for one). Measured on the abrupt presets (README, "Fidelity
benchmark"): it raises sigma(driver, own model) from 0.37 to 0.55 of the ceiling for oliver and
from 0.59 to 0.83 for tim (training seed 0); tim's completion is unchanged, oliver's falls on two
of three training seeds (100 / 85 / 80 % against 95 / 100 / 100 %).

Pedal output. A driver who works the pedal in bands (on/off: full gas, coasting, full brake) becomes
a network whose force fades between them. ``pedal_output="modes"`` reads the pedal levels off the
training targets, fits a mode classifier with hysteresis and keeps the network's force inside the
decided mode's band; ``"pulses"`` switches between the levels around the network's force so that
their time average follows it (:mod:`agents.imitation.pedal`). A
driver with a continuous pedal gets one mode, and the output is exactly the network's
(docs/hcs-agent.md, "Discontinuous commands").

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

Model files (:mod:`hcs_gym.files`, format ``hcs-gym/hcs-agent`` version 3): the JSON header holds the
representation, the regressor's parameters, the steering deadband, the pedal output, a training
summary and, under ``cascade``, the cascade network's own header fields; the network's arrays are
stored under the prefix ``cascade/`` (:meth:`agents.cascade.CascadeRegressor.to_arrays`), the pedal
modes' under ``pedal/`` (:meth:`agents.imitation.pedal.PedalModes.to_arrays`; header ``pedal``).
Loading checks the representation's bounds (:mod:`hcs_gym.limits`) and every array's shape against
the header and its values for NaN and infinity before the agent is built. Version-2 files (before
the pedal output) load with ``pedal_output="continuous"``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import hcs_gym
from agents.cascade import CascadeRegressor, ModelFileError
from agents.imitation.demonstrations import (
    EpisodeSource,
    driver_name,
    load_episodes,
    steer_deadband,
    training_set,
)
from agents.imitation.pedal import PEDAL_OUTPUTS, PedalModes, check_pedal_output
from agents.imitation.policy import RepresentationPolicy, check_deadband_setting
from hcs_gym.checks import NotFittedError
from hcs_gym.files import read_model_file, under_prefix, with_prefix, write_model_file
from hcs_gym.representation import InputRepresentation

FORMAT_NAME = "hcs-gym/hcs-agent"
FORMAT_VERSION = 3
READABLE_VERSIONS = (2, FORMAT_VERSION)
"""Format versions :meth:`HCSAgent.load` reads (version 2: no pedal output, i.e. "continuous")."""
CASCADE = "cascade"
"""Header key and array prefix of the cascade network inside an HCS model file."""
PEDAL = "pedal"
"""Header key and array prefix of the pedal modes inside an HCS model file."""


class HCSModelFileError(ModelFileError):
    """An HCS model file is missing, damaged, or of another format version (names the file)."""


def pedal_modes(
    path: Path,
    header: Any,
    arrays: dict[str, np.ndarray],
    representation: InputRepresentation,
    pedal_output: str,
) -> PedalModes:
    """The pedal modes stored in the HCS model file ``path`` (header ``pedal``, arrays ``pedal/*``),
    checked against the model's representation and pedal output; HCSModelFileError naming the file."""
    try:
        pedal = PedalModes.from_arrays(header, under_prefix(PEDAL, arrays), path, HCSModelFileError)
    except (KeyError, TypeError, ValueError) as error:
        if isinstance(error, HCSModelFileError):
            raise
        raise HCSModelFileError(f"{path}: damaged pedal modes in the HCS model ({error!r})") from error
    n_inputs = pedal.input_mean.shape[0] - 1
    if n_inputs != representation.n_inputs or pedal.output != pedal_output:
        raise HCSModelFileError(
            f"{path}: the pedal modes are for {n_inputs} inputs and output {pedal.output!r}, but the "
            f"model has {representation.n_inputs} inputs and pedal_output {pedal_output!r}"
        )
    return pedal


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
        ``"auto"``: read off the training episodes by
        :func:`agents.imitation.demonstrations.steer_deadband`.
    pedal_output : one of :data:`~agents.imitation.pedal.PEDAL_OUTPUTS` (module docstring); a bad name
        is refused here, before any fitting.

    Attributes after fit/load: ``regressor_``, ``training_`` (a JSON-able summary: samples, episodes,
    per-output training and validation e_RMS in physical units), ``steer_deadband_rad_`` (the
    deadband in use, rad), ``pedal_`` (the :class:`~agents.imitation.pedal.PedalModes`, or None for
    ``"continuous"``).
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
        pedal_output: str = "continuous",
    ) -> None:
        if not isinstance(representation, InputRepresentation):
            raise ValueError(
                f"representation must be an InputRepresentation, got {type(representation).__name__}"
            )
        if not isinstance(trainer, str):
            raise ValueError(f"trainer must be 'ndekf' or 'quickprop' (saved by name), got {trainer!r}")
        self.steer_deadband_rad = check_deadband_setting(steer_deadband_rad, "HCSAgent")
        self.pedal_output = check_pedal_output(pedal_output, "HCSAgent")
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
        self.pedal_ = None
        if self.pedal_output != "continuous":
            network = regressor.predict(X)[:, 1]
            self.pedal_ = PedalModes.fit(X, y[:, 1], network, self.representation.tau, self.pedal_output)
        self.training_ = {
            "n_samples": int(X.shape[0]),
            "n_episodes": len(train),
            "n_validation_samples": 0 if val is None else int(val[0].shape[0]),
            "drivers": sorted({driver_name(e) for e in train}),
            "intended_targets": sum(getattr(e, "intended_commands", None) is not None for e in train),
            "n_hidden_units": int(regressor.n_hidden_units_),
            "n_epochs": int(regressor.n_epochs_),
            "train_rms": self.open_loop_rms_of(X, y).tolist(),
            "validation_rms": None if val is None else self.open_loop_rms_of(*val).tolist(),
            "steer_deadband_rad": self.steer_deadband_rad_,
            "pedal_modes": 1 if self.pedal_ is None else self.pedal_.n_modes,
        }
        return self

    def _check_fitted(self) -> CascadeRegressor:
        regressor = getattr(self, "regressor_", None)
        if regressor is None:
            raise NotFittedError("this HCSAgent is not fitted: call fit or HCSAgent.load first")
        return regressor

    def predict_commands(self, X: np.ndarray) -> np.ndarray:
        """The network's commands (m, 2) [delta_rad, P_f_N] for input vectors X (m, n_inputs), unclipped."""
        return self._check_fitted().predict(X)

    def revise_commands(
        self, X: np.ndarray, commands: np.ndarray, previous: np.ndarray, memory: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The decisions: the network's commands with the pedal output applied to P_f (module docstring)."""
        pedal = getattr(self, "pedal_", None)
        if pedal is None or pedal.continuous:
            return commands, memory
        decided = np.array(commands, dtype=np.float64)
        decided[:, 1], memory = pedal.forces(X, decided[:, 1], previous[:, 1], memory)
        return decided, memory

    # -- persistence ------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted agent to ``path`` (.npz, no pickle; written beside and renamed, so a
        failed save leaves an existing file intact). Returns the path."""
        cascade_header, cascade_arrays = self._check_fitted().to_arrays()
        header = {
            "package_version": hcs_gym.__version__,
            "representation": self.representation.to_dict(),
            "params": {k: v for k, v in self.regressor_params().items() if k != "verbose"},
            "training": getattr(self, "training_", None),
            "steer_deadband": {
                "setting": self.steer_deadband_rad,
                "rad": float(getattr(self, "steer_deadband_rad_", 0.0)),
            },
            "pedal_output": self.pedal_output,
            CASCADE: cascade_header,
        }
        arrays = with_prefix(CASCADE, cascade_arrays)
        pedal = getattr(self, "pedal_", None)
        if pedal is not None:
            header[PEDAL], pedal_arrays = pedal.to_arrays()
            arrays.update(with_prefix(PEDAL, pedal_arrays))
        return write_model_file(path, FORMAT_NAME, FORMAT_VERSION, header, arrays, HCSModelFileError)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HCSAgent:
        """Read an agent written by :meth:`save`; HCSModelFileError (a ValueError) names the file."""
        path = Path(path)
        header, arrays = read_model_file(path, FORMAT_NAME, READABLE_VERSIONS, HCSModelFileError, "HCS model")
        try:
            representation = InputRepresentation.from_dict(header["representation"])
            deadband = header["steer_deadband"]
            version = header["format_version"]
            pedal_output = header["pedal_output"] if version == FORMAT_VERSION else "continuous"
            agent = cls(
                representation, steer_deadband_rad=deadband["setting"], pedal_output=pedal_output,
                **header["params"],
            )  # fmt: skip
            agent.steer_deadband_rad_ = float(deadband["rad"])
            cascade_header = header[CASCADE]
            pedal_header = header[PEDAL] if pedal_output != "continuous" else None
        except (KeyError, TypeError, ValueError) as error:
            raise HCSModelFileError(f"{path}: damaged HCS model header ({error!r})") from error
        agent.pedal_ = None
        if pedal_header is not None:
            agent.pedal_ = pedal_modes(path, pedal_header, arrays, representation, pedal_output)
        try:
            regressor = CascadeRegressor.from_arrays(cascade_header, under_prefix(CASCADE, arrays))
        except (KeyError, TypeError, ValueError) as error:
            where = f"{path}: damaged network inside the HCS model (its arrays {CASCADE}/*)"
            raise HCSModelFileError(f"{where}: {error!r}") from error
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
            + (f", pedal output {self.pedal_output}" if self.pedal_output != "continuous" else "")
            + (f" ({self.pedal_.n_modes} modes)" if getattr(self, "pedal_", None) is not None else "")
        )

    def __repr__(self) -> str:
        return f"HCSAgent({self.representation}, max_hidden_units={self.max_hidden_units})"


__all__ = [
    "FORMAT_VERSION",
    "PEDAL_OUTPUTS",
    "HCSAgent",
    "HCSModelFileError",
]
