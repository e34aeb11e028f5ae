"""Write the shipped demonstration datasets: three per scripted driver preset (``make recordings``).

For every preset of :mod:`agents.scripted`:

* ``recordings/<preset>-train-v0``: 3 clean episodes on the 2 km random roads of seeds 100, 101, 102,
  motor-noise seed 1 - each driver's *reference* (the similarity study's references, one side of the
  similarity ceiling) and the bulk of its HCS training data;
* ``recordings/<preset>-test-v0``: 3 clean episodes on the roads of seeds 200, 201, 202 (the same
  three unseen roads for every preset), motor-noise seed 2 - held out: an independent run of the same
  driver (the other side of the ceiling), the 5 drivers x 3 roads classification set, and the roads
  the HCS models are rolled out on and compared with their drivers;
* ``recordings/<preset>-perturbed-v0``: 1 perturbed episode on the 2 km road of seed 103, started
  from rest, motor-noise seed 1 - the drift remedy of :mod:`agents.imitation.hcs` (DART): seeded held pulses
  (:data:`hcs_gym.recording.perturbation.DEMONSTRATION_PERTURBATION`: 0.01 rad / 800 N held 1 s on half the
  windows, the agent's best setting) are added to the applied command and the driver's intended
  command is stored beside it (``episode.intended_commands``), so training pairs teach recoveries;
  starting at 0 m/s puts slow driving (pulling away, creeping through a bend) into the training data.

Why this layout (measured on these datasets, README "Demonstrations and recordings"): the
references and the held-out runs must stay clean and long - sigma classifies the 15 held-out runs
correctly with 3 x 2 km references (smallest margin 0.073) but not with 3 x 1 km (13 of 15), and
1 km held-out runs leave a margin of 0.002 - which leaves about 4 MB of the 25 MB budget, one 2 km
perturbed episode per preset. HCS models train on ``train`` + ``perturbed`` together
(:func:`agents.compare.recipes.shipped_demonstrations`).

Deterministic: the arrays depend only on this script, and ``SOURCE_DATE_EPOCH`` fixes the metadata's
timestamps, so a rerun rewrites identical files. The recipe of each split is
:data:`hcs_gym.recording.shipped.SPLIT_RECIPES`. Fails if the total exceeds the 25 MB budget.

    .venv/bin/python recordings/make_recordings.py [--out recordings]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from agents.scripted import PRESETS, preset
from hcs_gym.recording import DriverInfo, load, record
from hcs_gym.recording.shipped import SHIPPED_ROAD_LENGTH_M, SPLIT_RECIPES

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
        for split_name, split in SPLIT_RECIPES.items():
            driver = preset(name, seed=split.noise_seed)
            path = args.out / f"{name}-{split_name}-v0"
            record(
                driver,
                DriverInfo.of(driver, name, "scripted"),
                path,
                n_episodes=split.episodes,
                road_seed=split.road_seed,
                road_length_m=SHIPPED_ROAD_LENGTH_M,
                mode="overwrite",
                perturbation=split.perturbation,
                env_kwargs=split.env_kwargs,
                progress=False,
            )
            episodes = load(path)
            size = dataset_bytes(path)
            total += size
            ends = ", ".join(sorted({str(e.metadata.end_reason) for e in episodes}))
            print(
                f"{path.name:<22} {sum(e.n_steps for e in episodes):>6} steps  {size / 1e6:5.2f} MB  {ends}"
            )
    print(f"total {total / 1e6:.2f} MB (budget {BUDGET_BYTES / 1e6:.0f} MB)")
    if total > BUDGET_BYTES:
        print("over budget")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
