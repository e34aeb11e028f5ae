"""Input selection by SPSA (eq. 36-38) for the five presets and the test drivers: theta found, fidelity.

For each driver of ``--drivers`` (the scripted presets by default; the test drivers of
:mod:`agents.test_drivers` by name, their datasets recorded as ``experiments/model_yourself.py``
records them):

1. **validation runs** - 3 clean 2 km runs on the roads 300-302 (motor-noise seed 4), recorded
   under ``--out`` (reused): distinct from the training runs (roads 100-103) and the test runs
   (roads 200-202) the figures use;
2. **selection** - :func:`agents.selection.select_representation` on the driver's training runs
   (the preset's shipped ``train`` + ``perturbed``) and those validation runs: ``--iterations`` SPSA
   iterations (default 12) from the hand recipe, at most 5 hidden units, 1 km pieces of the
   validation roads, the evaluations as Ray tasks (cached under ``--out/<driver>/``: a run started
   again resumes). The known theta (n_s = n_c = the preset's ``order``, its ``tau_steps`` and
   ``delay_steps``, the continuous pedal) is evaluated too, by the same settings, so the table says
   what sigma prefers where theta* does not recover it, and by how much;
3. **final models** - the hand recipe (:func:`agents.compare.recipes.hand_representation`) and
   theta*, full size (:data:`agents.compare.recipes.HIDDEN_UNITS` hidden units, steering deadband
   read off the data), each for training seeds 0, 1, 2 (Ray tasks): completion on 20 unseen 2 km
   roads (seeds 5000-5019) and sigma(driver's training runs, model's rollouts on the test roads) /
   the ceiling sigma(training runs, test runs) - one Table-3 matrix per driver (its recordings fit
   the codebook, the similarity study's settings). The worst of the 3 seeds is the figure.

Targets: theta* within +-2 steps of the known delay and +-1 of the known tau for >= 4 of 5 presets;
with theta*: sigma >= 0.9 x ceiling, completion >= 95 %, sigma(theta*) >= sigma(hand) for every
preset; the test drivers >= 0.8 x ceiling. ``--scale`` instead times one SPSA iteration (its 2
evaluations, the first driver's hand theta and its delay + 1) through Ray with 1 and with 2
single-threaded workers (target: >= 1.7x faster with 2).
``--write-recipe`` stores each preset's theta* in :data:`agents.compare.recipes.SELECTED_FILE`,
which the preset recipe reads: theta* is *adopted* (replaces the hand theta) where the final figures
measured it no worse than the hand recipe - worst seed's sigma / ceiling and completion.

    .venv/bin/python experiments/input_selection.py [--drivers stan oliver] [--iterations 12] [--scale]
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from model_yourself import datasets

import hcs_gym
from agents.compare.recipes import HIDDEN_UNITS, SELECTED_FILE
from agents.compare.scoring import comparison_roads
from agents.drivers import make_driver
from agents.imitation.demonstrations import load_episodes
from agents.imitation.hcs import HCSAgent
from agents.scripted import PRESETS
from agents.selection import SearchSettings, representation_of, select_representation, start_point
from agents.selection.evaluation import evaluate_point, make_problem
from agents.selection.space import PEDAL, search_parameters
from agents.spsa import SPSA
from hcs_gym.distributed import ray_session, run_tasks
from hcs_gym.recording import DriverInfo, record_unless_complete
from hcs_gym.recording.shipped import SHIPPED_ROAD_LENGTH_M
from hcs_gym.reporting import (
    add_out_argument,
    add_roads_arguments,
    closed_loop,
    machine_line,
    markdown_table,
    pendulum_steps_per_s,
    script_parser,
)
from hcs_gym.similarity_study import (
    Run,
    drives_like,
    held_out_label,
    load_driver_runs,
    roll_out,
    study_similarity,
)
from hcs_gym.similarity_study.table3 import scorable, similarity_table, study_groups

VALIDATION_ROAD_SEED = 300
VALIDATION_NOISE_SEED = 4
VALIDATION_EPISODES = 3
TRAIN_SEEDS = (0, 1, 2)
DELAY_TOLERANCE = 2
TAU_TOLERANCE = 1
SIGMA_TARGET = 0.9
TEST_DRIVER_TARGET = 0.8
COMPLETION_TARGET = 0.95
SCALE_TARGET = 1.7


def validation_dataset(name: str, out: Path) -> Path:
    """The driver's validation runs (module docstring) under ``out``: reused when complete."""
    driver = make_driver(name, VALIDATION_NOISE_SEED)
    return record_unless_complete(
        driver,
        DriverInfo.of(driver, name, "scripted"),
        out / f"{name}-validation-v0",
        n_episodes=VALIDATION_EPISODES,
        road_seed=VALIDATION_ROAD_SEED,
        road_length_m=SHIPPED_ROAD_LENGTH_M,
        progress=False,
    )


def known_theta(name: str) -> dict[str, Any] | None:
    """A preset's true theta (module docstring); None for a test driver."""
    if name not in PRESETS:
        return None
    p = PRESETS[name]
    return {"n_s": p.order, "n_c": p.order, "tau": p.tau_steps, "delay": p.delay_steps, PEDAL: "continuous"}


def final_model(item: dict[str, Any]) -> dict[str, Any]:
    """One final model (a Ray task): fitted on the training runs with theta and seed, its completion
    on the unseen roads and its runs on the test roads."""
    theta, seed = item["theta"], item["seed"]
    agent = HCSAgent(
        representation_of(theta),
        max_hidden_units=HIDDEN_UNITS,
        steer_deadband_rad="auto",
        random_state=seed,
        n_jobs=1,
        pedal_output=theta[PEDAL],
    )
    agent.fit(item["training"])
    completion, _, ends = closed_loop(agent, item["roads"])
    label = f"{item['name']}'s HCS model ({item['recipe']}, seed {seed})"
    runs = roll_out(agent, item["test_drives"], item["name"], label, progress=False)
    return {"completion": completion, "ends": ends, "runs": runs, "label": label}


def final_path(out: Path, item: dict[str, Any]) -> Path:
    """Where a final model's figures are kept (a rerun with the same theta reuses them)."""
    return out / item["name"] / f"final-{item['recipe'].replace('*', 'star')}-seed{item['seed']}.npz"


def save_final(path: Path, item: dict[str, Any], value: dict[str, Any]) -> None:
    """``value`` of :func:`final_model` as arrays (no pickle), with the theta it was made with."""
    runs = [{"dt_s": r.dt_s, "road": r.road, "end_reason": r.end_reason} for r in value["runs"]]
    meta = {"theta": item["theta"], "version": hcs_gym.__version__, "completion": value["completion"],
            "ends": value["ends"], "label": value["label"], "runs": runs}  # fmt: skip
    arrays = {f"run{i}": r.trajectory for i, r in enumerate(value["runs"])}
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)


def load_final(path: Path, item: dict[str, Any]) -> dict[str, Any] | None:
    """The kept figures of ``item``'s final model, or None (absent, or made with another theta)."""
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as stored:
        meta = json.loads(str(stored["meta"]))
        if meta["theta"] != item["theta"] or meta["version"] != hcs_gym.__version__:
            return None
        runs = [Run(stored[f"run{i}"], r["dt_s"], item["name"], r["road"], meta["label"], r["end_reason"])
                for i, r in enumerate(meta["runs"])]  # fmt: skip
    return {"completion": meta["completion"], "ends": meta["ends"], "runs": runs, "label": meta["label"]}


def sigma_ratios(
    name: str, train: list[Run], test: list[Run], finals: dict[tuple[str, int], dict[str, Any]]
) -> tuple[float, dict[tuple[str, int], float]]:
    """(ceiling, (recipe, seed) -> sigma(train, model) / ceiling) from one matrix for the driver; a
    model none of whose rollouts is long enough for an HMM (:func:`scorable`) gets 0."""
    groups, recorded = study_groups({name: train}, {name: test})
    settings = study_similarity()
    models = {f["label"]: [r for r in f["runs"] if scorable(r, settings)] for f in finals.values()}
    matrix = similarity_table({**groups, **{label: runs for label, runs in models.items() if runs}}, recorded)
    labels, sigma = list(matrix.labels), np.asarray(matrix.sigma)
    ceiling = float(sigma[labels.index(name), labels.index(held_out_label(name))])

    def ratio(label: str) -> float:
        return float(sigma[labels.index(name), labels.index(label)]) / ceiling if models[label] else 0.0

    return ceiling, {key: ratio(f["label"]) for key, f in finals.items()}


def warm_up(_: int) -> None:
    """A task that starts a worker and imports what an evaluation needs (before the timed tasks)."""
    import agents.selection.evaluation  # noqa: F401


def scale_figure(training: list[Any], validation: list[Any], point: dict[str, Any]) -> tuple[float, float]:
    """(s with 1 worker, s with 2 workers) for one SPSA iteration's pair of evaluations, the workers
    started and warmed up before the clock starts."""
    problem = make_problem(training, validation, SearchSettings())
    pair = [dict(point), {**point, "delay": point["delay"] + 1}]
    seconds = []
    for workers in (1, 2):
        with ray_session(num_cpus=workers):
            run_tasks(warm_up, list(range(workers)))  # start the workers and import: not timed
            start = time.perf_counter()
            outcomes = run_tasks(lambda p: evaluate_point(problem, p), pair)
            seconds.append(time.perf_counter() - start)
        if not all(o.ok for o in outcomes):
            raise RuntimeError(f"scale run failed: {[o.error for o in outcomes]}")
    return seconds[0], seconds[1]


def driver_row(name: str, args: Any, roads: list[dict[str, Any]]) -> tuple[list[str], dict[str, Any]]:
    """The table row of one driver and its record (for the recipe file)."""
    start = time.perf_counter()
    paths = datasets(name, args.out)
    training = load_episodes([paths["train"], paths["perturbed"]])
    validation = load_episodes(validation_dataset(name, args.out))
    settings = SearchSettings()
    truth = known_theta(name)
    selection = select_representation(
        training,
        validation,
        spsa=SPSA(iterations=args.iterations, seed=0),
        settings=settings,
        out=args.out / name,
        progress=not args.quiet,
        also=[] if truth is None else [truth],
    )
    assert selection.theta is not None, f"{name}: every evaluation failed"
    theta = selection.theta
    parameters = search_parameters(min(e.commands.shape[0] for e in training))
    hand = start_point(training, parameters)
    truth_value = selection.also[0]["value"] if selection.also else None
    search_s = time.perf_counter() - start
    train_runs = load_driver_runs([paths["train"]])[name]
    test_runs = load_driver_runs([paths["test"]])[name]
    recipes = {"theta*": theta} if name not in PRESETS else {"hand": hand, "theta*": theta}
    items = [
        {"name": name, "recipe": recipe, "theta": t, "seed": seed, "training": training, "roads": roads,
         "test_drives": drives_like(test_runs)}
        for recipe, t in recipes.items() for seed in TRAIN_SEEDS
    ]  # fmt: skip
    kept = {k: load_final(final_path(args.out, item), item) for k, item in enumerate(items)}
    todo = [item for k, item in enumerate(items) if kept[k] is None]

    def arrived(index: int, outcome: Any) -> None:
        if outcome.ok:
            save_final(final_path(args.out, todo[index]), todo[index], outcome.value)

    desc = f"{name}: final models"
    outcomes = run_tasks(final_model, todo, progress=not args.quiet, desc=desc, on_result=arrived)
    failed = [o.error for o in outcomes if not o.ok]
    if failed:
        raise RuntimeError(f"{name}: final models failed: {failed}")
    made = iter(o.value for o in outcomes)
    finals = {(i["recipe"], i["seed"]): kept[k] or next(made) for k, i in enumerate(items)}
    ceiling, ratios = sigma_ratios(name, train_runs, test_runs, finals)
    wall_s = time.perf_counter() - start

    def worst(recipe: str) -> tuple[float, str]:
        values = [ratios[(recipe, s)] for s in TRAIN_SEEDS]
        return min(values), ", ".join(f"{v:.2f}" for v in values)

    def completion(recipe: str) -> float:
        return min(finals[(recipe, s)]["completion"] for s in TRAIN_SEEDS)

    star, star_seeds = worst("theta*")
    shown = f"{theta['n_s']}/{theta['n_c']}/{theta['tau']}/{theta['delay']}/{theta[PEDAL]}"
    record_ = {
        "theta": theta,
        "hand": hand,
        "selection_value": selection.value,
        "hand_value": selection.start_value,
        "known_value": truth_value,
        "sigma_over_ceiling": {"theta*": star, **({"hand": worst("hand")[0]} if "hand" in recipes else {})},
        "completion": {"theta*": completion("theta*")},
        "evaluations": selection.n_evaluations,
        "search_s": search_s,
    }
    if truth is None:
        true_text, hand_text = "-", "-"
    else:
        true_text = f"delay {truth['delay']}, tau {truth['tau']}, order {truth['n_s']}"
        hand_worst, hand_seeds = worst("hand")
        hand_text = f"{hand_worst:.2f} ({hand_seeds}); completion {completion('hand'):.0%}"
        record_["completion"]["hand"] = completion("hand")
    wall = f"{search_s:.0f} + {wall_s - search_s:.0f} s"
    row = [
        name, true_text, shown, hand_text, f"{star:.2f} ({star_seeds})", f"{ceiling:.3f}",
        f"{completion('theta*'):.0%}", str(selection.n_evaluations), wall,
    ]  # fmt: skip
    record_["ceiling"] = ceiling
    return row, record_


def verdicts(records: dict[str, dict[str, Any]]) -> list[str]:
    """The targets, one line each, with the measured values."""
    lines, recovered = [], 0
    presets = [n for n in records if n in PRESETS]
    for name in presets:
        r, truth = records[name], known_theta(name)
        assert truth is not None
        theta = r["theta"]
        hit = (
            abs(theta["delay"] - truth["delay"]) <= DELAY_TOLERANCE
            and abs(theta["tau"] - truth["tau"]) <= TAU_TOLERANCE
        )
        recovered += hit
        prefers = ""
        if not hit and r["known_value"] is not None:
            prefers = (
                f"; sigma prefers theta* by {r['selection_value'] - r['known_value']:+.3f} in the search's "
                f"value ({r['selection_value']:.3f} vs the known theta's {r['known_value']:.3f})"
            )
        lines.append(
            f"{name}: theta* delay {theta['delay']} (known {truth['delay']}), tau {theta['tau']} (known "
            f"{truth['tau']}): {'recovered' if hit else 'not recovered'}{prefers}"
        )
        sigma, hand = r["sigma_over_ceiling"]["theta*"], r["sigma_over_ceiling"]["hand"]
        done = r["completion"]["theta*"]
        passed = sigma >= SIGMA_TARGET and done >= COMPLETION_TARGET and sigma >= hand
        lines.append(
            f"{name}: sigma/ceiling theta* {sigma:.2f} (>= {SIGMA_TARGET}), hand {hand:.2f} (theta* >= "
            f"hand), completion {done:.0%} (>= 95 %): {'pass' if passed else 'FAIL'}"
        )
    if presets:
        enough = recovered >= min(4, len(presets))
        lines.append(
            f"verification: {recovered} of {len(presets)} presets recovered: {'pass' if enough else 'FAIL'}"
        )
    for name in (n for n in records if n not in PRESETS):
        sigma = records[name]["sigma_over_ceiling"]["theta*"]
        lines.append(f"{name}: sigma/ceiling {sigma:.2f} (>= {TEST_DRIVER_TARGET}): "
                     f"{'pass' if sigma >= TEST_DRIVER_TARGET else 'FAIL'}")  # fmt: skip
    return lines


def adopted(record_: dict[str, Any]) -> bool:
    """Whether theta* replaces the hand theta in the recipe: measured no worse on the final figures
    (worst seed's sigma / ceiling and completion)."""
    sigma, completion = record_["sigma_over_ceiling"], record_["completion"]
    return sigma["theta*"] >= sigma["hand"] and completion["theta*"] >= completion["hand"]


def write_recipe(records: dict[str, dict[str, Any]], iterations: int) -> None:
    """Each preset's theta* (with the hand theta it replaced and how it was made) into the recipe file
    (the other presets' entries kept)."""
    made = (
        f"experiments/input_selection.py --iterations {iterations} on {datetime.now(UTC):%Y-%m-%d}: "
        f"SPSA seed 0, search settings {SearchSettings().to_dict()}, validation runs on roads 300-302, "
        f"package {hcs_gym.__version__}"
    )
    kept = json.loads(SELECTED_FILE.read_text())["presets"] if SELECTED_FILE.is_file() else {}
    presets = kept | {
        name: {
            "theta": r["theta"],
            "replaced": r["hand"],
            "search_value": r["selection_value"],
            "replaced_search_value": r["hand_value"],
            "sigma_over_ceiling_worst_seed": r["sigma_over_ceiling"],
            "completion_worst_seed": r["completion"],
            "adopted": adopted(r),
        }
        for name, r in records.items()
        if name in PRESETS
    }
    SELECTED_FILE.write_text(
        json.dumps({"made_by": made, "presets": presets}, indent=1, sort_keys=True) + "\n"
    )


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--drivers", nargs="+", default=list(PRESETS), metavar="NAME")
    parser.add_argument("--iterations", type=int, default=12, help="SPSA iterations (default 12)")
    parser.add_argument("--scale", action="store_true", help="only time one iteration with 1 and 2 workers")
    parser.add_argument(
        "--write-recipe", action="store_true", help="store the presets' theta* for the recipe"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    add_roads_arguments(parser)
    add_out_argument(parser, "runs/input_selection", "datasets, caches and selections")
    args = parser.parse_args()
    began = time.perf_counter()
    baseline = pendulum_steps_per_s()
    print(
        f"at the start: {machine_line()}; Pendulum-v1 {baseline:,.0f} steps/s (same-run baseline)", flush=True
    )
    roads = comparison_roads(args.roads, args.road_seed, 2000.0)
    if args.scale:
        name = args.drivers[0]
        paths = datasets(name, args.out)
        training = load_episodes([paths["train"], paths["perturbed"]])
        validation = load_episodes(validation_dataset(name, args.out))
        hand = start_point(training, search_parameters(min(e.commands.shape[0] for e in training)))
        one, two = scale_figure(training, validation, hand)
        verdict = "pass" if one / two >= SCALE_TARGET else "FAIL"
        print(f"scale ({name}): one SPSA iteration (2 evaluations) {one:.1f} s with 1 worker, {two:.1f} s "
              f"with 2: {one / two:.2f}x (>= {SCALE_TARGET}x): {verdict}")  # fmt: skip
        print(f"at the end: {machine_line()}; Pendulum-v1 {pendulum_steps_per_s():,.0f} steps/s")
        return 0
    rows, records = [], {}
    with ray_session(num_cpus=2):
        for name in args.drivers:
            rows.append((row := driver_row(name, args, roads))[0])
            records[name] = row[1]
            print(" | ".join(rows[-1]), flush=True)
            (args.out / "records.json").write_text(json.dumps(records, indent=1, sort_keys=True) + "\n")
            if args.write_recipe:
                write_recipe(records, args.iterations)
    total_s = time.perf_counter() - began
    print(
        f"\ninput selection: {args.iterations} SPSA iterations, 5 hidden units and 1 km validation pieces "
        f"in the search, final fits {HIDDEN_UNITS} hidden units x seeds {list(TRAIN_SEEDS)}, {args.roads} "
        f"unseen 2 km roads from {args.road_seed}; {total_s:.0f} s in all ({total_s / 60:.1f} min), "
        "2 Ray workers"
    )
    end_baseline = pendulum_steps_per_s()
    print(f"at the end: {machine_line()}; Pendulum-v1 {end_baseline:,.0f} steps/s (start {baseline:,.0f})")
    columns = ["driver", "theta true", "theta* n_s/n_c/tau/delay/pedal", "hand sigma/ceiling, worst (seeds)",
               "theta* sigma/ceiling, worst (seeds)", "ceiling", "theta* completion, worst", "evaluations",
               "wall: search + finals"]  # fmt: skip
    print(markdown_table(rows, columns))
    print("\n".join(verdicts(records)))
    if args.write_recipe:
        print(f"theta* of the presets -> {SELECTED_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
