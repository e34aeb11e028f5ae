"""``hcs-gym compare``: scripted drivers, their HCS and BC models, PPO and SAC on the same unseen roads."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from agents.commands._options import (
    BUDGET_NAMES,
    PRESET_NAMES,
    RL_ALGORITHMS,
    ROADS,
    SEED,
    TIMESTEPS,
    add_out_argument,
    add_quiet_argument,
    add_ray_address_argument,
    add_road_arguments,
    listing,
)
from agents.commands._outputs import check_writable_dir

HELP = "compare scripted drivers, their HCS and BC models and RL baselines: one table, the thesis, plots"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--budget", choices=BUDGET_NAMES, default="full", help="tiny: a quick check; full: the README run"
    )
    add_out_argument(parser, "output directory", default=Path("runs/compare"))
    parser.add_argument(
        "--presets",
        nargs="+",
        default=None,
        metavar="NAME",
        help=f"scripted drivers compared, of: {listing(PRESET_NAMES)} (default: all)",
    )
    parser.add_argument(
        "--roads",
        type=ROADS,
        default=None,
        metavar="N",
        help="unseen roads of the criteria; sigma uses the held-out recordings' roads "
        "(default: the budget's, 20)",
    )
    add_road_arguments(
        parser,
        "first road seed",
        "road length, m (default: the budget's, 2000)",
        seed_default=5000,
        length_default=None,
    )
    parser.add_argument(
        "--seeds", type=SEED, nargs="+", default=[0], metavar="S", help="noise / training seeds"
    )
    parser.add_argument(
        "--rl-algos",
        nargs="*",
        default=["ppo", "sac"],
        metavar="ALGO",
        help=f"RL baselines, of: {listing(RL_ALGORITHMS)}",
    )
    parser.add_argument(
        "--timesteps",
        type=TIMESTEPS,
        default=None,
        metavar="N",
        help="RL samples per algorithm (default: the budget's)",
    )
    parser.add_argument(
        "--hcs-models", nargs="+", default=[], metavar="[DRIVER=]MODEL", help="HCS models to use, not train"
    )
    parser.add_argument(
        "--bc-models", nargs="+", default=[], metavar="[DRIVER=]MODEL", help="BC models to use, not train"
    )
    for algo in RL_ALGORITHMS:
        parser.add_argument(
            f"--{algo}",
            nargs="+",
            default=[],
            metavar="DIR",
            help=f"{algo.upper()} policies to use (policy.npz or its directory)",
        )
    parser.add_argument(
        "--trust-pickle",
        action="store_true",
        help="also load SB3 zips given above: they unpickle, which can run code (trusted files only)",
    )
    parser.add_argument(
        "--recordings-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="where <preset>-train/test-v0 live (default: the shipped recordings/)",
    )
    parser.add_argument("--retrain", action="store_true", help="train again even if the cache holds models")
    add_ray_address_argument(parser, "every job in this process")
    add_quiet_argument(parser)


def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces ``args`` (every option spelled out, ``--quiet`` left out)."""
    words = ["hcs-gym", "compare", "--budget", args.budget, "--out", str(args.out)]
    if args.presets:
        words += ["--presets", *args.presets]
    for option, value in (("--roads", args.roads), ("--road-length", args.road_length)):
        if value is not None:
            words += [option, f"{value:g}"]
    words += [
        "--road-seed",
        str(args.road_seed),
        "--seeds",
        *map(str, args.seeds),
        "--rl-algos",
        *args.rl_algos,
    ]
    if args.timesteps is not None:
        words += ["--timesteps", str(args.timesteps)]
    for option in ("hcs_models", "bc_models", "ppo", "sac", "td3"):
        if getattr(args, option):
            words += ["--" + option.replace("_", "-"), *map(str, getattr(args, option))]
    if args.recordings_dir is not None:
        words += ["--recordings-dir", str(args.recordings_dir)]
    if args.retrain:
        words.append("--retrain")
    if args.trust_pickle:
        words.append("--trust-pickle")
    if args.ray_address is not None:
        words += ["--ray-address", args.ray_address]
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    from agents.compare import compare
    from agents.scripted import PRESETS

    check_writable_dir(args.out, "--out")
    rl_models = {algo: getattr(args, algo) for algo in RL_ALGORITHMS if getattr(args, algo)}
    try:
        result = compare(
            args.presets or list(PRESETS),
            budget=args.budget,
            out_dir=args.out,
            n_roads=args.roads,
            road_seed=args.road_seed,
            road_length_m=args.road_length,
            seeds=args.seeds,
            rl_algos=args.rl_algos,
            timesteps=args.timesteps,
            hcs_models=args.hcs_models,
            bc_models=args.bc_models,
            rl_models=rl_models,
            recordings_dir=args.recordings_dir,
            retrain=args.retrain,
            trust_pickle=args.trust_pickle,
            progress=not args.quiet,
            command=command_line(args),
            ray_address=args.ray_address,
        )
    except KeyboardInterrupt:
        print("interrupted (models trained so far are cached under the output directory)", file=sys.stderr)
        return 130
    print(result.format())
    print(f"\n→ {args.out}: " + ", ".join(path.name for path in result.files))
    return 0
