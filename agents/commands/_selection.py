"""The input selection as ``hcs-gym select`` and ``hcs-gym train --representation auto`` run it."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def run_selection(
    args: argparse.Namespace, episodes: Sequence[Any], iterations: int, settings: Any, out: Path
) -> Any:
    """The :class:`agents.selection.Selection` on ``episodes`` and ``args.validation`` (loaded with
    ``args.skip_damaged``; without it the model-me split rule chooses, its notes printed first), by
    ``iterations`` of SPSA seeded by ``args.seed``, on ``args.ray_address``, cached under ``out``."""
    from agents.imitation.demonstrations import load_episodes
    from agents.selection import select_representation
    from agents.selection.runs import selection_runs
    from agents.spsa import SPSA

    validation = None
    if args.validation is not None:
        validation = load_episodes(args.validation, skip_damaged=args.skip_damaged)
    training, validation, notes = selection_runs(episodes, validation)
    for note in notes:
        print(note)
    selection = select_representation(
        training,
        validation,
        spsa=SPSA(iterations=iterations, seed=args.seed),
        settings=settings,
        ray_address=args.ray_address,
        out=out,
        progress=not args.quiet,
    )
    print(selection.describe())
    return selection
