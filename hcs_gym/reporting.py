"""What the scripts in ``benchmarks/`` and ``experiments/`` share when they report a run.

* :func:`machine_line` - CPU model, cores, Python and numpy versions, load average, and beside them a
  same-run baseline, :func:`pendulum_steps_per_s` (Gymnasium's Pendulum-v1 through ``gym.make``), so an
  absolute time measured on a shared machine can be put on another machine's scale;
* :func:`time_env_steps` / :func:`timed_blocks` - the timed stepping loop of the throughput figures;
* :func:`markdown_table` - the tables the scripts print;
* :func:`script_parser` and ``add_*_argument`` - the command-line options the scripts share;
* :func:`closed_loop` - completion and speed of a policy on unseen roads, the experiments' common figure.

The shipped recordings are found by :func:`hcs_gym.recording.shipped.shipped_recordings_dir`.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import gymnasium as gym

ACTION_BLOCK = 256
"""Random actions drawn in advance per block of timed steps (sampling is not timed)."""
BASELINE_ENV_ID = "Pendulum-v1"
BASELINE_S = 1.0
"""Seconds of Pendulum-v1 stepping behind the baseline of :func:`machine_line`."""


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else :func:`platform.processor`)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def load_average_text() -> str:
    """The 1-, 5- and 15-minute load averages, e.g. ``"load average 0.52 0.40 0.31"``."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


def machine_line(baseline_s: float | None = BASELINE_S) -> str:
    """One line: CPU model, cores, Python and numpy versions, load average and - unless ``baseline_s``
    is None - Pendulum-v1 steps/s measured now for ``baseline_s`` seconds (the same-run baseline)."""
    text = (
        f"machine: {cpu_model()}, {os.cpu_count()} cores; Python {platform.python_version()}, "
        f"numpy {np.__version__}; {load_average_text()}"
    )
    if baseline_s is not None:
        text += f"; same-run baseline {BASELINE_ENV_ID} {pendulum_steps_per_s(baseline_s):,.0f} steps/s"
    return text


@dataclass(frozen=True)
class StepRun:
    """A timed stepping run: steps taken, wall seconds, episodes that ended inside the loop."""

    steps: int
    seconds: float
    episodes_ended: int

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.seconds


def timed_blocks(step_block: Callable[[], int], block: int, seconds: float) -> StepRun:
    """Call ``step_block`` (``block`` steps; returns the episodes that ended) until ``seconds`` passed."""
    steps = ended = 0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        ended += step_block()
        steps += block
        now = time.perf_counter()
        if now >= deadline:
            return StepRun(steps, now - start, ended)


def random_actions(space: gym.spaces.Box, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """Uniform actions of ``space`` in an array of ``shape`` + the space's shape."""
    return rng.uniform(space.low, space.high, size=(*shape, *space.shape)).astype(space.dtype)


def time_env_steps(make: Callable[[], gym.Env], seconds: float) -> StepRun:
    """Step one env with uniformly random actions for ``seconds``, resetting at every episode end
    (50 untimed warm-up steps first: compilation, caches, the passive checker's first step)."""
    env = make()
    actions = random_actions(env.action_space, (ACTION_BLOCK,), np.random.default_rng(0))
    env.reset(seed=0)
    for k in range(50):
        _, _, terminated, truncated, _ = env.step(actions[k])
        if terminated or truncated:
            env.reset()
    env.reset(seed=1)

    def step_block() -> int:
        ended = 0
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                ended += 1
                env.reset()
        return ended

    run = timed_blocks(step_block, ACTION_BLOCK, seconds)
    env.close()
    return run


def pendulum_steps_per_s(seconds: float = BASELINE_S) -> float:
    """Steps/s of Gymnasium's Pendulum-v1 (``gym.make``, random actions) over ``seconds``, in this process."""
    import gymnasium as gym

    return time_env_steps(lambda: gym.make(BASELINE_ENV_ID), seconds).steps_per_s


def markdown_table(rows: Sequence[Sequence[Any]], columns: Sequence[str], align: str | None = None) -> str:
    """A Markdown table: ``columns`` as the header, one line per row (cells as ``str``), every column
    padded to its widest cell; ``align`` one letter per column, ``"l"`` or ``"r"`` (default all left)."""
    align = align or "l" * len(columns)
    if len(align) != len(columns) or set(align) - {"l", "r"}:
        raise ValueError(f"align needs one of 'l'/'r' per column ({len(columns)}), got {align!r}")
    cells = [[str(cell) for cell in row] for row in rows]
    if any(len(row) != len(columns) for row in cells):
        raise ValueError(f"every row needs {len(columns)} cells")
    widths = [max([len(columns[j]), 3, *(len(row[j]) for row in cells)]) for j in range(len(columns))]

    def line(values: Sequence[str]) -> str:
        padded = [
            v.rjust(w) if a == "r" else v.ljust(w) for v, w, a in zip(values, widths, align, strict=True)
        ]
        return "| " + " | ".join(padded) + " |"

    rule = ["-" * (w - 1) + ":" if a == "r" else "-" * w for w, a in zip(widths, align, strict=True)]
    return "\n".join([line(columns), line(rule), *(line(row) for row in cells)])


def script_parser(doc: str | None) -> argparse.ArgumentParser:
    """The argument parser of a script, described by the first line of its docstring."""
    return argparse.ArgumentParser(description=doc.splitlines()[0] if doc else None)


def add_out_argument(
    parser: argparse.ArgumentParser, default: str | Path, help: str = "output directory"
) -> None:
    """``--out DIR`` (a Path)."""
    parser.add_argument("--out", type=Path, default=Path(default), help=f"{help} (default {default})")


def add_seed_argument(parser: argparse.ArgumentParser, default: int = 0, help: str = "random seed") -> None:
    """``--seed N`` (an int)."""
    parser.add_argument("--seed", type=int, default=default, help=f"{help} (default {default})")


def add_presets_argument(parser: argparse.ArgumentParser, presets: Sequence[str]) -> None:
    """``--presets NAME ...``: some of ``presets`` (default all)."""
    parser.add_argument("--presets", nargs="+", default=list(presets), choices=list(presets))


def add_roads_arguments(parser: argparse.ArgumentParser, roads: int = 20, road_seed: int = 5000) -> None:
    """``--roads N`` unseen 2 km roads, the first of them random road ``--road-seed``."""
    parser.add_argument("--roads", type=int, default=roads, help=f"unseen 2 km roads (default {roads})")
    parser.add_argument(
        "--road-seed", type=int, default=road_seed, help=f"first unseen road seed (default {road_seed})"
    )


def closed_loop(policy: Any, roads: Sequence[Any]) -> tuple[float, float, dict[str, int]]:
    """One episode of ``policy`` per road (:func:`hcs_gym.evaluation.evaluate`, seed 0, serial): the
    completion rate, the mean speed (m/s) of the completed episodes (NaN if none), the end reasons."""
    from hcs_gym.evaluation import evaluate

    table = evaluate(policy, roads, seeds=(0,), n_jobs=1, progress=False)
    completed = table["completed"].astype(bool)
    speed = float(np.mean(table["average_speed_mps"][completed])) if completed.any() else float("nan")
    return table.completion_rate, speed, table.end_reasons()
