"""``hcs-gym rollout``: drive a trained HCS model on seeded random roads; show it, record it."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands._options import (
    add_episode_arguments,
    add_write_mode_arguments,
    check_episode_arguments,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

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


def run(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import hcs_gym
    from agents.imitation.hcs import HCSAgent
    from hcs_gym.layout import DT_S
    from hcs_gym.recording import DriverInfo, EpisodeRun, record
    from hcs_gym.recording.recorder import random_road_options

    env_kwargs = {"render_mode": "human"} if args.render else {}
    runs: list[tuple[int, EpisodeRun]] = []
    check_episode_arguments(args)
    if args.record is not None:
        check_dataset_dir(args.record, "--record", write_mode(args))
    agent = HCSAgent.load(args.model)
    if args.record is not None:
        driver = DriverInfo(
            args.name or args.model.stem,
            "model",
            {"model_file": str(args.model), "representation": agent.representation.to_dict()},
        )
        with removed_if_left_empty(args.record):
            record(
                agent,
                driver,
                args.record,
                n_episodes=args.episodes,
                road_seed=args.road_seed,
                road_length_m=args.road_length,
                mode=write_mode(args),
                env_kwargs=env_kwargs,
                on_commit=lambda index, run: runs.append((index, run)),
            )
    else:
        env = gym.make(hcs_gym.ENV_ID, **env_kwargs)
        try:
            for episode in range(args.episodes):
                seed = args.road_seed + episode
                run = EpisodeRun(env, agent, random_road_options(seed, args.road_length), reset_seed=seed)
                while not run.step():
                    pass
                runs.append((episode, run))
        finally:
            env.close()
    print(agent.describe())
    print(f"{'episode':>7}  {'road':>6}  {'end':<10} {'distance m':>10} {'time s':>7} {'mean speed m/s':>14}")
    for index, run in runs:
        distance = float(run.infos[-1]["arc_length_m"])
        seconds = run.n_steps * DT_S
        print(
            f"{index:>7}  {run.reset_seed:>6}  {run.end_reason or '-':<10} "
            f"{distance:>10.1f} {seconds:>7.1f} {distance / max(seconds, 1e-9):>14.2f}"
        )
    if args.record is not None:
        print(f"recorded → {args.record}")
    return 0
