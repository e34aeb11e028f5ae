"""``hcs-gym drive``: a person drives HCSDriving-v0 in its window; every run is recorded."""

from __future__ import annotations

import argparse

from agents.commands._options import (
    DRIVE_KEYS_HELP,
    FINITE,
    add_dataset_arguments,
    add_drive_window_arguments,
    add_perturbation_arguments,
    check_drive_window_arguments,
    check_driver_name,
    check_episode_arguments,
    drive_session_options,
    output_path,
    perturbation_of,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, removed_if_left_empty

HELP = "drive HCSDriving-v0 yourself (keyboard or gamepad, real time) and record it as a Minari dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--driver", required=True, metavar="NAME", help="your name, stored as the driver")
    add_dataset_arguments(parser)
    add_drive_window_arguments(parser)
    parser.add_argument(
        "--steer-rate",
        type=FINITE,
        default=0.5,
        metavar="RAD/S",
        help="keyboard steering rate up to 10 m/s (re-centring at twice it); faster it falls as (10/v)^2",
    )
    parser.add_argument(
        "--gamepad-deadzone",
        type=FINITE,
        default=0.08,
        metavar="F",
        help="fraction of the stick's travel around rest that does nothing",
    )
    add_perturbation_arguments(parser)
    parser.epilog = (
        "Each run waits for Enter, counts down, then the car moves. Arrows or WASD steer and work the "
        "pedals (gas up to +4000 N, brake down to -8000 N). "
        f"Keys: {DRIVE_KEYS_HELP}; closing the window or Ctrl-C ends the session too, and the run "
        "in progress is saved. Gamepad: left stick steers (x) and works the pedals (y, up = gas). "
        "Without a display (no DISPLAY/WAYLAND_DISPLAY, SDL_VIDEODRIVER=dummy) drive refuses to start "
        "unless --headless."
    )


def run(args: argparse.Namespace) -> int:
    from hcs_gym.recording.keyboard import GamepadAxes, RampRates
    from hcs_gym.recording.session import drive_session

    check_driver_name(args.driver, "--driver")
    check_episode_arguments(args)
    check_drive_window_arguments(args)
    if not 0 < args.steer_rate <= 10:
        raise ValueError(f"--steer-rate must be in (0, 10] rad/s, got {args.steer_rate:g}")
    rates = RampRates(steer_radps=args.steer_rate, centre_radps=2 * args.steer_rate)
    try:
        axes = GamepadAxes(deadzone=args.gamepad_deadzone)
    except ValueError as error:
        raise ValueError(f"--gamepad-deadzone: {error}") from None
    perturbation = perturbation_of(args)
    out = check_dataset_dir(output_path(args, args.driver), "--out", write_mode(args))
    with removed_if_left_empty(out):
        result = drive_session(
            args.driver,
            out,
            **drive_session_options(args),
            rates=rates,
            axes=axes,
            perturbation=perturbation,
        )
    for index, reason in zip(result.episodes, result.end_reasons, strict=True):
        print(f"episode {index}: {reason}")
    restarted = f", {result.restarts} restarted run(s) discarded" if result.restarts else ""
    print(f"{len(result.episodes)} episode(s) → {out}{restarted}")
    return 0
