"""``hcs-gym train``: fit an HCS model (cascade network, NDEKF) on recorded demonstrations."""

from __future__ import annotations

import argparse
import time
from typing import Any

from agents.commands._options import (
    HCS_CANDIDATE_POOLS,
    add_representation_arguments,
    add_training_arguments,
)
from agents.commands._outputs import check_writable_file

HELP = "train an HCS model (input representation + cascade network) on recordings; progress bar"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_representation_arguments(
        parser, "held-out datasets: the cascade's stopping rules and the held-out open-loop e_RMS"
    )
    parser.add_argument("--hidden", type=int, default=10, metavar="N", help="hidden units at most")
    parser.add_argument("--candidates", type=int, default=8, metavar="N", help="candidate pool")
    parser.add_argument(
        "--patience",
        type=int,
        default=3,
        metavar="N",
        help="stop after N units without a lower monitored e_RMS, and keep the best size (0: grow all)",
    )
    parser.add_argument(
        "--activations", choices=HCS_CANDIDATE_POOLS, default="variable", help="the candidates' activations"
    )
    add_training_arguments(parser, 0.0)


def fit_and_save(agent: Any, args: argparse.Namespace) -> None:
    """Fit ``agent`` (an HCSAgent or BCAgent) on ``args.recordings`` - by ``args.dagger_rounds`` of
    expert relabelling when > 0 - and save it to ``args.out`` (its directory made if missing); ValueError
    on bad input."""
    from agents.imitation.dagger import dagger, expert_for
    from agents.imitation.demonstrations import load_episodes

    if args.dagger_rounds < 0:
        raise ValueError(f"--dagger-rounds must be >= 0, got {args.dagger_rounds}")
    skip = args.skip_damaged
    episodes = load_episodes(args.recordings, skip_damaged=skip)
    validation = None if args.validation is None else load_episodes(args.validation, skip_damaged=skip)
    if args.dagger_rounds:
        dagger(agent, expert_for(episodes), episodes, args.dagger_rounds, validation)
    else:
        agent.fit(episodes, validation)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    agent.save(args.out)


def run(args: argparse.Namespace) -> int:
    from agents.imitation.hcs import HCSAgent
    from hcs_gym.representation import InputRepresentation

    check_writable_file(args.out, "--out")
    start = time.perf_counter()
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
    summary = agent.training_
    seconds = time.perf_counter() - start
    print(f"{agent.describe()}; {summary['n_samples']} samples of {summary['n_episodes']} episodes")
    print(f"training e_RMS: delta {summary['train_rms'][0]:.4g} rad, P_f {summary['train_rms'][1]:.4g} N")
    if summary["validation_rms"] is not None:
        rms = summary["validation_rms"]
        print(f"held-out open-loop e_RMS: delta {rms[0]:.4g} rad, P_f {rms[1]:.4g} N")
    print(f"{seconds:.1f} s → {args.out}  (hcs-gym rollout {args.out} --road-seed 0)")
    return 0
