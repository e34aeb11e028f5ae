"""The HCS model's pedal outputs per preset: completion on unseen roads, sigma / ceiling, per training seed.

For every preset of ``--presets`` (default oliver - the on/off pedal -, tim and stan) and every
pedal output of :data:`agents.imitation.pedal.PEDAL_OUTPUTS`, the preset's HCS model is made by the
one recipe (:func:`agents.compare.recipes.preset_agent` with ``pedal_output``, trained on
:func:`agents.compare.recipes.shipped_demonstrations`) for each training seed (``--train-seeds``,
default 0 1 2, for oliver; the presets with a continuous pedal get one mode, their models are the
continuous one's, and are trained with ``--other-seeds``, default 0). The network does not depend
on the pedal output, so it is trained once per preset and seed and each output fitted on it
(:meth:`agents.imitation.hcs.HCSAgent.with_pedal_output`: the same agent as ``fit`` gives). Then:

* **completion**: :func:`hcs_gym.reporting.closed_loop` on ``--roads`` unseen 2 km roads (random roads
  ``--road-seed`` ..., default 20 roads from 5000), and the completed episodes' mean speed;
* **sigma**: as ``experiments/hcs_fidelity.py``: the models' rollouts on the three unseen test roads
  (:func:`hcs_gym.similarity_study.model_rollouts`, 200-202) scored by
  :func:`hcs_gym.similarity_study.run_study` against every preset's shipped training (references)
  and test (held-out) recordings: sigma(driver, own model) over the ceiling sigma(train, test);
* **pedal**: the modes read off the training targets and the share of the rollouts' decisions that
  change P_f by more than 1000 N (the pedal's jumps; the driver's own share beside it).

``--dwell-percentiles P ...`` runs instead the sweep that chose the pulses' dwell rule
(:data:`agents.imitation.pedal.DWELL_PERCENTILE`): oliver's pulses with the dwell at each
percentile of his mode holds, on tuning roads (``--road-seed 6000``), completion and P_f jumps.

    .venv/bin/python experiments/pedal_output.py [--presets oliver] [--train-seeds 0 1 2] [--roads 20]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import time

import numpy as np

from agents.compare.recipes import preset_agent, preset_representation, shipped_demonstrations
from agents.compare.scoring import comparison_roads
from agents.imitation.demonstrations import load_episodes, training_set
from agents.imitation.hcs import HCSAgent
from agents.imitation.pedal import LEVEL_GAP_N, PEDAL_OUTPUTS, band_of, mode_holds
from agents.scripted import PRESETS
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.reporting import add_roads_arguments, closed_loop, machine_line, markdown_table, script_parser
from hcs_gym.similarity_study import load_driver_runs, model_rollouts, random_drives, roll_out, run_study
from hcs_gym.similarity_study.runs import RunGroups

JUMP_N = LEVEL_GAP_N
"""A change of P_f larger than this (N) between steps counts as a pedal jump."""


def jump_share(forces_n: list[np.ndarray]) -> float:
    """Share of the steps whose P_f changes by more than :data:`JUMP_N`, over some runs' forces (N)."""
    changes = np.concatenate([np.abs(np.diff(f)) for f in forces_n])
    return float(np.mean(changes > JUMP_N))


def spread(values: list[float], fmt: str) -> str:
    """Values per seed, and their minimum when there are several."""
    text = " / ".join(format(v, fmt) for v in values)
    return f"{text} (min {format(min(values), fmt)})" if len(values) > 1 else text


def dwell_sweep(args: argparse.Namespace, references: RunGroups) -> list[list[str]]:
    """How the pulses' dwell rule was chosen: oliver's pulses with the dwell at each of
    ``--dwell-percentiles`` of his mode holds, per training seed, on the ``--roads`` roads from
    ``--road-seed`` (tuning roads, not the reported ones): completion and P_f jumps per step."""
    demonstrations = shipped_demonstrations("oliver")
    _, y = training_set(preset_representation("oliver"), load_episodes(demonstrations))
    drives = random_drives(args.roads, args.road_seed, 2000.0, references["oliver"][0].env_kwargs)
    rows = []
    for seed in args.train_seeds:
        network = preset_agent("oliver", seed).fit(demonstrations)
        pulses = network.with_pedal_output("pulses", demonstrations)
        holds = mode_holds(band_of(pulses.pedal_.bands, y[:, 1]))
        for percentile in [None, *args.dwell_percentiles]:
            agent = network
            if percentile is not None:
                dwell = max(float(np.percentile(holds, percentile)) / network.representation.tau, 1.0)
                agent = copy.copy(pulses)
                agent.pedal_ = dataclasses.replace(pulses.pedal_, dwell=dwell)
            runs = roll_out(agent, drives, "oliver", "oliver's HCS model", progress=False)
            completion = np.mean([run.end_reason == "road_end" for run in runs])
            what = (
                "continuous"
                if percentile is None
                else f"pulses, dwell {percentile:g}th percentile = {dwell:g}"
            )
            rows.append(
                [seed, what, f"{completion:.0%}", f"{jump_share([r.trajectory[:, -1] for r in runs]):.1%}"]
            )
            print(rows[-1], flush=True)
    return rows


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--presets", nargs="+", default=["oliver", "tim", "stan"], choices=list(PRESETS))
    parser.add_argument("--outputs", nargs="+", default=list(PEDAL_OUTPUTS), choices=list(PEDAL_OUTPUTS))
    parser.add_argument("--train-seeds", nargs="+", type=int, default=[0, 1, 2], help="on/off pedal presets")
    parser.add_argument("--other-seeds", nargs="+", type=int, default=[0], help="continuous pedal presets")
    parser.add_argument("--dwell-percentiles", nargs="+", type=float, help="instead: the pulses' dwell sweep")
    add_roads_arguments(parser)
    args = parser.parse_args()
    start = time.perf_counter()
    machine = machine_line()
    roads = comparison_roads(args.roads, args.road_seed, 2000.0)
    references = load_driver_runs([shipped_dataset(d, "train") for d in PRESETS])
    if args.dwell_percentiles:
        rows = dwell_sweep(args, references)
        print(f"\noliver's pulses by dwell: {args.roads} roads from {args.road_seed}; "
              f"{time.perf_counter() - start:.0f} s\nat the start: {machine}")  # fmt: skip
        print(markdown_table(rows, ["seed", "pedal output", "completion", "P_f jumps per step"]))
        return 0
    held_out = load_driver_runs([shipped_dataset(d, "test") for d in PRESETS])
    seeds = {n: args.train_seeds if PRESETS[n].pedal == "on_off" else args.other_seeds for n in args.presets}
    figures: dict[tuple[str, str], dict[str, list]] = {}
    notes: list[str] = []
    for seed in sorted({s for n in args.presets for s in seeds[n]}):
        networks: dict[str, HCSAgent] = {}
        for name in [n for n in args.presets if seed in seeds[n]]:
            fit_start = time.perf_counter()
            networks[name] = preset_agent(name, seed).fit(shipped_demonstrations(name))
            fit_s = time.perf_counter() - fit_start
            notes.append(f"{name} seed {seed}: {networks[name].describe()}; fit {fit_s:.1f} s")
        for output in args.outputs:
            models = {name: agent.with_pedal_output(output, shipped_demonstrations(name))
                      for name, agent in networks.items()}  # fmt: skip
            for name, agent in models.items():
                completion, speed, _ = closed_loop(agent, roads)
                entry = figures.setdefault(
                    (name, output), {"completion": [], "speed": [], "sigma": [], "jumps": []}
                )
                entry["completion"].append(completion)
                entry["speed"].append(speed)
                entry["modes"] = 1 if agent.pedal_ is None else agent.pedal_.n_modes
                print(f"{name} seed {seed} {output}: completion {completion:.0%}", flush=True)
            rollouts = model_rollouts(models, references, held_out, progress=False)
            result = run_study(references, held_out, rollouts)
            for row in result.fidelity.rows():
                if row["driver"] in models:
                    entry = figures[(row["driver"], output)]
                    entry["sigma"].append(row["own_model_sigma"] / row["ceiling_sigma"])
                    entry["jumps"].append(
                        jump_share([run.trajectory[:, -1] for run in rollouts[row["driver"]]])
                    )
    rows = []
    for (name, output), entry in figures.items():
        driver = [run.trajectory[:, -1] for run in held_out[name]]
        rows.append([
            name, output, entry["modes"], spread(entry["completion"], ".0%"), spread(entry["sigma"], ".2f"),
            f"{np.nanmean(entry['speed']):.1f}", f"{np.mean(entry['jumps']):.1%} ({jump_share(driver):.1%})",
        ])  # fmt: skip
    print()
    print(
        f"Pedal outputs: {args.roads} unseen 2 km roads (random roads {args.road_seed}..), sigma on the "
        f"test roads 200-202, study seed 0; {time.perf_counter() - start:.0f} s\nat the start: {machine}"
    )
    print("\n".join(notes))
    columns = ["driver", "pedal output", "modes", "completion per seed", "sigma / ceiling per seed",
               "mean speed m/s", "P_f jumps (driver's)"]  # fmt: skip
    print(markdown_table(rows, columns))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
