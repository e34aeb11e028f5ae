"""``hcs-gym train-bc``: fit a behaviour-cloning MLP (:class:`agents.imitation.bc.BCAgent`) on recordings."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands._options import (
    BC_ACTIVATIONS,
    MAX_EPOCHS,
    MAX_HIDDEN_UNITS,
    MAX_LAYER_WIDTH,
    MAX_LAYERS,
    add_representation_arguments,
    add_training_arguments,
    int_in,
)
from agents.commands._outputs import check_writable_file
from agents.commands.train import fit_and_save, load_recordings, representation_of

HELP = "train a behaviour-cloning MLP on recordings (the HCS agent's representation and targets)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_representation_arguments(
        parser, "held-out datasets for early stopping (default: a blocked split of the training samples)"
    )
    size = parser.add_mutually_exclusive_group()
    size.add_argument(
        "--match-hidden-units",
        type=int_in(1, MAX_HIDDEN_UNITS),
        default=10,
        metavar="N",
        help="size the MLP like a cascade network of N hidden units on the same inputs, eq. (1)",
    )
    size.add_argument(
        "--match-model", type=Path, default=None, metavar="HCS_MODEL", help="size it like this HCS model"
    )
    size.add_argument(
        "--hidden-layers",
        type=int_in(1, MAX_LAYER_WIDTH),
        nargs="+",
        default=None,
        metavar="N",
        help="explicit hidden layer sizes",
    )
    parser.add_argument(
        "--depth", type=int_in(1, MAX_LAYERS), default=2, metavar="N", help="hidden layers when matching"
    )
    parser.add_argument(
        "--activation", choices=BC_ACTIVATIONS, default="tanh", help="the hidden layers' activation"
    )
    parser.add_argument(
        "--epochs", type=int_in(1, MAX_EPOCHS), default=300, metavar="N", help="at most N epochs"
    )
    parser.add_argument(
        "--patience",
        type=int_in(1, MAX_EPOCHS),
        default=20,
        metavar="N",
        help="stop after N epochs without a better validation loss",
    )
    add_training_arguments(parser, None, "0; with --match-model that model's setting")


def run(args: argparse.Namespace) -> int:
    from agents.imitation.bc import BCAgent
    from agents.imitation.hcs import HCSAgent

    check_writable_file(args.out, "--out")
    episodes = load_recordings(args)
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
        representation = representation_of(args, episodes)
        agent = BCAgent(
            representation,
            hidden_layers=args.hidden_layers,
            match_hidden_units=args.match_hidden_units,
            depth=args.depth,
            **params,
        )
    fit_and_save(agent, args, episodes)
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
