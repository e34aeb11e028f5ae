"""SPSA skill optimisation of a stable HCS model: J, completion, speed, Fig. 9 and sigma, before and after.

The article's "Future Work": a stable HCS model is optimised for a skill criterion by SPSA. Here the
model is a preset's (:mod:`agents.compare.recipes`: ``preset_agent`` trained on
``shipped_demonstrations``, training seed ``--train-seed``), the criterion the ``energy`` index
(:mod:`agents.skill.index`: energy per km + penalties for failed roads and for lateral acceleration
above 4 m/s^2), the search :func:`agents.skill.optimise.optimise_skill` (``--iterations``, q = 2,
the ``--scope`` weights, SPSA seed ``--seed``) on the default training roads (random roads from 6000;
:data:`~agents.skill.optimise.N_TRAINING_ROADS` of
:data:`~agents.skill.optimise.TRAINING_ROAD_LENGTH_M`); the defaults were chosen on the selection roads
7000-7019 by ``experiments/skill_tuning.py``. Figures, on the 20 unseen 2 km roads 5000-5019 (the
stability gate's), driven once the defaults were chosen:

* J improves by >= 15 %, completion stays >= the original's, and the mean speed of the completed
  episodes (:func:`hcs_gym.reporting.closed_loop`'s figure) stays >= 95 % of the original's;
* the Fig. 9 stability maps (:func:`hcs_gym.evaluation.stability_profile`) of both models, PNG;
* sigma(driver, model) / ceiling of both models (:func:`hcs_gym.similarity_study.run_study` with the
  preset's shipped recordings, as ``experiments/hcs_fidelity.py``): the cost in human-likeness.

    .venv/bin/python experiments/skill_optimisation.py [--preset stan] [--iterations N] [--out DIR]
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from agents.compare.recipes import preset_agent, shipped_demonstrations
from agents.imitation.hcs import HCSAgent
from agents.scripted import PRESETS
from agents.skill.gate import check_stable, completed_speed, completion, unseen_roads
from agents.skill.index import skill_index
from agents.skill.optimise import (
    DEFAULT_ITERATIONS,
    DEFAULT_SCOPE,
    N_TRAINING_ROADS,
    SCOPES,
    SPEED_RATIO,
    TRAINING_ROAD_LENGTH_M,
    TRAINING_ROAD_SEED,
    optimise_skill,
)
from agents.skill.rollouts import drive_models, episodes_on
from hcs_gym.evaluation import stability_profile
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.reporting import add_out_argument, machine_line, markdown_table, script_parser
from hcs_gym.similarity_study import load_driver_runs, model_rollouts, run_study

IMPROVEMENT_TARGET = 0.15
RADII_M = (20.0, 30.0, 50.0, 75.0, 100.0, 150.0, 200.0)
SPEEDS_MPS = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0)


def sigma_over_ceiling(name: str, model: HCSAgent) -> tuple[float, float]:
    """sigma(driver, model) and the ceiling sigma(driver's recordings, its held-out recordings)."""
    references = load_driver_runs([shipped_dataset(name, "train")])
    held_out = load_driver_runs([shipped_dataset(name, "test")])
    rollouts = model_rollouts({name: model}, references, held_out, progress=False)
    fidelity = run_study(references, held_out, rollouts).fidelity.rows()[0]
    return fidelity["own_model_sigma"], fidelity["ceiling_sigma"]


def mark(passed: bool) -> str:
    return "pass" if passed else "FAIL"


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--preset", default="stan", choices=list(PRESETS), help="whose model (default stan)")
    parser.add_argument(
        "--iterations",
        type=int,
        default=DEFAULT_ITERATIONS,
        help=f"SPSA iterations (default {DEFAULT_ITERATIONS})",
    )
    parser.add_argument(
        "--scope", default=DEFAULT_SCOPE, choices=SCOPES, help=f"weights (default {DEFAULT_SCOPE})"
    )
    parser.add_argument("--seed", type=int, default=0, help="SPSA seed (default 0)")
    parser.add_argument("--train-seed", type=int, default=0, help="random_state of training (default 0)")
    add_out_argument(parser, "runs/skill_optimisation")
    args = parser.parse_args()
    started = time.perf_counter()
    machine = machine_line()
    args.out.mkdir(parents=True, exist_ok=True)
    index = skill_index("energy")
    original = preset_agent(args.preset, random_state=args.train_seed).fit(
        shipped_demonstrations(args.preset)
    )
    fit_s = time.perf_counter() - started
    before = check_stable(original, f"{args.preset}'s HCS model")
    progress: list[str] = []

    def on_iteration(k: int, result: Any) -> None:
        if k % 10 == 9 and result.iterate_value(k) is not None:
            progress.append(f"iteration {k + 1}: the iterate's y {result.iterate_value(k):.1f} on its roads")
            print(progress[-1], flush=True)

    spsa_start = time.perf_counter()
    result = optimise_skill(
        original,
        index,
        iterations=args.iterations,
        seed=args.seed,
        scope=args.scope,
        on_iteration=on_iteration,
    )
    spsa_s = time.perf_counter() - spsa_start
    optimised = result.model
    original.save(args.out / f"{args.preset}.npz")
    optimised.save(args.out / f"{args.preset}-energy.npz")
    after = drive_models([optimised], episodes_on(unseen_roads()))[0]
    J0, J1 = index(before), index(after)
    improvement = 1.0 - J1 / J0
    speed0, speed1 = completed_speed(before), completed_speed(after)
    c0, c1 = completion(before), completion(after)
    profiles = {}
    for label, model in (("original", original), ("optimised", optimised)):
        profiles[label] = stability_profile(
            model,
            RADII_M,
            SPEEDS_MPS,
            png_path=args.out / f"stability_{label}.png",
            title=f"{args.preset}'s HCS model, {label}: s-curve completed",
            progress=False,
        )
    sigma0, ceiling = sigma_over_ceiling(args.preset, original)
    sigma1, _ = sigma_over_ceiling(args.preset, optimised)
    energy0 = float(np.mean([r["energy_kJ_per_km"] for r in before]))
    energy1 = float(np.mean([r["energy_kJ_per_km"] for r in after]))
    lat0 = float(np.mean([r["max_abs_lat_accel_mps2"] for r in before]))
    lat1 = float(np.mean([r["max_abs_lat_accel_mps2"] for r in after]))
    cells = len(RADII_M) * len(SPEEDS_MPS)
    rows = [
        ["J (energy index), 20 unseen roads", f"{J0:.1f}", f"{J1:.1f}", f"{improvement:.1%} lower",
         ">= 15 % lower", mark(improvement >= IMPROVEMENT_TARGET)],
        ["  energy per km, kJ/km (mean)", f"{energy0:.1f}", f"{energy1:.1f}", "", "", ""],
        ["  largest lateral accel., m/s^2 (mean)", f"{lat0:.2f}", f"{lat1:.2f}", "", "", ""],
        ["completion", f"{c0:.0%}", f"{c1:.0%}", "", ">= original's", mark(c1 >= c0)],
        ["mean speed, completed roads, m/s", f"{speed0:.2f}", f"{speed1:.2f}", f"{speed1 / speed0:.3f}",
         f">= {SPEED_RATIO:g}", mark(speed1 / speed0 >= SPEED_RATIO)],
        ["J, training roads", f"{result.before.J:.1f}", f"{result.after.J:.1f}",
         f"{1 - result.after.J / result.before.J:.1%} lower", "", ""],
        ["s-curves completed (Fig. 9 map)", f"{profiles['original'].success.sum()}/{cells}",
         f"{profiles['optimised'].success.sum()}/{cells}", "", "(reported)", ""],
        ["sigma(driver, model) / ceiling", f"{sigma0 / ceiling:.2f}", f"{sigma1 / ceiling:.2f}",
         f"ceiling {ceiling:.3f}", "(reported)", ""],
    ]  # fmt: skip
    print()
    print(
        f"Skill optimisation of {args.preset}'s HCS model (training seed {args.train_seed}, fit "
        f"{fit_s:.0f} s): energy index, SPSA {args.iterations} iterations, q = 2, scope {args.scope}, "
        f"seed {args.seed}; {N_TRAINING_ROADS} training roads of {TRAINING_ROAD_LENGTH_M / 1000:g} km from "
        f"seed {TRAINING_ROAD_SEED}; {result.spsa.n_evaluations} evaluations ({result.spsa.n_failed} "
        f"failed), {spsa_s:.0f} s; "
        f"total {time.perf_counter() - started:.0f} s\nat the start: {machine}"
    )
    print(markdown_table(rows, ["figure", "original", "optimised", "change", "target", "result"]))
    for label, profile in profiles.items():
        print(f"\nstability map, {label} (rows: start speed m/s, columns: radius m):")
        print(profile.to_markdown())
    print(f"\nmodels and maps -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
