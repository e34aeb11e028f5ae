"""The advice of one or several teachers for the apprentice's current state, and the teacher's path.

:class:`Advisor` asks every teacher (any SB3-style policy) for its command at each observation the
apprentice reaches, each teacher keeping its own SB3 state as if it drove (its history buffer and
delay see the apprentice's states and commands). Several teachers are combined by ``blend``
(:data:`BLENDS`, the article's Fig. 7 right: one apprentice, many experts):

* ``"mean"`` - the mean of their commands;
* ``"closest"`` - the command of the teacher closest to what the apprentice does (its last applied
  command, the observation's command slots), distances scaled by the command ranges
  (:data:`COMMAND_SCALE`).

:meth:`Advisor.path` is the teacher's path: a scratch copy of the env (``copy.deepcopy`` of the
unwrapped env: the same road, car state and step count) and of the teachers' states, driven
``horizon_s`` (default 2 s) further under the advice alone, from the current state;
:meth:`Advisor.path_steps` computes it a step at a time, so a window can spread it over its frames.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.teaching.teachers import Teacher
from hcs_gym.layout import COMMAND_SLICE, DT_S, FORCE_MAX_N, FORCE_MIN_N, STEER_LIMIT_RAD

BLENDS = ("mean", "closest")
COMMAND_SCALE = np.array([2 * STEER_LIMIT_RAD, FORCE_MAX_N - FORCE_MIN_N])
"""Ranges of (delta_rad, P_f_N): distances between commands are measured in these units."""
PATH_HORIZON_S = 2.0


@dataclass(frozen=True)
class Advice:
    """The advice for one observation: the command, every teacher's, and the teacher chosen (closest)."""

    command: np.ndarray
    per_teacher: np.ndarray
    chosen: int | None


def check_blend(blend: str) -> str:
    """``blend`` if it is one of :data:`BLENDS`, else ValueError."""
    if blend not in BLENDS:
        raise ValueError(f"blend must be one of {BLENDS}, got {blend!r}")
    return blend


class Advisor:
    """Every teacher's command at the apprentice's observations, blended (module docstring)."""

    def __init__(self, teachers: Sequence[Teacher], blend: str = "mean") -> None:
        if not teachers:
            raise ValueError("an advisor needs at least one teacher")
        self.teachers = list(teachers)
        self.blend = check_blend(blend)
        self.reset()

    def reset(self) -> None:
        """A new episode: every teacher starts afresh at the next observation."""
        self._states: list[Any] = [None] * len(self.teachers)
        self._started = False
        self.last: Advice | None = None

    def _commands(self, observation: np.ndarray, states: list[Any], start: bool) -> np.ndarray:
        commands = np.empty((len(self.teachers), 2))
        for i, teacher in enumerate(self.teachers):
            command, states[i] = teacher.policy.predict(
                observation, states[i], np.array([start]), deterministic=True
            )
            commands[i] = np.asarray(command, dtype=np.float64).reshape(2)
        return commands

    def _combine(self, commands: np.ndarray, reference: np.ndarray | None, chosen: int | None) -> Advice:
        if len(commands) == 1 or self.blend == "mean":
            return Advice(commands.mean(axis=0), commands, None)
        if chosen is None:
            distances = np.linalg.norm((commands - reference) / COMMAND_SCALE, axis=1)
            chosen = int(np.argmin(distances))
        return Advice(commands[chosen].copy(), commands, chosen)

    def advise(self, observation: np.ndarray) -> Advice:
        """The advice for ``observation`` (35,), the apprentice's newest; call once per step."""
        observation = np.asarray(observation, dtype=np.float32)
        commands = self._commands(observation, self._states, not self._started)
        self._started = True
        self.last = self._combine(commands, observation[COMMAND_SLICE].astype(np.float64), None)
        return self.last

    def path_steps(self, env: Any, horizon_s: float = PATH_HORIZON_S) -> Iterator[np.ndarray | None]:
        """The teacher's path computed a step at a time: yields None after each simulated step and,
        last, the world points (K, 2) of the car driven on from its current state under the advice for
        ``horizon_s`` s, in a scratch copy of ``env`` (module docstring); the path starts at the car."""
        if self.last is None:
            raise ValueError("path: no advice yet (call advise first)")
        scratch = copy.deepcopy(env.unwrapped)
        states = copy.deepcopy(self._states)
        command, chosen = self.last.command, self.last.chosen
        points = [scratch.car_state[:2].copy()]
        step_s = DT_S * scratch.config.action_repeat
        for _ in range(round(horizon_s / step_s)):
            observation, _, terminated, truncated, info = scratch.step(command.astype(np.float32))
            points.append(np.asarray(info["pose"][:2], dtype=np.float64))
            if terminated or truncated:
                break
            command = self._combine(self._commands(observation, states, False), None, chosen).command
            yield None
        yield np.array(points)

    def path(self, env: Any, horizon_s: float = PATH_HORIZON_S) -> np.ndarray:
        """The whole teacher's path at once (:meth:`path_steps`)."""
        *_, points = self.path_steps(env, horizon_s)
        return points
