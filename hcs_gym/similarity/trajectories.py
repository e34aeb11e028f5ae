"""What counts as "a trajectory" and "a group of trajectories" for the similarity measure.

Per the shared interface, a trajectory is a (T, d) array of samples (states then commands, one row
per step), or any object with ``states`` (T, 3) and ``commands`` (T, 2) arrays — an episode from
:mod:`hcs_gym.recording` — taken as ``np.column_stack([states, commands])``. A group is one
trajectory or a sequence of them (a list, a tuple, or a 3-D array of equal-length trajectories).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def as_trajectory(trajectory: Any, name: str = "trajectory") -> np.ndarray:
    """A (T, d) float64 array from an array or an object with ``states`` and ``commands``.

    Raises ValueError for the wrong dimensionality or mismatched ``states``/``commands`` lengths.
    Finite values are checked where the samples are used (:mod:`hcs_gym.similarity.features`).
    """
    if hasattr(trajectory, "states") and hasattr(trajectory, "commands"):
        states = np.asarray(trajectory.states, dtype=np.float64)
        commands = np.asarray(trajectory.commands, dtype=np.float64)
        if states.ndim != 2 or commands.ndim != 2 or states.shape[0] != commands.shape[0]:
            raise ValueError(
                f"{name}: states {states.shape} and commands {commands.shape} must be 2-D, one row per step"
            )
        return np.column_stack([states, commands])
    array = np.asarray(trajectory, dtype=np.float64)
    if array.ndim != 2:
        raise ValueError(f"{name} must be a (T, d) array or have states/commands, got shape {array.shape}")
    return array


def is_single_trajectory(value: Any) -> bool:
    """True for one trajectory (a 2-D array or an episode), False for a collection of them."""
    if hasattr(value, "states") and hasattr(value, "commands"):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 2


def as_trajectory_group(group: Any, name: str = "group") -> list[np.ndarray]:
    """A non-empty list of (T_i, d) trajectories from one trajectory or a sequence of them."""
    if is_single_trajectory(group):
        return [as_trajectory(group, name)]
    if isinstance(group, np.ndarray):
        if group.ndim != 3:
            raise ValueError(
                f"{name}: a trajectory must be a (T, d) array (or (n, T, d) for n), got {group.shape}"
            )
        members: Sequence[Any] = list(group)
    elif isinstance(group, Sequence) and not isinstance(group, str | bytes):
        members = group
    else:
        raise ValueError(
            f"{name} must be a trajectory or a sequence of trajectories, got {type(group).__name__}"
        )
    if len(members) == 0:
        raise ValueError(f"{name} holds no trajectories")
    return [as_trajectory(member, f"{name}[{i}]") for i, member in enumerate(members)]
