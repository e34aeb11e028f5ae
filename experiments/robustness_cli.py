"""The command-line cases of ``robustness.py``: ``hcs-gym`` run as a subprocess.

Each case is an argv (without ``hcs-gym``) built from a command's valid base line with one thing
made bad: a numeric option (:data:`NUMERIC_OPTIONS`: negative, zero, huge, NaN, not a number -
minus the values the option documents as valid), an input path, an output that cannot be written,
an output that already holds the user's files, a damaged dataset or model file.
"""

from __future__ import annotations

from pathlib import Path

import robustness_fixtures as fx_
from robustness_cases import FILE_WORDS, NUMBER_WORDS, REFUSE, Case
from robustness_fixtures import Fixtures

UNWRITABLE = Path("/sys/hcs-gym-robustness")
"""A directory no process may create (sysfs refuses even root)."""
PATH_WORDS = (
    "not a",
    "no such",
    "does not exist",
    "missing",
    "writable",
    "is a file",
    "is a directory",
    "exists",
    "has no episodes",
    "the dataset has",
    "holds no",
)
NUMERIC = "numeric options"
"""The category of the numeric-option cases (each bad input reads ``"--option value"``)."""
INT_BAD = ("-1", "0", "1" + "0" * 30, "nan", "abc")
FLOAT_BAD = ("-1", "0", "1e300", "nan", "abc")
NUMERIC_OPTIONS: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("train", "--n-s", "int", ("0",)),
    ("train", "--n-c", "int", ("0",)),
    ("train", "--n-r", "int", ()),
    ("train", "--tau", "int", ()),
    ("train", "--delay", "int", ("0",)),
    ("train", "--hidden", "int", ("0",)),
    ("train", "--candidates", "int", ()),
    ("train", "--patience", "int", ("0",)),
    ("train", "--dagger-rounds", "int", ("0",)),
    ("train", "--steer-deadband", "float", ("0",)),
    ("train", "--seed", "int", ("0",)),
    ("train-bc", "--match-hidden-units", "int", ("0",)),
    ("train-bc", "--hidden-layers", "int", ()),
    ("train-bc", "--depth", "int", ()),
    ("train-bc", "--epochs", "int", ()),
    ("train-bc", "--patience", "int", ()),
    ("train-bc", "--steer-deadband", "float", ("0",)),
    ("train-bc", "--seed", "int", ("0",)),
    ("train-bc", "--n-r", "int", ()),
    ("train-rl", "--timesteps", "int", ()),
    ("train-rl", "--n-envs", "int", ()),
    ("train-rl", "--action-repeat", "int", ()),
    ("train-rl", "--eval-roads", "int", ("0",)),
    ("train-rl", "--eval-every", "int", ()),
    ("train-rl", "--checkpoint-every", "int", ()),
    ("train-rl", "--seed", "int", ("0",)),
    ("rollout", "--episodes", "int", ()),
    ("rollout", "--road-seed", "int", ("0",)),
    ("rollout", "--road-length", "float", ()),
    ("replay", "--episode", "int", ("0",)),
    ("record", "--episodes", "int", ()),
    ("record", "--road-seed", "int", ("0",)),
    ("record", "--road-length", "float", ()),
    ("record", "--noise-seed", "int", ("0",)),
    ("record", "--perturb", "float", ("0",)),
    ("record", "--perturb-hold", "int", ()),
    ("record", "--perturb-fraction", "float", ("0",)),
    ("record", "--perturb-seed", "int", ("0",)),
    ("drive", "--episodes", "int", ()),
    ("drive", "--road-seed", "int", ("0",)),
    ("drive", "--road-length", "float", ()),
    ("similarity", "--roads", "int", ()),
    ("similarity", "--road-seed", "int", ("0",)),
    ("similarity", "--road-length", "float", ()),
    ("similarity", "--window", "float", ()),
    ("similarity", "--codebook-size", "int", ()),
    ("similarity", "--seed", "int", ("0",)),
    ("compare", "--roads", "int", ()),
    ("compare", "--road-seed", "int", ("0",)),
    ("compare", "--road-length", "float", ()),
    ("compare", "--seeds", "int", ("0",)),
    ("compare", "--timesteps", "int", ()),
    ("demo", "--hidden", "int", ("0",)),
    ("demo", "--train-seed", "int", ("0",)),
    ("demo", "--radii", "float", ("0",)),
    ("demo", "--speeds", "float", ("0",)),
    ("demo", "--trace-seconds", "float", ()),
)
"""(command, option, type, values the option documents as valid) of every numeric option."""
OPTION_CONTEXT = {("compare", "--timesteps"): ["--rl-algos", "ppo"]}
"""Arguments without which an option is not used (and so not checked)."""
TIMEOUTS_S = {"drive": 15.0, "compare": 40.0}
"""Seconds a command may run before it counts as not having refused (default :data:`TIMEOUT_S`)."""
TIMEOUT_S = 20.0


def base_argv(fx: Fixtures, command: str, out: Path) -> list[str]:
    """A valid, tiny command line of ``command`` writing under ``out``."""
    ds, hcs = str(fx.dataset), str(fx.hcs)
    length = ["--road-length", str(fx_.ROAD_LENGTH_M)]
    bases = {
        "train": [
            "--recordings",
            ds,
            "--out",
            str(out / "m.npz"),
            "--hidden",
            "1",
            "--candidates",
            "2",
            "--quiet",
        ],
        "train-bc": ["--recordings", ds, "--out", str(out / "m.npz"), "--epochs", "2", "--quiet"],
        "train-rl": [
            "--algo",
            "ppo",
            "--timesteps",
            "64",
            "--out",
            str(out),
            "--eval-roads",
            "0",
            "--n-envs",
            "1",
            "--quiet",
        ],
        "rollout": [hcs, *length],
        "replay": [ds],
        "record": [
            "--driver",
            "stan",
            "--out",
            str(out / "ds"),
            *length,
            "--perturb",
            "0.01",
            "100",
            "--quiet",
        ],
        "drive": ["--driver", "robust", "--out", str(out / "ds"), *length],
        "similarity": [
            "--recordings",
            ds,
            "--out",
            str(out),
            "--codebook-size",
            "4",
            "--models",
            f"stan={hcs}",
            "--roads",
            "1",
            *length,
            "--quiet",
        ],
        "compare": ["--budget", "tiny", "--out", str(out), "--presets", "stan", "--rl-algos", "--quiet"],
        "demo": ["--out", str(out), "--drivers", "stan", "--quiet"],
        "check": [ds],
    }
    return [command, *bases[command]]


def cli_case(category: str, argv: list[str], bad: str, expected: str = REFUSE, **fields: object) -> Case:
    """A case running ``hcs-gym ARGV`` (timeout: :data:`TIMEOUTS_S`)."""
    command = argv[0]
    fields.setdefault("timeout_s", TIMEOUTS_S.get(command, TIMEOUT_S))
    return Case(category, f"hcs-gym {command}", bad, expected, argv=tuple(argv), **fields)  # type: ignore[arg-type]


def numeric_cases(fx: Fixtures) -> list[Case]:
    """Every bad value of every numeric option, on an otherwise valid command line."""
    cases = []
    for k, (command, option, kind, valid) in enumerate(NUMERIC_OPTIONS):
        for value in INT_BAD if kind == "int" else FLOAT_BAD:
            if value in valid:
                continue
            out = fx.root / "cli" / f"n{k:02d}-{value[:6]}"
            values = [value, "100"] if option == "--perturb" else [value]
            argv = [*base_argv(fx, command, out), *OPTION_CONTEXT.get((command, option), []), option, *values]
            shown = "10**30" if len(value) > 20 else value
            words = option.lstrip("-").split("-")
            names = (option, "_".join(words), " ".join(words))
            cases.append(cli_case(NUMERIC, argv, f"{option} {shown}", names=names, problems=NUMBER_WORDS))
    return cases


def path_cases(fx: Fixtures) -> list[Case]:
    """Inputs that are missing or of the wrong kind, outputs that cannot be written, per command."""
    missing = str(fx.root / "no-such-path")
    a_file, under_file = str(fx.a_file), str(fx.a_file / "out")
    cases = []

    def add(argv: list[str], bad: str, names: tuple[str, ...], **fields: object) -> None:
        cases.append(
            cli_case("CLI paths", argv, bad, names=names, problems=PATH_WORDS + FILE_WORDS, **fields)
        )

    outputs = {
        "train": ("--out", "m.npz", True),
        "train-bc": ("--out", "m.npz", True),
        "train-rl": ("--out", "", False),
        "record": ("--out", "", False),
        "drive": ("--out", "", False),
        "similarity": ("--out", "", False),
        "compare": ("--out", "", False),
        "demo": ("--out", "", False),
        "rollout": ("--record", "", False),
    }
    for k, (command, (option, leaf, is_file)) in enumerate(outputs.items()):
        base = base_argv(fx, command, fx.root / "cli" / f"p{k:02d}")
        for bad, target in (
            (
                "an unwritable output (in /sys)",
                str(UNWRITABLE / "out" / leaf) if leaf else str(UNWRITABLE / "out"),
            ),
            ("an output under a regular file", str(Path(under_file) / leaf) if leaf else under_file),
            (
                "a directory where a file is expected"
                if is_file
                else "a regular file where a directory is expected",
                str(fx.root) if is_file else a_file,
            ),
        ):
            add([*base, option, target], f"{option}: {bad}", (option, Path(target).name, UNWRITABLE.name))
    ins = [
        (
            ["train", "--recordings", missing, "--out", str(fx.root / "cli" / "i0.npz")],
            "--recordings missing",
        ),
        (["train", "--recordings", a_file, "--out", str(fx.root / "cli" / "i1.npz")], "--recordings a file"),
        ([*base_argv(fx, "train", fx.root / "cli" / "i2"), "--validation", missing], "--validation missing"),
        (
            ["train-bc", "--recordings", missing, "--out", str(fx.root / "cli" / "i3.npz")],
            "--recordings missing",
        ),
        (
            [*base_argv(fx, "train-bc", fx.root / "cli" / "i4"), "--match-model", missing],
            "--match-model missing",
        ),
        (["rollout", missing], "MODEL missing"),
        (["rollout", str(fx.root)], "MODEL a directory"),
        (["rollout", str(fx.bc)], "MODEL a BC model file"),
        (["replay", missing], "PATH missing"),
        (["replay", a_file], "PATH a file"),
        (["replay", str(fx.empty_dataset)], "a dataset with no episodes"),
        (["replay", str(fx.dataset), "--episode", "99"], "--episode 99 (the dataset has 2)"),
        (["check", missing], "DATASET missing"),
        (["check", a_file], "DATASET a file"),
        (
            ["similarity", "--recordings", missing, "--out", str(fx.root / "cli" / "i5")],
            "--recordings missing",
        ),
        ([*base_argv(fx, "similarity", fx.root / "cli" / "i6"), "--held-out", missing], "--held-out missing"),
        ([*base_argv(fx, "similarity", fx.root / "cli" / "i7"), "--models", missing], "--models missing"),
        (
            [*base_argv(fx, "compare", fx.root / "cli" / "i8"), "--recordings-dir", missing],
            "--recordings-dir missing",
        ),
        (
            [*base_argv(fx, "compare", fx.root / "cli" / "i9"), "--hcs-models", missing],
            "--hcs-models missing",
        ),
        (
            [*base_argv(fx, "compare", fx.root / "cli" / "i10"), "--rl-algos", "ppo", "--ppo", missing],
            "--ppo missing",
        ),
    ]
    for argv, bad in ins:
        add(
            argv,
            bad,
            ("no-such-path", fx.a_file.name, fx.root.name, fx.empty_dataset.name, fx.bc.name, "--episode"),
        )
    names = [
        (
            [*base_argv(fx, "record", fx.root / "cli" / "w0"), "--driver", "bogus"],
            "--driver bogus",
            ("bogus",),
        ),
        ([*base_argv(fx, "drive", fx.root / "cli" / "w1"), "--driver", "1bad"], "--driver '1bad'", ("1bad",)),
        (
            [*base_argv(fx, "compare", fx.root / "cli" / "w2"), "--presets", "bogus"],
            "--presets bogus",
            ("bogus",),
        ),
        (
            [*base_argv(fx, "compare", fx.root / "cli" / "w3"), "--rl-algos", "bogus"],
            "--rl-algos bogus",
            ("bogus",),
        ),
        (
            [*base_argv(fx, "demo", fx.root / "cli" / "w4"), "--drivers", "bogus"],
            "--drivers bogus",
            ("bogus",),
        ),
        (
            [*base_argv(fx, "demo", fx.root / "cli" / "w5"), "--drivers", "stan", "stan"],
            "--drivers stan stan",
            ("stan",),
        ),
        (
            [
                "similarity",
                "--recordings",
                str(fx.dataset),
                "--out",
                str(fx.root / "cli" / "w6"),
                "--roads",
                "2",
            ],
            "--roads without --models",
            ("--roads", "--models"),
        ),
    ]
    for argv, bad, words in names:
        cases.append(
            cli_case(
                "CLI paths",
                argv,
                bad,
                names=words,
                problems=("unknown", "must", "not", "invalid", "twice", "give", "choose", "of:"),
            )
        )
    # the log importer: its cases count as "not available" in a checkout without the command
    empty = fx.root / "empty.log"
    empty.write_bytes(b"")
    noise = fx_.garbage(fx.root / "noise.log")
    for log, bad in (
        (missing, "a missing log"),
        (str(empty), "an empty log"),
        (str(noise), "a log of random bytes"),
        (str(fx.dataset), "a dataset directory as the log"),
    ):
        add(
            [
                "import-log",
                "--format",
                "udacity",
                log,
                "--out",
                str(fx.root / "cli" / f"log-{Path(log).name}"),
            ],
            bad,
            (Path(log).name,),
            needs_command="import-log",
        )
    add(
        ["import-log", "--format", "udacity", str(noise), "--out", str(UNWRITABLE / "ds")],
        "--out unwritable (in /sys)",
        ("--out",),
        needs_command="import-log",
    )
    return cases
