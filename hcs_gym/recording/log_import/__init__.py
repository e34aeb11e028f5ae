"""Import another simulator's driving log as a commands-only dataset (``hcs-gym import-log``).

:func:`import_log` reads time-stamped commands (and speed, if logged) from a CSV log
(:mod:`~hcs_gym.recording.log_import.reader`), converts them to the env's command layout
``[delta_rad, P_f_N]`` (:mod:`~hcs_gym.recording.log_import.columns`), cuts the log at time gaps
and resamples each part by zero-order hold to the log's median sample period
(:mod:`~hcs_gym.recording.log_import.timing`), and writes the episodes to a dataset of the layout
:mod:`hcs_gym.recording.storage` writes, marked ``source="imported:<format>"``, ``env_id`` None.

What an imported episode file holds (plain Minari reads it): ``actions`` (T, 2) the commands;
``observations`` (T + 1, 0) - none, the log has no env state; ``infos["speed_mps"]`` (T + 1,) the
logged speed at each grid point, only when the log has a speed column; ``infos["log_row"]`` (T + 1,)
the log line each grid point's sample came from; ``rewards`` zeros and ``terminations`` False
(Minari needs them), ``truncations`` True at the last step. Its metadata: ``dt_s`` the sample period,
``end_reason`` ``"time_gap"`` or ``"log_ended"``, ``driver_params["imported_from"]`` the log file,
its rows, column mapping and units. ``hcs_gym.recording.load`` returns such episodes with
``states``, ``observations``, ``poses`` and ``rewards`` None and ``sample_period_s`` the period;
replay, training and rollouts refuse them (:func:`hcs_gym.recording.loader.require_env_recording`).
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

import hcs_gym
from hcs_gym.recording.log_import.columns import UDACITY_UNITS, LogColumns, LogUnits
from hcs_gym.recording.log_import.reader import LOG_FORMATS, UDACITY_MAPPING, LogFormat, LogSamples, read_log
from hcs_gym.recording.log_import.timing import (
    Resampled,
    grid_steps,
    median_period_s,
    resample,
    split_at_gaps,
)
from hcs_gym.recording.schema import DRIVER_KINDS, IMPORTED_PREFIX, EpisodeMetadata
from hcs_gym.recording.storage import DatasetWriter, EpisodeArrays, WriteMode

__all__ = ["ImportedLog", "LogColumns", "LogUnits", "import_log"]

SPEED_INFO = "speed_mps"
LOG_ROW_INFO = "log_row"
DEFAULT_MAX_GAP_S = 1.0


@dataclass(frozen=True)
class ImportedLog:
    """What :func:`import_log` wrote: the dataset, the sample period (s), per episode its dataset
    index, first and last log row, steps and end reason; and the (first, last) rows of runs too short
    to hold a command (shorter than one period), left out."""

    out: Path
    sample_period_s: float
    episodes: tuple[tuple[int, int, int, int, str], ...]
    skipped: tuple[tuple[int, int], ...]


def _jsonable(config: Any) -> dict[str, Any]:
    return {key: value for key, value in dataclasses.asdict(config).items() if value is not None}


def _arrays(samples: LogSamples, episode: Resampled) -> EpisodeArrays:
    held = episode.samples
    n_steps = episode.n_steps
    infos = {LOG_ROW_INFO: samples.rows[held]}
    if samples.speed_mps is not None:
        infos[SPEED_INFO] = samples.speed_mps[held]
    truncations = np.zeros(n_steps, dtype=bool)
    truncations[-1] = True
    return EpisodeArrays(
        observations=np.zeros((n_steps + 1, 0)),
        actions=samples.commands[held[:-1]],
        rewards=np.zeros(n_steps),
        terminations=np.zeros(n_steps, dtype=bool),
        truncations=truncations,
        infos=infos,
    )


def _metadata(
    episode: Resampled,
    imported_from: dict[str, Any],
    period_s: float,
    driver: str,
    driver_kind: str,
    source: str,
) -> EpisodeMetadata:
    return EpisodeMetadata(
        driver=driver,
        driver_kind=driver_kind,
        driver_params={"imported_from": imported_from},
        noise_seed=None,
        road_spec=None,
        reset_options={},
        reset_seed=None,
        initial_state={},
        vehicle_params=None,
        dt_s=period_s,
        env_id=None,
        env_version=None,
        env_kwargs={},
        package_version=hcs_gym.__version__,
        timestamp=datetime.now(UTC).isoformat(timespec="seconds"),
        n_steps=episode.n_steps,
        end_reason=episode.end_reason,
        perturbation=None,
        source=source,
    )


def _spaces() -> dict[str, Any]:
    from gymnasium import spaces

    return {
        "observation_space": spaces.Box(-np.inf, np.inf, (0,), np.float64),
        "action_space": spaces.Box(-np.inf, np.inf, (2,), np.float64),
    }


def import_log(
    path: str | os.PathLike[str],
    format: LogFormat = "csv",
    mapping: LogColumns | None = None,
    units: LogUnits | None = None,
    *,
    out: str | os.PathLike[str],
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    driver: str | None = None,
    driver_kind: str = "human",
    mode: WriteMode = "create",
) -> ImportedLog:
    """Convert the log at ``path`` into the commands-only dataset ``out`` (see the module docstring).

    ``format`` ``"udacity"`` reads the Udacity simulator's ``driving_log.csv`` with its own columns
    (``mapping`` must be None) and units (``units`` default ``columns.UDACITY_UNITS``: steering
    normalised to 25 degrees, positive to the right; speed in mph); ``"csv"`` needs ``mapping`` (a
    header row naming its columns) and ``units`` (default: rad, seconds, m/s). ``max_gap_s``: a longer
    interval between samples starts a new episode. ``driver`` defaults to the name of the directory
    holding the log. Every row is read and checked (ValueError naming the row and column) before the
    dataset is opened; ``mode`` is :class:`~hcs_gym.recording.storage.DatasetWriter`'s.
    """
    path = Path(path)
    if format not in LOG_FORMATS:
        raise ValueError(f"log format must be one of {LOG_FORMATS}, got {format!r}")
    if format == "udacity":
        if mapping is not None:
            raise ValueError("the udacity format has its own columns: give no column mapping")
        mapping, units = UDACITY_MAPPING, UDACITY_UNITS if units is None else units
    elif mapping is None:
        raise ValueError("the csv format needs a column mapping (LogColumns: time, steer, ...)")
    units = LogUnits() if units is None else units
    if not (isinstance(max_gap_s, int | float) and 0 < max_gap_s < float("inf")):
        raise ValueError(f"max_gap_s must be a finite number > 0, got {max_gap_s!r}")
    if driver_kind not in DRIVER_KINDS:
        raise ValueError(f"driver_kind must be one of {DRIVER_KINDS}, got {driver_kind!r}")
    driver = driver or path.resolve().parent.name or path.stem
    samples = read_log(path, format, mapping, units)
    runs = split_at_gaps(samples.time_s, max_gap_s)
    period_s = median_period_s(samples.time_s, runs)
    if period_s is None:
        raise ValueError(
            f"{path}: no two samples within {max_gap_s:g} s of each other: no sample period to resample to"
        )
    episodes, skipped = [], []
    for k, run in enumerate(runs):
        first, last = int(samples.rows[run.start]), int(samples.rows[run.stop - 1])
        if grid_steps(samples.time_s, run, period_s) == 0:
            skipped.append((first, last))
            continue
        try:
            episode = resample(
                samples.time_s, run, period_s, "log_ended" if k == len(runs) - 1 else "time_gap"
            )
        except ValueError as error:
            raise ValueError(f"{path}: rows {first}-{last}: {error}") from None
        episodes.append((first, last, episode))
    if not episodes:
        raise ValueError(f"{path}: every run of samples is shorter than the sample period {period_s:g} s")
    if skipped:
        warnings.warn(
            f"{path}: left out {len(skipped)} run(s) shorter than one sample period ({period_s:g} s), rows "
            + ", ".join(f"{a}-{b}" for a, b in skipped),
            stacklevel=2,
        )
    source = f"{IMPORTED_PREFIX}{format}"
    written = []
    with DatasetWriter(
        out, **_spaces(), mode=mode, description=f"imported from {path.name} ({format})"
    ) as writer:
        for first, last, episode in episodes:
            imported_from = {
                "log": str(path),
                "format": format,
                "rows": [first, last],
                "columns": mapping.roles(),
                "units": _jsonable(units),
                "max_gap_s": max_gap_s,
            }
            metadata = _metadata(episode, imported_from, period_s, driver, driver_kind, source)
            index = writer.append(_arrays(samples, episode), metadata.to_json())
            written.append((index, first, last, episode.n_steps, episode.end_reason))
    return ImportedLog(Path(out), period_s, tuple(written), tuple(skipped))
