"""``hcs-gym replay``: replay recorded commands open loop and report the largest differences."""

from __future__ import annotations

import argparse
from contextlib import nullcontext
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from agents.commands._options import VIEWER_KEYS_HELP, add_skip_damaged_argument, int_in

if TYPE_CHECKING:
    from hcs_gym.recording.replayer import ReplayReport

HELP = "replay a recording's commands open loop on its rebuilt roads; report the largest state difference"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, metavar="PATH", help="a dataset directory")
    parser.add_argument(
        "--episode",
        type=int_in(0, None),
        action="append",
        default=None,
        metavar="K",
        help="replay only episode K, repeatable (default: all)",
    )
    parser.add_argument("--render", action="store_true", help="show the replay in the window, in real time")
    add_skip_damaged_argument(parser)
    parser.epilog = (
        f"Keys in the window: {VIEWER_KEYS_HELP}; closing the window or Ctrl-C ends too, and the episodes "
        "replayed so far are reported."
    )


def run(args: argparse.Namespace) -> int:
    from hcs_gym.recording import load
    from hcs_gym.recording.manifest import read_manifest

    n_episodes = read_manifest(args.path).n_episodes
    if n_episodes == 0:
        raise ValueError(f"{args.path} has no episodes")
    for index in args.episode or ():
        if index >= n_episodes:
            raise ValueError(
                f"--episode {index}: the dataset has {n_episodes} episode{'s' * (n_episodes != 1)} "
                f"(0..{n_episodes - 1})"
            )
    episodes = load(args.path, args.episode, skip_damaged=args.skip_damaged)
    from hcs_gym.recording.replayer import replay_episode
    from hcs_gym.render.window import Window

    reports: list[ReplayReport] = []
    window = Window() if args.render else None
    with window or nullcontext():
        for number, episode in enumerate(episodes, start=1):
            title = f"REPLAY  {episode.metadata.driver}  episode {episode.index}  ({number}/{len(episodes)})"
            watch = None if window is None else partial(window.follow, lines=[title])
            reports.append(replay_episode(episode, on_step=watch))
    stopped = None if window is None else window.stopped
    print(
        f"{'episode':>7}  {'driver':<12} {'steps':>6}  {'end':<13} {'max|Δstate|':>11} "
        f"{'max|Δobs|':>10} {'max|Δpose|':>10}"
    )
    for r in reports:
        print(
            f"{r.index:>7}  {r.driver:<12} {r.n_steps:>6}  {r.end_reason or '-':<13} "
            f"{r.max_state_diff:>11.3g} {r.max_observation_diff:>10.3g} {r.max_pose_diff:>10.3g}"
        )
    if stopped is not None:
        print(f"stopped ({stopped}) after {len(reports)} of {len(episodes)} episode(s)")
    exact = all(r.exact for r in reports)
    if reports:
        print("replay is exact (every difference is 0)" if exact else "replay DIFFERS from the recording")
    return 0 if exact else 1
