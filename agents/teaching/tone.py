"""An optional tone whose pitch follows the steering difference (the article's "multiple sensor modalities").

While the advice is shown and the apprentice's steering differs from the teacher's by more than
:data:`QUIET_RAD`, a soft sine tone plays: its pitch rises from :data:`BASE_HZ` by one octave per
:data:`OCTAVE_RAD` of difference, higher for "steer more left" than for "steer more right" by a
fifth (the difference's sign), so the ear hears how far and which way. pygame's mixer plays it; with
no audio device (``SDL_AUDIODRIVER=dummy``, none present) the mixer's dummy output is used or, if it
cannot open at all, the tone is silently unavailable (:attr:`AdviceTone.available`, the reason in
:attr:`AdviceTone.problem`) - the session never fails for it.
"""

from __future__ import annotations

import numpy as np
import pygame

BASE_HZ = 330.0
OCTAVE_RAD = 0.05
QUIET_RAD = 0.004
"""Steering differences below this (rad) are silent."""
SAMPLE_RATE_HZ = 22_050
_LEFT_FIFTH = 1.5
_SEMITONE = 2 ** (1 / 12)


class AdviceTone:
    """The tone (module docstring); :meth:`update` once per frame, :meth:`close` at the end."""

    def __init__(self) -> None:
        self.problem: str | None = None
        self._sound: pygame.mixer.Sound | None = None
        self._pitch_hz = 0.0
        try:
            pygame.mixer.init(frequency=SAMPLE_RATE_HZ, size=-16, channels=1)
        except pygame.error as error:
            self.problem = f"no audio output ({error})"

    @property
    def available(self) -> bool:
        """Whether the mixer opened."""
        return self.problem is None

    @staticmethod
    def pitch_hz(difference_rad: float) -> float:
        """The tone's pitch for a steering difference (advice minus applied, rad); 0: silent."""
        size = abs(difference_rad)
        if size < QUIET_RAD:
            return 0.0
        return BASE_HZ * 2 ** (size / OCTAVE_RAD) * (_LEFT_FIFTH if difference_rad > 0 else 1.0)

    def update(self, difference_rad: float | None) -> None:
        """Play the pitch of ``difference_rad`` (None: advice off, silence); a change under a semitone
        keeps the tone playing."""
        if not self.available:
            return
        pitch = 0.0 if difference_rad is None else min(self.pitch_hz(difference_rad), 4000.0)
        if pitch == 0.0:
            self._stop()
            return
        if self._sound is not None and abs(np.log(pitch / self._pitch_hz)) < np.log(_SEMITONE):
            return
        self._stop()
        period = max(1, round(SAMPLE_RATE_HZ / pitch))
        samples = (3000 * np.sin(2 * np.pi * np.arange(period * 8) / period)).astype(np.int16)
        try:
            self._sound = pygame.mixer.Sound(buffer=samples.tobytes())
            self._sound.play(loops=-1)
        except pygame.error as error:
            self.problem, self._sound = f"the tone cannot play ({error})", None
            return
        self._pitch_hz = pitch

    def _stop(self) -> None:
        if self._sound is not None:
            self._sound.stop()
            self._sound = None

    def close(self) -> None:
        """Stop the tone and close the mixer."""
        self._stop()
        if self.available:
            pygame.mixer.quit()
