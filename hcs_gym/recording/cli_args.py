"""Command-line options shared by ``hcs-gym record`` and ``hcs-gym drive`` (argparse)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hcs_gym.recording.storage import WriteMode

DEFAULT_RECORDINGS_DIR = Path("recordings")


def add_dataset_arguments(parser: argparse.ArgumentParser) -> None:
    """``--episodes --road-seed --road-length --out --append/--overwrite``."""
    parser.add_argument("--episodes", type=int, default=1, metavar="N", help="episodes to record (default 1)")
    parser.add_argument(
        "--road-seed",
        type=int,
        default=0,
        metavar="S",
        help="episode e drives the random road of seed S + e (default 0)",
    )
    parser.add_argument(
        "--road-length",
        type=float,
        default=2000.0,
        metavar="M",
        help="length of each road in metres (default 2000)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="PATH",
        help=f"dataset directory (default {DEFAULT_RECORDINGS_DIR}/<driver>-v0)",
    )
    existing = parser.add_mutually_exclusive_group()
    existing.add_argument("--append", action="store_true", help="add episodes to an existing dataset")
    existing.add_argument("--overwrite", action="store_true", help="replace an existing dataset")


def write_mode(args: argparse.Namespace) -> WriteMode:
    """The dataset write mode the options ask for."""
    return "append" if args.append else "overwrite" if args.overwrite else "create"


def output_path(args: argparse.Namespace, driver: str) -> Path:
    """``--out``, or ``recordings/<driver>-v0``."""
    return args.out if args.out is not None else DEFAULT_RECORDINGS_DIR / f"{driver}-v0"
