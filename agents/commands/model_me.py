"""``hcs-gym model-me``: you drive, an HCS model of your driving is trained, and you see how alike it is.

1. **record** - ``--runs`` runs in the drive window of ``hcs-gym drive``, appended to ``OUT/NAME-v0``
   (every other run perturbed; :mod:`agents.model_me.recording`); ``--runs 0`` models what is
   recorded already;
2. **split** - training, validation and ceiling runs (:mod:`agents.model_me.split`); too few runs:
   one line saying how many more to drive;
3. **train** - the HCS recipe with your control delay and steering deadband read off your runs
   (:mod:`agents.model_me.training`; ``--check-delay`` checks an uncertain reading in closed loop),
   saved as ``OUT/NAME.npz`` (``hcs-gym rollout`` drives it);
4. **roll out** - the model on your roads and on ``--unseen`` random roads
   (:mod:`agents.model_me.scoring`);
5. **report** - sigma(you, your model) beside the ceiling sigma(your runs, your other runs) and
   beside the shipped presets, completion and speed, Fig. 5 traces of your commands against the
   model's: printed, and written under ``OUT/NAME-report/`` (:mod:`agents.model_me.report`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands._options import (
    CODEWORDS,
    MAX_ROADS,
    PRESET_NAMES,
    ROAD_LENGTH,
    add_drive_window_arguments,
    add_quiet_argument,
    add_recipe_training_arguments,
    check_drive_window_arguments,
    check_driver_name,
    int_in,
    listing,
)
from agents.commands._outputs import check_dataset_dir, check_writable_dir, is_dataset, removed_if_left_empty

HELP = "drive a few runs, get an HCS model of your own driving and see how alike it drives"

DEFAULT_RUNS = 6
DEFAULT_ROAD_LENGTH_M = 1000.0
DEFAULT_UNSEEN = 3
DEFAULT_OUT = Path("runs/model-me")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--name", required=True, metavar="NAME", help="your name, stored as the driver")
    parser.add_argument(
        "--runs",
        type=int_in(0, MAX_ROADS),
        default=DEFAULT_RUNS,
        metavar="N",
        help="runs to drive now (0: model the recorded ones)",
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, metavar="DIR", help="your dataset, model and report go here"
    )
    parser.add_argument(
        "--road-length",
        type=ROAD_LENGTH,
        default=DEFAULT_ROAD_LENGTH_M,
        metavar="M",
        help="length of each road, m",
    )
    add_drive_window_arguments(parser)
    parser.add_argument(
        "--unseen",
        type=int_in(0, MAX_ROADS),
        default=DEFAULT_UNSEEN,
        metavar="N",
        help="unseen random roads the model drives",
    )
    parser.add_argument(
        "--presets",
        nargs="*",
        default=list(PRESET_NAMES),
        metavar="NAME",
        help=f"shipped presets to compare with, of: {listing(PRESET_NAMES)}",
    )
    add_recipe_training_arguments(parser)
    parser.add_argument(
        "--check-delay",
        action="store_true",
        help="check an uncertain delay reading in closed loop against delay windows before training "
        "(six small fits on your roads; docs: Model yourself)",
    )
    parser.add_argument(
        "--codebook-size",
        type=CODEWORDS,
        default=None,
        metavar="K",
        help="codewords of sigma (default: the study's)",
    )
    add_quiet_argument(parser)


def check_arguments(args: argparse.Namespace) -> Path:
    """The dataset path, after checking every argument and output before any work; ValueError naming
    the bad one."""
    from agents.compare.recipes import check_preset
    from agents.model_me.recording import dataset_path
    from agents.model_me.split import MIN_RUN_M
    from hcs_gym.checks import check_non_negative_int
    from hcs_gym.recording.session import require_display
    from hcs_gym.road import RandomRoadConfig

    check_driver_name(args.name, "--name")
    check_drive_window_arguments(args)
    for option in ("runs", "unseen", "train_seed"):
        check_non_negative_int(getattr(args, option), f"--{option.replace('_', '-')}")
    if args.hidden is not None:
        check_non_negative_int(args.hidden, "--hidden")
    if args.codebook_size is not None and args.codebook_size < 2:
        raise ValueError(f"--codebook-size must be >= 2, got {args.codebook_size}")
    presets = [check_preset(p) for p in args.presets]
    if args.name in presets:
        raise ValueError(f"--name {args.name!r} is a preset's name; choose another")
    try:
        RandomRoadConfig(length_m=args.road_length)
    except ValueError as error:
        raise ValueError(f"--road-length {args.road_length:g}: {error}") from None
    if args.road_length < MIN_RUN_M:
        raise ValueError(f"--road-length must be >= {MIN_RUN_M:g} m (a run counts from {MIN_RUN_M:g} m)")
    check_writable_dir(args.out, "--out")
    path = dataset_path(args.out, args.name)
    if args.runs:
        check_dataset_dir(path, "--out", "append" if is_dataset(path) else "create")
        if not args.headless:
            require_display("model-me")
    elif not is_dataset(path):
        raise ValueError(f"--runs 0: no runs recorded yet in {path}; drive some with --runs N")
    return path


def run(args: argparse.Namespace) -> int:
    from agents.model_me.recording import perturbed_run, record_runs
    from agents.model_me.report import PersonalReport, driving_table, save_report, similarity_rows
    from agents.model_me.scoring import personal_similarity, roll_out_model, runs_of
    from agents.model_me.split import split_runs
    from agents.model_me.training import train_personal_model
    from hcs_gym.recording import load
    from hcs_gym.similarity_study import study_similarity

    path = check_arguments(args)
    progress = not args.quiet
    notes: list[str] = []
    if args.runs:
        print(f"== 1. recording {args.runs} run(s) into {path}")
        with removed_if_left_empty(path):
            recorded = record_runs(
                args.name,
                path,
                args.runs,
                road_length_m=args.road_length,
                speed_mps=args.speed,
                countdown_s=args.countdown,
                headless=args.headless,
                input_mode=args.input,
            )
        print("\n".join(recorded.lines))
        notes += recorded.notes
    episodes = load(path)
    print(f"\n== 2. splitting your {len(episodes)} run(s)")
    split = split_runs(episodes, lambda k: perturbed_run(len(episodes) + k))
    print(split.describe())
    notes += split.notes
    for note in split.notes:
        print(f"note: {note}")
    print("\n== 3. training your HCS model")
    model, training_notes = train_personal_model(
        split.training, split.validation, args.train_seed, args.hidden, progress, args.check_delay
    )
    notes += training_notes
    print("\n".join(training_notes))
    model_path = model.save(args.out / f"{args.name}.npz")
    print(
        f"\n== 4. your model on your {len(episodes) - len(split.excluded)} road(s) and {args.unseen} unseen"
    )
    driven = [e for e in episodes if all(e is not x for x in split.excluded)]
    rollouts = roll_out_model(
        model, args.name, driven, split.held_out, args.unseen, args.road_length, progress
    )
    similarity = study_similarity(
        **({} if args.codebook_size is None else {"codebook_size": args.codebook_size})
    )
    matrix = personal_similarity(
        args.name, split.references, split.held_out, rollouts.held_out, args.presets, similarity
    )
    report = PersonalReport(
        name=args.name,
        driving=driving_table(args.name, rollouts),
        similarity=similarity_rows(args.name, matrix, args.presets),
        matrix=matrix,
        rollouts=rollouts,
        held_out_runs=runs_of(split.held_out),
        split_text=split.describe(),
        notes=notes,
    )
    print(report.driving.to_markdown(digits=3))
    print("\n== 5. how alike: sigma (eq. 14) of your reference runs against")
    print(report.similarity.to_markdown(digits=3))
    print("\nwrote:")
    for written in [model_path, *save_report(report, args.out / f"{args.name}-report")]:
        print(f"  {written}")
    return 0
