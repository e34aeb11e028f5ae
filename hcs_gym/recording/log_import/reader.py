"""Read a log file into time-stamped samples of the env's command layout, every cell checked.

Rows are named by their line in the file (1 = the first line, the header included). The ``csv``
format needs a header row naming the mapped columns. The ``udacity`` format reads the simulator's
``driving_log.csv``: a header row or none (a first row whose steering cell is not a number is taken
as the header), columns center, left, right (image paths: Windows or POSIX, absolute or relative),
steering, throttle, brake, speed, any further columns ignored; each sample's time is in its center
image's name, ``center_YYYY_MM_DD_HH_MM_SS_mmm.jpg`` (the simulator's local clock, ms).
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Literal

import numpy as np

from hcs_gym.recording.log_import.columns import (
    UDACITY_COLUMNS,
    LogColumns,
    LogUnits,
    first_outside,
    force_n,
    speed_mps,
    steering_rad,
)

LogFormat = Literal["udacity", "csv"]
LOG_FORMATS: tuple[LogFormat, ...] = ("udacity", "csv")
UDACITY_MAPPING = LogColumns(
    steer="steering", time="center", throttle="throttle", brake="brake", speed="speed"
)
_UDACITY_IMAGE = re.compile(r"center_(\d{4}_\d{2}_\d{2}_\d{2}_\d{2}_\d{2})_(\d{3})\.\w+")
_RANGES = {"throttle": (-1.0, 1.0), "brake": (0.0, 1.0), "pedal": (-1.0, 1.0)}
"""The ranges of normalised pedal columns."""


@dataclass(frozen=True)
class LogSamples:
    """A log's N samples in file order: ``rows`` (N,) their lines in the file, ``time_s`` (N,) s from
    the first sample (strictly increasing), ``commands`` (N, 2) [delta_rad, P_f_N], ``speed_mps``
    (N,) or ``None`` when the log has no speed; ``columns`` the header (or Udacity's) column names."""

    rows: np.ndarray
    time_s: np.ndarray
    commands: np.ndarray
    speed_mps: np.ndarray | None
    columns: tuple[str, ...]


def _records(path: Path) -> Iterator[tuple[int, list[str]]]:
    """(line, stripped cells) of every non-blank row."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            reader = csv.reader(handle, skipinitialspace=True)
            line = 1
            for cells in reader:
                cells = [cell.strip() for cell in cells]
                if any(cells):
                    yield line, cells
                line = reader.line_num + 1
    except UnicodeDecodeError as error:
        raise ValueError(f"{path}: not a UTF-8 text file ({error.reason} at byte {error.start})") from None
    except csv.Error as error:
        raise ValueError(f"{path}: not a CSV file ({error})") from None


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _number(path: Path, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{path}: row {line}, column {column!r}: {text!r:.40} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{path}: row {line}, column {column!r}: {text!r:.40} is not finite")
    return value


def _udacity_time(path: Path, line: int, text: str) -> datetime:
    name = re.split(r"[\\/]", text)[-1]
    match = _UDACITY_IMAGE.fullmatch(name)
    if match is None:
        raise ValueError(
            f"{path}: row {line}, column 'center': {text!r:.80} is not an image named "
            "center_YYYY_MM_DD_HH_MM_SS_mmm.jpg (the Udacity simulator's, whose name stamps the sample)"
        )
    try:
        stamp = datetime.strptime(match[1], "%Y_%m_%d_%H_%M_%S")
    except ValueError as error:
        raise ValueError(
            f"{path}: row {line}, column 'center': {name!r} is not a valid time ({error})"
        ) from None
    return stamp + timedelta(milliseconds=int(match[2]))


def _time_s(path: Path, line: int, column: str, text: str, time_format: str | None) -> float | datetime:
    if time_format is None:
        return _number(path, line, column, text)
    try:
        return datetime.strptime(text, time_format)
    except ValueError:
        raise ValueError(
            f"{path}: row {line}, column {column!r}: {text!r:.40} does not match the time format "
            f"{time_format!r}"
        ) from None


def _table(
    path: Path, log_format: LogFormat, mapping: LogColumns
) -> tuple[tuple[str, ...], list[tuple[int, list[str]]]]:
    """The column names and the data rows (line, cells), each row as long as the header."""
    records = list(_records(path))
    if log_format == "udacity":
        if records and (len(records[0][1]) < 4 or not _is_number(records[0][1][3])):
            records = records[1:]  # a header row
        columns = UDACITY_COLUMNS
    else:
        if not records:
            raise ValueError(f"{path}: empty log (no header row, no samples)")
        columns = tuple(records[0][1])
        records = records[1:]
        duplicated = sorted({name for name in columns if columns.count(name) > 1})
        if duplicated:
            raise ValueError(f"{path}: the header names columns {duplicated} more than once")
        for role, name in mapping.roles().items():
            if name not in columns:
                raise ValueError(
                    f"{path}: no column {name!r} (the {role} column); the columns are {list(columns)}"
                )
    if not records:
        raise ValueError(f"{path}: the log holds no samples (no data rows)")
    for line, cells in records:
        if len(cells) < len(columns):
            raise ValueError(
                f"{path}: row {line} has {len(cells)} columns, expected {len(columns)} ({', '.join(columns)})"
            )
    return columns, records


def read_log(
    path: str | os.PathLike[str], log_format: LogFormat, mapping: LogColumns, units: LogUnits
) -> LogSamples:
    """The samples of the log at ``path`` (``mapping`` and ``units`` as the format needs them; the
    Udacity format's are :data:`UDACITY_MAPPING` and ``columns.UDACITY_UNITS``). ValueError naming the
    file, row and column of the first bad cell, a missing column (listing those found), timestamps that
    repeat or run backwards (naming both rows), or an empty log."""
    path = Path(path)
    if log_format not in LOG_FORMATS:
        raise ValueError(f"log format must be one of {LOG_FORMATS}, got {log_format!r}")
    if log_format == "csv" and mapping.time is None:
        raise ValueError("the csv format needs a time column")
    columns, records = _table(path, log_format, mapping)
    index = {name: columns.index(name) for name in mapping.roles().values()}
    rows = np.array([line for line, _ in records], dtype=np.int64)
    values: dict[str, np.ndarray] = {}
    for role, name in mapping.roles().items():
        if role == "time":
            continue
        values[role] = np.array([_number(path, line, name, cells[index[name]]) for line, cells in records])
    stamps = [
        _udacity_time(path, line, cells[index[mapping.time]])
        if log_format == "udacity"
        else _time_s(path, line, mapping.time, cells[index[mapping.time]], units.time_format)
        for line, cells in records
    ]
    time_s = np.array([(s - stamps[0]).total_seconds() if isinstance(s, datetime) else s for s in stamps])
    backwards = np.flatnonzero(np.diff(time_s) <= 0)
    if backwards.size:
        k = int(backwards[0]) + 1
        now, before = (records[j][1][index[mapping.time]] for j in (k, k - 1))
        raise ValueError(
            f"{path}: row {rows[k]}: time {now!r} is not after row {rows[k - 1]}'s ({before!r}); "
            "timestamps must increase (none repeated or backwards)"
        )
    ranges = dict(_RANGES, steer=(-1.0, 1.0) if units.steer == "normalised" else (-math.inf, math.inf))
    for role, (low, high) in ranges.items():
        bad = None if role not in values else first_outside(values[role], low, high)
        if bad is not None:
            raise ValueError(
                f"{path}: row {rows[bad]}, column {getattr(mapping, role)!r}: {values[role][bad]:g} is "
                f"outside [{low:g}, {high:g}] (a normalised {role})"
            )
    commands = np.column_stack(
        [
            steering_rad(values["steer"], units),
            force_n(
                values.get("throttle"),
                values.get("brake"),
                values.get("pedal"),
                values.get("force"),
                len(rows),
            ),
        ]
    )
    speed = values.get("speed")
    return LogSamples(rows, time_s, commands, None if speed is None else speed_mps(speed, units), columns)
