"""``hcs-gym import-log``: another simulator's driving log as a commands-only dataset.

    hcs-gym import-log --format udacity data/driving_log.csv --out runs/udacity-v0
    hcs-gym import-log --format csv log.csv --time t --steer wheel --steer-unit deg \\
        --pedal pedal --speed v --speed-unit km/h --out runs/mylog-v0

The work is :func:`hcs_gym.recording.import_log`; the dataset can be scored by ``hcs-gym similarity``,
not replayed, trained on or driven from (it holds no env states).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from agents.commands._options import (
    DURATION_S,
    FULL_LOCK_MAX_RAD,
    add_write_mode_arguments,
    float_in,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

HELP = (
    "import another simulator's driving log (Udacity driving_log.csv, or any CSV) as a commands-only dataset"
)
LOG_FORMATS = ("udacity", "csv")
"""The log formats (hcs_gym.recording.log_import.reader.LOG_FORMATS)."""
STEER_UNITS = ("rad", "deg", "normalised")
SPEED_UNITS = ("m/s", "km/h", "mph")
COLUMN_OPTIONS = ("time", "steer", "throttle", "brake", "pedal", "force", "speed")
"""The column options, named as the LogColumns fields they fill."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", type=Path, metavar="FILE", help="the log file")
    parser.add_argument("--format", choices=LOG_FORMATS, required=True, help="the log's format")
    parser.add_argument(
        "--out", type=Path, required=True, metavar="DATASET", help="dataset directory to write"
    )
    add_write_mode_arguments(parser)
    parser.add_argument(
        "--max-gap-s",
        type=DURATION_S,
        default=1.0,
        metavar="S",
        help="a longer gap between samples starts a new episode",
    )
    parser.add_argument(
        "--driver", default=None, metavar="NAME", help="driver name (if omitted: the log's directory name)"
    )
    parser.add_argument(
        "--full-lock-rad",
        type=float_in(0.0, FULL_LOCK_MAX_RAD, "rad", lo_open=True),
        default=None,
        metavar="X",
        help="full lock of normalised steering, rad (udacity: 25 degrees if omitted)",
    )
    columns = parser.add_argument_group("csv format: columns (header names) and units")
    columns.add_argument(
        "--time", metavar="COL", help="time column: seconds, or datetimes with --time-format"
    )
    columns.add_argument(
        "--time-format", metavar="FMT", help="strptime format of the time column, e.g. %%H:%%M:%%S.%%f"
    )
    columns.add_argument("--steer", metavar="COL", help="steering column")
    columns.add_argument("--steer-unit", choices=STEER_UNITS, default="rad", help="steering unit")
    columns.add_argument(
        "--steer-positive",
        choices=("left", "right"),
        default="left",
        help="the way a positive steering value turns",
    )
    columns.add_argument("--throttle", metavar="COL", help="throttle column, in [-1, 1] (negative brakes)")
    columns.add_argument("--brake", metavar="COL", help="brake column, in [0, 1]")
    columns.add_argument(
        "--pedal", metavar="COL", help="combined pedal column (throttle - brake), in [-1, 1]"
    )
    columns.add_argument("--force", metavar="COL", help="longitudinal force column, N")
    columns.add_argument("--speed", metavar="COL", help="speed column (optional)")
    columns.add_argument("--speed-unit", choices=SPEED_UNITS, default="m/s", help="speed unit")


def _mapping_and_units(args: argparse.Namespace) -> tuple[Any, Any]:
    """The LogColumns and LogUnits the options ask for (ValueError naming a misused option)."""
    import dataclasses

    from hcs_gym.recording import LogColumns, LogUnits
    from hcs_gym.recording.log_import.columns import UDACITY_UNITS

    given = {name: getattr(args, name) for name in COLUMN_OPTIONS if getattr(args, name) is not None}
    if args.format == "udacity":
        unit_options = {"--time-format": args.time_format, "--steer-unit": args.steer_unit != "rad"}
        unit_options |= {
            "--steer-positive": args.steer_positive != "left",
            "--speed-unit": args.speed_unit != "m/s",
        }
        misused = [f"--{name}" for name in given] + [
            option for option, value in unit_options.items() if value
        ]
        if misused:
            raise ValueError(f"{', '.join(misused)}: the udacity format has its own columns and units")
        if args.full_lock_rad is None:
            return None, None
        return None, dataclasses.replace(UDACITY_UNITS, full_lock_rad=args.full_lock_rad)
    for name in ("time", "steer"):
        if name not in given:
            raise ValueError(f"--format csv needs --{name} COL")
    try:
        mapping = LogColumns(**given)
        units = LogUnits(
            args.steer_unit, args.full_lock_rad, args.steer_positive, args.speed_unit, args.time_format
        )
    except ValueError as error:
        raise ValueError(f"--format csv: {error}") from None
    return mapping, units


def run(args: argparse.Namespace) -> int:
    from hcs_gym.recording import import_log

    check_dataset_dir(args.out, "--out", write_mode(args))
    mapping, units = _mapping_and_units(args)
    with removed_if_left_empty(args.out):
        imported = import_log(
            args.log,
            args.format,
            mapping,
            units,
            out=args.out,
            max_gap_s=args.max_gap_s,
            driver=args.driver,
            mode=write_mode(args),
        )
    print(f"{'episode':>7}  {'rows':>13}  {'steps':>6}  end")
    for index, first, last, n_steps, end_reason in imported.episodes:
        print(f"{index:>7}  {f'{first}-{last}':>13}  {n_steps:>6}  {end_reason}")
    print(
        f"{len(imported.episodes)} episode(s) at a sample period of {imported.sample_period_s:.4g} s "
        f"→ {imported.out}"
        + (f" ({len(imported.skipped)} run(s) shorter than one period left out)" if imported.skipped else "")
    )
    return 0
