"""BCAgent: behaviour cloning - an MLP on the HCS agent's input representation, trained on the same data.

The article's baseline for cascade networks is "comparably sized multi-layer feedforward neural
networks" (Table 2). :class:`BCAgent` is that comparison for driving: a fully connected network
(PyTorch, CPU) from the eq. (11), (32)-(35) input vector of a
:class:`~hcs_gym.representation.InputRepresentation` to the command, trained by plain regression on
the training pairs the HCS agent uses (:func:`agents.imitation.demonstrations.training_set`: the
driver's *intended* command as the target when a recording carries perturbations, the applied
commands in the inputs),
and driven with the HCS agent's timing (:class:`agents.imitation.policy.DecisionSchedule`: decisions
every tau steps, held, landing ``delay`` steps later, the history buffer in SB3's ``state``).
Expert relabelling works unchanged: :func:`agents.imitation.dagger.dagger` accepts a BCAgent. The HCS
agent's steering deadband is available too (``steer_deadband_rad``, default 0: none; ``"auto"`` reads
it off the training episodes by :func:`agents.imitation.demonstrations.steer_deadband`; applied by
:func:`agents.imitation.policy.hold_small_steering`), so the two networks can be compared with the same
output rule.

Size. By default the network has two equal hidden layers whose width makes its free parameters
(weights and biases, :func:`agents.cascade.mlp.mlp_n_params`) closest to those of a cascade network
with ``match_hidden_units`` hidden units on the same inputs, eq. (1):
``n_w = n_i n_o + n_h (n_i + n_o) + (n_h - 1) n_h / 2`` with ``n_i`` = inputs + bias, ``n_o`` = 2
(:func:`matched_hidden_layers`). For the HCS agent's default driver representation (n_s = n_c = 2,
n_r = 15: 40 inputs) and 10 hidden units that is 557 cascade weights against 542 MLP parameters
(40-10-10-2). :meth:`BCAgent.matching` sizes the MLP after a trained HCS model's actual weight count.
Where the article's Table 2 tried one and two hidden layers, two equal layers of tanh units are our
choice (a smooth map like the cascade's, the usual behaviour-cloning MLP); ``depth`` and
``hidden_layers`` change it.

Training (the article gives none for this baseline; our choices): inputs and targets standardised
per column (:class:`agents.cascade.scaling.Standardizer`, the cascade's own), so both outputs weigh
the same in the mean squared error; Adam, minibatches of ``batch_size``, float64; early stopping on
a validation set - the given ``validation`` episodes, else a blocked split of the training samples:
contiguous blocks of ``validation_block_s`` seconds of each episode, ``validation_fraction`` of all
blocks drawn at random (neighbouring 20 ms samples are nearly identical, so a per-sample split would
measure memory, not generalisation) - keeping the weights of the best validation epoch and stopping
after ``patience`` epochs without improvement or at ``max_epochs``. Everything is seeded by
``random_state`` (PyTorch's global generator is forked, not disturbed) and uses one thread.

Model files are one ``.npz`` read with ``allow_pickle=False`` (:mod:`hcs_gym.files`): a JSON
header (format ``hcs-gym/bc-agent`` version 1, the representation, the parameters, the layer sizes,
a training summary) and the network's state_dict tensors and standardisation statistics as arrays;
loading checks the representation's bounds (:mod:`hcs_gym.limits`), every array's shape against the
header (before the network is built) and its values for NaN and infinity.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

import hcs_gym
from agents.cascade import ModelFileError, n_weights
from agents.cascade.mlp import mlp_n_params
from agents.cascade.scaling import Standardizer
from agents.imitation.demonstrations import (
    EpisodeSource,
    driver_name,
    load_episodes,
    steer_deadband,
    training_set,
)
from agents.imitation.policy import RepresentationPolicy, check_deadband_setting
from hcs_gym.checks import NotFittedError, check_positive_int
from hcs_gym.files import check_array, read_model_file, write_model_file
from hcs_gym.layout import DT_S
from hcs_gym.representation import InputRepresentation

FORMAT_NAME = "hcs-gym/bc-agent"
FORMAT_VERSION = 1
N_OUTPUTS = 2
ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}
_NETWORK_PREFIX = "network."
_SCALERS = ("input_mean", "input_scale", "output_mean", "output_scale")


class BCModelFileError(ModelFileError):
    """A BC model file is missing, damaged, or of another format version (names the file)."""


def cascade_weights(n_inputs: int, n_hidden_units: int, n_outputs: int = N_OUTPUTS) -> int:
    """Eq. (1): free parameters of a cascade network with ``n_inputs`` inputs (bias not counted
    here), ``n_hidden_units`` hidden units and ``n_outputs`` outputs."""
    return n_weights(n_inputs + 1, n_hidden_units, n_outputs)


def matched_hidden_layers(
    n_inputs: int, target_params: int, depth: int = 2, n_outputs: int = N_OUTPUTS
) -> tuple[int, ...]:
    """``depth`` equal hidden layers whose MLP has the parameter count closest to ``target_params``
    (ties: the smaller network)."""
    if depth < 1 or target_params < 1 or n_inputs < 1:
        raise ValueError(
            f"matching needs depth >= 1, target_params >= 1 and n_inputs >= 1, got depth {depth}, "
            f"target {target_params}, inputs {n_inputs}"
        )
    best, best_gap = 1, math.inf
    width = 1
    while True:
        count = mlp_n_params(n_inputs, (width,) * depth, n_outputs)
        gap = abs(count - target_params)
        if gap < best_gap:
            best, best_gap = width, gap
        if count >= target_params:
            return (best,) * depth
        width += 1


def build_network(n_inputs: int, hidden_layers: Sequence[int], activation: str) -> nn.Sequential:
    """Linear -> activation -> ... -> Linear (2 outputs), float64."""
    sizes = [n_inputs, *hidden_layers]
    layers: list[nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes):
        layers += [nn.Linear(fan_in, fan_out), ACTIVATIONS[activation]()]
    layers.append(nn.Linear(sizes[-1], N_OUTPUTS))
    return nn.Sequential(*layers).double()


def blocked_validation_mask(
    episode_samples: Sequence[int], fraction: float, block_steps: int, rng: np.random.Generator
) -> np.ndarray:
    """True for the samples of the validation blocks (module docstring): each episode's samples cut
    into consecutive blocks of ``block_steps``, ``round(fraction x blocks)`` (at least 1) of all
    blocks drawn without replacement. ValueError when there are fewer than 2 blocks."""
    blocks = [-(-count // block_steps) for count in episode_samples]
    offsets = np.cumsum([0, *blocks[:-1]])
    block_ids = np.concatenate(
        [
            np.arange(count) // block_steps + offset
            for count, offset in zip(episode_samples, offsets, strict=True)
        ]
    )
    n_blocks = int(block_ids.max()) + 1 if block_ids.size else 0
    if n_blocks < 2:
        raise ValueError(
            f"{sum(episode_samples)} training samples make {n_blocks} validation block(s) of {block_steps} "
            "steps; a validation split needs at least 2 (pass validation episodes, a shorter "
            "validation_block_s, or validation_fraction=0)"
        )
    n_validation = min(max(1, round(fraction * n_blocks)), n_blocks - 1)
    chosen = rng.choice(n_blocks, size=n_validation, replace=False)
    return np.isin(block_ids, chosen)


class BCAgent(RepresentationPolicy):
    """Behaviour cloning on an input representation (module docstring); SB3-style ``predict``.

    Parameters
    ----------
    representation : the input representation (eq. 11, 32-35), as the HCS model's.
    hidden_layers : hidden layer sizes; None sizes the MLP after a cascade network with
        ``match_hidden_units`` hidden units (eq. 1), ``depth`` equal layers.
    activation : "tanh" or "relu".
    learning_rate, batch_size, weight_decay : Adam's step, minibatch size, L2 weight decay.
    max_epochs, patience : at most ``max_epochs`` passes; stop after ``patience`` epochs without a
        lower validation loss (the best epoch's weights are kept).
    validation_fraction, validation_block_s : the blocked split when no validation episodes are
        given (0: no validation, train ``max_epochs`` and keep the last weights).
    random_state : seed of the split, the initial weights and the minibatch order.
    steer_deadband_rad : steering changes up to this (rad) are not made, as in
        :class:`agents.imitation.hcs.HCSAgent`; ``"auto"``: read off the training episodes.
    verbose : progress bar over epochs.

    Attributes after fit/load: ``network_`` (torch), ``input_scaler_``, ``output_scaler_``,
    ``hidden_layers_``, ``training_`` (JSON-able summary: samples, epochs, per-output training and
    validation e_RMS in physical units, parameters, fit wall time), ``steer_deadband_rad_`` (rad).
    """

    def __init__(
        self,
        representation: InputRepresentation,
        hidden_layers: Sequence[int] | None = None,
        match_hidden_units: int = 10,
        depth: int = 2,
        activation: str = "tanh",
        learning_rate: float = 1e-3,
        batch_size: int = 256,
        weight_decay: float = 0.0,
        max_epochs: int = 300,
        patience: int = 20,
        validation_fraction: float = 0.15,
        validation_block_s: float = 5.0,
        random_state: int | None = 0,
        steer_deadband_rad: float | str = 0.0,
        verbose: bool = False,
    ) -> None:
        if not isinstance(representation, InputRepresentation):
            raise ValueError(
                f"representation must be an InputRepresentation, got {type(representation).__name__}"
            )
        self.representation = representation
        self.hidden_layers = None if hidden_layers is None else tuple(int(n) for n in hidden_layers)
        self.match_hidden_units = match_hidden_units
        self.depth = depth
        self.activation = activation
        self.learning_rate = learning_rate
        self.batch_size = batch_size
        self.weight_decay = weight_decay
        self.max_epochs = max_epochs
        self.patience = patience
        self.validation_fraction = validation_fraction
        self.validation_block_s = validation_block_s
        self.random_state = random_state
        self.steer_deadband_rad = steer_deadband_rad
        self.verbose = verbose
        self._check_params()

    @classmethod
    def matching(cls, hcs_agent: Any, depth: int = 2, **params: Any) -> BCAgent:
        """A BCAgent on ``hcs_agent``'s representation whose size matches its trained cascade network's
        weight count (``regressor_.n_weights_``) and, unless ``params`` say otherwise, with its
        steering-deadband setting (``steer_deadband_rad``, e.g. ``"auto"``)."""
        representation = hcs_agent.representation
        target = int(hcs_agent.regressor_.n_weights_)
        hidden = matched_hidden_layers(representation.n_inputs, target, depth)
        params.setdefault("steer_deadband_rad", getattr(hcs_agent, "steer_deadband_rad", 0.0))
        return cls(representation, hidden_layers=hidden, depth=depth, **params)

    def get_params(self) -> dict[str, Any]:
        """The constructor's parameters besides the representation (what a model file stores)."""
        return {
            "hidden_layers": None if self.hidden_layers is None else list(self.hidden_layers),
            "match_hidden_units": self.match_hidden_units,
            "depth": self.depth,
            "activation": self.activation,
            "learning_rate": self.learning_rate,
            "batch_size": self.batch_size,
            "weight_decay": self.weight_decay,
            "max_epochs": self.max_epochs,
            "patience": self.patience,
            "validation_fraction": self.validation_fraction,
            "validation_block_s": self.validation_block_s,
            "random_state": self.random_state,
            "steer_deadband_rad": self.steer_deadband_rad,
        }

    def _check_params(self) -> None:
        for name in ("match_hidden_units", "depth", "batch_size", "max_epochs", "patience"):
            check_positive_int(getattr(self, name), f"BCAgent {name}")
        if self.hidden_layers is not None and (not self.hidden_layers or min(self.hidden_layers) < 1):
            raise ValueError(f"BCAgent hidden_layers must be sizes >= 1, got {self.hidden_layers!r}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(
                f"BCAgent activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}"
            )
        for name, low_open in (
            ("learning_rate", True),
            ("weight_decay", False),
            ("validation_block_s", True),
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and (value > 0 if low_open else value >= 0)):
                raise ValueError(
                    f"BCAgent {name} must be finite and {'>' if low_open else '>='} 0, got {value!r}"
                )
        check_deadband_setting(self.steer_deadband_rad, "BCAgent")
        if not 0.0 <= self.validation_fraction < 1.0:
            raise ValueError(
                f"BCAgent validation_fraction must be in [0, 1), got {self.validation_fraction!r}"
            )

    @property
    def target_hidden_layers(self) -> tuple[int, ...]:
        """The hidden layers ``fit`` builds: ``hidden_layers``, or the size matched by eq. (1)."""
        if self.hidden_layers is not None:
            return self.hidden_layers
        target = cascade_weights(self.representation.n_inputs, self.match_hidden_units)
        return matched_hidden_layers(self.representation.n_inputs, target, self.depth)

    # -- training ---------------------------------------------------------------------------------
    def fit(
        self,
        episodes: EpisodeSource | Iterable[EpisodeSource],
        validation: EpisodeSource | Iterable[EpisodeSource] | None = None,
    ) -> BCAgent:
        """Train on episodes or dataset paths; ``validation`` episodes (if given) are the early-stopping
        set, else the blocked split (module docstring). Every episode is checked (step, layout,
        length) before any training starts. Returns self."""
        self._check_params()
        start = time.perf_counter()
        rep = self.representation
        train = load_episodes(episodes)
        X, y = training_set(rep, train)
        seed = (
            self.random_state
            if self.random_state is not None
            else int(np.random.SeedSequence().entropy % 2**63)
        )
        rng = np.random.default_rng(seed)
        if validation is not None:
            X_val, y_val = training_set(rep, load_episodes(validation))
            split = "episodes"
        elif self.validation_fraction > 0.0:
            counts = [rep.sample_steps(np.asarray(e.commands).shape[0]).size for e in train]
            block_steps = max(1, round(self.validation_block_s / DT_S))
            held = blocked_validation_mask(counts, self.validation_fraction, block_steps, rng)
            X, y, X_val, y_val = X[~held], y[~held], X[held], y[held]
            split = "blocks"
        else:
            X_val = y_val = None
            split = "none"
        hidden = self.target_hidden_layers
        self.input_scaler_ = Standardizer.fit(X)
        self.output_scaler_ = Standardizer.fit(y)
        previous_threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(seed)
                self.network_ = build_network(rep.n_inputs, hidden, self.activation)
                epochs, best_epoch = self._train(X, y, X_val, y_val, seed)
        finally:
            torch.set_num_threads(previous_threads)
        self.network_.eval()
        self.hidden_layers_ = hidden
        auto = self.steer_deadband_rad == "auto"
        self.steer_deadband_rad_ = steer_deadband(train) if auto else float(self.steer_deadband_rad)
        self.training_ = {
            "n_samples": int(X.shape[0]),
            "n_episodes": len(train),
            "validation": split,
            "n_validation_samples": 0 if X_val is None else int(X_val.shape[0]),
            "drivers": sorted({driver_name(e) for e in train}),
            "intended_targets": sum(getattr(e, "intended_commands", None) is not None for e in train),
            "hidden_layers": list(hidden),
            "n_params": self.n_params,
            "matched_cascade_weights": None
            if self.hidden_layers is not None
            else cascade_weights(rep.n_inputs, self.match_hidden_units),
            "n_epochs": epochs,
            "best_epoch": best_epoch,
            "train_rms": self.open_loop_rms_of(X, y).tolist(),
            "validation_rms": None if X_val is None else self.open_loop_rms_of(X_val, y_val).tolist(),
            "steer_deadband_rad": self.steer_deadband_rad_,
            "fit_wall_s": time.perf_counter() - start,
        }
        return self

    def _train(
        self,
        X: np.ndarray,
        y: np.ndarray,
        X_val: np.ndarray | None,
        y_val: np.ndarray | None,
        seed: int,
    ) -> tuple[int, int]:
        """Adam with early stopping (module docstring); returns (epochs run, best epoch, 1-based)."""
        from tqdm.auto import tqdm

        net = self.network_
        inputs = torch.from_numpy(self.input_scaler_.transform(X))
        targets = torch.from_numpy(self.output_scaler_.transform(y))
        val = None
        if X_val is not None and y_val is not None:
            val = (
                torch.from_numpy(self.input_scaler_.transform(X_val)),
                torch.from_numpy(self.output_scaler_.transform(y_val)),
            )
        optimiser = torch.optim.Adam(net.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay)
        order = torch.Generator().manual_seed(seed)
        best_loss, best_epoch, best_state = math.inf, 0, None
        bar = tqdm(range(1, self.max_epochs + 1), desc="BC epochs", unit="epoch", disable=not self.verbose)
        epoch = 0
        for epoch in bar:
            net.train()
            permutation = torch.randperm(inputs.shape[0], generator=order)
            for batch in permutation.split(self.batch_size):
                optimiser.zero_grad()
                loss = torch.mean((net(inputs[batch]) - targets[batch]) ** 2)
                loss.backward()
                optimiser.step()
            if val is None:
                continue
            net.eval()
            with torch.no_grad():
                val_loss = float(torch.mean((net(val[0]) - val[1]) ** 2))
            bar.set_postfix(val_mse=f"{val_loss:.4g}", best=best_epoch)
            if val_loss < best_loss:
                best_loss, best_epoch = val_loss, epoch
                best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
            elif epoch - best_epoch >= self.patience:
                break
        bar.close()
        if best_state is not None:
            net.load_state_dict(best_state)
        return epoch, best_epoch if val is not None else epoch

    def _check_fitted(self) -> nn.Module:
        network = getattr(self, "network_", None)
        if network is None:
            raise NotFittedError("this BCAgent is not fitted: call fit or BCAgent.load first")
        return network

    @property
    def n_params(self) -> int:
        """Free parameters of the fitted network (weights and biases)."""
        return int(sum(p.numel() for p in self._check_fitted().parameters()))

    def predict_commands(self, X: np.ndarray) -> np.ndarray:
        """The network's commands (m, 2) [delta_rad, P_f_N] for input vectors X (m, n_inputs), unclipped."""
        network = self._check_fitted()
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.representation.n_inputs:
            raise ValueError(
                f"input vectors must have shape (m, {self.representation.n_inputs}), got {X.shape}"
            )
        with torch.no_grad():
            scaled = network(torch.from_numpy(self.input_scaler_.transform(X))).numpy()
        return self.output_scaler_.inverse(scaled)

    # -- persistence ------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted agent to ``path`` (.npz, no pickle; written beside and renamed, so a failed
        save leaves an existing file intact). Returns the path."""
        network = self._check_fitted()
        header = {
            "package_version": hcs_gym.__version__,
            "representation": self.representation.to_dict(),
            "params": self.get_params(),
            "hidden_layers": list(self.hidden_layers_),
            "steer_deadband_rad": self.steer_deadband_rad_,
            "training": getattr(self, "training_", None),
        }
        arrays = {_NETWORK_PREFIX + k: v.detach().numpy() for k, v in network.state_dict().items()}
        arrays.update(
            input_mean=self.input_scaler_.mean,
            input_scale=self.input_scaler_.scale,
            output_mean=self.output_scaler_.mean,
            output_scale=self.output_scaler_.scale,
        )
        return write_model_file(path, FORMAT_NAME, FORMAT_VERSION, header, arrays, BCModelFileError)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> BCAgent:
        """Read an agent written by :meth:`save`; BCModelFileError (a ValueError) names the file."""
        path = Path(path)
        header, arrays = read_model_file(path, FORMAT_NAME, FORMAT_VERSION, BCModelFileError, "BC model")
        try:
            representation = InputRepresentation.from_dict(header["representation"])
            agent = cls(representation, **header["params"])
            hidden = tuple(int(n) for n in header["hidden_layers"])
            if not hidden or min(hidden) < 1:
                raise ValueError(f"hidden_layers must be sizes >= 1, got {list(hidden)}")
            with torch.device("meta"):  # the layer shapes only: nothing is allocated
                layout = build_network(representation.n_inputs, hidden, agent.activation)
            deadband_rad = float(header.get("steer_deadband_rad", 0.0))  # absent before it existed
        except (KeyError, TypeError, ValueError) as error:
            raise BCModelFileError(f"{path}: damaged BC model header ({error})") from error
        missing = [name for name in _SCALERS if name not in arrays]
        state = {k[len(_NETWORK_PREFIX) :]: v for k, v in arrays.items() if k.startswith(_NETWORK_PREFIX)}
        expected = {k: tuple(v.shape) for k, v in layout.state_dict().items()}
        found = {k: tuple(v.shape) for k, v in state.items()}
        n_in, n_out = representation.n_inputs, N_OUTPUTS
        scaler_shapes = [arrays[name].shape for name in _SCALERS if name in arrays]
        if missing or found != expected or scaler_shapes != [(n_in,), (n_in,), (n_out,), (n_out,)]:
            raise BCModelFileError(
                f"{path}: the stored network {found} (scalers {scaler_shapes}, missing {missing}) does not "
                f"fit its header: {representation.n_inputs} inputs, hidden layers {list(hidden)}, 2 outputs"
            )
        for name in (*(_NETWORK_PREFIX + k for k in state), *_SCALERS):
            shape = arrays[name].shape  # checked above; now the values: finite, scales > 0
            check_array(arrays, name, shape, path, BCModelFileError, positive=name.endswith("_scale"))
        network = build_network(representation.n_inputs, hidden, agent.activation)
        network.load_state_dict(
            {k: torch.from_numpy(np.asarray(v, dtype=np.float64)) for k, v in state.items()}
        )
        network.eval()
        agent.network_ = network
        agent.hidden_layers_ = hidden
        agent.steer_deadband_rad_ = deadband_rad
        agent.input_scaler_ = Standardizer(arrays["input_mean"], arrays["input_scale"])
        agent.output_scaler_ = Standardizer(arrays["output_mean"], arrays["output_scale"])
        agent.training_ = header.get("training")
        return agent

    def describe(self) -> str:
        """One line about the fitted agent: representation and network size."""
        self._check_fitted()
        rep = self.representation
        layers = "-".join(str(n) for n in (rep.n_inputs, *self.hidden_layers_, N_OUTPUTS))
        deadband = (
            f", steering deadband {self.steer_deadband_rad_:.4g} rad" if self.steer_deadband_rad_ else ""
        )
        return (
            f"n_s={rep.n_s} n_c={rep.n_c} n_r={rep.n_r} tau={rep.tau} delay={rep.delay}: MLP {layers} "
            f"{self.activation} ({self.n_params} parameters){deadband}"
        )

    def __repr__(self) -> str:
        return f"BCAgent({self.representation}, hidden_layers={self.target_hidden_layers})"


__all__ = [
    "FORMAT_VERSION",
    "BCAgent",
    "BCModelFileError",
    "blocked_validation_mask",
    "build_network",
    "cascade_weights",
    "matched_hidden_layers",
]
