"""The "model yourself" recipe on drivers it was not tuned on: completion, speed and sigma / ceiling.

For each driver of ``--drivers`` (the scripted presets by default; any driver
:func:`agents.drivers.make_driver` resolves: test and tuning drivers by name, ``MODULE:ATTRIBUTE``), an
HCS model is made by the recipe a person gets from ``hcs-gym model-me``: the control delay and steering
deadband read off the driver's demonstrations (:func:`agents.model_me.training.estimated_settings`, with
the state history that covers an uncertain delay), checked in closed loop against delay windows on the
roads of the driver's clean ``train`` runs unless read to the step, with ``--check-delay`` (model-me's
option; :func:`agents.model_me.training.choose_settings`), the command history n_c = 2 or 0 checked
the same way (:func:`agents.model_me.training.choose_command_history`; the checks run as Ray tasks),
then :func:`agents.model_me.training.personal_agent` (n_r = 15, tau = 1, at most 10 hidden units) -
no setting chosen per driver. The demonstrations are recorded as the presets' shipped ones are
(``recordings/make_recordings.py``: ``train`` 3 clean 2 km runs on roads 100-102, motor-noise seed 1;
``perturbed`` 1 run from rest on road 103 with the recipe's pulses; ``test`` 3 clean runs on roads
200-202, motor-noise seed 2) - the presets' shipped datasets themselves, other drivers' recorded under
``--out``. The model trains on ``train`` + ``perturbed``, for each ``--train-seeds``.

Figures per driver (means over the training seeds):

* completion on ``--roads`` unseen 2 km roads (random roads ``--road-seed`` ..., default 20 from 5000)
  and the mean speed of the completed episodes over the driver's own there (motor-noise seed 3);
  target for the test drivers: completion >= 90 %, speed within 10 %;
* sigma(driver's train runs, the model's rollouts on the test roads) / the ceiling sigma(train, test),
  one codebook fitted on every driver's recordings (the similarity study's settings);
* for the presets, the same with the known-delay recipe (:func:`agents.compare.recipes.preset_agent`,
  the preset's ``delay_steps``) on the same seeds; target: the estimated recipe's sigma / ceiling at
  most 0.05 below it. When the estimates equal the known settings the two models are the same fit.

    .venv/bin/python experiments/model_yourself.py [--drivers stan oliver] [--roads 20] [--train-seeds 0 1 2]
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.compare.recipes import preset_agent, shipped_demonstrations
from agents.compare.scoring import comparison_roads
from agents.drivers import driver_label, make_driver
from agents.imitation.demonstrations import steer_deadband
from agents.imitation.hcs import HCSAgent
from agents.model_me.training import (
    HISTORY,
    choose_command_history,
    choose_settings,
    estimated_settings,
    personal_agent,
)
from agents.scripted import PRESETS
from hcs_gym.distributed import map_tasks, ray_session
from hcs_gym.recording import DriverInfo, load, record_unless_complete
from hcs_gym.recording.shipped import SHIPPED_ROAD_LENGTH_M, SPLIT_RECIPES, shipped_dataset
from hcs_gym.reporting import (
    add_out_argument,
    add_roads_arguments,
    closed_loop,
    machine_line,
    markdown_table,
    script_parser,
)
from hcs_gym.similarity_study import drives_like, held_out_label, load_driver_runs, roll_out, similarity_table
from hcs_gym.similarity_study.table3 import study_groups

COMPLETION_TARGET = 0.9
SPEED_TOLERANCE = 0.1
SIGMA_MARGIN = 0.05
DRIVER_NOISE_SEED = 3
"""Motor-noise seed of the driver on the unseen roads (as ``experiments/hcs_fidelity.py``)."""


def datasets(spec: str, out: Path) -> dict[str, Path]:
    """split -> the dataset of driver ``spec`` (:func:`agents.drivers.make_driver`): the shipped ones
    of a preset, else recorded under ``out`` (reused)."""
    if spec in PRESETS:
        return {split: shipped_dataset(spec, split) for split in ("train", "perturbed", "test")}
    name = driver_label(spec)
    paths = {}
    for split_name, split in SPLIT_RECIPES.items():
        driver = make_driver(spec, split.noise_seed)
        paths[split_name] = record_unless_complete(
            driver,
            DriverInfo.of(driver, name, "scripted"),
            out / f"{name}-{split_name}-v0",
            n_episodes=split.episodes,
            road_seed=split.road_seed,
            road_length_m=SHIPPED_ROAD_LENGTH_M,
            perturbation=split.perturbation,
            env_kwargs=split.env_kwargs,
            progress=False,
        )
    return paths


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--drivers", nargs="+", default=list(PRESETS), metavar="NAME")
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--hidden", type=int, default=None, help="experiment: hidden units at most")
    parser.add_argument(
        "--check-delay",
        action="store_true",
        help="check an uncertain delay reading in closed loop against the windows (model-me's option)",
    )
    add_roads_arguments(parser)
    add_out_argument(parser, "runs/model_yourself", "where other drivers' demonstrations are recorded")
    args = parser.parse_args()
    start = time.perf_counter()
    print(f"at the start: {machine_line()}", flush=True)
    roads = comparison_roads(args.roads, args.road_seed, 2000.0)
    specs = {driver_label(spec): spec for spec in args.drivers}
    paths = {name: datasets(spec, args.out) for name, spec in specs.items()}
    references = load_driver_runs([p["train"] for p in paths.values()])
    held_out = load_driver_runs([p["test"] for p in paths.values()])
    models: dict[str, list[Any]] = {}
    closed: dict[tuple[str, str], list[tuple[float, float]]] = {}
    notes, driver_speed, chosen = [], {}, {}
    with ray_session():  # for the closed-loop checks
        for name in specs:
            clean = load(paths[name]["train"])
            demonstrations = clean + load(paths[name]["perturbed"])
            settings = estimated_settings(demonstrations)
            checked = []
            if args.check_delay:
                settings, checked = choose_settings(demonstrations, clean, settings, args.hidden, map_tasks)
                print(f"{name}: {'; '.join(settings.notes[-2:])}", flush=True)
            settings, _ = choose_command_history(
                demonstrations, clean, settings, args.hidden, map_tasks, checked=checked
            )
            print(f"{name}: {settings.notes[-1]}", flush=True)
            delay, deadband = settings.delay_steps, settings.deadband_rad
            chosen[name] = f"{delay}, {settings.state_history}, {settings.command_history}"
            _, driver_speed[name], _ = closed_loop(make_driver(specs[name], DRIVER_NOISE_SEED), roads)
            recipes = ["estimated"] + (["known"] if name in PRESETS else [])
            read = (delay, settings.state_history, settings.command_history, deadband)
            same = name in PRESETS and read == (
                PRESETS[name].delay_steps,
                HISTORY,
                HISTORY,
                steer_deadband(demonstrations),
            )
            known = f", known delay {PRESETS[name].delay_steps}" if name in PRESETS else ""
            notes.append(
                f"{name}: {settings.notes[0]}{known}; model delay {delay}, n_s {settings.state_history}, "
                f"n_c {settings.command_history}, deadband {deadband:.4f} rad"
                + (" (the known settings: one fit serves both recipes)" if same else "")
                + (f"; {settings.notes[-2]}" if args.check_delay else "")
                + f"; {settings.notes[-1]}"
            )
            for seed in args.train_seeds:
                fitted: dict[str, HCSAgent] = {}
                fitted["estimated"] = personal_agent(
                    delay, deadband, seed, args.hidden, settings.state_history, settings.command_history
                ).fit(demonstrations)
                if "known" in recipes:
                    overrides = {} if args.hidden is None else {"max_hidden_units": args.hidden}
                    fitted["known"] = (
                        fitted["estimated"]
                        if same
                        else preset_agent(name, seed, **overrides).fit(shipped_demonstrations(name))
                    )
                scored: dict[int, tuple[list[Any], tuple[float, float]]] = {}  # one fit serving both recipes
                for recipe, agent in fitted.items():
                    label = f"{name}'s HCS model ({recipe} delay, seed {seed})"
                    if id(agent) not in scored:
                        runs = roll_out(agent, drives_like(held_out[name]), name, label, progress=False)
                        scored[id(agent)] = runs, closed_loop(agent, roads)[:2]
                    models[label], (completion, speed) = scored[id(agent)]
                    closed.setdefault((name, recipe), []).append((completion, speed))
                    print(f"{label}: completion {completion:.0%}, speed {speed:.2f} m/s", flush=True)
    groups, recorded = study_groups(references, held_out)
    matrix = similarity_table({**groups, **models}, recorded)
    labels = list(matrix.labels)
    sigma = np.asarray(matrix.sigma)

    def cell(row: str, column: str) -> float:
        return float(sigma[labels.index(row), labels.index(column)])

    rows, verdicts = [], []
    for (name, recipe), figures in closed.items():
        ceiling = cell(name, held_out_label(name))
        ratios = [
            cell(name, f"{name}'s HCS model ({recipe} delay, seed {s})") / ceiling for s in args.train_seeds
        ]
        completion = float(np.mean([c for c, _ in figures]))
        speed_ratio = float(np.nanmean([s for _, s in figures])) / driver_speed[name]
        per_seed = ", ".join(f"{r:.2f}" for r in ratios)
        ratio = f"{np.mean(ratios):.2f} ({per_seed})"
        used = chosen[name] if recipe == "estimated" else f"{PRESETS[name].delay_steps}, {HISTORY}, {HISTORY}"
        rows.append([name, recipe, used, f"{completion:.0%}", f"{speed_ratio:.3f}", ratio, f"{ceiling:.3f}"])
        if recipe == "known":
            estimated = float(
                np.mean(
                    [
                        cell(name, f"{name}'s HCS model (estimated delay, seed {s})") / ceiling
                        for s in args.train_seeds
                    ]
                )
            )
            passed = estimated >= np.mean(ratios) - SIGMA_MARGIN
            verdicts.append(
                f"{name}: sigma/ceiling estimated {estimated:.2f} vs known {np.mean(ratios):.2f} "
                f"(>= known - {SIGMA_MARGIN}): {'pass' if passed else 'FAIL'}"
            )
        elif name not in PRESETS:
            passed = completion >= COMPLETION_TARGET and abs(speed_ratio - 1.0) <= SPEED_TOLERANCE
            verdicts.append(
                f"{name}: completion {completion:.0%} (>= 90 %), speed / driver's "
                f"{speed_ratio:.3f} (within 10 %): {'pass' if passed else 'FAIL'}"
            )
    print(
        f"\nmodel yourself: {args.roads} unseen 2 km roads (random roads {args.road_seed}..), "
        f"training seeds {args.train_seeds}, study seed 0; {time.perf_counter() - start:.0f} s"
    )
    print(f"at the end: {machine_line()}")
    print("\n".join(notes))
    columns = [
        "driver",
        "recipe",
        "delay, n_s, n_c",
        "completion",
        "speed / driver's",
        "sigma / ceiling (per seed)",
        "ceiling",
    ]
    print(markdown_table(rows, columns))
    print("\n".join(verdicts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
