"""A person drives HCSDriving-v0 in its window and every episode is recorded (``hcs-gym drive``).

The frame is :class:`hcs_gym.render.Renderer`'s driver's perspective view, HUD and map — the view of
``render_mode="human"`` — drawn by the session itself because it adds HUD lines the env's own
``render()`` does not take: a red "● REC" with the dataset's name, the elapsed time and the episode
count (the Renderer's HUD shows speed, steering and the gas/brake bar). In ``"human"`` mode the
Renderer holds 50 frames per second, one env step per frame, so the drive runs in real time.

Each episode is committed the moment it ends. Esc, closing the window or Ctrl-C ends the session and
saves the episode in progress as well (flagged truncated at its last step, ``end_reason``
``"session_ended"``): a person's drive cannot be regenerated. Space pauses (the frame stays, time
stops).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np

import hcs_gym
from hcs_gym.layout import DT_S
from hcs_gym.recording.keyboard import DEFAULT_RAMP_RATES, HumanDriver, InputTracker, RampRates
from hcs_gym.recording.recorder import DriverInfo, EpisodeRun, commit, open_dataset, random_road_options
from hcs_gym.recording.schema import SESSION_ENDED
from hcs_gym.recording.storage import WriteMode

InputMode = Literal["auto", "keyboard", "gamepad"]


@dataclass
class SessionResult:
    """What a session saved: the dataset, the committed episode indices and their end reasons."""

    path: Path
    episodes: list[int] = field(default_factory=list)
    end_reasons: list[str] = field(default_factory=list)


def _joystick(input_mode: InputMode) -> Any | None:
    import pygame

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


def _hud_lines(
    name: str, run: EpisodeRun, step_s: float, episode: int, n_episodes: int, paused: bool
) -> list[str]:
    info = run.infos[-1]
    return [
        f"● REC {name}  episode {episode + 1}/{n_episodes}",
        f"{info['speed_mps'] * 3.6:5.0f} km/h   t {run.n_steps * step_s:6.1f} s",
        f"{info['arc_length_m']:6.0f} / {info['road_length_m']:.0f} m",
        "PAUSED — Space resumes, Esc ends" if paused else "Space pause · Esc end",
    ]


def _drive_episode(
    run: EpisodeRun, tracker: InputTracker, renderer: Any, hud: Callable[[bool], list[str]]
) -> bool:
    """Play ``run`` one frame per step until it ends (False) or the person ends the session (True)."""
    try:
        while True:
            tracker.poll()
            if tracker.quit_requested:
                return True
            if not tracker.paused and run.step():
                return False
            command = run.actions[-1] if run.actions else np.zeros(2)
            info = run.infos[-1]
            renderer.draw(
                info["pose"], info["speed_mps"], float(command[0]), float(command[1]), hud(tracker.paused)
            )
    except KeyboardInterrupt:
        return True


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
    import pygame

    from hcs_gym.render import Renderer

    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    pygame.display.init()  # the event queue, in either render mode
    joystick = _joystick(input_mode)
    tracker = InputTracker()
    env = gym.make(hcs_gym.ENV_ID, **dict(env_kwargs or {}))
    step_s = DT_S * env.unwrapped.config.action_repeat
    human = HumanDriver(env.action_space.low, env.action_space.high, step_s, tracker, rates, joystick)
    driver = DriverInfo(driver_name, "human", human.params)
    renderer = Renderer(render_mode)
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
                road = env.unwrapped.road
                renderer.set_road(road.median_xy(), road.width_m)
                ended_early = _drive_episode(
                    run,
                    tracker,
                    renderer,
                    lambda paused, run=run, episode=episode: _hud_lines(
                        driver_name, run, step_s, episode, n_episodes, paused
                    ),
                )
                if ended_early:
                    if run.n_steps:
                        result.episodes.append(commit(writer, run, driver, end_reason=SESSION_ENDED))
                        result.end_reasons.append(SESSION_ENDED)
                    break
                result.episodes.append(commit(writer, run, driver))
                result.end_reasons.append(str(run.end_reason))
    finally:
        renderer.close()
        env.close()
    return result
