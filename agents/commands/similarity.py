"""``hcs-gym similarity``: the Table-3 matrix, the ceiling, model fidelity and driver classification.

    hcs-gym similarity --recordings recordings/*-train-v0 --held-out recordings/*-test-v0 \\
        [--models stan.npz tim=runs/tim.npz ...] [--roads N --road-seed S] [--out runs/similarity] \\
        [--measure FILE | --save-measure FILE]

``--recordings`` are each driver's reference (training) recordings, grouped by the driver named in the
episodes; ``--held-out`` are other runs of the same drivers, classified against the references and
compared with them (the ceiling). Each ``--models`` file is an HCS model (``hcs-gym train``), rolled
out on the roads of its driver's held-out runs (else of its reference runs; ``--roads N --road-seed
S``: N seeded random roads instead) and added to the matrix as "<driver>'s HCS model"; its driver is
the one it was trained on, or ``DRIVER=MODEL``. One driver gives the matrix and its ceiling, no
classification (it needs two). sigma depends on the population the codebook is fitted on:
``--save-measure FILE`` saves the measure fitted on this study's recorded groups, ``--measure FILE``
reuses a saved one (its codebook, scaling and settings) for every cell and the classification. The
work itself is :func:`hcs_gym.similarity_study.run_study`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from agents.commands._options import (
    CODEWORDS,
    DT_S,
    EPISODE_S,
    ROADS,
    add_out_argument,
    add_quiet_argument,
    add_recordings_argument,
    add_road_arguments,
    add_seed_argument,
    float_in,
)
from agents.commands._outputs import check_writable_dir, check_writable_file

HELP = "similarity matrix (Table 3) of drivers and HCS models, ceiling, and driver classification"
DEFAULT_OUT = Path("runs/similarity")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_recordings_argument(parser, "datasets of each driver's reference (training) runs")
    parser.add_argument(
        "--held-out",
        type=Path,
        nargs="+",
        default=None,
        metavar="PATH",
        help="datasets of held-out runs of the same drivers: classified, and compared with the "
        "references (the ceiling)",
    )
    parser.add_argument(
        "--models",
        nargs="+",
        default=None,
        metavar="[DRIVER=]MODEL",
        help="HCS model files to roll out and compare (driver: the one the model was trained on)",
    )
    parser.add_argument(
        "--roads",
        type=ROADS,
        default=None,
        metavar="N",
        help="roll models out on N seeded random roads instead of their drivers' recorded roads",
    )
    add_road_arguments(parser, "with --roads: road k has seed S + k", "with --roads: road length, m")
    parser.add_argument(
        "--pair",
        nargs=2,
        default=None,
        metavar=("A", "B"),
        help="the pair of drivers to also classify alone (default: the closest in aggregate statistics)",
    )
    parser.add_argument(
        "--window",
        type=float_in(2 * DT_S, EPISODE_S, "s (2 samples to one episode)"),
        default=None,
        metavar="S",
        help="window of the Bayes classifier's aggregate statistics, s (default: the study's, 20)",
    )
    parser.add_argument(
        "--codebook-size",
        type=CODEWORDS,
        default=None,
        metavar="N",
        help="LBG codewords (default: chosen from the references, 512 on the presets; the article used 128)",
    )
    measure = parser.add_mutually_exclusive_group()
    measure.add_argument(
        "--measure",
        type=Path,
        default=None,
        metavar="FILE",
        help="reuse a saved similarity measure (codebook, scaling, settings) instead of fitting one",
    )
    measure.add_argument(
        "--save-measure",
        type=Path,
        default=None,
        metavar="FILE",
        help="save the measure fitted on the recorded groups (.npz; an existing file is never replaced)",
    )
    add_seed_argument(parser, "seed of the codebook and HMM starts")
    add_out_argument(parser, "output directory", default=DEFAULT_OUT)
    add_quiet_argument(parser, "progress bars (model rollouts)")


def model_driver(spec: str) -> tuple[str | None, Path]:
    """``DRIVER=PATH`` -> (DRIVER, PATH); ``PATH`` -> (None, PATH)."""
    driver, separator, path = spec.partition("=")
    return (driver, Path(path)) if separator else (None, Path(spec))


def load_models(specs: list[str]) -> dict[str, Any]:
    """driver -> loaded HCS model; ValueError for an unreadable file, an unknown or ambiguous driver,
    or two models of one driver."""
    from agents.imitation.hcs import HCSAgent

    models: dict[str, Any] = {}
    for spec in specs:
        driver, path = model_driver(spec)
        agent = HCSAgent.load(path)
        if driver is None:
            drivers = list((agent.training_ or {}).get("drivers") or [])
            if len(drivers) != 1:
                raise ValueError(
                    f"{path}: the model was trained on drivers {drivers}; name its driver as DRIVER={path}"
                )
            driver = str(drivers[0])
        if driver in models:
            raise ValueError(f"{path}: a second model of driver {driver!r}")
        models[driver] = agent
    return models


def measure_path(path: Path) -> Path:
    """Where ``--save-measure`` writes (``.npz`` appended as the measure's ``save`` does); ValueError if
    a file is already there (it is never replaced) or it cannot be written."""
    path = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
    if path.exists():
        raise ValueError(f"--save-measure {path}: already exists; reuse it with --measure {path}")
    return check_writable_file(path, "--save-measure")


def run(args: argparse.Namespace) -> int:
    from hcs_gym.similarity import StochasticSimilarity
    from hcs_gym.similarity_study import (
        format_study,
        load_driver_runs,
        model_rollouts,
        run_study,
        save_study,
        study_measure,
        study_similarity,
    )

    if args.roads is not None and not args.models:
        raise ValueError("--roads chooses where --models are rolled out; give --models too")
    if args.measure is not None and args.codebook_size is not None:
        raise ValueError("--codebook-size: the settings come from --measure's file; give one of the two")
    check_writable_dir(args.out, "--out")
    save_to = None if args.save_measure is None else measure_path(args.save_measure)
    saved = None if args.measure is None else StochasticSimilarity.load(args.measure)
    skip = args.skip_damaged
    references = load_driver_runs(args.recordings, skip_damaged=skip)
    held_out = None if args.held_out is None else load_driver_runs(args.held_out, skip_damaged=skip)
    rollouts = None
    if args.models:
        rollouts = model_rollouts(
            load_models(args.models),
            references,
            held_out,
            n_roads=args.roads,
            road_seed=args.road_seed,
            road_length_m=args.road_length,
            progress=not args.quiet,
        )
    overrides = {"random_state": args.seed}
    if args.codebook_size is not None:
        overrides["codebook_size"] = args.codebook_size
    options = {} if args.window is None else {"window_s": args.window}
    similarity = study_similarity(**overrides) if saved is None else saved
    result = run_study(references, held_out, rollouts, similarity=similarity, pair=args.pair, **options)
    print(format_study(result))
    paths = save_study(result, args.out)
    if save_to is not None:
        paths.append(study_measure(references, held_out, study_similarity(**overrides)).save(save_to))
    print(f"\nwrote {', '.join(str(p) for p in paths)}")
    return 0
