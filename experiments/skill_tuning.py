"""Choosing the skill optimisation's settings on the selection roads, never on the test roads.

The settings of :func:`agents.skill.optimise.optimise_skill` - the scope, the training roads, SPSA's c
(``perturbation``) and first step, the iterations - are chosen here on a THIRD set of roads, the 20
selection roads (random roads 7000-7019, 2 km: :func:`agents.skill.gate.selection_roads`), which
neither the search (training roads 6000 on) nor the report of ``experiments/skill_optimisation.py``
(the test roads 5000-5019, never driven here) uses. For stan's preset model (the same model as
``experiments/skill_optimisation.py`` builds) each setting of :data:`GRID` is one SPSA run (energy
index, q = 2, seed ``--seed``), judged on the selection roads only.

The rule, fixed before the runs: among the runs whose completion on the selection roads is >= the
original's and whose mean speed of the completed roads there is >= 95 % of the original's, the one
with the lowest J on the selection roads is chosen.

    .venv/bin/python experiments/skill_tuning.py [--preset stan] [--seed 0] [--runs NAME ...]
"""

from __future__ import annotations

import math
import time
from typing import Any

from agents.compare.recipes import preset_agent, shipped_demonstrations
from agents.scripted import PRESETS
from agents.skill.gate import completed_speed, completion, random_roads, selection_roads
from agents.skill.index import skill_index
from agents.skill.optimise import SPEED_RATIO, TRAINING_ROAD_SEED, optimise_skill
from agents.skill.rollouts import drive_models, episodes_on
from hcs_gym.reporting import machine_line, markdown_table, script_parser

BASE: dict[str, Any] = {
    "scope": "output",
    "roads": 20,
    "road_length_m": 1000.0,
    "perturbation": 0.2,
    "first_step": 0.3,
    "iterations": 40,
    "fresh_roads": False,
}
"""The settings before this tuning (the run of ``experiments/skill_optimisation.py`` recorded then);
each run of :data:`GRID` changes one of them."""
GRID: dict[str, dict[str, Any]] = {
    "base": {},
    "40 roads of 1 km": {"roads": 40},
    "20 roads of 2 km": {"road_length_m": 2000.0},
    "scope all": {"scope": "all"},
    "c = 0.4": {"perturbation": 0.4},
    "first step 0.6": {"first_step": 0.6},
    "60 iterations": {"iterations": 60},
    "fresh roads": {"fresh_roads": True},
    "fresh roads, 120 iterations": {"fresh_roads": True, "iterations": 120},
}
"""The runs, in the order they are run (the likeliest to help first, as the gain overfits the training
roads): name -> the settings that differ from :data:`BASE`."""


def eligible(row: dict[str, Any], original: dict[str, Any]) -> bool:
    """The rule's conditions on the selection roads: completion and mean speed held."""
    return (
        row["completion"] >= original["completion"]
        and row["speed_mps"] >= SPEED_RATIO * original["speed_mps"]
    )


def judged(rows: list[dict[str, Any]], index: Any) -> dict[str, Any]:
    """J, completion and mean speed of the completed episodes of one model's selection-road rows."""
    return {"J": index(rows), "completion": completion(rows), "speed_mps": completed_speed(rows)}


def training_roads_label(row: dict[str, Any]) -> str:
    """'20 x 1 km', with ', fresh each iteration' for a run on fresh roads."""
    fresh = ", fresh each iteration" if row["fresh_roads"] else ""
    return f"{row['roads']} x {row['road_length_m'] / 1000:g} km{fresh}"


def report(results: dict[str, dict[str, Any]], reference: dict[str, Any], header: str) -> None:
    """Print the table of the runs so far (after each run: a stopped tuning keeps its table) and the
    choice by the rule of the module docstring."""
    candidates = [name for name, row in results.items() if row["eligible"] and math.isfinite(row["J"])]
    chosen = min(candidates, key=lambda name: results[name]["J"]) if candidates else None
    table = [
        [name, r["scope"], training_roads_label(r), f"{r['perturbation']:g}",
         f"{r['first_step']:g}", r["iterations"], f"{r['before']:.1f} -> {r['after']:.1f}", f"{r['J']:.1f}",
         f"{1 - r['J'] / reference['J']:.1%}", f"{r['completion']:.0%}",
         f"{r['speed_mps'] / reference['speed_mps']:.3f}", "yes" if r["eligible"] else "no",
         "**chosen**" if name == chosen else "", f"{r['s']:.0f}"]
        for name, r in results.items()
    ]  # fmt: skip
    columns = ["run", "scope", "training roads", "c", "first step", "iterations", "J training",
               "J selection", "J lower by", "completion", "speed ratio", "eligible", "", "s"]  # fmt: skip
    print()
    print(header)
    print(markdown_table(table, columns))
    print(f"\nchosen (lowest selection J among the eligible runs): {chosen or 'none eligible'}")


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--preset", default="stan", choices=list(PRESETS), help="whose model (default stan)")
    parser.add_argument("--seed", type=int, default=0, help="SPSA seed (default 0)")
    parser.add_argument("--train-seed", type=int, default=0, help="random_state of training (default 0)")
    parser.add_argument(
        "--runs", nargs="+", default=list(GRID), choices=list(GRID), help="runs (default all)"
    )
    args = parser.parse_args()
    started = time.perf_counter()
    machine = machine_line()
    index = skill_index("energy")
    original = preset_agent(args.preset, random_state=args.train_seed).fit(
        shipped_demonstrations(args.preset)
    )
    selection = episodes_on(selection_roads())
    reference = judged(drive_models([original], selection)[0], index)
    J0, c0, v0 = reference["J"], reference["completion"], reference["speed_mps"]
    print(f"original on the selection roads: J {J0:.1f}, completion {c0:.0%}, mean speed {v0:.2f} m/s "
          f"(fit and drive {time.perf_counter() - started:.0f} s)", flush=True)  # fmt: skip
    results: dict[str, dict[str, Any]] = {}
    for name in args.runs:
        setting = {**BASE, **GRID[name]}
        run_start = time.perf_counter()
        result = optimise_skill(
            original,
            index,
            iterations=setting["iterations"],
            seed=args.seed,
            roads=random_roads(TRAINING_ROAD_SEED, setting["roads"], setting["road_length_m"]),
            perturbation=setting["perturbation"],
            first_step=setting["first_step"],
            scope=setting["scope"],
            fresh_roads=setting["fresh_roads"],
            on_iteration=lambda k, run, name=name: (
                print(f"{name}: iteration {k + 1}, the iterate's y {run.iterate_value(k):.1f}", flush=True)
                if k % 10 == 9 and run.iterate_value(k) is not None
                else None
            ),
        )
        row = judged(drive_models([result.model], selection)[0], index)
        row.update(setting, before=result.before.J, after=result.after.J, s=time.perf_counter() - run_start)
        row["eligible"] = eligible(row, reference)
        results[name] = row
        header = (
            f"Skill tuning of {args.preset}'s HCS model (training seed {args.train_seed}): energy index, "
            f"q = 2, SPSA seed {args.seed}; judged on the 20 selection roads 7000-7019 (2 km): "
            f"original J {J0:.1f}, completion {c0:.0%}, mean speed {v0:.2f} m/s; "
            f"{len(results)} of {len(args.runs)} runs, total {time.perf_counter() - started:.0f} s\n"
            f"at the start: {machine}"
        )
        report(results, reference, header)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
