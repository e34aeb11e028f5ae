"""``hcs-gym teach``: drive with a virtual teacher's advice (an HCS model or any policy); p(t) of eq. (39)."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands._options import (
    add_dataset_arguments,
    add_drive_window_arguments,
    check_drive_window_arguments,
    check_driver_name,
    check_episode_arguments,
    drive_session_options,
    int_in,
    output_path,
    write_mode,
)
from agents.commands._outputs import check_dataset_dir, check_writable_dir, removed_if_left_empty

HELP = "drive with a virtual teacher's advice (ghost markers, its path, p(t) of eq. 39) and record it"
BLEND_NAMES = ("mean", "closest")
"""The advice blends (agents.teaching.advice.BLENDS)."""
WINDOW_SYMBOLS = 50
"""Default symbols per window of p (agents.teaching.profile.WINDOW_SYMBOLS)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--teacher",
        required=True,
        nargs="+",
        metavar="MODEL",
        help="the teacher(s): an HCS or BC model file, an RL policy file (or its directory), or preset:NAME",
    )
    parser.add_argument("--driver", required=True, metavar="NAME", help="your name, stored as the driver")
    add_dataset_arguments(parser)
    (out,) = (action for action in parser._actions if "--out" in action.option_strings)
    out.help = "dataset directory (default: recordings/<driver>-teach-v0)"
    add_drive_window_arguments(parser)
    parser.add_argument(
        "--blend",
        choices=BLEND_NAMES,
        default="mean",
        help="several teachers: the mean of their advice, or the teacher closest to what you do",
    )
    parser.add_argument(
        "--reference",
        type=Path,
        default=None,
        metavar="FILE",
        help="lambda_Gamma for p: a saved similarity measure (default: fitted on the first teacher's own "
        "rollouts with the study settings and saved beside its file as <model>.reference.npz)",
    )
    parser.add_argument(
        "--window-symbols",
        type=int_in(2, 10_000),
        default=WINDOW_SYMBOLS,
        metavar="W",
        help="symbols per window of p (50 symbols: 8.2 s)",
    )
    parser.add_argument(
        "--tone", action="store_true", help="a tone whose pitch follows the steering difference"
    )
    parser.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="DIR",
        help="where the report (p(t) PNG, runs table) goes (default: <out>-report beside the dataset)",
    )
    parser.epilog = (
        "The teacher's advice for the state you are in is shown as hollow markers on the steering and "
        "gas/brake bars and as its path 2 s ahead; H switches the advice off and on (each switch is "
        "logged with its step). p(t) of eq. (39) - how likely your last 8 s of driving are under the "
        "teacher's HMM - is plotted on the HUD; 'learned' is 0.8 x the teacher's own p. Every run is "
        "recorded with the advice, the advice-on flag and p per step; the session ends with a report. "
        "Without a display teach refuses to start unless --headless."
    )


def run(args: argparse.Namespace) -> int:
    from agents.teaching.advice import Advisor
    from agents.teaching.coach import Coach
    from agents.teaching.profile import teacher_profile
    from agents.teaching.report import teaching_report
    from agents.teaching.teachers import load_teachers
    from agents.teaching.tone import AdviceTone
    from hcs_gym.recording.session import drive_session, require_display

    check_driver_name(args.driver, "--driver")
    check_episode_arguments(args)
    check_drive_window_arguments(args)
    if not args.headless:
        require_display("teach")
    if args.reference is not None and not args.reference.is_file():
        raise ValueError(f"--reference {args.reference}: no such file")
    out = check_dataset_dir(output_path(args, f"{args.driver}-teach"), "--out", write_mode(args))
    report = args.report if args.report is not None else out.with_name(f"{out.name}-report")
    check_writable_dir(report, "--report")
    teachers = load_teachers(args.teacher)
    print(f"teachers: {', '.join(f'{t.name} ({t.kind})' for t in teachers)}; preparing lambda_Gamma ...")
    profile = teacher_profile(teachers[0], out.parent, args.reference, args.window_symbols)
    tone = AdviceTone() if args.tone else None
    coach = Coach(Advisor(teachers, args.blend), profile, tone=tone)
    try:
        with removed_if_left_empty(out):
            result = drive_session(args.driver, out, **drive_session_options(args), companion=coach)
    finally:
        if tone is not None:
            tone.close()
    for index, reason in zip(result.episodes, result.end_reasons, strict=True):
        print(f"episode {index}: {reason}")
    print(f"{len(result.episodes)} episode(s) → {out}")
    if result.episodes:
        print(teaching_report(out, report), end="")
    return 0
