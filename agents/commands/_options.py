"""Options the hcs-gym sub-commands share, and the one help style (argparse).

The names offered as choices (presets, budgets, RL algorithms, activations) are spelled out here so
that building the parser imports nothing heavy; tests/test_cli.py checks them against
agents.scripted.PRESETS, agents.compare.budget.BUDGETS, agents.rl.settings (algorithms, normalisations),
agents.cascade.activations.CANDIDATE_POOLS and agents.imitation.bc.ACTIVATIONS.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hcs_gym.recording.storage import WriteMode

PRESET_NAMES = ("stan", "oliver", "nora", "tom", "tim")
"""The scripted driver presets (agents.scripted.PRESETS)."""
BUDGET_NAMES = ("full", "tiny")
"""The budgets of hcs-gym compare (agents.compare.budget.BUDGETS)."""
RL_ALGORITHMS = ("ppo", "sac", "td3")
"""The RL baselines (agents.rl.settings.ALGORITHMS)."""
RL_NORMALIZATIONS = ("fixed", "running", "none")
"""The RL baselines' observation normalisations (agents.rl.settings.NORMALIZATIONS)."""
HCS_CANDIDATE_POOLS = ("variable", "sinusoidal", "sigmoidal")
"""The cascade network's candidate pools (agents.cascade.activations.CANDIDATE_POOLS)."""
BC_ACTIVATIONS = ("tanh", "relu")
"""The behaviour-cloning MLP's activations (agents.imitation.bc.ACTIVATIONS)."""
DRIVE_KEYS_HELP = "Enter start · Space pause · R restart run (not recorded) · Esc end"
"""The press keys of the drive window (hcs_gym.recording.keymap.key_help(DRIVE_ACTIONS))."""
VIEWER_KEYS_HELP = "Space pause · N next episode · Esc end"
"""The keys of the replay and rollout windows (hcs_gym.recording.keymap.key_help(VIEWER_ACTIONS))."""
DEFAULT_RECORDINGS_DIR = Path("recordings")
"""Where hcs-gym record and drive write a dataset without --out."""
DEFAULT_ROAD_LENGTH_M = 2000.0
DRIVE_SPEED_MPS = 10.0
"""hcs-gym drive's start speed (hcs_gym.recording.session.DRIVE_SPEED_MPS)."""
RECORD_SPEED_MPS = 20.0
"""hcs-gym record's start speed: the env's default (hcs_gym.layout.DEFAULT_SPEED_MPS)."""
PERTURBATION_DEFAULTS = {"hold_steps": 50, "active_fraction": 0.5, "seed": 0}
"""The --perturb-* defaults of record and drive: the presets' demonstrations'
(hcs_gym.recording.perturbation.DEMONSTRATION_PERTURBATION)."""


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, appending "(default: X)" to every option that has a default.

    Switches (default False) and options without a default (None) get nothing; a help text that
    already says "(default: ...)" - a default in words - is left as it is. Lists are shown as they
    are typed (space-separated), numbers as written (2000.0 as 2000).
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if "(default" in text or default is None or default is argparse.SUPPRESS or isinstance(default, bool):
            return text
        if isinstance(default, (list, tuple)) and not default:
            return text
        return f"{text} (default: {shown(default)})".lstrip()


def shown(value: Any) -> str:
    """``value`` as typed on the command line, with ``%`` escaped for argparse's help expansion."""
    if isinstance(value, (list, tuple)):
        text = " ".join(shown(item) for item in value)
    elif isinstance(value, float):
        text = f"{value:g}"
    else:
        text = str(value)
    return text.replace("%", "%%")


def listing(names: Sequence[str]) -> str:
    """``names`` as written in a help text: ``a, b, c``."""
    return ", ".join(names)


def add_quiet_argument(parser: argparse.ArgumentParser, what: str = "progress bars") -> None:
    """``--quiet``: no progress bars."""
    parser.add_argument("--quiet", action="store_true", help=f"no {what}")


def add_seed_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """``--seed S`` (an int, default 0)."""
    parser.add_argument("--seed", type=int, default=0, metavar="S", help=help)


def add_out_argument(
    parser: argparse.ArgumentParser, help: str, default: Path | None = None, metavar: str = "DIR"
) -> None:
    """``--out``: where the command writes; required when there is no default."""
    parser.add_argument(
        "--out", type=Path, default=default, required=default is None, metavar=metavar, help=help
    )


def add_recordings_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """``--recordings PATH [PATH ...]``: the dataset directories a command reads (required)."""
    parser.add_argument("--recordings", type=Path, nargs="+", required=True, metavar="PATH", help=help)
    add_skip_damaged_argument(parser)


def add_skip_damaged_argument(parser: argparse.ArgumentParser) -> None:
    """``--skip-damaged``: load the intact episodes of a dataset, naming the damaged ones, instead of
    refusing the whole dataset (hcs_gym.recording.load's skip_damaged)."""
    parser.add_argument(
        "--skip-damaged",
        action="store_true",
        help="leave out damaged episodes (each named in a warning) instead of refusing the dataset",
    )


def add_road_arguments(
    parser: argparse.ArgumentParser,
    seed_help: str,
    length_help: str = "road length, m",
    seed_default: int = 0,
    length_default: float | None = DEFAULT_ROAD_LENGTH_M,
) -> None:
    """``--road-seed S --road-length M``: which seeded random roads (hcs_gym.road), how long."""
    parser.add_argument("--road-seed", type=int, default=seed_default, metavar="S", help=seed_help)
    parser.add_argument("--road-length", type=float, default=length_default, metavar="M", help=length_help)


def add_episode_arguments(parser: argparse.ArgumentParser) -> None:
    """``--episodes N --road-seed S --road-length M`` of record, drive and rollout."""
    parser.add_argument("--episodes", type=int, default=1, metavar="N", help="episodes to drive")
    add_road_arguments(parser, "episode e drives the random road of seed S + e")


def check_episode_arguments(args: argparse.Namespace) -> None:
    """``--episodes``, ``--road-seed`` and ``--road-length`` (:func:`add_episode_arguments`), checked
    before a dataset is opened: ValueError naming the option."""
    from hcs_gym.checks import check_positive_int, check_seed
    from hcs_gym.road import RandomRoadConfig

    check_positive_int(args.episodes, "--episodes")
    check_seed(args.road_seed, "--road-seed")
    check_seed(args.road_seed + args.episodes - 1, "--road-seed + --episodes - 1")
    try:
        RandomRoadConfig(length_m=args.road_length)
    except ValueError as error:
        raise ValueError(f"--road-length {args.road_length:g}: {error}") from None


def add_write_mode_arguments(parser: argparse.ArgumentParser) -> None:
    """``--append`` or ``--overwrite`` an existing dataset (neither: refuse to touch one)."""
    existing = parser.add_mutually_exclusive_group()
    existing.add_argument("--append", action="store_true", help="add episodes to an existing dataset")
    existing.add_argument("--overwrite", action="store_true", help="replace an existing dataset")


def write_mode(args: argparse.Namespace) -> WriteMode:
    """The dataset write mode ``--append`` / ``--overwrite`` ask for."""
    return "append" if args.append else "overwrite" if args.overwrite else "create"


def add_dataset_arguments(parser: argparse.ArgumentParser) -> None:
    """The episodes and roads of a recording session, ``--out`` and the write mode (record, drive)."""
    add_episode_arguments(parser)
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="PATH",
        help=f"dataset directory (default: {DEFAULT_RECORDINGS_DIR}/<driver>-v0)",
    )
    add_write_mode_arguments(parser)


def output_path(args: argparse.Namespace, driver: str) -> Path:
    """``--out``, or ``recordings/<driver>-v0``."""
    return args.out if args.out is not None else DEFAULT_RECORDINGS_DIR / f"{driver}-v0"


def add_speed_argument(parser: argparse.ArgumentParser, default_mps: float) -> None:
    """``--speed M/S``: every run's start speed (record, drive)."""
    parser.add_argument(
        "--speed", type=float, default=default_mps, metavar="M/S", help="start speed, m/s (0: from rest)"
    )


def check_speed_argument(args: argparse.Namespace) -> None:
    """``--speed`` within [0, the car's top speed], else ValueError naming it."""
    from hcs_gym.dynamics import VehicleParams
    from hcs_gym.simulation.config import check_speed

    check_speed(args.speed, VehicleParams(), "--speed")


def add_drive_window_arguments(parser: argparse.ArgumentParser) -> None:
    """How the drive window runs (drive, model-me): --speed, --countdown, --input, --headless."""
    add_speed_argument(parser, DRIVE_SPEED_MPS)
    parser.add_argument(
        "--countdown", type=float, default=3.0, metavar="S", help="countdown before each run, s"
    )
    parser.add_argument(
        "--input",
        choices=("auto", "keyboard", "gamepad"),
        default="auto",
        help="auto: a gamepad when one is connected, else the keyboard",
    )
    parser.add_argument(
        "--headless",
        action="store_true",
        help="draw off screen, unpaced, with no display (for tests driving with posted key events)",
    )


def check_driver_name(name: str, option: str) -> None:
    """A driver's name as stored in recordings and file names, else ValueError naming ``option``."""
    if not re.fullmatch(r"[A-Za-z][\w.-]*", name):
        raise ValueError(
            f"driver name {name!r} ({option}) must start with a letter and contain only letters, digits, "
            "'_', '.', '-'"
        )


def check_drive_window_arguments(args: argparse.Namespace) -> None:
    """``--speed`` and ``--countdown`` in range, else ValueError naming them."""
    check_speed_argument(args)
    if not args.countdown >= 0 or args.countdown > 60:
        raise ValueError(f"--countdown must be in [0, 60] s, got {args.countdown:g}")


def add_perturbation_arguments(parser: argparse.ArgumentParser) -> None:
    """``--perturb STEER_RAD FORCE_N`` and ``--perturb-hold/-fraction/-seed`` (record, drive)."""
    parser.add_argument(
        "--perturb",
        type=float,
        nargs=2,
        default=None,
        metavar=("STEER_RAD", "FORCE_N"),
        help="inject seeded pulses of these standard deviations into the applied command (the "
        "presets' demonstrations use 0.01 800); the driver's intended command is stored too",
    )
    parser.add_argument(
        "--perturb-hold",
        type=int,
        default=PERTURBATION_DEFAULTS["hold_steps"],
        metavar="STEPS",
        help="steps each pulse is held, 50 steps = 1 s",
    )
    parser.add_argument(
        "--perturb-fraction",
        type=float,
        default=PERTURBATION_DEFAULTS["active_fraction"],
        metavar="F",
        help="fraction of the hold windows that are perturbed",
    )
    parser.add_argument(
        "--perturb-seed", type=int, default=PERTURBATION_DEFAULTS["seed"], metavar="S", help="pulse seed"
    )


def perturbation_of(args: argparse.Namespace) -> Any:
    """The :class:`~hcs_gym.recording.perturbation.Perturbation` the ``--perturb*`` options ask for, or
    None without ``--perturb``; ValueError naming the option that is out of range."""
    from hcs_gym.recording.perturbation import Perturbation

    if args.perturb is None:
        return None
    try:
        return Perturbation(
            steer_std_rad=args.perturb[0],
            force_std_n=args.perturb[1],
            hold_steps=args.perturb_hold,
            active_fraction=args.perturb_fraction,
            seed=args.perturb_seed,
        )
    except ValueError as error:
        raise ValueError(f"--perturb: {error}") from None


def add_representation_arguments(parser: argparse.ArgumentParser, validation_help: str) -> None:
    """The recordings and the input representation (eq. 11, 32-35) of an imitation model (train,
    train-bc)."""
    add_recordings_argument(parser, "dataset directories")
    parser.add_argument(
        "--validation", type=Path, nargs="+", default=None, metavar="PATH", help=validation_help
    )
    parser.add_argument("--n-s", type=int, default=2, metavar="N", help="state samples, eq. (32)")
    parser.add_argument("--n-c", type=int, default=2, metavar="N", help="command samples, eq. (33)")
    parser.add_argument("--n-r", type=int, default=15, metavar="N", help="road points, eq. (34)")
    parser.add_argument("--tau", type=int, default=1, metavar="STEPS", help="granularity, eq. (11)")
    parser.add_argument(
        "--delay",
        type=delay_argument,
        default="auto",
        metavar="STEPS|auto",
        help="control delay, eq. (11); 'auto': read off the recordings' answers to perturbation pulses "
        "(0 with a warning when they show none)",
    )


def add_training_arguments(
    parser: argparse.ArgumentParser, deadband_default: float | None, deadband_default_help: str = ""
) -> None:
    """DAgger rounds, steering deadband, seed, model file and progress switch of an imitation model
    (train, train-bc); ``deadband_default_help`` says the default in words when it is None."""
    parser.add_argument(
        "--dagger-rounds",
        type=int,
        default=0,
        metavar="N",
        help="scripted drivers only: N rounds of expert relabelling of model-visited states",
    )
    parser.add_argument(
        "--steer-deadband",
        type=deadband_argument,
        default=deadband_default,
        metavar="RAD|auto",
        help="steering changes up to RAD are not made; 'auto': read off the recordings"
        + (f" (default: {deadband_default_help})" if deadband_default_help else ""),
    )
    add_seed_argument(parser, "random_state of training")
    add_out_argument(parser, "model file to write (.npz)", metavar="MODEL")
    add_quiet_argument(parser, "progress bar")


def delay_argument(text: str) -> int | str:
    """``auto`` or a whole number of steps (InputRepresentation checks the value)."""
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or whole steps, got {text!r}") from None


def deadband_argument(text: str) -> float | str:
    """``auto`` or a number of radians (HCSAgent's ``steer_deadband_rad``; it checks the value)."""
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or radians, got {text!r}") from None
