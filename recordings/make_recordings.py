"""Write the shipped demonstration datasets: two per scripted driver preset (``make recordings``).

For every preset of :mod:`agents.scripted`:

* ``recordings/<preset>-train-v0``: 3 episodes on the 2 km random roads of seeds 100, 101, 102,
  motor-noise seed 1 — training data;
* ``recordings/<preset>-test-v0``: 3 episodes on the roads of seeds 200, 201, 202 (the same three
  unseen roads for every preset), motor-noise seed 2 — held out: an independent run of the same
  driver for the similarity ceiling, and the 5 drivers x 3 roads classification test.

No perturbations (``hcs-gym record --perturb`` or ``hcs_gym.recording.record(perturbation=...)``
makes perturbed training data on the fly). Deterministic: the arrays depend only on this script,
and ``SOURCE_DATE_EPOCH`` fixes the metadata's timestamps, so a rerun rewrites identical files.
Fails if the total exceeds the 25 MB budget.

    .venv/bin/python recordings/make_recordings.py [--out recordings]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from agents.scripted import PRESETS, preset
from hcs_gym.recording import DriverInfo, load, record

SPLITS = {"train": (100, 1), "test": (200, 2)}  # split: (first road seed, noise seed)
EPISODES = 3
ROAD_LENGTH_M = 2000.0
BUDGET_BYTES = 25_000_000
SOURCE_DATE_EPOCH = "1735689600"  # 2025-01-01T00:00:00Z, the timestamp stored in every episode


def dataset_bytes(path: Path) -> int:
    """Total size of the files under ``path``."""
    return sum(file.stat().st_size for file in path.rglob("*") if file.is_file())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    args = parser.parse_args()
    os.environ["SOURCE_DATE_EPOCH"] = SOURCE_DATE_EPOCH
    total = 0
    for name in PRESETS:
        for split, (road_seed, noise_seed) in SPLITS.items():
            driver = preset(name, seed=noise_seed)
            path = args.out / f"{name}-{split}-v0"
            record(
                driver,
                DriverInfo.of(driver, name, "scripted"),
                path,
                n_episodes=EPISODES,
                road_seed=road_seed,
                road_length_m=ROAD_LENGTH_M,
                mode="overwrite",
            )
            episodes = load(path)
            size = dataset_bytes(path)
            total += size
            ends = ", ".join(sorted({str(e.metadata.end_reason) for e in episodes}))
            print(
                f"{path.name:<20} {sum(e.n_steps for e in episodes):>6} steps  {size / 1e6:5.2f} MB  {ends}"
            )
    print(f"total {total / 1e6:.2f} MB (budget {BUDGET_BYTES / 1e6:.0f} MB)")
    if total > BUDGET_BYTES:
        print("over budget")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
