"""Where the shipped recordings (``recordings/make_recordings.py``) are: the one resolver for the code,
the tests, the benchmarks and the experiments.

:func:`shipped_recordings_dir` looks in order, and the first directory that exists and holds datasets
(``<name>/data/metadata.json``, the layout of :mod:`hcs_gym.recording.storage`) wins:

1. the directory named by the ``HCS_GYM_RECORDINGS`` environment variable, if it is set;
2. ``recordings/`` beside the package in a source checkout (:data:`CHECKOUT_RECORDINGS`);
3. ``recordings/`` in the working directory.

None of them: ``FileNotFoundError`` naming every place and how to fix it. Nothing is looked up at
import time, so a non-editable install without the recordings imports fine.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import hcs_gym
from hcs_gym.recording.perturbation import DEMONSTRATION_PERTURBATION, Perturbation
from hcs_gym.recording.storage import DATA_DIR, METADATA_FILE

ENV_VAR = "HCS_GYM_RECORDINGS"
"""Environment variable naming the directory of the shipped datasets."""
CHECKOUT_RECORDINGS = Path(hcs_gym.__file__).resolve().parents[1] / "recordings"
"""``recordings/`` of the source checkout the package is imported from (absent in a wheel install)."""
WORKING_DIR_RECORDINGS = Path("recordings")
"""``recordings/`` relative to the working directory (resolved when looked up)."""
SPLITS = ("train", "test", "perturbed")
"""The shipped datasets of each scripted preset: ``<preset>-<split>-v0``."""


@dataclass(frozen=True)
class SplitRecipe:
    """How one shipped dataset of a driver is recorded: its episodes, first road seed, motor-noise seed,
    perturbation and env options (``recordings/make_recordings.py`` says why this layout)."""

    episodes: int
    road_seed: int
    noise_seed: int
    perturbation: Perturbation | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)


SPLIT_RECIPES = {
    "train": SplitRecipe(episodes=3, road_seed=100, noise_seed=1),
    "test": SplitRecipe(episodes=3, road_seed=200, noise_seed=2),
    "perturbed": SplitRecipe(
        episodes=1,
        road_seed=103,
        noise_seed=1,
        perturbation=DEMONSTRATION_PERTURBATION,
        env_kwargs={"speed_mps": 0.0},
    ),
}
"""The recipe of each of :data:`SPLITS`, for the presets and for any driver recorded the same way."""
SHIPPED_ROAD_LENGTH_M = 2000.0
"""Length of every road of the shipped datasets, m."""


def candidate_dirs() -> list[Path]:
    """The places :func:`shipped_recordings_dir` looks, in order (module docstring)."""
    places = []
    if os.environ.get(ENV_VAR):
        places.append(Path(os.environ[ENV_VAR]).expanduser().resolve())
    places += [CHECKOUT_RECORDINGS, WORKING_DIR_RECORDINGS.resolve()]
    return places


def holds_datasets(directory: Path) -> bool:
    """True if ``directory`` exists and holds at least one recorded dataset."""
    return directory.is_dir() and any(directory.glob(f"*/{DATA_DIR}/{METADATA_FILE}"))


def shipped_recordings_dir() -> Path:
    """The directory of the shipped datasets: the first of :func:`candidate_dirs` that holds datasets.

    Raises FileNotFoundError naming every place looked at when none does.
    """
    places = candidate_dirs()
    for place in places:
        if holds_datasets(place):
            return place
    looked = "\n".join(f"  {place}" for place in dict.fromkeys(places))
    raise FileNotFoundError(
        f"no shipped recordings found; looked for datasets (<name>/{DATA_DIR}/{METADATA_FILE}) in:\n"
        f"{looked}\n"
        f"set {ENV_VAR} to the directory holding <preset>-train-v0 etc., or run from a source checkout "
        "(its recordings/, rewritten by `make recordings`)"
    )


def shipped_dataset(driver: str, split: str) -> Path:
    """The shipped dataset ``<driver>-<split>-v0`` (``split``: train, test or perturbed)."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    return shipped_recordings_dir() / f"{driver}-{split}-v0"
