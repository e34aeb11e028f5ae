"""Demonstrations of HCSDriving-v0 as Minari datasets: record, load, replay; a person's input.

* :mod:`~hcs_gym.recording.schema` — the versioned per-episode metadata (:class:`EpisodeMetadata`).
* :mod:`~hcs_gym.recording.storage` — crash-safe Minari HDF5 datasets (:class:`DatasetWriter`).
* :mod:`~hcs_gym.recording.manifest` — a dataset's manifest and episode files, checked as read.
* :mod:`~hcs_gym.recording.loader` — :func:`load`: episodes with named arrays (:class:`Episode`);
  :func:`check_dataset`: every episode's state (:class:`EpisodeStatus`).
* :mod:`~hcs_gym.recording.recorder` — :func:`record` any SB3-style policy; :class:`EpisodeRun`.
* :mod:`~hcs_gym.recording.perturbation` — seeded command perturbations (:class:`Perturbation`).
* :mod:`~hcs_gym.recording.replayer` — open-loop :func:`replay` with the largest differences.
* :mod:`~hcs_gym.recording.keyboard` — keyboard/gamepad → command, as pure functions.
* :mod:`~hcs_gym.recording.keymap` — the one key map of every window (drive, replay, rollout).
* :mod:`~hcs_gym.recording.session` — a person driving in the window (``hcs-gym drive``).
* :mod:`~hcs_gym.recording.companion` — the hooks that ride along a session (``hcs-gym teach``).
* :mod:`~hcs_gym.recording.log_import` — :func:`import_log`: another simulator's log as a
  commands-only dataset (``hcs-gym import-log``).

Plain Minari reads every dataset written here: ``minari.MinariDataset("PATH/data")``, or
``minari.load_dataset("NAME-v0")`` with ``MINARI_DATASETS_PATH`` set to the directory holding
``NAME-v0`` (Minari's default, ``~/.minari/datasets``, is never written by hcs-gym).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "FORMAT_VERSION": "manifest",
    "SCHEMA_VERSION": "schema",
    "DatasetError": "manifest",
    "DatasetWriter": "storage",
    "DriverInfo": "recorder",
    "Episode": "loader",
    "ImportedLog": "log_import",
    "LogColumns": "log_import",
    "LogUnits": "log_import",
    "EpisodeMetadata": "schema",
    "EpisodeRun": "recorder",
    "EpisodeStatus": "loader",
    "Perturbation": "perturbation",
    "ReplayReport": "replayer",
    "check_dataset": "loader",
    "check_env_spec": "schema",
    "import_log": "log_import",
    "load": "loader",
    "record": "recorder",
    "record_unless_complete": "recorder",
    "replay": "replayer",
    "replay_episode": "replayer",
    "require_env_recording": "loader",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import the submodule of an exported name on first use (keeps ``hcs-gym --help`` fast)."""
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
