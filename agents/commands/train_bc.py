"""``hcs-gym train-bc``: fit a behaviour-cloning MLP (:class:`agents.bc.BCAgent`) on recordings."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agents.commands.train import deadband_argument  # the HCS command's option, shared

HELP = "train a behaviour-cloning MLP on recordings (the HCS agent's representation and targets)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--recordings", type=Path, nargs="+", required=True, metavar="PATH", help="dataset directories"
    )
    parser.add_argument(
        "--validation",
        type=Path,
        nargs="+",
        default=None,
        metavar="PATH",
        help="held-out datasets for early stopping (default: a blocked split of the training samples)",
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
    size = parser.add_mutually_exclusive_group()
    size.add_argument(
        "--match-hidden-units",
        type=int,
        default=10,
        metavar="N",
        help="size the MLP like a cascade network of N hidden units on the same inputs, eq. (1) (default 10)",
    )
    size.add_argument(
        "--match-model", type=Path, default=None, metavar="HCS_MODEL", help="size it like this HCS model"
    )
    size.add_argument(
        "--hidden-layers", type=int, nargs="+", default=None, metavar="N", help="explicit hidden layer sizes"
    )
    parser.add_argument("--depth", type=int, default=2, metavar="N", help="hidden layers when matching (2)")
    parser.add_argument("--activation", default="tanh", help="tanh | relu (default tanh)")
    parser.add_argument("--epochs", type=int, default=300, metavar="N", help="at most N epochs (default 300)")
    parser.add_argument(
        "--patience",
        type=int,
        default=20,
        metavar="N",
        help="stop after N epochs without a better validation loss",
    )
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
        default=None,
        metavar="RAD|auto",
        help="steering changes up to RAD are not made; 'auto': read off the recordings "
        "(default 0, with --match-model that model's setting)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, metavar="S", help="random_state of training (default 0)"
    )
    parser.add_argument("--out", type=Path, required=True, metavar="MODEL", help="model file to write (.npz)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from agents.bc import BCAgent
    from agents.hcs import HCSAgent, load_episodes
    from agents.hcs_dagger import dagger, expert_for
    from hcs_gym.representation import InputRepresentation

    try:
        params = {
            **({} if args.steer_deadband is None else {"steer_deadband_rad": args.steer_deadband}),
            "activation": args.activation,
            "max_epochs": args.epochs,
            "patience": args.patience,
            "random_state": args.seed,
            "verbose": not args.quiet,
        }
        matched_weights = None
        if args.match_model is not None:
            hcs_model = HCSAgent.load(args.match_model)
            matched_weights = int(hcs_model.regressor_.n_weights_)
            agent = BCAgent.matching(hcs_model, depth=args.depth, **params)
        else:
            representation = InputRepresentation(args.n_s, args.n_c, args.n_r, args.tau, args.delay)
            agent = BCAgent(
                representation,
                hidden_layers=args.hidden_layers,
                match_hidden_units=args.match_hidden_units,
                depth=args.depth,
                **params,
            )
        if args.dagger_rounds < 0:
            raise ValueError(f"--dagger-rounds must be >= 0, got {args.dagger_rounds}")
        episodes = load_episodes(args.recordings)
        validation = None if args.validation is None else load_episodes(args.validation)
        if args.dagger_rounds:
            dagger(agent, expert_for(episodes), episodes, args.dagger_rounds, validation)
        else:
            agent.fit(episodes, validation)
        agent.save(args.out)
    except ValueError as error:
        print(f"hcs-gym train-bc: error: {error}", file=sys.stderr)
        return 2
    summary = agent.training_
    print(f"{agent.describe()}; {summary['n_samples']} samples of {summary['n_episodes']} episodes")
    if summary["matched_cascade_weights"] is not None:
        print(f"sized after a cascade network of {summary['matched_cascade_weights']} weights (eq. 1)")
    elif matched_weights is not None:
        print(f"sized after {args.match_model}: its cascade network has {matched_weights} weights")
    print(f"{summary['n_epochs']} epochs, best {summary['best_epoch']} (validation: {summary['validation']})")
    print(f"training e_RMS: delta {summary['train_rms'][0]:.4g} rad, P_f {summary['train_rms'][1]:.4g} N")
    if summary["validation_rms"] is not None:
        rms = summary["validation_rms"]
        print(f"validation open-loop e_RMS: delta {rms[0]:.4g} rad, P_f {rms[1]:.4g} N")
    print(f"{summary['fit_wall_s']:.1f} s → {args.out}")
    return 0
