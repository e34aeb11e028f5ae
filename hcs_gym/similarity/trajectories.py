"""What counts as "a trajectory" for the similarity measure: samples, a role per channel, a sample period.

A :class:`SampledTrajectory` holds (T, d) samples, the role of each column (``"state"``: a smooth
signal, FFT PSD; ``"command"``: an on-off signal, FWT PSD) and the time between samples.
:func:`as_sampled` makes one from

* a :class:`SampledTrajectory`: as it is;
* an object with ``states`` and ``commands`` (a recorded :class:`hcs_gym.recording.Episode`, a study
  :class:`~hcs_gym.similarity_study.Run`): states then commands, roles 3 x ``"state"`` + 2 x
  ``"command"``; ``states`` ``None`` (an imported log): the commands alone. Its period is its
  ``dt_s``, else its ``metadata.dt_s``, else the ``sample_period_s`` given;
* a bare (T, d) array: roles from ``channels``; without them only the env's own 5-column layout
  (3 states + 2 commands, :mod:`hcs_gym.layout`) is accepted, any other width raises ValueError
  naming ``channels=`` and ``transforms=``. Its period is ``sample_period_s``, default the env's
  ``DT_S`` (0.02 s).

Every sample must be finite: a NaN or inf raises ValueError naming the trajectory, the step and the
channel. A group is one trajectory or a sequence of them (a list, a tuple, or an (n, T, d) array).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hcs_gym.layout import COMMAND_SLICE, DT_S, STATE_SLICE

STATE = "state"
COMMAND = "command"
ROLES: tuple[str, ...] = (STATE, COMMAND)
ROLE_TRANSFORMS = {STATE: "fft", COMMAND: "fwt"}
"""The article's transform of each role: Hamming + FFT PSD for states, sequency FWT PSD for commands."""
ENV_CHANNELS: tuple[str, ...] = (STATE,) * (STATE_SLICE.stop - STATE_SLICE.start) + (COMMAND,) * (
    COMMAND_SLICE.stop - COMMAND_SLICE.start
)
"""Roles of the env's 5-column layout: v_xi, v_eta, yaw rate (states), delta, P_f (commands)."""


def check_channels(channels: Sequence[str], n_dims: int | None = None) -> tuple[str, ...]:
    """Validate one role (``"state"`` or ``"command"``) per column; ``n_dims``: the expected count."""
    if isinstance(channels, str):
        raise ValueError(f"channels must be a sequence of roles, one per column, got the string {channels!r}")
    channels = tuple(channels)
    bad = [role for role in channels if role not in ROLES]
    if bad or not channels:
        raise ValueError(f"channels must name one role among {ROLES} per column, got {list(channels)}")
    if n_dims is not None and len(channels) != n_dims:
        raise ValueError(f"channels name {len(channels)} columns, the trajectory has {n_dims}")
    return channels


def check_sample_period(sample_period_s: Any, name: str = "sample_period_s") -> float:
    """A finite sample period > 0 s, as float."""
    try:
        value = float(sample_period_s)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of seconds, got {sample_period_s!r}") from None
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0 s, got {sample_period_s!r}")
    return value


def transforms_of(channels: Sequence[str]) -> tuple[str, ...]:
    """The transform of each role (:data:`ROLE_TRANSFORMS`)."""
    return tuple(ROLE_TRANSFORMS[role] for role in check_channels(channels))


def roles_of(transforms: Sequence[str]) -> tuple[str, ...]:
    """The role each transform stands for: ``"fft"`` -> state, ``"fwt"`` -> command."""
    inverse = {transform: role for role, transform in ROLE_TRANSFORMS.items()}
    unknown = [t for t in transforms if t not in inverse]
    if unknown:
        raise ValueError(
            f"transforms: unknown transform(s) {unknown}; each dimension uses one of {tuple(inverse)}"
        )
    return tuple(inverse[t] for t in transforms)


@dataclass(frozen=True, eq=False)
class SampledTrajectory:
    """(T, d) samples with a role per column and the time between samples.

    Attributes:
        values: (T, d) float64 samples, row k at time k * sample_period_s.
        channels: the role of each column, ``"state"`` or ``"command"``.
        sample_period_s: time between samples, s.
    """

    values: np.ndarray
    channels: tuple[str, ...]
    sample_period_s: float = DT_S

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=np.float64)
        if values.ndim != 2:
            raise ValueError(f"a trajectory's values must be a (T, d) array, got shape {values.shape}")
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "channels", check_channels(self.channels, values.shape[1]))
        object.__setattr__(self, "sample_period_s", check_sample_period(self.sample_period_s))

    @property
    def n_steps(self) -> int:
        """T, the number of samples."""
        return int(self.values.shape[0])


def _has_channels(value: Any) -> bool:
    return hasattr(value, "states") and hasattr(value, "commands")


def describe(value: Any, name: str) -> str:
    """``name``, with the episode's source where the object names one."""
    source = getattr(value, "source", None)
    if source is None or isinstance(value, np.ndarray):
        return name
    index = getattr(value, "index", None)
    return f"{name} ({source}{'' if index is None else f' episode {index}'})"


def _episode_period(value: Any) -> float | None:
    for owner in (value, getattr(value, "metadata", None)):
        period = getattr(owner, "dt_s", None)
        if period is not None:
            return float(period)
    return None


def _from_episode(value: Any, name: str, sample_period_s: float | None) -> SampledTrajectory:
    commands = np.asarray(value.commands, dtype=np.float64)
    if value.states is None:
        values, channels = commands, (COMMAND,) * (commands.shape[1] if commands.ndim == 2 else 0)
    else:
        states = np.asarray(value.states, dtype=np.float64)
        if states.ndim != 2 or commands.ndim != 2 or states.shape[0] != commands.shape[0]:
            raise ValueError(
                f"{name}: states {states.shape} and commands {commands.shape} must be 2-D, one row per step"
            )
        values = np.column_stack([states, commands])
        channels = (STATE,) * states.shape[1] + (COMMAND,) * commands.shape[1]
    if values.ndim != 2:
        raise ValueError(f"{name}: commands must be a (T, d) array, got shape {commands.shape}")
    period = _episode_period(value)
    if period is None:
        period = DT_S if sample_period_s is None else sample_period_s
    return SampledTrajectory(values, channels, period)


def check_finite(trajectory: SampledTrajectory, name: str) -> SampledTrajectory:
    """The trajectory; ValueError naming it, the first step and the channel holding a NaN or inf."""
    finite = np.isfinite(trajectory.values)
    if not finite.all():
        step, channel = np.argwhere(~finite)[0]
        raise ValueError(
            f"{name} holds NaN/inf samples (first at step {step}, channel {channel}: "
            f"{trajectory.channels[channel]}, value {trajectory.values[step, channel]})"
        )
    return trajectory


def as_sampled(
    value: Any,
    name: str = "trajectory",
    channels: Sequence[str] | None = None,
    sample_period_s: float | None = None,
) -> SampledTrajectory:
    """A checked :class:`SampledTrajectory` from any trajectory (module docstring).

    ``channels`` and ``sample_period_s`` describe bare arrays only; a :class:`SampledTrajectory` or an
    episode carries its own.
    """
    name = describe(value, name)
    if isinstance(value, SampledTrajectory):
        return check_finite(value, name)
    if _has_channels(value):
        return check_finite(_from_episode(value, name, sample_period_s), name)
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2:
        raise ValueError(f"{name} must be a (T, d) array or have states/commands, got shape {array.shape}")
    if channels is None:
        if array.shape[1] != len(ENV_CHANNELS):
            raise ValueError(
                f"{name}: a bare ({array.shape[0]}, {array.shape[1]}) array has no channel roles; only the "
                f"env's 5-column layout {ENV_CHANNELS} is assumed. Pass channels=(one of {ROLES} per "
                "column) or transforms=, or a SampledTrajectory"
            )
        channels = ENV_CHANNELS
    period = DT_S if sample_period_s is None else sample_period_s
    return check_finite(SampledTrajectory(array, tuple(channels), period), name)


def is_single_trajectory(value: Any) -> bool:
    """True for one trajectory (a 2-D array, a SampledTrajectory or an episode), False for a collection."""
    if isinstance(value, SampledTrajectory) or _has_channels(value):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 2


def group_members(group: Any, name: str = "group") -> list[Any]:
    """The trajectories of a group (one trajectory or a non-empty sequence of them), unconverted."""
    if is_single_trajectory(group):
        return [group]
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
    return list(members)


def as_sampled_group(
    group: Any,
    name: str = "group",
    channels: Sequence[str] | None = None,
    sample_period_s: float | None = None,
    what: str = "",
) -> list[SampledTrajectory]:
    """Every trajectory of a group as a checked :class:`SampledTrajectory` (named ``name[i]`` and
    ``what``, e.g. ``" (the scored trajectory)"``)."""
    return [
        as_sampled(member, f"{name}[{i}]{what}", channels, sample_period_s)
        for i, member in enumerate(group_members(group, name))
    ]
