"""``hcs-gym train``: fit an HCS model (cascade network, NDEKF) on recorded demonstrations."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

HELP = "train an HCS model (input representation + cascade network) on recordings; progress bar"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_representation_arguments(
        parser, "held-out datasets: the cascade's stopping rules and the held-out open-loop e_RMS"
    )
    parser.add_argument(
        "--hidden", type=int, default=10, metavar="N", help="hidden units at most (default 10)"
    )
    parser.add_argument("--candidates", type=int, default=8, metavar="N", help="candidate pool (default 8)")
    parser.add_argument(
        "--patience",
        type=int,
        default=3,
        metavar="N",
        help="stop after N units without a lower monitored e_RMS, and keep the best size (0: grow all)",
    )
    parser.add_argument(
        "--activations", default="variable", help="variable | sinusoidal | sigmoidal (default variable)"
    )
    add_training_arguments(parser, 0.0, "default 0")


def add_representation_arguments(parser: argparse.ArgumentParser, validation_help: str) -> None:
    """The recordings and the input representation (eq. 11, 32-35) of an imitation model's command
    (``train`` and ``train-bc``)."""
    parser.add_argument(
        "--recordings", type=Path, nargs="+", required=True, metavar="PATH", help="dataset directories"
    )
    parser.add_argument(
        "--validation", type=Path, nargs="+", default=None, metavar="PATH", help=validation_help
    )
    parser.add_argument("--n-s", type=int, default=2, metavar="N", help="state samples, eq. (32) (default 2)")
    parser.add_argument(
        "--n-c", type=int, default=2, metavar="N", help="command samples, eq. (33) (default 2)"
    )
    parser.add_argument("--n-r", type=int, default=15, metavar="N", help="road points, eq. (34) (default 15)")
    parser.add_argument(
        "--tau", type=int, default=1, metavar="STEPS", help="granularity, eq. (11) (default 1)"
    )
    parser.add_argument("--delay", type=int, default=0, metavar="STEPS", help="control delay (default 0)")


def add_training_arguments(
    parser: argparse.ArgumentParser, deadband_default: float | None, deadband_default_help: str
) -> None:
    """DAgger rounds, steering deadband, seed, output file and progress switch of an imitation model's
    command (``train`` and ``train-bc``)."""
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
        help="steering changes up to RAD are not made; 'auto': read off the recordings "
        f"({deadband_default_help})",
    )
    parser.add_argument(
        "--seed", type=int, default=0, metavar="S", help="random_state of training (default 0)"
    )
    parser.add_argument("--out", type=Path, required=True, metavar="MODEL", help="model file to write (.npz)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def deadband_argument(text: str) -> float | str:
    """``auto`` or a number of radians (HCSAgent's ``steer_deadband_rad``; it checks the value)."""
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or radians, got {text!r}") from None


def fit_and_save(agent: Any, args: argparse.Namespace) -> None:
    """Fit ``agent`` (an HCSAgent or BCAgent) on ``args.recordings`` - by ``args.dagger_rounds`` of
    expert relabelling when > 0 - and save it to ``args.out``; ValueError on bad input."""
    from agents.imitation.dagger import dagger, expert_for
    from agents.imitation.demonstrations import load_episodes

    if args.dagger_rounds < 0:
        raise ValueError(f"--dagger-rounds must be >= 0, got {args.dagger_rounds}")
    episodes = load_episodes(args.recordings)
    validation = None if args.validation is None else load_episodes(args.validation)
    if args.dagger_rounds:
        dagger(agent, expert_for(episodes), episodes, args.dagger_rounds, validation)
    else:
        agent.fit(episodes, validation)
    agent.save(args.out)


def run(args: argparse.Namespace) -> int:
    from agents.imitation.hcs import HCSAgent
    from hcs_gym.representation import InputRepresentation

    start = time.perf_counter()
    try:
        representation = InputRepresentation(args.n_s, args.n_c, args.n_r, args.tau, args.delay)
        agent = HCSAgent(
            representation,
            max_hidden_units=args.hidden,
            activations=args.activations,
            n_candidates=args.candidates,
            patience=args.patience or None,
            random_state=args.seed,
            verbose=not args.quiet,
            steer_deadband_rad=args.steer_deadband,
        )
        fit_and_save(agent, args)
    except ValueError as error:
        print(f"hcs-gym train: error: {error}", file=sys.stderr)
        return 2
    summary = agent.training_
    seconds = time.perf_counter() - start
    print(f"{agent.describe()}; {summary['n_samples']} samples of {summary['n_episodes']} episodes")
    print(f"training e_RMS: delta {summary['train_rms'][0]:.4g} rad, P_f {summary['train_rms'][1]:.4g} N")
    if summary["validation_rms"] is not None:
        rms = summary["validation_rms"]
        print(f"held-out open-loop e_RMS: delta {rms[0]:.4g} rad, P_f {rms[1]:.4g} N")
    print(f"{seconds:.1f} s → {args.out}  (hcs-gym rollout {args.out} --road-seed 0)")
    return 0
