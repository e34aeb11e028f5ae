"""A :class:`Window`: the :class:`~hcs_gym.render.Renderer`'s frames answering the key map.

Every hcs-gym window (``drive``, ``replay --render``, ``rollout --render``) shows its frames through
one: each :meth:`Window.show` draws a frame (the caller's HUD lines plus the key help written from
:mod:`hcs_gym.recording.keymap`) and reads the keys. Esc or the close button raise :class:`WindowClosedError`;
Space holds the frame on screen until pressed again; N (where the window answers it) skips drawing
until the next road is set. pygame reports a display that went away (the X connection broken, the
video system shut down) as ``pygame.error`` from the event queue or from ``display.flip``; the window
raises it as :class:`WindowLostError`, an ``OSError``, so callers can save what they hold first.

Xlib itself ends the process on a fatal X IO error (its default handler calls ``exit``) before Python
sees anything: :func:`hcs_gym.render.x11.x_connection_guard` is the drive session's answer to that.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pygame

from hcs_gym.layout import DT_S
from hcs_gym.recording.keymap import Action, KeyInput, key_help
from hcs_gym.render.hud import HudOverlay
from hcs_gym.render.renderer import Renderer


class WindowClosedError(Exception):
    """The person ended the window (Esc or its close button)."""


class WindowLostError(OSError):
    """The display went away under the window (``pygame.error`` while drawing or reading events)."""


def progress_line(steps: int, step_s: float, info: dict[str, Any]) -> str:
    """The HUD line with an episode's time after ``steps`` steps of ``step_s`` s and its distance (m)."""
    return f"t {steps * step_s:6.1f} s   {info['arc_length_m']:6.0f} / {info['road_length_m']:.0f} m"


class Window:
    """Shows a drive frame by frame in ``renderer`` (default: a new window) and answers ``keys``.

    Used as a context manager it closes the renderer at the end, and a person ending the window
    (:class:`WindowClosedError`, Ctrl-C) ends the block quietly, noted in :attr:`stopped`.
    """

    def __init__(self, renderer: Renderer | None = None, keys: KeyInput | None = None) -> None:
        self.renderer = renderer if renderer is not None else Renderer("human")
        self.keys = keys if keys is not None else KeyInput()
        self.skipping = False
        """True after N until the next :meth:`set_road`: frames are not drawn."""
        self.stopped: str | None = None
        """How the person ended the window inside ``with`` ("ended in the window", "Ctrl-C"), or None."""
        self._steps = 0

    def __enter__(self) -> Window:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, trace: Any) -> bool:
        """Close; :class:`WindowClosedError` or Ctrl-C ends the block quietly, noted in :attr:`stopped`."""
        self.close()
        if kind is not None and issubclass(kind, WindowClosedError):
            self.stopped = "ended in the window"
        elif kind is not None and issubclass(kind, KeyboardInterrupt):
            self.stopped = "Ctrl-C"
        return self.stopped is not None

    def set_road(self, median_xy: np.ndarray, width_m: float) -> None:
        """Show this road from now on (and draw again after a skip)."""
        self.renderer.set_road(median_xy, width_m)
        self.skipping = False

    def show(
        self, pose: np.ndarray, speed_mps: float, steer_rad: float, force_N: float, lines: Sequence[str]
    ) -> None:
        """Draw one frame with ``lines`` and the key help, then read the keys (paused: until resumed).

        Raises :class:`WindowClosedError` when the person ends the window, :class:`WindowLostError` when the
        display is gone.
        """
        while True:
            if not self.skipping:
                help_line = key_help(self.keys.actions, self.keys.paused)
                self.draw(pose, speed_mps, steer_rad, force_N, [*lines, help_line])
            self.poll()
            if self.keys.take(Action.NEXT):
                self.skipping, self.keys.paused = True, False
            if not self.keys.paused or self.skipping:
                return

    def follow(
        self, env: Any, info: dict[str, Any], command: np.ndarray | None, lines: Sequence[str]
    ) -> None:
        """Show HCSDriving-v0's state after a reset (``command`` None: its road is set) or a step.

        Adds a line with the episode's time (s) and the distance along the road (m) to ``lines``.
        """
        if command is None:
            road = env.unwrapped.road
            self.set_road(road.median_xy(), road.width_m)
            self._steps = 0
        else:
            self._steps += 1
        step_s = DT_S * env.unwrapped.config.action_repeat
        applied = np.zeros(2) if command is None else np.asarray(command, dtype=float)
        progress = progress_line(self._steps, step_s, info)
        self.show(info["pose"], info["speed_mps"], float(applied[0]), float(applied[1]), [*lines, progress])

    def draw(
        self,
        pose: np.ndarray,
        speed_mps: float,
        steer_rad: float,
        force_N: float,
        lines: Sequence[str],
        overlay: HudOverlay | None = None,
    ) -> None:
        """Draw one frame with exactly ``lines`` and ``overlay`` (:class:`WindowLostError`: display gone)."""
        self._guarded(self.renderer.draw, pose, speed_mps, steer_rad, force_N, list(lines), overlay)

    def poll(self) -> None:
        """Read the keys once; :class:`WindowClosedError` when the person ended the window."""
        self._guarded(self.keys.poll)
        if self.keys.quit_requested:
            raise WindowClosedError

    def close(self) -> None:
        """Close the renderer (and its window)."""
        self.renderer.close()

    @staticmethod
    def _guarded(call: Any, *args: Any) -> None:
        try:
            call(*args)
        except pygame.error as error:
            raise WindowLostError(f"the window was lost ({error or 'pygame error'})") from error
