"""Driving runs of a study: one episode of one driver (or model) on one road, as the study sees it.

A :class:`Run` is what every part of the study consumes: the (T, 5) trajectory (states v_xi, v_eta
in m/s, yaw rate in rad/s, then the applied commands delta in rad and P_f in N, as
:func:`hcs_gym.recording.load` returns them), its step period ``dt_s``, who drove it, the road and
where it came from. Having ``states`` and ``commands`` it is a trajectory for
:mod:`hcs_gym.similarity` as it is.

:func:`load_driver_runs` reads recorded datasets (:func:`hcs_gym.recording.load`) and groups their
episodes by the driver named in each episode's metadata, keeping the order of first appearance.
Every run of a study must share one step period: sigma compares spectra of 16-sample frames, and
frames of 0.32 s and 0.64 s are different signals (:func:`check_same_step`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.evaluation import COMPLETED, road_label
from hcs_gym.layout import COMMAND_SLICE, STATE_SLICE

N_STATES = STATE_SLICE.stop - STATE_SLICE.start
N_COMMANDS = COMMAND_SLICE.stop - COMMAND_SLICE.start

RunGroups = Mapping[str, Sequence["Run"]]
"""Named groups of runs: a driver's recordings, a model's rollouts, ..."""


@dataclass(frozen=True, eq=False)
class Run:
    """One run of T steps (module docstring).

    Attributes:
        trajectory: (T, 5) float64, read-only: states then applied commands, row k = (x_k, u_k)
            (T = 0 for a rollout whose first command was refused).
        dt_s: step period, s.
        driver: the driver whose strategy produced it (a model's rollouts name the model's driver).
        road: a short name of the road (:func:`hcs_gym.evaluation.road_label`, e.g. ``random_road 200``).
        source: where it came from (``<dataset> episode <k>``, or the model that drove it).
        end_reason: the env's end reason (``road_end`` = completed).
        road_spec: the road's spec (:meth:`hcs_gym.road.Road.from_spec`), to drive it again.
        reset_options: the env's reset options of the run apart from the road (the start speed).
        env_kwargs: the ``gym.make`` keyword arguments of the env it was driven in.
    """

    trajectory: np.ndarray
    dt_s: float
    driver: str
    road: str
    source: str
    end_reason: str = ""
    road_spec: Mapping[str, Any] = field(default_factory=dict)
    reset_options: Mapping[str, Any] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        trajectory = np.array(self.trajectory, dtype=np.float64)
        width = N_STATES + N_COMMANDS
        if trajectory.ndim != 2 or trajectory.shape[1] != width:
            raise ValueError(
                f"{self.source}: a run's trajectory must have shape (T, {width}), got {trajectory.shape}"
            )
        if not (np.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ValueError(f"{self.source}: step period dt_s must be finite and > 0, got {self.dt_s!r}")
        trajectory.flags.writeable = False
        object.__setattr__(self, "trajectory", trajectory)
        object.__setattr__(self, "dt_s", float(self.dt_s))

    @property
    def states(self) -> np.ndarray:
        """(T, 3) x_0..x_{T-1}: v_xi (m/s), v_eta (m/s), yaw rate (rad/s)."""
        return self.trajectory[:, :N_STATES]

    @property
    def commands(self) -> np.ndarray:
        """(T, 2) u_0..u_{T-1}: delta (rad), P_f (N), as applied."""
        return self.trajectory[:, N_STATES:]

    @property
    def n_steps(self) -> int:
        """T, the number of steps."""
        return self.trajectory.shape[0]

    @property
    def completed(self) -> bool:
        """Whether the run reached the road's end."""
        return self.end_reason == COMPLETED

    @classmethod
    def from_metadata(cls, trajectory: np.ndarray, metadata: Any, source: str) -> Run:
        """A run from its trajectory and an :class:`hcs_gym.recording.EpisodeMetadata`."""
        return cls(
            trajectory=trajectory,
            dt_s=float(metadata.dt_s),
            driver=str(metadata.driver),
            road=road_label(metadata.road_spec),
            source=source,
            end_reason=str(metadata.end_reason),
            road_spec=dict(metadata.road_spec),
            reset_options=dict(metadata.reset_options or {}),
            env_kwargs=dict(metadata.env_kwargs or {}),
        )

    @classmethod
    def from_episode(cls, episode: Any) -> Run:
        """The run of a recorded :class:`hcs_gym.recording.Episode`."""
        source = f"{dataset_name(episode.source)} episode {episode.index}"
        if episode.states is None:
            raise ValueError(
                f"{source}: an imported episode of commands only (no states); the study's Bayes classifier "
                "and model rollouts need the states - score commands-only logs with "
                "hcs_gym.similarity.StochasticSimilarity"
            )
        return cls.from_metadata(episode.trajectory, episode.metadata, source)


def dataset_name(episode_file: str | os.PathLike[str]) -> str:
    """The dataset directory holding an episode file (``<dataset>/data/episodes/...``)."""
    path = Path(episode_file)
    for parent in path.parents:
        if parent.name == "data":
            return str(parent.parent)
    return str(path)


def load_runs(path: str | os.PathLike[str], *, skip_damaged: bool = False) -> list[Run]:
    """Every episode of the dataset at ``path`` as a :class:`Run`; ValueError naming ``path`` if it
    does not exist or is not a readable dataset (``skip_damaged``: as :func:`hcs_gym.recording.load`)."""
    from hcs_gym.recording import load

    if not Path(path).exists():
        raise ValueError(f"{path}: no such recording dataset (the directory does not exist)")
    runs = [Run.from_episode(episode) for episode in load(path, skip_damaged=skip_damaged)]
    if not runs:
        raise ValueError(f"{path}: the dataset holds no episodes")
    return runs


def group_by_driver(runs: Iterable[Run]) -> dict[str, list[Run]]:
    """Runs grouped by driver, drivers in order of first appearance, runs in their given order."""
    groups: dict[str, list[Run]] = {}
    for run in runs:
        groups.setdefault(run.driver, []).append(run)
    return groups


def load_driver_runs(
    paths: Sequence[str | os.PathLike[str]], *, skip_damaged: bool = False
) -> dict[str, list[Run]]:
    """The runs of the datasets at ``paths``, grouped by driver (:func:`group_by_driver`).

    Raises ValueError when no path is given, a path is not a dataset (naming it), or the datasets
    do not share one step period (naming the dataset that differs).
    """
    if not paths:
        raise ValueError("no recording datasets given")
    runs = [run for path in paths for run in load_runs(path, skip_damaged=skip_damaged)]
    check_same_step(runs)
    return group_by_driver(runs)


def check_same_step(runs: Iterable[Run], expected_dt_s: float | None = None) -> float:
    """The common step period of ``runs`` (s); ValueError naming the first run that differs (from
    ``expected_dt_s`` when given, else from the first run)."""
    common = expected_dt_s
    first = "the expected step"
    for run in runs:
        if common is None:
            common, first = run.dt_s, run.source
        elif not np.isclose(run.dt_s, common, rtol=1e-9, atol=0.0):
            raise ValueError(
                f"{run.source}: step period {run.dt_s} s differs from {common} s of {first}; every run "
                f"compared by the similarity study must share one step period"
            )
    if common is None:
        raise ValueError("no runs given")
    return float(common)
