"""A person drives HCSDriving-v0 in its window and every run is recorded (``hcs-gym drive``).

The frame is :class:`hcs_gym.render.Renderer`'s driver's perspective view, HUD and map, drawn by the
session through a :class:`~hcs_gym.render.window.Window` with its own HUD lines ("● REC", the driver,
the run count, time and distance, frames per second and the real-time factor, the keys of the
moment) and a :class:`~hcs_gym.render.hud.HudOverlay`. Shown in a window (``render_mode="human"``)
the Renderer holds the env's rate — 50 frames per second for 0.02 s steps, one step per frame — and a
:class:`~hcs_gym.render.pace.PaceMeter` measures what the machine achieves: below 0.95 x real time the
HUD warns, and every episode's metadata stores its ``pace``.

A run goes through these phases (:class:`Phase`): *waiting* at the start of the road ("press Enter
to start", with every key of the map), a *countdown* of ``countdown_s`` (the car does not move),
*driving* (Space pauses, R restarts the run from the start of its road — the run is discarded, not
recorded), then, when the env ends the episode, it is committed at once and the session shows why
it ended: "OFF ROAD — press Enter for the next run" (Enter starts the next road's countdown), or
after the last run a *summary* of every run, until any key. Esc, closing the window or Ctrl-C end
the session at any time and save the run in progress (flagged truncated at its last step,
``end_reason`` ``"session_ended"``): a person's drive cannot be regenerated. So does a display that
goes away under the window (``pygame.error``, raised again as
:class:`~hcs_gym.render.window.WindowLostError` once the run is saved), and so does a fatal X IO
error (the X server gone, the window killed), on which Xlib ends the process:
:func:`hcs_gym.render.x11.x_connection_guard` saves the run first.

With a :class:`~hcs_gym.recording.perturbation.Perturbation`, seeded pulses are added to the applied
command (a marker on the HUD while one is active) and the person's own command is stored as the
intended one (``episode.intended_commands``), as ``hcs-gym record --perturb`` does for the presets.

A drive needs a display a person looks at: ``render_mode="human"`` refuses to start without one
(:func:`display_problem`). ``render_mode="rgb_array"`` draws off screen without pacing; tests and
synthetic people drive it with posted key events from ``on_frame``, called with a
:class:`SessionFrame` after each frame is drawn and before its keys are read.

Two hooks extend a session without a second loop: a :class:`~hcs_gym.recording.companion.SessionCompanion`
(``hcs-gym teach``'s advice, its key, HUD parts and per-step fields) and ``driver_policy``, an
SB3-style policy that gives the commands instead of the person's keys (a headless apprentice; the keys
still start, pause, toggle and end).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import pygame

import hcs_gym
from hcs_gym.layout import DT_S
from hcs_gym.recording.companion import SessionCompanion
from hcs_gym.recording.keyboard import (
    DEFAULT_GAMEPAD_AXES,
    DEFAULT_RAMP_RATES,
    GamepadAxes,
    HumanDriver,
    InputTracker,
    RampRates,
)
from hcs_gym.recording.keymap import DRIVE_ACTIONS, Action, key_help, key_table
from hcs_gym.recording.perturbation import Perturbation
from hcs_gym.recording.recorder import (
    DriverInfo,
    EpisodeRun,
    Policy,
    commit,
    open_dataset,
    random_road_options,
)
from hcs_gym.recording.schema import SESSION_ENDED
from hcs_gym.recording.storage import DatasetWriter, WriteMode
from hcs_gym.render import Renderer
from hcs_gym.render.hud import KMH_PER_MPS, HudOverlay
from hcs_gym.render.pace import PaceMeter
from hcs_gym.render.window import Window, WindowClosedError, WindowLostError, progress_line
from hcs_gym.render.x11 import x_connection_guard

InputMode = Literal["auto", "keyboard", "gamepad"]
DRIVE_SPEED_MPS = 10.0
"""Start speed of a person's runs, m/s (36 km/h): slow enough to find the controls."""
HEADLESS_VIDEO_DRIVERS = ("dummy", "offscreen")
"""``SDL_VIDEODRIVER`` values that draw no window."""
GO_STEPS = 25
"""Steps "GO" stays on screen once the car moves (0.5 s)."""
SUMMARY_GRACE_STEPS = 50
"""Frames (1 s) before a key closes the summary: a key still pressed as the last run ends does not."""
END_TEXTS = {"off_road": "OFF ROAD", "road_end": "ROAD END", "spin_out": "SPUN OUT", "time_limit": "TIME UP"}
"""What the screen calls each ``end_reason`` of the env."""


class Phase(StrEnum):
    """Where a session is (module docstring)."""

    WAITING = "waiting"
    COUNTDOWN = "countdown"
    DRIVING = "driving"
    ENDED = "ended"
    SUMMARY = "summary"


@dataclass(frozen=True)
class SessionFrame:
    """What ``on_frame`` sees: the phase, the run (0-based, of ``n_runs``), its steps and the env's state."""

    phase: Phase
    paused: bool
    run: int
    n_runs: int
    step: int
    observation: np.ndarray
    info: dict[str, Any]


@dataclass
class SessionResult:
    """What a session saved: the dataset, the committed episode indices, their end reasons, restarts."""

    path: Path
    episodes: list[int] = field(default_factory=list)
    end_reasons: list[str] = field(default_factory=list)
    restarts: int = 0
    """Runs discarded with the restart key."""


def display_problem(environ: Mapping[str, str] | None = None, platform: str = sys.platform) -> str | None:
    """Why a window would reach nobody (``SDL_VIDEODRIVER`` dummy/offscreen; on X11/Wayland systems
    neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` set), or None."""
    environ = os.environ if environ is None else environ
    driver = environ.get("SDL_VIDEODRIVER", "").strip().lower()
    if driver in HEADLESS_VIDEO_DRIVERS:
        return f"SDL_VIDEODRIVER={driver} draws no window"
    if platform not in ("win32", "darwin") and not (environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    return None


def require_display(command: str) -> None:
    """ValueError naming ``command`` when a window would reach nobody (:func:`display_problem`)."""
    problem = display_problem()
    if problem is not None:
        raise ValueError(
            f"{command} needs a real display: {problem} (a run nobody sees is no person's drive; "
            "--headless draws off screen, for tests)"
        )


def _joystick(input_mode: InputMode) -> Any | None:
    if input_mode not in ("auto", "keyboard", "gamepad"):
        raise ValueError(f"input must be 'auto', 'keyboard' or 'gamepad', got {input_mode!r}")
    if input_mode == "keyboard":
        return None
    pygame.joystick.init()
    if pygame.joystick.get_count() == 0:
        if input_mode == "gamepad":
            raise ValueError("input 'gamepad' asked for, but pygame finds no joystick or gamepad")
        return None
    return pygame.joystick.Joystick(0)


def _speed_text(speed_mps: float) -> str:
    return f"{speed_mps:.0f} m/s ({speed_mps * KMH_PER_MPS:.0f} km/h)"


def _end_text(reason: str) -> str:
    return END_TEXTS.get(reason, reason.replace("_", " ").upper())


class _Session:
    """The phases of one session (module docstring); :meth:`drive` runs them to the end."""

    def __init__(
        self,
        env: gym.Env,
        window: Window,
        human: HumanDriver,
        driver: DriverInfo,
        writer: DatasetWriter,
        plan: _Plan,
        result: SessionResult,
    ) -> None:
        self.env, self.window, self.human, self.driver, self.writer = env, window, human, driver, writer
        self.plan, self.result = plan, result
        self.companion = plan.companion
        self.commands: Policy = human if plan.driver_policy is None else plan.driver_policy
        self.keys: InputTracker = human.tracker
        self.step_s = DT_S * env.unwrapped.config.action_repeat
        self.countdown_steps = round(plan.countdown_s / self.step_s)
        self.phase = Phase.WAITING
        self.countdown = 0
        self.run_index = 0
        self.summary: list[str] = []
        self.shown = 0
        """Frames the current phase has been on screen."""
        self.run = self._new_run()

    def _new_run(self) -> EpisodeRun:
        """The current run's road, from its start (a restart drives the same road again)."""
        seed = self.plan.road_seed + self.run_index
        run = EpisodeRun(
            self.env,
            self.commands,
            random_road_options(seed, self.plan.road_length_m),
            reset_seed=seed,
            perturbation=self.plan.perturbation,
            perturbation_key=self.writer.n_episodes,
        )
        road = self.env.unwrapped.road
        self.window.set_road(road.median_xy(), road.width_m)
        self.meter = PaceMeter(self.step_s)
        if self.companion is not None:
            self.companion.start_run(run, self.run_index)
        return run

    def _enter(self, phase: Phase) -> None:
        self.phase, self.shown = phase, 0

    def _start_countdown(self) -> None:
        self._enter(Phase.COUNTDOWN)
        self.countdown = self.countdown_steps
        self.keys.paused = False

    def drive(self) -> None:
        """Frame after frame until the summary is dismissed; Esc/close raise WindowClosedError."""
        while True:
            self._draw()
            if self.plan.on_frame is not None:
                self.plan.on_frame(self._frame())
            self.window.poll()
            self.shown += 1
            if self._answer_keys():
                return
            if self.phase is Phase.COUNTDOWN and not self.keys.paused:
                if self.countdown > 0:
                    self.countdown -= 1
                else:
                    self._enter(Phase.DRIVING)
                    self.meter.restart()
            if self.phase is Phase.DRIVING:
                if self.keys.paused:
                    self.meter.restart()
                else:
                    self.meter.tick()
                    ended = self.run.step()
                    if self.companion is not None:
                        self.companion.after_step(self.run)
                    if ended:
                        self._commit()

    def _answer_keys(self) -> bool:
        """Act on the keys pressed this frame (the others are dropped); True when the session is over."""
        keys = self.keys
        start, restart, any_key = keys.take(Action.START), keys.take(Action.RESTART), keys.take_any_key()
        if self.companion is not None:
            for action in self.companion.actions:
                for _ in range(keys.presses.count(action)):
                    self.companion.press(action, self.run)
        keys.presses.clear()
        if self.phase is Phase.SUMMARY:
            return any_key and self.shown > SUMMARY_GRACE_STEPS
        if self.phase in (Phase.WAITING, Phase.ENDED):
            if start:
                if self.phase is Phase.ENDED:
                    self.run_index += 1
                    self.run = self._new_run()
                self._start_countdown()
        elif restart:
            self.result.restarts += 1
            self.run = self._new_run()
            self._start_countdown()
        return False

    def _commit(self, end_reason: str | None = None) -> None:
        """Write the current run (``end_reason`` None: as the env ended it) and show why it ended."""
        run = self.run
        teaching = None if self.companion is None else self.companion.run_record(run)
        self.result.episodes.append(
            commit(self.writer, run, self.driver, end_reason, self.meter.summary(), teaching)
        )
        reason = end_reason if end_reason is not None else str(run.end_reason)
        self.result.end_reasons.append(reason)
        info = run.infos[-1]
        self.summary.append(
            f"run {self.run_index + 1}: {_end_text(reason).lower()} after {run.n_steps * self.step_s:.1f} s, "
            f"{info['arc_length_m']:.0f} of {info['road_length_m']:.0f} m"
        )
        self._enter(Phase.SUMMARY if self.run_index + 1 == self.plan.n_runs else Phase.ENDED)

    def save_unfinished(self) -> None:
        """The session ends: keep the run in progress, if it has steps and is not saved yet."""
        if self.phase is Phase.DRIVING and self.run.n_steps and not self.run.done:
            self._commit(SESSION_ENDED)

    def _frame(self) -> SessionFrame:
        return SessionFrame(
            self.phase,
            self.keys.paused,
            self.run_index,
            self.plan.n_runs,
            self.run.n_steps,
            self.run.observations[-1],
            self.run.infos[-1],
        )

    def _draw(self) -> None:
        run, info = self.run, self.run.infos[-1]
        applied = run.actions[-1] if run.actions else np.zeros(2)
        lines = [self._title(), progress_line(run.n_steps, self.step_s, info)]
        overlay = self._overlay()
        if self.phase is Phase.DRIVING and self.meter.fps is not None:
            lines.append(f"{self.meter.fps:4.0f} fps   {self.meter.real_time_factor:.2f} x real time")
        lines.append(self._help_line())
        if self.companion is not None:
            lines, overlay = self.companion.decorate(lines, overlay, self.phase is Phase.DRIVING)
        self.window.draw(
            info["pose"], info["speed_mps"], float(applied[0]), float(applied[1]), lines, overlay
        )

    def _title(self) -> str:
        title = f"● REC {self.driver.name}   run {self.run_index + 1}/{self.plan.n_runs}"
        perturbation = self.plan.perturbation
        if perturbation is not None:
            title += f"   perturbed ±{perturbation.steer_std_rad:g} rad ±{perturbation.force_std_n:g} N"
        return title

    def _help_line(self) -> str:
        if self.phase is Phase.SUMMARY:
            return "any key closes"
        if self.phase in (Phase.WAITING, Phase.ENDED):
            return key_help((Action.START, *self._extra_actions(), Action.QUIT))
        return key_help((Action.PAUSE, Action.RESTART, *self._extra_actions(), Action.QUIT), self.keys.paused)

    def _extra_actions(self) -> tuple[Action, ...]:
        return () if self.companion is None else self.companion.actions

    def _overlay(self) -> HudOverlay:
        phase, run = self.phase, self.run
        warning = pulse = countdown = None
        message: tuple[str, ...] = ()
        if phase is Phase.WAITING:
            start = _speed_text(self.run.infos[-1]["speed_mps"])
            message = (
                "press Enter to start",
                f"run {self.run_index + 1} of {self.plan.n_runs}, from {start}",
                "",
                *key_table(DRIVE_ACTIONS),
            )
        elif phase is Phase.COUNTDOWN:
            countdown = str(math.ceil(self.countdown * self.step_s)) if self.countdown else "GO"
        elif phase is Phase.ENDED:
            message = (
                f"{_end_text(self.result.end_reasons[-1])} — press Enter for the next run",
                f"{self.summary[-1]}: recorded",
                f"next: run {self.run_index + 2} of {self.plan.n_runs}    Esc ends the session",
            )
        elif phase is Phase.SUMMARY:
            message = (
                f"{_end_text(self.result.end_reasons[-1])} — that was the last run",
                *self.summary,
                f"{len(self.result.episodes)} run(s) recorded in {self.result.path}",
                "press any key to close",
            )
        else:
            if run.n_steps < GO_STEPS and self.countdown_steps:
                countdown = "GO"
            if run.perturbation is not None and np.any(run.perturbation.current != 0):
                steer, force = run.perturbation.current
                pulse = (float(steer), float(force))
            if self.meter.slow:
                factor, fps = self.meter.real_time_factor, self.meter.fps
                warning = (
                    f"SLOW: {factor:.2f} x real time ({fps:.0f} of {1 / self.step_s:.0f} fps) "
                    "— close other programs"
                )
        return HudOverlay(countdown=countdown, message=message, warning=warning, pulse=pulse)


@dataclass(frozen=True)
class _Plan:
    """The session's runs: how many, their roads, countdown, perturbation and the hooks."""

    n_runs: int
    road_seed: int
    road_length_m: float
    countdown_s: float
    perturbation: Perturbation | None
    on_frame: Callable[[SessionFrame], None] | None
    companion: SessionCompanion | None = None
    driver_policy: Policy | None = None


def drive_session(
    driver_name: str,
    out: str | os.PathLike[str],
    *,
    n_episodes: int = 1,
    road_seed: int = 0,
    road_length_m: float = 2000.0,
    mode: WriteMode = "create",
    input_mode: InputMode = "auto",
    rates: RampRates = DEFAULT_RAMP_RATES,
    axes: GamepadAxes = DEFAULT_GAMEPAD_AXES,
    speed_mps: float = DRIVE_SPEED_MPS,
    countdown_s: float = 3.0,
    perturbation: Perturbation | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    render_mode: Literal["human", "rgb_array"] = "human",
    on_frame: Callable[[SessionFrame], None] | None = None,
    companion: SessionCompanion | None = None,
    driver_policy: Policy | None = None,
) -> SessionResult:
    """Let a person drive ``n_episodes`` runs on roads ``road_seed``, ``road_seed + 1``, … from
    ``speed_mps``, recording each (module docstring). ``companion`` rides along (advice, its keys and
    fields); ``driver_policy`` gives the commands instead of the keys (recorded as a scripted driver).

    ``render_mode="human"`` needs a real display (ValueError "drive needs a real display: ..." before
    anything is opened); ``"rgb_array"`` draws off screen, unpaced, for tests and synthetic people
    (``on_frame``).
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    if not (math.isfinite(countdown_s) and countdown_s >= 0):
        raise ValueError(f"countdown_s must be a finite number >= 0, got {countdown_s}")
    if render_mode not in ("human", "rgb_array"):
        raise ValueError(f"render_mode must be 'human' or 'rgb_array', got {render_mode!r}")
    if env_kwargs is not None and "speed_mps" in env_kwargs:
        raise ValueError("give the start speed as speed_mps, not in env_kwargs")
    if render_mode == "human":
        require_display("drive")
    env = gym.make(hcs_gym.ENV_ID, **{**dict(env_kwargs or {}), "speed_mps": speed_mps})
    try:
        pygame.display.init()  # the event queue, in either render mode
        joystick = _joystick(input_mode)
        step_s = DT_S * env.unwrapped.config.action_repeat
        human = HumanDriver(
            env.action_space.low, env.action_space.high, step_s, InputTracker(), rates, joystick, axes
        )
        if companion is not None:
            human.tracker.actions = (*human.tracker.actions, *companion.actions)
        window = Window(Renderer(render_mode, fps=round(1 / step_s)), human.tracker)
    except BaseException:
        env.close()
        raise
    plan = _Plan(
        n_episodes, road_seed, road_length_m, countdown_s, perturbation, on_frame, companion, driver_policy
    )
    driver = (
        DriverInfo(driver_name, "human", human.params)
        if driver_policy is None
        else DriverInfo.of(driver_policy, driver_name, "scripted")
    )
    result = SessionResult(Path(out))
    try:
        with open_dataset(out, env, mode, description=f"{driver_name} driving HCSDriving-v0") as writer:
            session = _Session(env, window, human, driver, writer, plan, result)

            def save_before_exit() -> str:
                session.save_unfinished()
                return f"{len(result.episodes)} episode(s) of this session saved in {out}"

            try:
                with x_connection_guard(save_before_exit):  # a no-op unless SDL draws on X11
                    session.drive()
            except (WindowClosedError, KeyboardInterrupt):
                session.save_unfinished()
            except WindowLostError as lost:
                session.save_unfinished()
                raise WindowLostError(
                    f"{lost}; {len(result.episodes)} episode(s) of this session saved in {out}"
                ) from lost
    finally:
        window.close()
        env.close()
    return result
