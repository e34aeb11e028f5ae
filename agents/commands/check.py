"""``hcs-gym check``: every episode of a recorded dataset, intact or damaged and why."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "check a recorded dataset: a table of its episodes, intact or damaged and why (1 if any is damaged)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, metavar="DATASET", help="a dataset directory")


def run(args: argparse.Namespace) -> int:
    from hcs_gym.recording import check_dataset

    statuses = check_dataset(args.path)  # not a dataset: ValueError, reported by agents.cli (exit 2)
    print(f"{'episode':>7}  {'steps':>6}  {'state':<7}  file / problem")
    for status in statuses:
        state = "intact" if status.intact else "DAMAGED"
        print(f"{status.index:>7}  {status.n_steps:>6}  {state:<7}  {status.problem or status.file.name}")
    damaged = sum(not status.intact for status in statuses)
    print(f"{args.path}: {len(statuses) - damaged} of {len(statuses)} episode(s) intact, {damaged} damaged")
    return 1 if damaged else 0
