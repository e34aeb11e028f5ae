"""What can ride along a drive session: the hooks ``hcs-gym teach`` uses to advise a person.

A :class:`SessionCompanion` is given to :func:`hcs_gym.recording.session.drive_session`; the session
calls it at the start of every run (and at a restart), after every step, for every press of one of
its :attr:`~SessionCompanion.actions`, for every frame's HUD, and when a run is committed. It may
add per-step info keys to the run (they are recorded with the episode; the schema's rule for added
fields applies, :mod:`hcs_gym.recording.schema`) and a metadata record of the run (``teaching``).
The session never needs to know what the companion computes (hcs_gym imports no agent).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

from hcs_gym.recording.keymap import Action
from hcs_gym.recording.recorder import EpisodeRun
from hcs_gym.render.hud import HudOverlay


class SessionCompanion(Protocol):
    """The hooks of a drive session (module docstring)."""

    actions: tuple[Action, ...]
    """Press keys the session answers for the companion (e.g. the advice toggle)."""

    def start_run(self, run: EpisodeRun, run_index: int) -> None:
        """A run starts from its road's start (also after a restart): add its keys to ``run.infos[0]``."""

    def after_step(self, run: EpisodeRun) -> None:
        """The run took a step: add the companion's keys to ``run.infos[-1]``."""

    def press(self, action: Action, run: EpisodeRun) -> None:
        """One of :attr:`actions` was pressed while ``run`` is current."""

    def decorate(self, lines: list[str], overlay: HudOverlay, driving: bool) -> tuple[list[str], HudOverlay]:
        """This frame's HUD lines and overlay with the companion's parts added."""

    def run_record(self, run: EpisodeRun) -> Mapping[str, Any]:
        """The metadata record (``teaching``) of ``run``, about to be committed."""
