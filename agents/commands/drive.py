"""``hcs-gym drive``: a person drives HCSDriving-v0 in its window; every episode is recorded."""

from __future__ import annotations

import argparse
import re

from agents.commands._options import (
    DRIVE_KEYS_HELP,
    add_dataset_arguments,
    check_episode_arguments,
    output_path,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

HELP = "drive HCSDriving-v0 yourself (keyboard or gamepad, real time) and record it as a Minari dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--driver", required=True, metavar="NAME", help="your name, stored as the driver")
    add_dataset_arguments(parser)
    parser.add_argument(
        "--input",
        choices=("auto", "keyboard", "gamepad"),
        default="auto",
        help="auto: a gamepad when one is connected, else the keyboard",
    )
    parser.epilog = (
        "Arrows or WASD steer and work the pedals (gas up to +4000 N, brake down to -8000 N). "
        f"Keys: {DRIVE_KEYS_HELP}; closing the window or Ctrl-C ends the session too, and the episode "
        "in progress is saved. Gamepad: left stick steers (x) and works the pedals (y, up = gas)."
    )


def run(args: argparse.Namespace) -> int:
    from hcs_gym.recording.session import drive_session

    if not re.fullmatch(r"[A-Za-z][\w.-]*", args.driver):
        raise ValueError(
            f"driver name {args.driver!r} must start with a letter and contain only "
            "letters, digits, '_', '.', '-'"
        )
    check_episode_arguments(args)
    out = check_dataset_dir(output_path(args, args.driver), "--out", write_mode(args))
    with removed_if_left_empty(out):
        result = drive_session(
            args.driver,
            out,
            n_episodes=args.episodes,
            road_seed=args.road_seed,
            road_length_m=args.road_length,
            mode=write_mode(args),
            input_mode=args.input,
        )
    for index, reason in zip(result.episodes, result.end_reasons, strict=True):
        print(f"episode {index}: {reason}")
    print(f"{len(result.episodes)} episode(s) → {out}")
    return 0
