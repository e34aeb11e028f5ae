"""``hcs-gym select``: choose a driver's input representation by SPSA (eq. 36-38) on Ray.

theta = n_s, n_c, tau, delay and the pedal output model (:mod:`agents.selection`); each evaluation
trains a small HCS model with theta on the training runs and scores sigma and completion on the
validation roads; the evaluations of an iteration run as Ray tasks (a local instance by default,
``--ray-address`` joins a cluster). Without ``--validation`` the runs are split by the model-me rule.
``DIR/selection.json`` holds theta* and every evaluation, ``DIR/evaluations.jsonl`` the cache: run
the same command again with the same ``--out`` and it resumes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands._options import (
    HIDDEN_UNITS,
    add_quiet_argument,
    add_ray_address_argument,
    add_recordings_argument,
    add_seed_argument,
    int_in,
)
from agents.commands._outputs import check_writable_dir

HELP = "choose the input representation (n_s, n_c, tau, delay, pedal output) by SPSA; Ray tasks; resumes"

MAX_ITERATIONS = 1_000
DEFAULT_OUT = Path("runs/select")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_recordings_argument(parser, "the driver's dataset directories")
    parser.add_argument(
        "--validation",
        type=Path,
        nargs="+",
        default=None,
        metavar="PATH",
        help="the driver's validation datasets (default: chosen from --recordings by the model-me split)",
    )
    parser.add_argument(
        "--iterations", type=int_in(1, MAX_ITERATIONS), default=12, metavar="N", help="SPSA iterations"
    )
    parser.add_argument(
        "--hidden", type=HIDDEN_UNITS, default=5, metavar="N", help="hidden units at most during the search"
    )
    add_seed_argument(parser, "random_state of the search's training and SPSA's perturbations")
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, metavar="DIR", help="selection.json and the cache"
    )
    add_ray_address_argument(parser)
    add_quiet_argument(parser, "progress bars")


def run(args: argparse.Namespace) -> int:
    from agents.commands._selection import run_selection
    from agents.imitation.demonstrations import load_episodes
    from agents.selection import SearchSettings
    from agents.selection.search import SELECTION_FILE

    check_writable_dir(args.out, "--out")
    episodes = load_episodes(args.recordings, skip_damaged=args.skip_damaged)
    settings = SearchSettings(hidden_units=args.hidden, seed=args.seed)
    selection = run_selection(args, episodes, args.iterations, settings, args.out)
    print(f"→ {args.out / SELECTION_FILE}")
    return 0 if selection.theta is not None else 1
