"""The virtual teacher riding along a drive: advice, the learning monitor p(t) and what is recorded.

:class:`Coach` is the :class:`~hcs_gym.recording.companion.SessionCompanion` of ``hcs-gym teach``
(and of the headless teaching loop, :mod:`agents.teaching.loop`). For every observation o_k the
apprentice reaches it

* asks the :class:`~agents.teaching.advice.Advisor` for the advice (the teachers' command for o_k);
* measures the state's novelty against the first teacher's experience
  (:class:`~agents.teaching.profile.Novelty`);
* feeds the monitor p(t) of eq. (39) (:class:`~hcs_gym.similarity.LearningMonitor`, against
  lambda_Gamma of the profile) with the sample (x_{k-1}, u_{k-1}) the apprentice just produced;
* records in o_k's info the advice, whether it is shown and the latest p (NaN before the first
  window): :data:`~hcs_gym.recording.schema.ADVICE_INFO`, ``ADVICE_ON_INFO``, ``LEARNING_P_INFO``.

The advice key (H, :attr:`~hcs_gym.recording.keymap.Action.ADVICE`) switches the advice off and on;
each switch is logged with its step and kept in the run's ``teaching`` record. The advice is still
computed and recorded while it is off (only not shown), so an episode shows what the teacher would
have said. On the HUD: the teachers, advice on/off, p and its "learned" level
(:data:`LEARNED_FRACTION` x the teacher's own p), ghost markers, the teacher's path (from the state
of 5 frames before, redrawn at 10 Hz: :data:`PATH_STEPS_PER_FRAME`), the novelty warning and the p plot.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from agents.teaching.advice import Advisor
from agents.teaching.profile import TeacherProfile
from agents.teaching.tone import AdviceTone
from hcs_gym.layout import STATE_SLICE
from hcs_gym.recording.keymap import Action
from hcs_gym.recording.recorder import EpisodeRun
from hcs_gym.recording.schema import ADVICE_INFO, ADVICE_ON_INFO, LEARNING_P_INFO
from hcs_gym.render.hud import HudOverlay
from hcs_gym.similarity import LearningMonitor

LEARNED_FRACTION = 0.8
"""The apprentice has "learned" once p >= this fraction of the teacher's own p."""
PATH_STEPS_PER_FRAME = 20
"""Simulated steps of the teacher's path computed per frame: its 100 steps (2 s) take 5 frames, so the
path is redrawn at 10 Hz at 50 frames/s, its cost spread over the frames."""
PLOT_VALUES = 60
"""p values in the HUD plot (the last 60 symbols, 9.6 s)."""
FAR_TEXT = "far from the teacher's experience — its advice may be poor"


class Coach:
    """Advice, novelty and p(t) for every step of a drive (module docstring)."""

    actions: tuple[Action, ...] = (Action.ADVICE,)

    def __init__(
        self,
        advisor: Advisor,
        profile: TeacherProfile,
        *,
        advice_on: bool = True,
        tone: AdviceTone | None = None,
        show_path: bool = True,
    ) -> None:
        self.advisor, self.profile, self.tone, self.show_path = advisor, profile, tone, show_path
        self.monitor = LearningMonitor(profile.reference, profile.window_symbols)
        self.advice_on = bool(advice_on)
        self.current_advice = np.zeros(2)
        self.p: float = float("nan")
        self.far = False
        self.switches: list[tuple[int, bool]] = []
        self._novelty_buffer = profile.novelty.new_buffer()
        self._path: np.ndarray | None = None
        self._path_steps: Iterator[np.ndarray | None] | None = None
        self._far_steps = 0

    @property
    def learned_p(self) -> float:
        """The "learned" level of p: :data:`LEARNED_FRACTION` x the teacher's own p."""
        return LEARNED_FRACTION * self.profile.teacher_p

    # -- the session's hooks -------------------------------------------------------------------
    def start_run(self, run: EpisodeRun, run_index: int) -> None:
        """A run starts from its road's start: everything per run starts afresh (the advice state stays)."""
        self.advisor.reset()
        self.monitor.reset()
        self.p = float("nan")
        self.switches = []
        self._novelty_buffer = self.profile.novelty.new_buffer()
        self._path, self._path_steps, self._far_steps = None, None, 0
        self._annotate(run)

    def after_step(self, run: EpisodeRun) -> None:
        """Monitor the sample the apprentice produced, then advise on the new observation."""
        sample = np.concatenate([run.observations[-2][STATE_SLICE], run.actions[-1]])
        value = self.monitor.update(sample)
        if value is not None:
            self.p = value
        self._annotate(run)

    def press(self, action: Action, run: EpisodeRun) -> None:
        """The advice key: switch the advice, log the step, and flag the current observation."""
        if action is Action.ADVICE:
            self.set_advice(not self.advice_on, run)

    def set_advice(self, on: bool, run: EpisodeRun | None = None) -> None:
        """Show (True) or hide the advice from now on; a change is logged at ``run``'s step."""
        on = bool(on)
        if on == self.advice_on:
            return
        self.advice_on = on
        if run is not None:
            self.switches.append((run.n_steps, on))
            run.infos[-1][ADVICE_ON_INFO] = on

    def decorate(self, lines: list[str], overlay: HudOverlay, driving: bool) -> tuple[list[str], HudOverlay]:
        """The teaching line, p, the ghost markers, the teacher's path, the novelty warning, the plot."""
        names = " + ".join(teacher.name for teacher in self.advisor.teachers)
        blend = f" ({self.advisor.blend})" if len(self.advisor.teachers) > 1 else ""
        state = "ON" if self.advice_on else "OFF"
        p_text = "p —" if np.isnan(self.p) else f"p {self.p:.3f}"
        learned = " LEARNED" if self.p >= self.learned_p else ""
        line = (
            f"TEACHER {names}{blend}   advice {state}   {p_text} (learned at {self.learned_p:.3f}){learned}"
        )
        shown = driving and self.advice_on
        if shown and self.show_path:
            self._advance_path()
        if self.tone is not None:
            applied = self._applied_steer()
            self.tone.update(None if not shown or applied is None else self.current_advice[0] - applied)
        extras: dict[str, Any] = {
            "p_history": tuple(self.monitor.values[-PLOT_VALUES:]),
            "p_threshold": self.learned_p if np.isfinite(self.learned_p) else None,
            "notice": FAR_TEXT if self.far and driving else overlay.notice,
        }
        if shown:
            extras.update(
                ghost=(float(self.current_advice[0]), float(self.current_advice[1])), path_world=self._path
            )
        return [lines[0], line, *lines[1:]], dataclasses.replace(overlay, **extras)

    def run_record(self, run: EpisodeRun) -> Mapping[str, Any]:
        """The run's ``teaching`` record (:mod:`hcs_gym.recording.schema`)."""
        profile = self.profile
        return {
            "teachers": [teacher.record() for teacher in self.advisor.teachers],
            "blend": self.advisor.blend,
            "reference": None if profile.reference_path is None else str(profile.reference_path),
            "window_symbols": profile.window_symbols,
            "teacher_p": profile.teacher_p if np.isfinite(profile.teacher_p) else None,
            "learned_fraction": LEARNED_FRACTION,
            "advice_switches": [[step, on] for step, on in self.switches],
            "novelty_threshold": profile.novelty.threshold,
            "far_steps": self._far_steps,
        }

    # -- inside --------------------------------------------------------------------------------
    def _annotate(self, run: EpisodeRun) -> None:
        observation = run.observations[-1]
        advice = self.advisor.advise(observation)
        self.current_advice = advice.command
        distance, self._novelty_buffer = self.profile.novelty.distance(self._novelty_buffer, observation)
        self.far = distance > self.profile.novelty.threshold
        self._far_steps += self.far
        info = run.infos[-1]
        info[ADVICE_INFO] = advice.command.astype(np.float32)
        info[ADVICE_ON_INFO] = self.advice_on
        info[LEARNING_P_INFO] = self.p
        self._run = run

    def _advance_path(self) -> None:
        """A few more steps of the path being computed; a finished one is shown, the next one begun."""
        if self._path_steps is None:
            self._path_steps = self.advisor.path_steps(self._run.env)
        for _ in range(PATH_STEPS_PER_FRAME):
            points = next(self._path_steps)
            if points is not None:
                self._path, self._path_steps = points, None
                return

    def _applied_steer(self) -> float | None:
        return float(self._run.actions[-1][0]) if self._run.actions else None
