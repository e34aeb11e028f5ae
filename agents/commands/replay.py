"""``hcs-gym replay``: replay recorded commands open loop and report the largest differences."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "replay a recording's commands open loop on its rebuilt roads; report the largest state difference"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, metavar="PATH", help="a dataset directory")
    parser.add_argument(
        "--episode",
        type=int,
        action="append",
        default=None,
        metavar="K",
        help="replay only episode K, repeatable (default: all)",
    )
    parser.add_argument("--render", action="store_true", help="show the replay in the window, in real time")


def run(args: argparse.Namespace) -> int:
    from hcs_gym.recording import replay

    try:
        reports = replay(args.path, args.episode, render=args.render)
    except IndexError as error:  # an --episode the dataset does not hold: a bad argument
        raise ValueError(str(error)) from error
    print(
        f"{'episode':>7}  {'driver':<12} {'steps':>6}  {'end':<13} {'max|Δstate|':>11} "
        f"{'max|Δobs|':>10} {'max|Δpose|':>10}"
    )
    for r in reports:
        print(
            f"{r.index:>7}  {r.driver:<12} {r.n_steps:>6}  {r.end_reason or '-':<13} "
            f"{r.max_state_diff:>11.3g} {r.max_observation_diff:>10.3g} {r.max_pose_diff:>10.3g}"
        )
    exact = all(r.exact for r in reports)
    print("replay is exact (every difference is 0)" if exact else "replay DIFFERS from the recording")
    return 0 if exact else 1
