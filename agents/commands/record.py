"""``hcs-gym record``: record a scripted driver headless into a Minari dataset.

``--driver`` is a preset, a test or tuning driver, or ``MODULE:ATTRIBUTE`` - any SB3-style policy
class or factory (:func:`agents.drivers.make_driver`)."""

from __future__ import annotations

import argparse
import sys

from agents.commands._options import (
    PRESET_NAMES,
    RECORD_SPEED_MPS,
    SEED,
    add_dataset_arguments,
    add_perturbation_arguments,
    add_quiet_argument,
    add_speed_argument,
    check_episode_arguments,
    check_speed_argument,
    listing,
    output_path,
    perturbation_of,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

HELP = "record a scripted driver (headless, progress bar) into a Minari dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--driver",
        required=True,
        metavar="DRIVER",
        help=f"a scripted driver: a preset, of: {listing(PRESET_NAMES)}; a test or tuning driver "
        "(docs: Model yourself); or MODULE:ATTRIBUTE, an SB3-style policy class or factory "
        "(imports and runs that module)",
    )
    add_dataset_arguments(parser)
    parser.add_argument(
        "--noise-seed", type=SEED, default=0, metavar="S", help="seed of the driver's motor noise"
    )
    add_speed_argument(parser, RECORD_SPEED_MPS)
    add_perturbation_arguments(parser)
    add_quiet_argument(parser, "progress bar")


def run(args: argparse.Namespace) -> int:
    from agents.drivers import driver_label, make_driver
    from hcs_gym.recording import DriverInfo, record

    name = driver_label(args.driver)
    out = output_path(args, name)
    driver = make_driver(args.driver, seed=args.noise_seed)
    check_episode_arguments(args)
    check_speed_argument(args)
    perturbation = perturbation_of(args)
    check_dataset_dir(out, "--out", write_mode(args))
    committed: list[str] = []
    try:
        with removed_if_left_empty(out):
            record(
                driver,
                DriverInfo.of(driver, name, "scripted"),
                out,
                n_episodes=args.episodes,
                road_seed=args.road_seed,
                road_length_m=args.road_length,
                mode=write_mode(args),
                perturbation=perturbation,
                env_kwargs={"speed_mps": args.speed},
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
