"""The search space of the input selection: theta's parameters, their bounds and the start point.

theta (eq. 36) = n_s, n_c (state and command samples, eq. 32-33), tau (granularity, steps), delay
(control delay, steps) - integers - and the pedal output model (a choice among
:data:`agents.imitation.pedal.PEDAL_OUTPUTS`). The road points stay at n_r = 15 (all preview points)
and the steering deadband is read off the training runs (``"auto"``), as in the hand recipe:
neither is searched (the deadband is a property of the driver's steering, measured directly).

Default bounds (:data:`DEFAULT_BOUNDS`), all in env steps of 20 ms:

* n_s, n_c in 1 .. 10 - the article's longest histories (its Oliver model: n_s = n_c = 10);
* tau in 1 .. 10 - a decision every step up to one every 0.2 s;
* delay in 0 .. :data:`agents.imitation.estimation.MAX_LAG_STEPS` (60 steps, 1.2 s) - the longest
  delay the estimator looks for.

Every bound is checked before any training (:func:`search_parameters`): integers, low <= high,
within :mod:`hcs_gym.limits`, and against the data - a representation needs
``(max(n_s, n_c) - 1) tau + tau + delay`` steps per training sample (history, then the target
``tau + delay - 1`` steps later), so bounds whose smallest representation needs more steps than the
shortest training episode has exclude every feasible representation, and bounds whose largest one
does ask for more history than that episode allows: both are refused (ValueError).

Start point (:func:`start_point`): the hand recipe - n_s = n_c = 2, tau = 1, the delay
:func:`agents.imitation.estimation.estimate_delay` reads off the training runs, the continuous pedal -
clipped into the bounds.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from agents.imitation.estimation import MAX_LAG_STEPS, estimate_delay
from agents.imitation.pedal import PEDAL_OUTPUTS
from agents.spsa import Parameter, Point
from hcs_gym.layout import N_PREVIEW
from hcs_gym.limits import check_steps
from hcs_gym.representation import InputRepresentation

INTEGER_PARAMETERS = ("n_s", "n_c", "tau", "delay")
"""The integer components of theta, in order."""
PEDAL = "pedal_output"
"""Name of theta's pedal output component."""
DEFAULT_BOUNDS: Mapping[str, tuple[int, int]] = {
    "n_s": (1, 10),
    "n_c": (1, 10),
    "tau": (1, 10),
    "delay": (0, MAX_LAG_STEPS),
}
"""(low, high) of each integer component (module docstring)."""
HAND_START: Mapping[str, Any] = {"n_s": 2, "n_c": 2, "tau": 1, PEDAL: "continuous"}
"""The hand recipe's theta apart from the delay (read off the data)."""


def steps_needed(n_s: int, n_c: int, tau: int, delay: int) -> int:
    """Steps an episode needs for one training sample of this representation (module docstring)."""
    return (max(n_s, n_c, 1) - 1) * tau + tau + delay


def representation_of(point: Mapping[str, Any], n_r: int = N_PREVIEW) -> InputRepresentation:
    """The input representation of theta ``point`` (its integer components), ``n_r`` road points."""
    return InputRepresentation(
        n_s=int(point["n_s"]),
        n_c=int(point["n_c"]),
        n_r=n_r,
        tau=int(point["tau"]),
        delay=int(point["delay"]),
    )


def _checked_bounds(bounds: Mapping[str, Sequence[int]] | None) -> dict[str, tuple[int, int]]:
    merged = dict(DEFAULT_BOUNDS)
    for name, pair in (bounds or {}).items():
        if name not in DEFAULT_BOUNDS:
            raise ValueError(f"unknown theta parameter {name!r}; bounds are given for {list(DEFAULT_BOUNDS)}")
        if len(pair) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in pair):
            raise ValueError(f"bounds of {name} must be two integers (low, high), got {pair!r}")
        merged[name] = (int(pair[0]), int(pair[1]))
    for name, (low, high) in merged.items():
        floor = 0 if name == "delay" else 1
        if low < floor:
            raise ValueError(f"bounds of {name}: low must be >= {floor}, got {low}")
        if low > high:
            raise ValueError(f"bounds of {name}: low {low} > high {high}")
        check_steps(high, f"bounds of {name}: high")
    return merged


def search_parameters(
    shortest_episode_steps: int,
    bounds: Mapping[str, Sequence[int]] | None = None,
    pedal_outputs: Sequence[str] = PEDAL_OUTPUTS,
) -> list[Parameter]:
    """theta's parameters with ``bounds`` (name -> (low, high); missing: :data:`DEFAULT_BOUNDS`) and
    the ``pedal_outputs`` to choose from, checked against ``shortest_episode_steps`` (the shortest
    training episode) - ValueError before any training (module docstring)."""
    merged = _checked_bounds(bounds)
    low = {name: pair[0] for name, pair in merged.items()}
    high = {name: pair[1] for name, pair in merged.items()}
    smallest, largest = steps_needed(**low), steps_needed(**high)
    if smallest > shortest_episode_steps:
        raise ValueError(
            f"theta bounds {merged} exclude every feasible representation: the smallest one needs "
            f"{smallest} steps per training sample, but the shortest training episode has "
            f"{shortest_episode_steps} steps"
        )
    if largest > shortest_episode_steps:
        raise ValueError(
            f"theta bounds {merged} ask for more history than the shortest training episode "
            f"({shortest_episode_steps} steps) allows: n_s/n_c {max(high['n_s'], high['n_c'])}, tau "
            f"{high['tau']}, delay {high['delay']} need {largest} steps per sample; lower the high bounds"
        )
    unknown = [name for name in pedal_outputs if name not in PEDAL_OUTPUTS]
    if not pedal_outputs or unknown:
        raise ValueError(f"pedal outputs must be among {PEDAL_OUTPUTS}, got {list(pedal_outputs)}")
    parameters = [Parameter(name, *merged[name], integer=True) for name in INTEGER_PARAMETERS]
    return [*parameters, Parameter.choice(PEDAL, list(pedal_outputs))]


def start_point(training: Sequence[Any], parameters: Sequence[Parameter], delay: int | None = None) -> Point:
    """The hand recipe's theta (module docstring) clipped into ``parameters``' bounds; ``delay``
    (steps) instead of the one read off the ``training`` episodes when given."""
    if delay is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # its fallback (0) is a valid start
            delay = estimate_delay(list(training)).steps
    values = {**HAND_START, "delay": delay}
    point: Point = {}
    for parameter in parameters:
        value = values[parameter.name]
        if parameter.choices and value not in parameter.choices:
            value = parameter.choices[0]
        point[parameter.name] = parameter.value(parameter.coordinate(value) if parameter.choices else value)
    return point
