"""Options the hcs-gym sub-commands share, and the one help style (argparse).

The names offered as choices (presets, budgets, RL algorithms, activations) are spelled out here so
that building the parser imports nothing heavy; tests/test_cli.py checks them against
agents.scripted.PRESETS, agents.compare.budget.BUDGETS, agents.rl.settings (algorithms, normalisations),
agents.cascade.activations.CANDIDATE_POOLS and agents.imitation.bc.ACTIVATIONS.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable, Sequence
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
HCS_PEDAL_OUTPUTS = ("continuous", "modes", "pulses")
"""The HCS model's pedal outputs (agents.imitation.pedal.PEDAL_OUTPUTS)."""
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

# Bounds of the numeric options (docs/limits.md, "Command-line options"). The physical ones repeat
# hcs_gym.layout's and hcs_gym.limits' numbers (tests/test_cli_numeric_options.py checks them) so that
# building the parser imports nothing heavy; the counts are what a 2-core machine finishes in a day.
SEED_MAX = 2**63 - 1
"""Seeds are integers in [0, 2**63) (hcs_gym.checks.SEED_LIMIT)."""
EPISODE_STEPS = 15_000
"""Steps of one 300 s episode at 50 Hz (hcs_gym.limits.EPISODE_STEPS): bound of counts of env steps."""
EPISODE_S = 300.0
"""The env's default time limit, s (hcs_gym.layout.DEFAULT_TIME_LIMIT_S): bound of durations."""
DT_S = 0.02
"""The env's step, s (hcs_gym.layout.DT_S)."""
MAX_LENGTH_M = 100_000.0
"""Bound of road lengths and radii, m (hcs_gym.limits.MAX_ROAD_LENGTH_M)."""
STEER_LIMIT_RAD = 0.2
"""The steering limit, rad (hcs_gym.layout.STEER_LIMIT_RAD): bound of steering deadbands and pulses."""
FORCE_LIMIT_N = 8000.0
"""The largest force command's magnitude, N (-hcs_gym.layout.FORCE_MIN_N): bound of force pulses."""
N_PREVIEW = 15
"""Road preview points of the observation (hcs_gym.layout.N_PREVIEW): bound of ``--n-r``."""
FULL_LOCK_MAX_RAD = math.pi / 2
"""Bound of an imported log's full steering lock, rad: a wheel turned at most a right angle."""
MAX_HIDDEN_UNITS = 1_000
"""Bound of a cascade network's hidden units and candidate pool."""
MAX_LAYER_WIDTH = 10_000
"""Bound of one hidden layer's width of the behaviour-cloning MLP."""
MAX_LAYERS = 100
"""Bound of the behaviour-cloning MLP's hidden layers."""
MAX_EPOCHS = 100_000
"""Bound of training epochs, and of the patience counted in them."""
MAX_ROUNDS = 100
"""Bound of DAgger rounds (each drives every road and retrains)."""
MAX_ROADS = 10_000
"""Bound of counts of roads, episodes and runs."""
MAX_CARS = 1_000
"""Bound of cars simulated at once."""
MAX_TIMESTEPS = 10**9
"""Bound of RL samples (and of the samples between checks or checkpoints)."""
MAX_CODEWORDS = 65_536
"""Bound of an LBG codebook's size."""


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, appending a number option's range ("; in [1, 1000]", the ``bounds`` of its
    ``type=``, :func:`int_in`, :func:`float_in`) and "(default: X)" to every option that has a default.

    Switches (default False) and options without a default (None) get nothing; a help text that
    already says "(default: ...)" - a default in words - is left as it is. Lists are shown as they
    are typed (space-separated), numbers as written (2000.0 as 2000).
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        bounds = getattr(action.type, "bounds", "")
        if bounds and text:
            text = f"{text}; {bounds}"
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


class OptionRangeError(argparse.ArgumentTypeError):
    """A number that parsed but lies outside its option's range (raised by :func:`int_in`,
    :func:`float_in`): :class:`CommandParser` reports it as one ``error:`` line, exit 2, like a
    command's own ValueError; text that is no number stays an argparse usage error."""


class OptionValueError(ValueError):
    """An option's value out of range, with the line ``hcs-gym CMD: error: argument --X: ...``."""


class CommandParser(argparse.ArgumentParser):
    """argparse's parser; an :class:`OptionRangeError` raises :class:`OptionValueError` instead of
    printing the usage and exiting (agents.cli prints it and returns 2)."""

    def error(self, message: str) -> Any:  # type: ignore[override]
        # argparse calls error() while handling the ArgumentError it raised from the type's error
        handled = sys.exc_info()[1]
        if isinstance(handled, argparse.ArgumentError) and isinstance(handled.__context__, OptionRangeError):
            raise OptionValueError(f"{self.prog}: error: {message}")
        super().error(message)


def _range_text(lo: float, hi: float | None, lo_open: bool, unit: str) -> str:
    """``in [lo, hi] unit`` as an error shows it; ``hi`` None: ``>= lo``; seeds: ``in [0, 2**63)``;
    both infinite: nothing."""
    if hi is None:
        text = f"{'>' if lo_open else '>='} {shown(lo)}"
    elif math.isinf(lo) and math.isinf(hi):
        text = ""
    elif hi == SEED_MAX:
        text = f"in [{shown(lo)}, 2**63)"
    else:
        text = f"in {'(' if lo_open else '['}{shown(lo)}, {shown(hi)}]"
    return f"{text} {unit}".rstrip()


def _got(text: str) -> str:
    """The typed value as an error quotes it, cut to 40 characters."""
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def int_in(lo: int, hi: int | None, unit: str = "") -> Callable[[str], int]:
    """An argparse ``type=``: a whole number in [lo, hi] (hi None: no upper bound), else
    :class:`OptionRangeError` giving the range, which argparse prefixes with the option's name."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {_got(text)!r}") from None
        if value < lo or (hi is not None and value > hi):
            raise OptionRangeError(f"must be an integer {_range_text(lo, hi, False, unit)}, got {_got(text)}")
        return value

    parse.__name__ = "integer"
    parse.bounds = _range_text(lo, hi, False, unit)  # type: ignore[attr-defined]
    return parse


def float_in(lo: float, hi: float, unit: str = "", lo_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type=``: a finite number in [lo, hi] (``lo_open``: (lo, hi]), else
    :class:`OptionRangeError` giving the range (nan and inf are out of every range)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {_got(text)!r}") from None
        if not (math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi):
            bounds = _range_text(lo, hi, lo_open, unit)
            raise OptionRangeError(f"must be a finite number {bounds}".rstrip() + f", got {_got(text)}")
        return value

    parse.__name__ = "number"
    parse.bounds = _range_text(lo, hi, lo_open, unit)  # type: ignore[attr-defined]
    return parse


SEED = int_in(0, SEED_MAX)
"""``type=`` of every seed."""
STEPS = int_in(1, EPISODE_STEPS, "steps")
"""``type=`` of counts of env steps (one episode at most)."""
HIDDEN_UNITS = int_in(0, MAX_HIDDEN_UNITS)
"""``type=`` of a cascade network's hidden units at most (0: the linear part only)."""
CODEWORDS = int_in(1, MAX_CODEWORDS)
"""``type=`` of an LBG codebook's size (a power of two: hcs_gym.similarity.symbolise checks it)."""
DURATION_S = float_in(0.0, EPISODE_S, "s", lo_open=True)
"""``type=`` of durations (one episode at most)."""
ROADS = int_in(1, MAX_ROADS)
"""``type=`` of counts of roads and episodes."""
TIMESTEPS = int_in(1, MAX_TIMESTEPS)
"""``type=`` of counts of RL samples."""
FINITE = float_in(-math.inf, math.inf)
"""``type=`` of numbers whose range the command checks with its own message (--speed: the car's top
speed; drive's --steer-rate and --gamepad-deadzone)."""
ROAD_LENGTH = float_in(0.0, MAX_LENGTH_M, "m", lo_open=True)
"""``type=`` of road lengths (a random road's minimum is RandomRoadConfig's)."""


def speed_mps(text: str) -> float:
    """``type=`` of speeds: [0, the car's top speed] m/s (hcs_gym.dynamics, imported when parsing)."""
    from hcs_gym.dynamics import VehicleParams

    top = math.floor(VehicleParams().top_speed_mps() * 100) / 100
    return float_in(0.0, top, "m/s (the car's top speed)")(text)


speed_mps.__name__ = "number"
speed_mps.bounds = "in [0, the car's top speed] m/s"  # type: ignore[attr-defined]


def listing(names: Sequence[str]) -> str:
    """``names`` as written in a help text: ``a, b, c``."""
    return ", ".join(names)


def add_quiet_argument(parser: argparse.ArgumentParser, what: str = "progress bars") -> None:
    """``--quiet``: no progress bars."""
    parser.add_argument("--quiet", action="store_true", help=f"no {what}")


def add_ray_address_argument(
    parser: argparse.ArgumentParser, default_help: str = "a local Ray instance of all cores"
) -> None:
    """``--ray-address ADDRESS``: where the command's Ray tasks run (hcs_gym.distributed.ray_session):
    ``local`` a local instance, ``auto`` the cluster ``ray start`` runs on this machine, ``host:6379``
    or ``ray://host:10001`` that cluster; absent (None): ``default_help`` says what the command does."""
    parser.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDRESS",
        help="run the independent jobs as Ray tasks: 'local' (a local instance), 'auto' (the cluster "
        "`ray start` runs here), HOST:6379 or ray://HOST:10001 (a cluster); absent: "
        f"{default_help} (docs/distributed.md)",
    )


def add_seed_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """``--seed S`` (an int, default 0)."""
    parser.add_argument("--seed", type=SEED, default=0, metavar="S", help=help)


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
    parser.add_argument("--road-seed", type=SEED, default=seed_default, metavar="S", help=seed_help)
    parser.add_argument(
        "--road-length", type=ROAD_LENGTH, default=length_default, metavar="M", help=length_help
    )


def add_episode_arguments(parser: argparse.ArgumentParser) -> None:
    """``--episodes N --road-seed S --road-length M`` of record, drive and rollout."""
    parser.add_argument("--episodes", type=ROADS, default=1, metavar="N", help="episodes to drive")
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
        "--speed",
        type=FINITE,
        default=default_mps,
        metavar="M/S",
        help="start speed, m/s (0: from rest), at most the car's top speed",
    )


def check_speed_argument(args: argparse.Namespace) -> None:
    """``--speed`` within [0, the car's top speed], else ValueError naming it."""
    from hcs_gym.dynamics import VehicleParams
    from hcs_gym.simulation.config import check_speed

    check_speed(args.speed, VehicleParams(), "--speed")


def add_recipe_training_arguments(parser: argparse.ArgumentParser) -> None:
    """``--hidden`` and ``--train-seed`` of a model trained by the preset recipe (demo, model-me)."""
    parser.add_argument(
        "--hidden",
        type=HIDDEN_UNITS,
        default=None,
        metavar="N",
        help="hidden units at most (default: the recipe's)",
    )
    parser.add_argument("--train-seed", type=SEED, default=0, metavar="S", help="random_state of training")


def add_drive_window_arguments(parser: argparse.ArgumentParser) -> None:
    """How the drive window runs (drive, model-me): --speed, --countdown, --input, --headless."""
    add_speed_argument(parser, DRIVE_SPEED_MPS)
    parser.add_argument(
        "--countdown",
        type=float_in(0.0, 60.0, "s"),
        default=3.0,
        metavar="S",
        help="countdown before each run, s",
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
    """``--speed`` in range, else ValueError naming it (``--countdown``'s type bounds it)."""
    check_speed_argument(args)


def drive_session_options(args: argparse.Namespace) -> dict[str, Any]:
    """The :func:`hcs_gym.recording.session.drive_session` keyword arguments that the dataset options
    (:func:`add_dataset_arguments`) and the drive-window options (:func:`add_drive_window_arguments`)
    give (drive, teach)."""
    return {
        "n_episodes": args.episodes,
        "road_seed": args.road_seed,
        "road_length_m": args.road_length,
        "mode": write_mode(args),
        "input_mode": args.input,
        "speed_mps": args.speed,
        "countdown_s": args.countdown,
        "render_mode": "rgb_array" if args.headless else "human",
    }


def add_perturbation_arguments(parser: argparse.ArgumentParser) -> None:
    """``--perturb STEER_RAD FORCE_N`` and ``--perturb-hold/-fraction/-seed`` (record, drive)."""
    parser.add_argument(
        "--perturb",
        type=float_in(0.0, FORCE_LIMIT_N),
        nargs=2,
        default=None,
        metavar=("STEER_RAD", "FORCE_N"),
        help="inject seeded pulses of these standard deviations into the applied command (the "
        "presets' demonstrations use 0.01 800); the driver's intended command is stored too; "
        f"STEER_RAD at most {STEER_LIMIT_RAD:g} (the steering limit), both",
    )
    parser.add_argument(
        "--perturb-hold",
        type=STEPS,
        default=PERTURBATION_DEFAULTS["hold_steps"],
        metavar="STEPS",
        help="steps each pulse is held, 50 steps = 1 s",
    )
    parser.add_argument(
        "--perturb-fraction",
        type=float_in(0.0, 1.0),
        default=PERTURBATION_DEFAULTS["active_fraction"],
        metavar="F",
        help="fraction of the hold windows that are perturbed",
    )
    parser.add_argument(
        "--perturb-seed", type=SEED, default=PERTURBATION_DEFAULTS["seed"], metavar="S", help="pulse seed"
    )


def perturbation_of(args: argparse.Namespace) -> Any:
    """The :class:`~hcs_gym.recording.perturbation.Perturbation` the ``--perturb*`` options ask for, or
    None without ``--perturb``; ValueError naming the option that is out of range."""
    from hcs_gym.recording.perturbation import Perturbation

    if args.perturb is None:
        return None
    if args.perturb[0] > STEER_LIMIT_RAD:
        raise ValueError(
            f"argument --perturb: STEER_RAD must be in [0, {STEER_LIMIT_RAD:g}] rad (the steering limit), "
            f"got {args.perturb[0]:g}"
        )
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
    parser.add_argument("--n-s", type=STEPS, default=2, metavar="N", help="state samples, eq. (32)")
    parser.add_argument("--n-c", type=STEPS, default=2, metavar="N", help="command samples, eq. (33)")
    parser.add_argument(
        "--n-r", type=int_in(1, N_PREVIEW), default=15, metavar="N", help="road points, eq. (34)"
    )
    parser.add_argument("--tau", type=STEPS, default=1, metavar="STEPS", help="granularity, eq. (11)")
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
        type=int_in(0, MAX_ROUNDS),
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
    """``auto`` or whole steps in [0, one episode]."""
    if text == "auto":
        return text
    try:
        return _DELAY(text)
    except OptionRangeError:
        raise
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or whole steps, got {_got(text)!r}") from None


def deadband_argument(text: str) -> float | str:
    """``auto`` or finite radians at most the steering limit; a negative value is left to HCSAgent's
    ``steer_deadband_rad`` check, which names it."""
    if text == "auto":
        return text
    try:
        value = FINITE(text)
    except OptionRangeError:
        raise
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or radians, got {_got(text)!r}") from None
    if value > STEER_LIMIT_RAD:
        raise OptionRangeError(
            f"must be at most {STEER_LIMIT_RAD:g} rad (the steering limit), got {_got(text)}"
        )
    return value


_DELAY = int_in(0, EPISODE_STEPS, "steps")
delay_argument.bounds = _DELAY.bounds  # type: ignore[attr-defined]
deadband_argument.bounds = f"at most {STEER_LIMIT_RAD:g} rad"  # type: ignore[attr-defined]
