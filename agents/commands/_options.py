"""Options the hcs-gym sub-commands share, and the one help style (argparse).

The names offered as choices (presets, budgets, RL algorithms, activations) are spelled out here so
that building the parser imports nothing heavy; tests/test_cli.py checks them against
agents.scripted.PRESETS, agents.compare.budget.BUDGETS, agents.rl.settings (algorithms, normalisations),
agents.cascade.activations.CANDIDATE_POOLS and agents.imitation.bc.ACTIVATIONS.
"""

from __future__ import annotations

import argparse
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
DEFAULT_RECORDINGS_DIR = Path("recordings")
"""Where hcs-gym record and drive write a dataset without --out."""
DEFAULT_ROAD_LENGTH_M = 2000.0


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
