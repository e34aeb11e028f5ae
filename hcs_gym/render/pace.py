"""How fast a paced drive really runs: frames per second and the real-time factor, from a wall clock.

A window shows one env step per frame and holds the env's rate (50 frames/s for 0.02 s steps); on a
loaded machine the frames come late and simulated time runs slower than the person's. The
:class:`PaceMeter` measures it: the real-time factor is simulated seconds per wall-clock second
(1.0: real time), over the last ``window_steps`` steps for the HUD and per block of ``window_steps``
steps for the run's summary (its minimum is the worst second of the run). Pauses and countdowns are
left out: the caller calls :meth:`PaceMeter.restart` when stepping resumes.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

SLOW_REAL_TIME_FACTOR = 0.95
"""Below this real-time factor the HUD warns that the drive runs slower than real time."""
MIN_MEASURED_STEPS = 25
"""Steps measured before the HUD shows a rate (the first frames after a start are noisy)."""


class PaceMeter:
    """Frames per second and real-time factor of steps of ``step_s`` seconds, read off ``clock`` (s)."""

    def __init__(
        self, step_s: float, window_steps: int = 50, clock: Callable[[], float] = time.perf_counter
    ) -> None:
        if not step_s > 0 or window_steps < 1:
            raise ValueError(
                f"PaceMeter: step_s must be > 0 and window_steps >= 1, got {step_s}, {window_steps}"
            )
        self.step_s, self.window_steps, self._clock = step_s, window_steps, clock
        self._recent: deque[float] = deque(maxlen=window_steps)
        self._last: float | None = None
        self._wall_s = 0.0
        self._steps = 0
        self._block_wall_s = 0.0
        self._block_steps = 0
        self._block_factors: list[float] = []

    def restart(self) -> None:
        """Stepping resumes (after a start, pause or countdown): the time since the last tick is left out."""
        self._last = None
        self._recent.clear()

    def tick(self) -> None:
        """One step is taken now."""
        now = self._clock()
        if self._last is not None:
            interval = max(now - self._last, 1e-9)
            self._recent.append(interval)
            self._wall_s += interval
            self._steps += 1
            self._block_wall_s += interval
            self._block_steps += 1
            if self._block_steps == self.window_steps:
                self._block_factors.append(self._block_steps * self.step_s / self._block_wall_s)
                self._block_wall_s, self._block_steps = 0.0, 0
        self._last = now

    @property
    def fps(self) -> float | None:
        """Steps (frames) per wall-clock second over the last window, None until enough are measured."""
        if len(self._recent) < min(MIN_MEASURED_STEPS, self.window_steps):
            return None
        return len(self._recent) / sum(self._recent)

    @property
    def real_time_factor(self) -> float | None:
        """Simulated over wall-clock time over the last window (1.0: real time), None until measured."""
        fps = self.fps
        return None if fps is None else fps * self.step_s

    @property
    def slow(self) -> bool:
        """Whether the drive runs measurably slower than :data:`SLOW_REAL_TIME_FACTOR` x real time."""
        factor = self.real_time_factor
        return factor is not None and factor < SLOW_REAL_TIME_FACTOR

    def summary(self) -> dict[str, float] | None:
        """The run's pace for its metadata, or None when no step interval was measured:
        ``real_time_factor_mean`` (all measured steps), ``real_time_factor_min`` (the slowest block of
        ``window_steps`` steps, or the whole run when that is slower: a slow unfinished last block
        can pull the mean below every full block), ``fps_mean`` and ``fps_target`` (1 / step_s)."""
        if self._steps == 0:
            return None
        mean = self._steps * self.step_s / self._wall_s
        return {
            "real_time_factor_mean": mean,
            "real_time_factor_min": min([*self._block_factors, mean]),
            "fps_mean": self._steps / self._wall_s,
            "fps_target": 1.0 / self.step_s,
        }
