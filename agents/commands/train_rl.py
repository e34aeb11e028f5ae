"""``hcs-gym train-rl``: train a PPO, SAC or TD3 baseline on HCSDriving-v0 (:func:`agents.rl.train_rl`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "train an RL baseline (PPO, SAC or TD3 of stable-baselines3) on generated roads, with held-out checks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", required=True, help="ppo, sac or td3")
    parser.add_argument(
        "--timesteps", type=int, required=True, help="training budget: decisions, all cars summed"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the networks, exploration and roads (0)")
    parser.add_argument(
        "--out", type=Path, required=True, help="output directory: policy, curve, checkpoints"
    )
    parser.add_argument(
        "--n-envs", type=int, default=None, help="cars simulated at once (tuned default per algo)"
    )
    parser.add_argument(
        "--action-repeat", type=int, default=None, help="physics steps of 0.02 s per decision (tuned default)"
    )
    parser.add_argument(
        "--normalize-obs",
        choices=("fixed", "running", "none"),
        default=None,
        help="observation normalisation",
    )
    parser.add_argument(
        "--eval-roads", type=int, default=20, help="held-out 2 km roads checked (20; 0: none)"
    )
    parser.add_argument(
        "--eval-every", type=int, default=None, help="samples between checks (timesteps / 20)"
    )
    parser.add_argument(
        "--checkpoint-every", type=int, default=None, help="samples between checkpoints (none)"
    )
    parser.add_argument("--tensorboard", action="store_true", help="log to OUT/tensorboard")
    parser.add_argument("--overwrite", action="store_true", help="replace a policy already saved in OUT")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from agents.rl import train_rl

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
        )
    except ValueError as error:
        print(f"hcs-gym train-rl: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: the checkpoints written so far are in {args.out}", file=sys.stderr)
        return 130
    print(f"{args.algo.upper()}: {result.samples} samples in {result.wall_s:.0f} s -> {result.directory}")
    if result.curve:
        final = result.curve[-1]
        rate, speed = final.completion_rate, final.average_speed_mps
        print(f"held-out roads: {rate:.0%} completed at an average speed of {speed:.1f} m/s")
    return 0
