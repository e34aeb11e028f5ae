"""Does the study's sigma tell people apart from their command logs? Populations x codebook rules x seeds.

For every population of :data:`agents.control_laws.POPULATIONS` (six simulated people, each log 3-8
minutes of steering and throttle - brake at 8-14 Hz with gaps; tuning and held-out populations), the
split-half protocol of :mod:`hcs_gym.similarity_study.people` with the study's settings and the
codebook size ``auto`` (the study's default), 32, 128 and 512, seeds 0-2: wins out of people x seeds,
halves classified correctly out of 2 x people x seeds, and the sizes auto chose. Then the presets'
classification (5 drivers x 3 held-out runs, the shipped recordings) with the study's defaults, and
what the choice costs beside one plain fit. ``--self-identification`` also prints the split-half
self-identification scores (the rejected rule, :func:`hcs_gym.similarity.codebook_size.
self_identification_scores`) on the tuning populations, seed 0.

    .venv/bin/python experiments/similarity_people.py [--populations preview mixed] [--seeds 3]
"""

from __future__ import annotations

import time

import numpy as np

from agents.control_laws import POPULATIONS, drive_log, population
from agents.scripted import PRESETS
from hcs_gym.recording.shipped import shipped_dataset
from hcs_gym.reporting import machine_line, markdown_table, script_parser
from hcs_gym.similarity import Symboliser
from hcs_gym.similarity.codebook_size import choose_codebook_size, self_identification_scores
from hcs_gym.similarity.measure import HMMSettings
from hcs_gym.similarity_study import load_driver_runs
from hcs_gym.similarity_study.classification import classify_by_similarity
from hcs_gym.similarity_study.people import (
    COMMAND_CHANNELS,
    RATE_HZ,
    CommandLog,
    log_pieces,
    people_similarity,
    split_halves,
)
from hcs_gym.similarity_study.table3 import study_similarity

RULES = ("auto", 32, 128, 512)


def population_logs(name: str) -> list[CommandLog]:
    """The simulated logs of a population: person k's log seed is k + 1 in a tuning population (the
    logs the rule was tuned on), 100 i + k + 1 in held-out population i (other durations)."""
    offset = 0 if POPULATIONS[name][0] == "tuning" else 100 * list(POPULATIONS).index(name)
    return [drive_log(person, seed=offset + k + 1) for k, person in enumerate(population(name))]


def protocol_row(name: str, logs: list[CommandLog], rule: str | int, seeds: int) -> list[str]:
    wins = correct = 0
    sizes = []
    for seed in range(seeds):
        measure = study_similarity(
            channels=COMMAND_CHANNELS, sample_period_s=1.0 / RATE_HZ, codebook_size=rule, random_state=seed
        )
        result = people_similarity(logs, measure)
        wins += int(result.wins.sum())
        correct += int(result.correct.sum())
        sizes.append(result.n_symbols)
    n = len(logs) * seeds
    return [name, POPULATIONS[name][0], str(rule), f"{wins}/{n}", f"{correct}/{2 * n}",
            ", ".join(map(str, sorted(set(sizes))))]  # fmt: skip


def half_features(logs: list[CommandLog]) -> list[list[np.ndarray]]:
    """Scaled feature pieces of every half (the protocol's reference groups), scale fitted on all."""
    halves = [half for log in logs for half in split_halves(log_pieces(log))]
    symboliser = Symboliser(
        codebook_size=2, random_state=0, channels=COMMAND_CHANNELS, sample_period_s=1.0 / RATE_HZ
    )
    symboliser.fit([piece for half in halves for piece in half])
    return [[symboliser.features(piece) for piece in half] for half in halves]


def presets_classification() -> tuple[str, str, str]:
    """(correct of 15, size chosen, choice time / plain fit time) of the presets with the study defaults."""
    references = load_driver_runs([shipped_dataset(d, "train") for d in PRESETS])
    held_out = load_driver_runs([shipped_dataset(d, "test") for d in PRESETS])
    runs = [run for driver_runs in held_out.values() for run in driver_runs]
    similarity = study_similarity()
    classification = classify_by_similarity(references, runs, similarity)
    size = similarity.matrix_symboliser_.n_symbols
    pooled = [run for driver_runs in references.values() for run in driver_runs]
    symboliser = Symboliser(codebook_size=size, random_state=0)
    start = time.perf_counter()
    symboliser.fit(pooled)
    fit_s = time.perf_counter() - start
    features = [[symboliser.features(run) for run in driver_runs] for driver_runs in references.values()]
    start = time.perf_counter()
    choose_codebook_size(features)
    choice_s = time.perf_counter() - start
    correct = f"{int(classification.correct.sum())}/{len(runs)}"
    return correct, str(size), f"{choice_s:.3f} s / {fit_s:.1f} s (codebook fit alone)"


def main() -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--populations", nargs="+", default=list(POPULATIONS), choices=list(POPULATIONS))
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 of the measure (default 3)")
    parser.add_argument("--self-identification", action="store_true", help="print the rejected rule's scores")
    args = parser.parse_args()
    machine = machine_line()
    start = time.perf_counter()
    rows, diagnostics = [], []
    for name in args.populations:
        logs = population_logs(name)
        minutes = [log.times_s[-1] / 60.0 for log in logs]
        print(f"{name}: {len(logs)} people, logs {min(minutes):.1f}-{max(minutes):.1f} min", flush=True)
        for rule in RULES:
            rows.append(protocol_row(name, logs, rule, args.seeds))
            print(rows[-1], flush=True)
        if args.self_identification and POPULATIONS[name][0] == "tuning":
            features = half_features(logs)
            scores = self_identification_scores(features, hmm_settings=HMMSettings(), random_state=0)
            diagnostics.append([name, *(f"{a}+{b}" for a, b in scores.values())])
    correct, size, cost = presets_classification()
    print()
    elapsed = time.perf_counter() - start
    print(f"similarity people: seeds 0-{args.seeds - 1}, {elapsed:.0f} s\nat the start: {machine}")
    print(markdown_table(rows, ["population", "role", "codebook", "wins", "halves correct", "size used"]))
    print(f"\npresets, 5 drivers x 3 held-out runs, study defaults: {correct} correct, codebook {size}; "
          f"choice {cost}")  # fmt: skip
    if diagnostics:
        print("\nsplit-half self-identification within the references (identified halves + wins), seed 0")
        print(markdown_table(diagnostics, ["population", "16", "32", "64", "128", "256", "512"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
