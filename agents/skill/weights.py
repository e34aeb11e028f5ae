"""An HCS model's weights as one flat vector theta, and the model with other weights.

theta is the cascade network's weights on standardised data (:mod:`agents.cascade.network`): every
hidden unit's input weights in installation order, then the output weights row by row - the eq. (1)
count, ``regressor_.n_weights_``. The standardisers, the activations, the representation and the
steering deadband stay as they are, so a model with other weights is still a normal HCS model
(:meth:`agents.imitation.hcs.HCSAgent.save` writes it as any other).

Search scale (:func:`weight_steps`): one SPSA step of weight i is ``relative`` times its magnitude,
with a floor of ``floor`` times the RMS of the weights of its unit (its hidden unit's input weights,
or its output row), so weights near zero still move, on the scale of their neighbours.
"""

from __future__ import annotations

import copy

import numpy as np

from agents.cascade import CascadeNetwork
from agents.imitation.hcs import HCSAgent

RELATIVE_STEP = 0.05
"""Default step of a weight: 5 % of its magnitude."""
STEP_FLOOR = 0.1
"""Default floor of a step, as a fraction of the RMS of its unit's weights."""


def _network(agent: HCSAgent) -> CascadeNetwork:
    return agent._check_fitted().network_


def weight_vector(agent: HCSAgent) -> np.ndarray:
    """theta of a fitted HCS model (module docstring), a new float64 array."""
    network = _network(agent)
    return np.concatenate([*network.hidden_weights, network.output_weights.ravel()]).astype(np.float64)


def weight_names(agent: HCSAgent) -> list[str]:
    """One name per component of theta: ``h<unit>.<input>`` and ``out<output>.<feature>``."""
    network = _network(agent)
    names = [f"h{h}.{i}" for h, w in enumerate(network.hidden_weights) for i in range(w.shape[0])]
    rows, columns = network.output_weights.shape
    return names + [f"out{j}.{i}" for j in range(rows) for i in range(columns)]


def weight_steps(agent: HCSAgent, relative: float = RELATIVE_STEP, floor: float = STEP_FLOOR) -> np.ndarray:
    """The search step of every component of theta (module docstring), all > 0."""
    if not (relative > 0 and floor > 0 and np.isfinite(relative) and np.isfinite(floor)):
        raise ValueError(f"relative step and floor must be finite and > 0, got {relative!r}, {floor!r}")
    network = _network(agent)
    units = [*network.hidden_weights, *network.output_weights]
    steps = []
    for weights in units:
        rms = float(np.sqrt(np.mean(np.square(weights)))) if weights.size else 0.0
        steps.append(relative * np.maximum(np.abs(weights), floor * rms if rms > 0 else 1.0))
    return np.concatenate(steps)


def with_weights(agent: HCSAgent, theta: np.ndarray) -> HCSAgent:
    """A copy of ``agent`` whose network has the weights ``theta``; ``agent`` is not changed.
    ValueError when theta has another length than the network's weight count."""
    network = _network(agent)
    theta = np.asarray(theta, dtype=np.float64)
    if theta.shape != (network.n_weights,):
        raise ValueError(f"theta must hold the model's {network.n_weights} weights, got shape {theta.shape}")
    sizes = [w.shape[0] for w in network.hidden_weights]
    ends = np.cumsum(sizes)
    hidden = np.split(theta[: int(ends[-1]) if sizes else 0], ends[:-1]) if sizes else []
    output = theta[int(ends[-1]) if sizes else 0 :].reshape(network.output_weights.shape)
    new_network = CascadeNetwork(
        network.n_inputs,
        network.n_outputs,
        [w.copy() for w in hidden],
        list(network.hidden_activations),
        output.copy(),
    )
    regressor = copy.copy(agent.regressor_)
    regressor.network_ = new_network
    model = copy.copy(agent)
    model.regressor_ = regressor
    model.training_ = copy.deepcopy(getattr(agent, "training_", None))
    return model
