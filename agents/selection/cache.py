"""Evaluations of theta cached on disk, so an interrupted selection resumes where it stopped.

The cache is one JSON-lines file (:data:`CACHE_FILE` in the run's output directory; no pickle,
nothing executes on load): one line per finished evaluation, appended and flushed as each arrives,
``{"key": ..., "point": ..., "result": ...}``. The key (:func:`cache_key`) is the SHA-256 of theta,
the SHA-256 of the data (:func:`data_digest`: every array of the training and validation episodes
that an evaluation reads), the training seed, the search settings and the package version - change
any of them and the evaluation is made again. A damaged line (an interrupted write) is skipped;
failed evaluations are not cached (a resumed run tries them again).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import hcs_gym
from agents.selection.evaluation import EvaluationResult

CACHE_FILE = "evaluations.jsonl"
"""Name of the cache file in a selection's output directory."""
_EPISODE_ARRAYS = ("observations", "commands", "intended_commands", "states")


def data_digest(*groups: Sequence[Any]) -> str:
    """SHA-256 (hex) over the arrays of every episode of ``groups`` (each a sequence of episodes), in
    order: their observations, commands, intended commands and states, with shapes and dtypes."""
    digest = hashlib.sha256()
    for g, group in enumerate(groups):
        digest.update(f"group {g}: {len(group)} episodes;".encode())
        for episode in group:
            for name in _EPISODE_ARRAYS:
                array = getattr(episode, name, None)
                if array is None:
                    digest.update(f"{name}: none;".encode())
                    continue
                array = np.ascontiguousarray(array)
                digest.update(f"{name}: {array.dtype.str} {array.shape};".encode())
                digest.update(array.tobytes())
    return digest.hexdigest()


def cache_key(
    point: Mapping[str, Any],
    data_sha256: str,
    seed: int,
    settings: Mapping[str, Any],
    version: str = hcs_gym.__version__,
) -> str:
    """SHA-256 (hex) of everything an evaluation's result depends on (module docstring)."""
    ingredients = {
        "point": dict(point),
        "data_sha256": data_sha256,
        "seed": int(seed),
        "settings": dict(settings),
        "package_version": version,
    }
    return hashlib.sha256(json.dumps(ingredients, sort_keys=True).encode()).hexdigest()


class EvaluationCache:
    """The evaluations stored in ``path`` (a JSON-lines file, made on the first :meth:`put`)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.entries: dict[str, EvaluationResult] = {}
        if self.path.exists():
            for line in self.path.read_text(encoding="utf-8").splitlines():
                try:
                    entry = json.loads(line)
                    self.entries[str(entry["key"])] = EvaluationResult.from_dict(entry["result"])
                except (ValueError, KeyError, TypeError):
                    continue  # an interrupted or foreign line: evaluated again when needed

    def __len__(self) -> int:
        return len(self.entries)

    def get(self, key: str) -> EvaluationResult | None:
        return self.entries.get(key)

    def put(self, key: str, point: Mapping[str, Any], result: EvaluationResult) -> None:
        """Store ``result`` under ``key``: appended to the file and flushed at once."""
        self.entries[key] = result
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps({"key": key, "point": dict(point), "result": result.to_dict()}, sort_keys=True)
        with self.path.open("a+b") as handle:
            if handle.seek(0, os.SEEK_END) > 0:
                handle.seek(-1, os.SEEK_END)
                if handle.read(1) != b"\n":  # an interrupted line: end it, keep it apart
                    handle.write(b"\n")
            handle.write(line.encode() + b"\n")
            handle.flush()
            os.fsync(handle.fileno())
