"""``hcs-gym train``: fit an HCS model (cascade network, NDEKF) on recorded demonstrations.

``--representation auto`` chooses n_s, n_c, tau, delay and the pedal output by the input selection
(:mod:`agents.selection`, as ``hcs-gym select``: at most 5 hidden units - fewer when ``--hidden``
is smaller - the runs split by the model-me rule unless ``--validation`` is given), then trains
the model with the selected theta on all the recordings; theta and the selection's summary are
stored in the model file (the training summary's ``selection``). It supersedes ``--delay auto``
(which still reads only the delay off the recordings).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from agents.commands._options import (
    HCS_CANDIDATE_POOLS,
    HCS_PEDAL_OUTPUTS,
    HIDDEN_UNITS,
    MAX_HIDDEN_UNITS,
    add_ray_address_argument,
    add_representation_arguments,
    add_training_arguments,
    int_in,
)
from agents.commands._outputs import check_writable_dir, check_writable_file

if TYPE_CHECKING:
    from hcs_gym.representation import EpisodeLike, InputRepresentation

HELP = "train an HCS model (input representation + cascade network) on recordings; progress bar"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_representation_arguments(
        parser, "held-out datasets: the cascade's stopping rules and the held-out open-loop e_RMS"
    )
    parser.add_argument("--hidden", type=HIDDEN_UNITS, default=10, metavar="N", help="hidden units at most")
    parser.add_argument(
        "--candidates", type=int_in(1, MAX_HIDDEN_UNITS), default=8, metavar="N", help="candidate pool"
    )
    parser.add_argument(
        "--patience",
        type=int_in(0, MAX_HIDDEN_UNITS),
        default=3,
        metavar="N",
        help="stop after N units without a lower monitored e_RMS, and keep the best size (0: grow all)",
    )
    parser.add_argument(
        "--activations", choices=HCS_CANDIDATE_POOLS, default="variable", help="the candidates' activations"
    )
    parser.add_argument(
        "--pedal-output",
        choices=HCS_PEDAL_OUTPUTS,
        default="continuous",
        help="pedal force: the network's, or levels read off the recordings (docs: Discontinuous commands)",
    )
    add_training_arguments(parser, 0.0)
    parser.add_argument(
        "--representation",
        choices=("options", "auto"),
        default="options",
        help="'options': the --n-s/--n-c/--tau/--delay and --pedal-output given; 'auto': chosen by the input "
        "selection (supersedes --delay auto; those options are then not used)",
    )
    parser.add_argument(
        "--selection-iterations",
        type=int_in(1, 1_000),
        default=12,
        metavar="N",
        help="with --representation auto: SPSA iterations",
    )
    add_ray_address_argument(parser)


def selection_dir(model: Path) -> Path:
    """Where ``--representation auto`` keeps its selection (cache and summary): beside the model."""
    return model.with_name(model.stem + "-selection")


def representation_of(args: argparse.Namespace, episodes: Sequence[EpisodeLike]) -> InputRepresentation:
    """The input representation the options ask for; ``--delay auto`` is read off ``episodes``
    (:func:`agents.imitation.estimation.estimate_delay`), the estimate printed, and a warning of
    its fallback printed to stderr."""
    from agents.imitation.estimation import estimate_delay
    from hcs_gym.representation import InputRepresentation

    delay = args.delay
    if delay == "auto":
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            estimate = estimate_delay(episodes)
        if estimate.warning is not None:
            print(f"warning: {estimate.warning}", file=sys.stderr)
        print(f"control delay read off the recordings: {estimate.describe()}")
        delay = estimate.steps
    return InputRepresentation(args.n_s, args.n_c, args.n_r, args.tau, delay)


def load_recordings(args: argparse.Namespace) -> list[EpisodeLike]:
    """The episodes of ``args.recordings``; ValueError on a bad ``--dagger-rounds`` first."""
    from agents.imitation.demonstrations import load_episodes

    if args.dagger_rounds < 0:
        raise ValueError(f"--dagger-rounds must be >= 0, got {args.dagger_rounds}")
    return load_episodes(args.recordings, skip_damaged=args.skip_damaged)


def fit_and_save(
    agent: Any,
    args: argparse.Namespace,
    episodes: Sequence[EpisodeLike],
    summary: dict[str, Any] | None = None,
) -> None:
    """Fit ``agent`` (an HCSAgent or BCAgent) on ``episodes`` (:func:`load_recordings`) - by
    ``args.dagger_rounds`` of expert relabelling when > 0 - and save it to ``args.out`` (its directory
    made if missing), ``summary`` added to its training summary; ValueError on bad input."""
    from agents.imitation.dagger import dagger, expert_for
    from agents.imitation.demonstrations import load_episodes

    skip = args.skip_damaged
    validation = None if args.validation is None else load_episodes(args.validation, skip_damaged=skip)
    if args.dagger_rounds:
        dagger(agent, expert_for(episodes), episodes, args.dagger_rounds, validation)
    else:
        agent.fit(episodes, validation)
    agent.training_.update(summary or {})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    agent.save(args.out)


def selected(args: argparse.Namespace, episodes: Sequence[EpisodeLike]) -> tuple[dict[str, Any], Any]:
    """(the HCS keyword arguments theta* gives, the selection) of ``--representation auto``."""
    from agents.commands._selection import run_selection
    from agents.selection import SearchSettings, representation_of
    from agents.selection.space import PEDAL

    settings = SearchSettings(
        hidden_units=min(args.hidden, SearchSettings.hidden_units),
        seed=args.seed,
        steer_deadband=args.steer_deadband,
    )
    selection = run_selection(args, episodes, args.selection_iterations, settings, selection_dir(args.out))
    if selection.theta is None:
        raise ValueError("the input selection found no representation: every evaluation failed")
    theta = selection.theta
    return {"representation": representation_of(theta, args.n_r), "pedal_output": theta[PEDAL]}, selection


def run(args: argparse.Namespace) -> int:
    from agents.imitation.hcs import HCSAgent

    check_writable_file(args.out, "--out")
    if args.representation == "auto":
        check_writable_dir(selection_dir(args.out), "--out (its selection directory)")
    start = time.perf_counter()
    episodes = load_recordings(args)
    if args.representation == "auto":
        chosen, selection = selected(args, episodes)
    else:
        chosen = {"representation": representation_of(args, episodes), "pedal_output": args.pedal_output}
        selection = None
    agent = HCSAgent(
        **chosen,
        max_hidden_units=args.hidden,
        activations=args.activations,
        n_candidates=args.candidates,
        patience=args.patience or None,
        random_state=args.seed,
        verbose=not args.quiet,
        steer_deadband_rad=args.steer_deadband,
    )
    fit_and_save(agent, args, episodes, None if selection is None else {"selection": selection.to_dict()})
    summary = agent.training_
    seconds = time.perf_counter() - start
    print(f"{agent.describe()}; {summary['n_samples']} samples of {summary['n_episodes']} episodes")
    print(f"training e_RMS: delta {summary['train_rms'][0]:.4g} rad, P_f {summary['train_rms'][1]:.4g} N")
    if summary["validation_rms"] is not None:
        rms = summary["validation_rms"]
        print(f"held-out open-loop e_RMS: delta {rms[0]:.4g} rad, P_f {rms[1]:.4g} N")
    print(f"{seconds:.1f} s → {args.out}  (hcs-gym rollout {args.out} --road-seed 0)")
    return 0
