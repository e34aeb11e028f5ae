"""``hcs-gym train-rl``: train a PPO, SAC or TD3 baseline on HCSDriving-v0 (:func:`agents.rl.train_rl`)."""

from __future__ import annotations

import argparse
import sys

from agents.commands._options import (
    MAX_CARS,
    MAX_ROADS,
    RL_ALGORITHMS,
    RL_NORMALIZATIONS,
    STEPS,
    TIMESTEPS,
    add_out_argument,
    add_quiet_argument,
    add_seed_argument,
    int_in,
)
from agents.commands._outputs import check_writable_dir

HELP = "train an RL baseline (PPO, SAC or TD3 of stable-baselines3) on generated roads, with held-out checks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", required=True, choices=RL_ALGORITHMS, help="the algorithm")
    parser.add_argument(
        "--timesteps",
        type=TIMESTEPS,
        required=True,
        metavar="N",
        help="training budget: decisions, all cars summed",
    )
    add_seed_argument(parser, "seed of the networks, exploration and roads")
    add_out_argument(parser, "output directory: policy, curve, checkpoints")
    parser.add_argument(
        "--n-envs",
        type=int_in(1, MAX_CARS),
        default=None,
        metavar="N",
        help="cars simulated at once (default: tuned per algorithm)",
    )
    parser.add_argument(
        "--action-repeat",
        type=STEPS,
        default=None,
        metavar="N",
        help="physics steps of 0.02 s per decision (default: tuned per algorithm)",
    )
    parser.add_argument(
        "--normalize-obs",
        choices=RL_NORMALIZATIONS,
        default=None,
        help="observation normalisation (default: tuned per algorithm)",
    )
    parser.add_argument(
        "--eval-roads",
        type=int_in(0, MAX_ROADS),
        default=20,
        metavar="N",
        help="held-out 2 km roads checked (0: none)",
    )
    parser.add_argument(
        "--eval-every",
        type=TIMESTEPS,
        default=None,
        metavar="N",
        help="samples between checks (default: timesteps / 20)",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=TIMESTEPS,
        default=None,
        metavar="N",
        help="samples between checkpoints (default: none)",
    )
    parser.add_argument("--tensorboard", action="store_true", help="log to OUT/tensorboard")
    parser.add_argument("--overwrite", action="store_true", help="replace a policy already saved in OUT")
    parser.add_argument(
        "--save-sb3-zip",
        action="store_true",
        help="also write SB3's own zip (pickle; optimiser state, to continue training) beside each policy",
    )
    add_quiet_argument(parser, "progress bar")


def run(args: argparse.Namespace) -> int:
    from agents.rl import train_rl

    check_writable_dir(args.out, "--out")
    try:
        result = train_rl(
            args.algo,
            args.timesteps,
            args.seed,
            args.out,
            n_envs=args.n_envs,
            action_repeat=args.action_repeat,
            normalize_obs=args.normalize_obs,
            eval_roads=args.eval_roads,
            eval_every=args.eval_every,
            checkpoint_every=args.checkpoint_every,
            tensorboard=args.tensorboard,
            progress=not args.quiet,
            overwrite=args.overwrite,
            save_sb3_zip=args.save_sb3_zip,
        )
    except KeyboardInterrupt:
        print(f"interrupted: the checkpoints written so far are in {args.out}", file=sys.stderr)
        return 130
    print(f"{args.algo.upper()}: {result.samples} samples in {result.wall_s:.0f} s -> {result.directory}")
    if result.curve:
        final = result.curve[-1]
        rate, speed = final.completion_rate, final.average_speed_mps
        print(f"held-out roads: {rate:.0%} completed at an average speed of {speed:.1f} m/s")
    return 0
