"""A person drives HCSDriving-v0 in its window and every episode is recorded (``hcs-gym drive``).

The frame is :class:`hcs_gym.render.Renderer`'s driver's perspective view, HUD and map — the view of
``render_mode="human"`` — drawn by the session itself because it adds HUD lines the env's own
``render()`` does not take: "● REC" with the driver's name and the episode count, the elapsed time,
the distance along the road and the key help (the Renderer's HUD shows speed, steering and the
gas/brake bar), through a :class:`~hcs_gym.render.window.Window`. In ``"human"`` mode the Renderer
holds 50 frames per second, one env step per frame, so the drive runs in real time.

Each episode is committed the moment it ends. Esc, closing the window or Ctrl-C ends the session and
saves the episode in progress as well (flagged truncated at its last step, ``end_reason``
``"session_ended"``): a person's drive cannot be regenerated. So does a display that goes away
under the window (``pygame.error``, raised again as :class:`~hcs_gym.render.window.WindowLostError` once
the episode is saved); only an X IO error on which Xlib ends the process itself cannot be caught.
Space pauses (the frame stays, time stops). The keys are the windows' one key map
(:mod:`hcs_gym.recording.keymap`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import pygame

import hcs_gym
from hcs_gym.layout import DT_S
from hcs_gym.recording.keyboard import DEFAULT_RAMP_RATES, HumanDriver, InputTracker, RampRates
from hcs_gym.recording.recorder import DriverInfo, EpisodeRun, commit, open_dataset, random_road_options
from hcs_gym.recording.schema import SESSION_ENDED
from hcs_gym.recording.storage import WriteMode
from hcs_gym.render import Renderer
from hcs_gym.render.window import Window, WindowClosedError, WindowLostError

InputMode = Literal["auto", "keyboard", "gamepad"]


@dataclass
class SessionResult:
    """What a session saved: the dataset, the committed episode indices and their end reasons."""

    path: Path
    episodes: list[int] = field(default_factory=list)
    end_reasons: list[str] = field(default_factory=list)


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


def _drive_episode(run: EpisodeRun, window: Window, title: str) -> bool:
    """Play ``run`` one frame per step until it ends (False) or the person ends the session (True).

    :class:`~hcs_gym.render.window.WindowLostError` (the display went away) propagates.
    """
    try:
        run.play(lambda env, info, command: window.follow(env, info, command, [title]))
    except (WindowClosedError, KeyboardInterrupt):
        return True
    return False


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
    env_kwargs: Mapping[str, Any] | None = None,
    render_mode: Literal["human", "rgb_array"] = "human",
) -> SessionResult:
    """Let a person drive ``n_episodes`` roads (seeds ``road_seed``, ``road_seed + 1``, …), recording each.

    ``render_mode="rgb_array"`` draws off screen without pacing (tests post key events instead of
    pressing keys).
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    pygame.display.init()  # the event queue, in either render mode
    joystick = _joystick(input_mode)
    tracker = InputTracker()
    env = gym.make(hcs_gym.ENV_ID, **dict(env_kwargs or {}))
    step_s = DT_S * env.unwrapped.config.action_repeat
    human = HumanDriver(env.action_space.low, env.action_space.high, step_s, tracker, rates, joystick)
    driver = DriverInfo(driver_name, "human", human.params)
    window = Window(Renderer(render_mode), tracker)
    result = SessionResult(Path(out))
    try:
        with open_dataset(out, env, mode, description=f"{driver_name} driving HCSDriving-v0") as writer:
            for episode in range(n_episodes):
                run = EpisodeRun(
                    env,
                    human,
                    random_road_options(road_seed + episode, road_length_m),
                    reset_seed=road_seed + episode,
                )
                lost: WindowLostError | None = None
                try:
                    ended_early = _drive_episode(
                        run, window, f"● REC {driver_name}  episode {episode + 1}/{n_episodes}"
                    )
                except WindowLostError as error:
                    ended_early, lost = True, error
                if ended_early:
                    if run.n_steps:
                        result.episodes.append(commit(writer, run, driver, end_reason=SESSION_ENDED))
                        result.end_reasons.append(SESSION_ENDED)
                    if lost is not None:
                        raise WindowLostError(
                            f"{lost}; {len(result.episodes)} episode(s) of this session saved in {out}"
                        ) from lost
                    break
                result.episodes.append(commit(writer, run, driver))
                result.end_reasons.append(str(run.end_reason))
    finally:
        window.close()
        env.close()
    return result
