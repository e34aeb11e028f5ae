"""Command-line cases of ``robustness.py`` over files: outputs that already hold the
user's files (nothing may be lost; a refused recording leaves no empty dataset), damaged datasets
given to the commands that read them, damaged model files given to the commands that load them."""

from __future__ import annotations

from pathlib import Path

import robustness_fixtures as fx_
from robustness_cases import ACCEPT, NUMBER_WORDS, Case
from robustness_cli import base_argv, cli_case
from robustness_datasets import CLI_DAMAGES, DAMAGES
from robustness_fixtures import Fixtures
from robustness_models import DamagedModel


def existing_output_cases(fx: Fixtures) -> list[Case]:
    """Commands pointed at outputs that already hold the user's files: nothing may be lost, and a
    refused recording leaves no empty dataset behind."""
    root = fx.root / "kept"
    cases = []

    def user_dir(name: str) -> Path:
        path = root / name
        path.mkdir(parents=True)
        (path / "thesis.tex").write_text("the user's own file\n")
        return path

    dataset = fx_.copied(fx.dataset, root / "record-existing-v0")
    cases.append(
        cli_case(
            "CLI paths",
            ["record", "--driver", "stan", "--out", str(dataset), "--road-length", "300", "--quiet"],
            "--out an existing dataset, no --append/--overwrite",
            names=("--append", "--overwrite", dataset.name),
            problems=("exists", "already"),
            guard=(dataset,),
        )
    )
    for flag in ([], ["--overwrite"], ["--append"]):
        target = user_dir(f"user-dir{''.join(flag)}")
        cases.append(
            cli_case(
                "CLI paths",
                [
                    "record",
                    "--driver",
                    "stan",
                    "--out",
                    str(target),
                    "--road-length",
                    "300",
                    "--quiet",
                    *flag,
                ],
                f"--out a directory of the user's files {' '.join(flag)}".strip(),
                names=(target.name,),
                problems=("not a dataset", "exists", "refus"),
                guard=(target,),
            )
        )
    kept = fx_.copied(fx.dataset, root / "overwrite-bad-length-v0")
    cases.append(
        cli_case(
            "CLI paths",
            [
                "record",
                "--driver",
                "stan",
                "--out",
                str(kept),
                "--overwrite",
                "--road-length",
                "50",
                "--quiet",
            ],
            "--overwrite with --road-length 50: the old dataset must survive",
            names=("--road-length",),
            problems=NUMBER_WORDS,
            guard=(kept,),
        )
    )
    for k, (option, value) in enumerate(
        (
            ("--road-length", "50"),
            ("--road-length", "nan"),
            ("--road-seed", "-1"),
            ("--road-seed", str(2**63 - 1)),
        )
    ):
        out = root / f"never-made-{k}-v0"
        extra = ["--episodes", "2"] if value == str(2**63 - 1) else []
        cases.append(
            cli_case(
                "CLI paths",
                ["record", "--driver", "stan", "--out", str(out), option, value, *extra, "--quiet"],
                f"{option} {value}{' --episodes 2' if extra else ''}: no empty dataset left",
                names=(option,),
                problems=NUMBER_WORDS,
                absent=(out,),
            )
        )
    notes = fx_.copied(fx.dataset, root / "overwrite-notes-v0")
    (notes / "NOTES.txt").write_text("the user's notes beside the data\n")
    cases.append(
        cli_case(
            "CLI paths",
            [
                "record",
                "--driver",
                "stan",
                "--out",
                str(notes),
                "--overwrite",
                "--road-length",
                "300",
                "--quiet",
            ],
            "--overwrite a dataset holding the user's NOTES.txt",
            ACCEPT,
            guard=(notes / "NOTES.txt",),
        )
    )
    rollout_ds = fx_.copied(fx.dataset, root / "rollout-existing-v0")
    cases.append(
        cli_case(
            "CLI paths",
            ["rollout", str(fx.hcs), "--record", str(rollout_ds), "--road-length", "300"],
            "--record an existing dataset, no --append/--overwrite",
            names=("--append", "--overwrite", rollout_ds.name),
            problems=("exists", "already"),
            guard=(rollout_ds,),
        )
    )
    model = fx_.copied(fx.hcs, root / "model-kept.npz")
    cases.append(
        cli_case(
            "CLI paths",
            ["train", "--recordings", str(fx.empty_dataset), "--out", str(model), "--quiet"],
            "--out an existing model, --recordings without episodes",
            names=(fx.empty_dataset.name, "episodes"),
            problems=("no episode", "empty"),
            guard=(model,),
        )
    )
    bc_model = fx_.copied(fx.bc, root / "bc-kept.npz")
    cases.append(
        cli_case(
            "CLI paths",
            ["train-bc", "--recordings", str(fx.dataset), "--out", str(bc_model), "--epochs", "0", "--quiet"],
            "--out an existing model, --epochs 0",
            names=("--epochs", "epochs"),
            problems=NUMBER_WORDS,
            guard=(bc_model,),
        )
    )
    policy = fx_.copied(fx.ppo, root / "ppo-kept")
    cases.append(
        cli_case(
            "CLI paths",
            [*base_argv(fx, "train-rl", policy)],
            "--out a directory holding a policy, no --overwrite",
            names=(policy.name, "--overwrite", "overwrite"),
            problems=("already", "exists", "holds"),
            guard=(policy,),
        )
    )
    return cases


def damaged_input_cases(fx: Fixtures, damaged: dict[str, Path], models: list[DamagedModel]) -> list[Case]:
    """Damaged datasets given to check, replay, train and similarity; damaged models to rollout,
    train-bc --match-model, similarity --models and compare."""
    by_name = {d.name: d for d in DAMAGES}
    cases = []
    for k, name in enumerate(CLI_DAMAGES):
        damage, path = by_name[name], str(damaged[name])
        words = {"names": (*damage.names, Path(path).name), "problems": damage.problems}
        if damage.level == "episode":
            cases.append(
                cli_case(
                    "recordings", ["check", path], name, ACCEPT, accept_check=_check_reports(damage.names)
                )
            )
        else:
            cases.append(cli_case("recordings", ["check", path], name, **words))
        cases.append(cli_case("recordings", ["replay", path], name, **words))
        out = fx.root / "cli" / f"r{k:02d}"
        cases.append(
            cli_case(
                "recordings",
                ["train", "--recordings", path, "--out", str(out / "m.npz"), "--hidden", "1", "--quiet"],
                name,
                **words,
            )
        )
        cases.append(
            cli_case(
                "recordings",
                ["similarity", "--recordings", path, "--out", str(out), "--codebook-size", "4", "--quiet"],
                name,
                **words,
            )
        )
    cases.append(
        cli_case(
            "similarity inputs",
            [
                "similarity",
                "--recordings",
                str(fx.dataset),
                str(fx.dataset_ar2),
                "--out",
                str(fx.root / "cli" / "rate"),
                "--quiet",
            ],
            "datasets of two sample rates",
            names=(fx.dataset_ar2.name,),
            problems=("step", "period", "differ", "dt"),
        )
    )
    hcs_models = [m for m in models if m.kind == "hcs"]
    for m in hcs_models:
        cases.append(
            cli_case(
                "model files",
                ["rollout", str(m.path), "--road-length", "300"],
                m.damage,
                names=m.names,
                problems=m.problems,
            )
        )
    for k, m in enumerate(
        hcs_models[:1] + [m for m in hcs_models if m.damage.startswith(("header delay", "NaN"))]
    ):
        out = fx.root / "cli" / f"mm{k}"
        cases.append(
            cli_case(
                "model files",
                [*base_argv(fx, "train-bc", out), "--match-model", str(m.path)],
                m.damage,
                names=m.names,
                problems=m.problems,
            )
        )
        cases.append(
            cli_case(
                "model files",
                [*base_argv(fx, "similarity", out), "--models", f"stan={m.path}"],
                m.damage,
                names=m.names,
                problems=m.problems,
            )
        )
    given = [("--hcs-models", m) for m in hcs_models if m.damage.startswith("header delay")]
    given += [("--bc-models", m) for m in models if m.kind == "bc" and m.damage.startswith("header hidden")]
    given += [
        ("--ppo", m)
        for m in models
        if m.kind == "ppo" and m.damage.startswith(("SB3-zip", "policy.npz header", "policy.npz trunc"))
    ]
    for k, (option, m) in enumerate(given):
        spec = str(m.path) if option == "--ppo" else f"stan={m.path}"
        rl = ["--rl-algos", "ppo"] if option == "--ppo" else []
        argv = [*base_argv(fx, "compare", fx.root / "cli" / f"cmp{k}"), *rl, option, spec]
        cases.append(
            cli_case("model files", argv, m.damage, names=m.names, problems=m.problems, marker=m.marker)
        )
    return cases


def _check_reports(names: tuple[str, ...]) -> object:
    def check(result: object) -> str | None:
        code, output = result  # type: ignore[misc]
        if code != 1:
            return f"exit {code}, expected 1 (a damaged episode)"
        lines = [line for line in output.lower().splitlines() if "damaged" in line]
        if not any(any(n.lower() in line for n in names) for line in lines):
            return f"no DAMAGED line names {names}"
        return None

    return check
