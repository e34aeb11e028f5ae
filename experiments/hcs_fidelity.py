"""The HCS models' fidelity figures for the five scripted presets: one table, true values, pass/fail.

For every preset of :mod:`agents.scripted`, its HCS model is made by the one recipe
(:mod:`agents.compare.recipes`: ``preset_agent`` trained on ``shipped_demonstrations`` - the shipped
clean runs on roads 100-102 and the perturbed run from rest on road 103; n_s = n_c = 2, tau = 1,
delay = the driver's control delay, 10 hidden units at most, the steering deadband
:func:`agents.imitation.demonstrations.steer_deadband` reads off the demonstrations). The delay is the
one :func:`agents.imitation.estimation.estimate_delay` reads off the demonstrations (the article's
"determined experimentally"); the notes show it beside the preset's true ``delay_steps``. Then:

* **completion / speed**: :func:`hcs_gym.evaluation.evaluate` on ``--roads`` unseen generated 2 km
  roads (random roads ``--road-seed`` ...; default 20 roads from 5000): share of ``road_end``
  (target >= 90 %) and mean speed of the completed episodes over the driver's own on the same roads
  (the preset with motor-noise seed 3; target within 10 %);
* **sigma**: :func:`hcs_gym.similarity_study.run_study` with every model's rollouts on the three
  unseen test roads (200-202, the held-out recordings' roads and start speed): the ceiling is sigma
  between the driver's two independent recorded sets (``<preset>-train-v0`` against
  ``<preset>-test-v0``), the own-model figure sigma(driver, own model) / ceiling (target >= 0.9),
  the cross figure the highest sigma(driver, another driver's model) (target <= 0.1), beside it the
  highest sigma between the driver's recordings and another *driver's* recordings - what a perfect
  model of that other driver would score, i.e. the floor of the cross figure;
* **classification**: the 15 held-out runs (5 drivers x 3 unseen roads) by sigma (target 100 %) and
  by the Bayes classifiers on aggregate statistics (reported), over all five drivers and over the
  matched pair tom/tim alone.

Seeds: training ``--train-seed`` (default 0), study codebook / HMM seed 0, roads as above. Options
``--history N`` (n_s = n_c = N) and ``--hidden N`` override the recipe for experiments.

    .venv/bin/python experiments/hcs_fidelity.py [--presets stan oliver] [--roads 20] [--train-seed 0]
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from agents.compare.recipes import preset_agent, preset_delay, preset_representation, shipped_demonstrations
from agents.compare.scoring import comparison_roads
from agents.imitation.hcs import HCSAgent
from agents.scripted import PRESETS, HumanLikeDriver, preset
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.reporting import (
    add_presets_argument,
    add_roads_arguments,
    closed_loop,
    machine_line,
    markdown_table,
    script_parser,
)
from hcs_gym.similarity_study import (
    Classification,
    load_driver_runs,
    model_label,
    model_rollouts,
    run_study,
)

COMPLETION_TARGET = 0.9
SPEED_TOLERANCE = 0.1
OWN_MODEL_TARGET = 0.9
OTHER_MODEL_TARGET = 0.1
DRIVER_NOISE_SEED = 3


def train(name: str, seed: int, history: int | None, hidden: int | None) -> tuple[HCSAgent, float]:
    """The recipe's model of ``name`` (with the experiment overrides), fitted; and its fit time (s)."""
    overrides = {} if hidden is None else {"max_hidden_units": hidden}
    representation = preset_representation(name)
    if history is not None:
        representation = dataclasses.replace(representation, n_s=history, n_c=history)
    agent = preset_agent(name, random_state=seed, representation=representation, **overrides)
    start = time.perf_counter()
    agent.fit(shipped_demonstrations(name))
    return agent, time.perf_counter() - start


def noise_free(name: str) -> HumanLikeDriver:
    """The preset's own strategy without motor noise: the best a deterministic model of it can do."""
    params = dataclasses.replace(PRESETS[name], steer_noise_rad=0.0, force_noise_n=0.0)
    return HumanLikeDriver(params, seed=DRIVER_NOISE_SEED)


def mark(passed: bool | None) -> str:
    return "-" if passed is None else ("pass" if passed else "FAIL")


def classification_rows(classifications: tuple[Classification, ...], scope: str) -> list[list[str]]:
    """One row per classifier: the sigma one has the 100 % target, the Bayes ones are reported."""
    rows = []
    for c in classifications:
        correct = int(np.sum(c.correct))
        target = "100 %" if c.key == "similarity" else "(reported)"
        passed = c.accuracy == 1.0 if c.key == "similarity" else None
        rows.append([f"classification, {c.key}", scope, f"{correct}/{len(c.runs)} = {c.accuracy:.0%}", target,
                     mark(passed)])  # fmt: skip
    return rows


def main() -> int:
    parser = script_parser(__doc__)
    add_presets_argument(parser, PRESETS)
    add_roads_arguments(parser)
    parser.add_argument("--train-seed", type=int, default=0, help="random_state of training (default 0)")
    parser.add_argument("--history", type=int, default=None, help="experiment: n_s = n_c = N")
    parser.add_argument("--hidden", type=int, default=None, help="experiment: hidden units at most")
    args = parser.parse_args()
    roads = comparison_roads(args.roads, args.road_seed, 2000.0)
    machine = machine_line()
    models: dict[str, HCSAgent] = {}
    rows: list[list[str]] = []
    notes: list[str] = []
    for name in args.presets:
        agent, fit_s = train(name, args.train_seed, args.history, args.hidden)
        models[name] = agent
        rep = agent.representation
        delay = preset_delay(name)
        _, driver_speed, _ = closed_loop(preset(name, seed=DRIVER_NOISE_SEED), roads)
        completion, speed, _ = closed_loop(agent, roads)
        ratio = speed / driver_speed
        notes.append(
            f"{name}: n_s={rep.n_s} n_c={rep.n_c} n_r={rep.n_r} tau={rep.tau} delay={rep.delay} "
            f"(delay_steps {PRESETS[name].delay_steps}; estimated {delay.steps} "
            f"+/- {delay.uncertainty_steps:.1f}, {delay.method}), "
            f"steering deadband {agent.steer_deadband_rad_:.4f} rad, "
            f"{agent.regressor_.n_hidden_units_} hidden units, fit {fit_s:.1f} s"
        )
        rows.append(["completion, unseen 2 km roads", name, f"{completion:.0%}", ">= 90 %",
                     mark(completion >= COMPLETION_TARGET)])  # fmt: skip
        rows.append(["mean speed / driver's", name, f"{speed:.2f} / {driver_speed:.2f} = {ratio:.3f}",
                     "0.9 .. 1.1", mark(bool(abs(ratio - 1.0) <= SPEED_TOLERANCE))])  # fmt: skip
        print(rows[-2], rows[-1], flush=True)
    references = load_driver_runs([shipped_dataset(d, "train") for d in PRESETS])
    held_out = load_driver_runs([shipped_dataset(d, "test") for d in PRESETS])
    rollouts = model_rollouts(models, references, held_out, progress=False)
    result = run_study(references, held_out, rollouts)
    oracle = run_study(
        references,
        held_out,
        model_rollouts({n: noise_free(n) for n in models}, references, held_out, progress=False),
    )
    whose = {model_label(d): d for d in models}
    for fidelity, best in zip(result.fidelity.rows(), oracle.fidelity.rows(), strict=True):
        name = fidelity["driver"]
        if name in models:
            own, ceiling = fidelity["own_model_sigma"], fidelity["ceiling_sigma"]
            rows.append(["sigma(driver, own model) / ceiling", name,
                         f"{own:.3f} / {ceiling:.3f} = {own / ceiling:.2f} (noise-free driver: "
                         f"{best['own_over_ceiling']:.2f})", ">= 0.9",
                         mark(own / ceiling >= OWN_MODEL_TARGET)])  # fmt: skip
        other = fidelity["max_other_model_sigma"]
        if np.isfinite(other):
            rows.append(["max sigma(driver, other driver's model)", name,
                         f"{other:.3f} ({fidelity['closest_other_model']}); noise-free drivers: "
                         f"{best['max_other_model_sigma']:.3f} ({whose[best['closest_other_model']]})",
                         "<= 0.1", mark(other <= OTHER_MODEL_TARGET)])  # fmt: skip
    rows += classification_rows(result.classifications, "5 drivers x 3 roads")
    first, second = result.pair
    rows += classification_rows(result.pair_classifications, f"{first}/{second} runs")
    print()
    print(
        f"HCS fidelity: {args.roads} unseen 2 km roads (random roads {args.road_seed}..), training seed "
        f"{args.train_seed}, study seed 0\nat the start: {machine}"
    )
    print("\n".join(notes))
    print(markdown_table(rows, ["figure", "driver", "value", "target", "result"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
