"""``hcs-gym rollout``: drive a trained HCS model on seeded random roads; show it, record it."""

from __future__ import annotations

import argparse
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Any

from agents.commands._options import (
    VIEWER_KEYS_HELP,
    add_episode_arguments,
    add_write_mode_arguments,
    check_episode_arguments,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

if TYPE_CHECKING:
    import numpy as np

    from hcs_gym.recording.recorder import DriverInfo, EpisodeRun, StepWatcher
    from hcs_gym.render.window import Window

HELP = "drive an HCS model on seeded random roads (optionally in the window, optionally recorded)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, metavar="MODEL", help="a model file written by hcs-gym train")
    add_episode_arguments(parser)
    parser.add_argument("--render", action="store_true", help="show the drive in the window, in real time")
    parser.add_argument(
        "--record", type=Path, default=None, metavar="PATH", help="record the rollouts into this dataset"
    )
    add_write_mode_arguments(parser)
    parser.add_argument(
        "--name",
        default=None,
        metavar="NAME",
        help="driver name in the recording (default: the model file's stem)",
    )
    parser.epilog = (
        f"Keys in the window: {VIEWER_KEYS_HELP} (N: the model drives on unseen); closing the window or "
        "Ctrl-C ends too. The episodes driven to their end are reported (and recorded)."
    )


def _watcher(args: argparse.Namespace, name: str, window: Window) -> StepWatcher:
    """Show each step in ``window``, with the model's name, the episode and its road on the HUD."""
    episode = -1

    def on_step(env: Any, info: dict[str, Any], command: np.ndarray | None) -> None:
        nonlocal episode
        episode += command is None
        title = f"MODEL  {name}  episode {episode + 1}/{args.episodes}  road {args.road_seed + episode}"
        lines = [title] if args.record is None else [title, f"● REC {args.record}"]
        window.follow(env, info, command, lines)

    return on_step


def _drive(
    args: argparse.Namespace,
    agent: Any,
    driver: DriverInfo,
    on_step: StepWatcher | None,
    runs: list[tuple[int, EpisodeRun]],
) -> None:
    """Drive every episode (recorded if asked), appending (index, run) to ``runs`` as each ends."""
    import gymnasium as gym

    import hcs_gym
    from hcs_gym.recording import EpisodeRun, record
    from hcs_gym.recording.recorder import random_road_options

    if args.record is not None:
        with removed_if_left_empty(args.record):
            record(
                agent,
                driver,
                args.record,
                n_episodes=args.episodes,
                road_seed=args.road_seed,
                road_length_m=args.road_length,
                mode=write_mode(args),
                on_commit=lambda index, run: runs.append((index, run)),
                on_step=on_step,
            )
        return
    env = gym.make(hcs_gym.ENV_ID)
    try:
        for episode in range(args.episodes):
            seed = args.road_seed + episode
            run = EpisodeRun(env, agent, random_road_options(seed, args.road_length), reset_seed=seed)
            run.play(on_step)
            runs.append((episode, run))
    finally:
        env.close()


def run(args: argparse.Namespace) -> int:
    from agents.imitation.hcs import HCSAgent
    from hcs_gym.layout import DT_S
    from hcs_gym.recording import DriverInfo
    from hcs_gym.render.window import Window

    check_episode_arguments(args)
    if args.record is not None:
        check_dataset_dir(args.record, "--record", write_mode(args))
    agent = HCSAgent.load(args.model)
    name = args.name or args.model.stem
    driver = DriverInfo(
        name, "model", {"model_file": str(args.model), "representation": agent.representation.to_dict()}
    )
    runs: list[tuple[int, EpisodeRun]] = []
    window = Window() if args.render else None
    with window or nullcontext():
        _drive(args, agent, driver, None if window is None else _watcher(args, name, window), runs)
    stopped = None if window is None else window.stopped
    print(agent.describe())
    print(f"{'episode':>7}  {'road':>6}  {'end':<10} {'distance m':>10} {'time s':>7} {'mean speed m/s':>14}")
    for index, run in runs:
        distance = float(run.infos[-1]["arc_length_m"])
        seconds = run.n_steps * DT_S
        print(
            f"{index:>7}  {run.reset_seed:>6}  {run.end_reason or '-':<10} "
            f"{distance:>10.1f} {seconds:>7.1f} {distance / max(seconds, 1e-9):>14.2f}"
        )
    if stopped is not None:
        unsaved = "; the episode in progress was not recorded" if args.record is not None else ""
        print(f"stopped ({stopped}) after {len(runs)} of {args.episodes} episode(s){unsaved}")
    if args.record is not None and runs:
        print(f"recorded → {args.record}")
    return 0
