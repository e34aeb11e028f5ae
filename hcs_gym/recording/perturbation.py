"""Seeded perturbations of the applied command, so recordings show how a driver recovers.

A model that sees its own past commands drifts in closed loop: the states it visits were never in
the demonstrations. As in DART (Laskey et al., "DART: Noise Injection for Robust Imitation
Learning", CoRL 2017), the recorder adds small disturbances to the command that is *applied* while
storing the driver's *intended* command as well, so that training data contains off-nominal states
and the driver's corrections from them. We use held pulses rather than white noise, which the car's
dynamics would average away: time is cut into windows of ``hold_steps``; each window is perturbed
with probability ``active_fraction`` by a zero-mean Gaussian offset (``steer_std_rad``,
``force_std_n``), else left alone. The sequence depends only on ``(seed, episode_key)``.

:data:`DEMONSTRATION_PERTURBATION` is the one set of defaults of perturbed demonstrations: the
scripted presets' (``agents.compare.recipes``, ``recordings/make_recordings.py``) and the
``--perturb-*`` options of ``hcs-gym record`` and ``hcs-gym drive``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Perturbation:
    """Parameters of the injected disturbance (see the module docstring)."""

    steer_std_rad: float = 0.01
    force_std_n: float = 400.0
    hold_steps: int = 25
    active_fraction: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.steer_std_rad >= 0 and self.force_std_n >= 0):
            raise ValueError(
                f"perturbation standard deviations must be >= 0, got steer {self.steer_std_rad} rad, "
                f"force {self.force_std_n} N"
            )
        if self.hold_steps < 1:
            raise ValueError(f"perturbation hold_steps must be >= 1, got {self.hold_steps}")
        if not 0 <= self.active_fraction <= 1:
            raise ValueError(f"perturbation active_fraction must be in [0, 1], got {self.active_fraction}")

    def spec(self, episode_key: int) -> dict[str, Any]:
        """What an episode's metadata stores: these parameters and the episode's key."""
        return {**asdict(self), "episode_key": int(episode_key)}

    def stream(self, episode_key: int) -> PerturbationStream:
        """The offsets of one episode, step by step."""
        return PerturbationStream(self, episode_key)


DEMONSTRATION_PERTURBATION = Perturbation(
    steer_std_rad=0.01, force_std_n=800.0, hold_steps=50, active_fraction=0.5, seed=0
)
"""Pulses of 0.01 rad / 800 N held 50 steps (1 s) on half the windows: perturbed demonstrations' defaults."""


class PerturbationStream:
    """Offsets (delta_rad, P_f_N) of one episode, drawn window by window from one seeded generator."""

    def __init__(self, perturbation: Perturbation, episode_key: int) -> None:
        self._perturbation = perturbation
        self._rng = np.random.default_rng([perturbation.seed, episode_key])
        self._window = -1
        self._offset = np.zeros(2)

    def offset(self, step: int) -> np.ndarray:
        """The offset added at ``step`` (steps must be visited in increasing order)."""
        window = step // self._perturbation.hold_steps
        if window < self._window:
            raise ValueError(f"perturbation steps must increase: step {step} after window {self._window}")
        while self._window < window:
            self._window += 1
            active = self._rng.random()
            gaussian = self._rng.standard_normal(2)
            scale = np.array([self._perturbation.steer_std_rad, self._perturbation.force_std_n])
            self._offset = gaussian * scale if active < self._perturbation.active_fraction else np.zeros(2)
        return self._offset.copy()

    @property
    def current(self) -> np.ndarray:
        """The offset of the window last visited (zeros before the first step): what a HUD shows."""
        return self._offset.copy()
