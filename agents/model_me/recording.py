"""Recording a person's runs for their model: the drive window, one run at a time, appended to one dataset.

Each run is one :func:`hcs_gym.recording.session.drive_session` episode (the window of ``hcs-gym
drive``) appended to ``DIR/NAME-v0``, so rerunning ``hcs-gym model-me`` adds runs to the same
dataset. Run ``k`` of the dataset drives the random road of seed :data:`PERSON_ROAD_SEED` + ``k``
(a new road every run, none of the shipped recordings' roads); every other run
(:func:`perturbed_run`) has the presets' demonstration perturbations
(:data:`hcs_gym.recording.perturbation.DEMONSTRATION_PERTURBATION`) injected into the applied command,
the person's own command stored as the intended one.

Without a display the drive window cannot open: ``hcs-gym model-me`` refuses
(:func:`hcs_gym.recording.session.require_display`, the drive window's own rule) unless ``headless``
(the window then draws off screen without pacing, for posted key events - tests and scripts).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from hcs_gym.recording.session import DRIVE_SPEED_MPS

PERSON_ROAD_SEED = 300
"""Random road of the first run of a person's dataset; run k drives seed PERSON_ROAD_SEED + k."""


def dataset_path(out: str | os.PathLike[str], name: str) -> Path:
    """The person's dataset: ``out/<name>-v0``."""
    return Path(out) / f"{name}-v0"


def perturbed_run(index: int) -> bool:
    """Whether run ``index`` of a person's dataset is perturbed: every other one, from the second."""
    return index % 2 == 1


def recorded_runs(path: Path) -> int:
    """Runs already in the dataset at ``path`` (0 when there is none)."""
    from hcs_gym.recording.storage import DATA_DIR, METADATA_FILE, read_manifest

    return read_manifest(path).n_episodes if (path / DATA_DIR / METADATA_FILE).is_file() else 0


@dataclass
class Recorded:
    """What :func:`record_runs` did: one line per run and the notes."""

    lines: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    ended_by_person: bool = False


def record_runs(
    name: str,
    path: Path,
    n_runs: int,
    *,
    road_length_m: float,
    speed_mps: float = DRIVE_SPEED_MPS,
    countdown_s: float = 3.0,
    headless: bool = False,
    input_mode: str = "auto",
) -> Recorded:
    """Drive ``n_runs`` runs into the dataset ``path`` (appending); Esc or closing the window ends
    the session early (the run in progress is saved)."""
    from hcs_gym.recording.perturbation import DEMONSTRATION_PERTURBATION
    from hcs_gym.recording.schema import SESSION_ENDED
    from hcs_gym.recording.session import drive_session

    recorded = Recorded()
    for _ in range(n_runs):
        index = recorded_runs(path)
        perturbed = perturbed_run(index)
        result = drive_session(
            name,
            path,
            n_episodes=1,
            road_seed=PERSON_ROAD_SEED + index,
            road_length_m=road_length_m,
            mode="append" if index else "create",
            input_mode=input_mode,  # type: ignore[arg-type]
            speed_mps=speed_mps,
            countdown_s=countdown_s,
            render_mode="rgb_array" if headless else "human",
            perturbation=DEMONSTRATION_PERTURBATION if perturbed else None,
        )
        for episode, reason in zip(result.episodes, result.end_reasons, strict=True):
            kind = "perturbed" if perturbed else "clean"
            recorded.lines.append(f"run {episode} ({kind}, road {PERSON_ROAD_SEED + index}): {reason}")
        if not result.episodes or result.end_reasons[-1] == SESSION_ENDED:
            recorded.ended_by_person = True
            break
    return recorded
