"""``hcs-gym record``: record a scripted driver preset headless into a Minari dataset."""

from __future__ import annotations

import argparse
import sys

from agents.commands._options import (
    PRESET_NAMES,
    add_dataset_arguments,
    add_quiet_argument,
    check_episode_arguments,
    listing,
    output_path,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

HELP = "record a scripted driver preset (headless, progress bar) into a Minari dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--driver",
        required=True,
        metavar="PRESET",
        help=f"a scripted driver preset, of: {listing(PRESET_NAMES)}",
    )
    add_dataset_arguments(parser)
    parser.add_argument(
        "--noise-seed", type=int, default=0, metavar="S", help="seed of the driver's motor noise"
    )
    parser.add_argument(
        "--perturb",
        type=float,
        nargs=2,
        default=None,
        metavar=("STEER_RAD", "FORCE_N"),
        help="inject seeded perturbations of these standard deviations into the applied "
        "command; the driver's intended command is stored too",
    )
    parser.add_argument(
        "--perturb-hold",
        type=int,
        default=25,
        metavar="STEPS",
        help="steps each perturbation is held, 25 steps = 0.5 s",
    )
    parser.add_argument(
        "--perturb-fraction",
        type=float,
        default=0.5,
        metavar="F",
        help="fraction of the hold windows that are perturbed",
    )
    parser.add_argument("--perturb-seed", type=int, default=0, metavar="S", help="perturbation seed")
    add_quiet_argument(parser, "progress bar")


def run(args: argparse.Namespace) -> int:
    from agents.scripted import preset
    from hcs_gym.recording import DriverInfo, Perturbation, record

    out = output_path(args, args.driver)
    driver = preset(args.driver, seed=args.noise_seed)
    check_episode_arguments(args)
    perturbation = None
    if args.perturb is not None:
        perturbation = Perturbation(
            steer_std_rad=args.perturb[0],
            force_std_n=args.perturb[1],
            hold_steps=args.perturb_hold,
            active_fraction=args.perturb_fraction,
            seed=args.perturb_seed,
        )
    check_dataset_dir(out, "--out", write_mode(args))
    committed: list[str] = []
    try:
        with removed_if_left_empty(out):
            record(
                driver,
                DriverInfo.of(driver, args.driver, "scripted"),
                out,
                n_episodes=args.episodes,
                road_seed=args.road_seed,
                road_length_m=args.road_length,
                mode=write_mode(args),
                perturbation=perturbation,
                progress=not args.quiet,
                on_commit=lambda index, run: committed.append(
                    f"episode {index}: {run.n_steps} steps, {run.end_reason}"
                ),
            )
    except KeyboardInterrupt:
        print(f"interrupted: {len(committed)} episode(s) of this session are safe in {out}", file=sys.stderr)
        return 130
    print("\n".join(committed))
    print(
        f"{len(committed)} episode(s) → {out}  (hcs_gym.recording.load({str(out)!r}) or "
        f"minari.MinariDataset({str(out / 'data')!r}))"
    )
    return 0
