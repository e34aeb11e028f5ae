"""The one loader of a teacher argument: an HCS or BC model file, an RL policy file, or ``preset:NAME``.

Any SB3-style policy can teach. :func:`load_teacher` resolves ``hcs-gym teach --teacher`` arguments
and refuses, naming the argument, before any window opens:

* a path that does not exist, or a file that is not an hcs-gym policy (no model-file header, another
  ``format``: a similarity measure, a cascade network, any foreign file);
* a damaged file of a known format (its own loader's check: missing arrays, wrong shapes, NaN weights);
* a policy made for another observation layout (an RL policy's spaces, a representation the env's
  observation cannot feed), found by its loader or by one probe ``predict`` on HCSDriving-v0's first
  observation, which must give a finite command of shape (2,).

``preset:NAME`` is the scripted preset ``NAME`` (:mod:`agents.scripted`; motor-noise seed 0).
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hcs_gym
from hcs_gym.files import HEADER_ENTRY
from hcs_gym.representation import InputRepresentation

PRESET_PREFIX = "preset:"
TEACHER_KINDS = ("hcs", "bc", "rl", "preset")
TEACHER_FORMATS = {"hcs-gym/hcs-agent": "hcs", "hcs-gym/bc-agent": "bc", "hcs-gym/rl-policy": "rl"}
"""Model-file format -> teacher kind: the formats of agents.imitation.hcs, agents.imitation.bc and
agents.rl.policy_file, named here so that reading an HCS teacher imports no torch."""
RL_POLICY_FILE = "policy.npz"
"""An RL policy directory's file (agents.rl.policy_file.POLICY_FILE)."""


@dataclass(frozen=True)
class Teacher:
    """A resolved teacher: its name, kind (:data:`TEACHER_KINDS`), the policy and where it came from."""

    name: str
    kind: str
    policy: Any
    source: str
    """The argument as given (a file's path, or ``preset:NAME``)."""
    representation: InputRepresentation | None
    """The teacher's input representation (HCS, BC), else None."""

    @property
    def path(self) -> Path | None:
        """The teacher's file (None for a preset)."""
        return None if self.kind == "preset" else Path(self.source)

    def record(self) -> dict[str, str]:
        """What a recording keeps of the teacher."""
        return {"name": self.name, "kind": self.kind, "source": self.source}


def _header_format(path: Path) -> str | None:
    """The ``format`` in a model file's JSON header, or None when the file has none (read without pickle)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if not hasattr(data, "files") or HEADER_ENTRY not in data.files:
                return None
            header = json.loads(str(data[HEADER_ENTRY]))
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    return header.get("format") if isinstance(header, dict) else None


def _load_file(path: Path) -> tuple[str, Any, InputRepresentation | None]:
    file = path / RL_POLICY_FILE if path.is_dir() else path
    if not file.is_file():
        raise ValueError("no such file" if not path.exists() else f"a directory without {RL_POLICY_FILE}")
    found = _header_format(file)
    kind = TEACHER_FORMATS.get(str(found))
    if kind == "hcs":
        from agents.imitation.hcs import HCSAgent

        agent = HCSAgent.load(file)
        return kind, agent, agent.representation
    if kind == "bc":
        from agents.imitation.bc import BCAgent

        agent = BCAgent.load(file)
        return kind, agent, agent.representation
    if kind == "rl":
        from agents.rl.policy import load_rl_policy

        return kind, load_rl_policy(file), None
    what = "no hcs-gym model file" if found is None else f"a {found!r} file"
    raise ValueError(
        f"not an hcs-gym policy ({what}; a teacher is one of {list(TEACHER_FORMATS)} or preset:NAME)"
    )


def _probe(policy: Any) -> None:
    """One ``predict`` on the env's first observation: a finite (2,) command, else ValueError."""
    env = gym.make(hcs_gym.ENV_ID)
    try:
        observation, _ = env.reset(seed=0)
    finally:
        env.close()
    try:
        command, _ = policy.predict(observation, None, np.array([True]), deterministic=True)
        command = np.asarray(command, dtype=np.float64)
    except (ValueError, TypeError, IndexError, RuntimeError) as error:
        raise ValueError(f"made for another observation layout ({error})") from None
    if command.shape != (2,) or not np.all(np.isfinite(command)):
        raise ValueError(f"gives commands of shape {command.shape} (or NaN) for HCSDriving-v0's observation")


def load_teacher(spec: str | Path) -> Teacher:
    """The teacher ``spec`` names (module docstring); ValueError ``teacher SPEC: what is wrong``."""
    from agents.scripted import PRESETS, preset

    text = str(spec)
    try:
        if text.startswith(PRESET_PREFIX):
            name = text[len(PRESET_PREFIX) :]
            if name not in PRESETS:
                raise ValueError(f"unknown preset {name!r}; presets: {list(PRESETS)}")
            return Teacher(name, "preset", preset(name), text, None)
        path = Path(text)
        kind, policy, representation = _load_file(path)
        _probe(policy)
    except ValueError as error:
        message = str(error)
        shown = message if message.startswith(text) else f"{text}: {message}"
        raise ValueError(f"teacher {shown}") from None
    name = path.name if path.is_dir() else path.parent.name if path.name == RL_POLICY_FILE else path.stem
    return Teacher(name or text, kind, policy, text, representation)


def load_teachers(specs: Sequence[str | Path]) -> list[Teacher]:
    """Every teacher of ``specs`` (at least one), each loaded and checked; two of one name are refused."""
    if not specs:
        raise ValueError("give at least one teacher")
    teachers = [load_teacher(spec) for spec in specs]
    names = [teacher.name for teacher in teachers]
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ValueError(f"teachers {twice} are named twice; give each teacher once")
    return teachers
