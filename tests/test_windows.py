"""The windows (drive, replay --render, rollout --render): one key map, closing, pausing, a lost display."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pygame
import pytest

from agents.cli import main
from agents.commands import _options
from hcs_gym.recording import DriverInfo, load, record
from hcs_gym.recording.keymap import (
    DRIVE_ACTIONS,
    KEY_MAP,
    VIEWER_ACTIONS,
    Action,
    KeyInput,
    key_help,
)
from hcs_gym.recording.schema import SESSION_ENDED
from hcs_gym.recording.session import Phase, SessionFrame, drive_session
from hcs_gym.render import Renderer
from hcs_gym.render.window import Window, WindowClosedError, WindowLostError

ROAD_XY = np.array([[0.0, 0.0], [500.0, 0.0]])
POSE = np.array([10.0, 0.0, 0.0])


def _post(key: int) -> None:
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))


def _escape_after(monkeypatch: pytest.MonkeyPatch, n_frames: int) -> None:
    """Esc is pressed while the n-th frame (of any Renderer) is drawn."""
    draw = Renderer.draw
    frames = {"n": 0}

    def draw_then_escape(self: Renderer, *args: object, **kwargs: object) -> object:
        frames["n"] += 1
        if frames["n"] == n_frames:
            _post(pygame.K_ESCAPE)
        return draw(self, *args, **kwargs)

    monkeypatch.setattr(Renderer, "draw", draw_then_escape)


class _Zero:
    """Coasts straight on: the command (0 rad, 0 N) at every step."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(2, np.float32), None


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[list[str]]:
    """The HUD lines of every frame any Renderer draws."""
    lines: list[list[str]] = []
    draw = Renderer.draw

    def recording_draw(self, pose, speed_mps, steer_rad, force_N, hud_lines=(), overlay=None):
        lines.append(list(hud_lines))
        return draw(self, pose, speed_mps, steer_rad, force_N, hud_lines, overlay)

    monkeypatch.setattr(Renderer, "draw", recording_draw)
    return lines


def _press_enter_when_asked(frame: SessionFrame) -> None:
    if frame.phase in (Phase.WAITING, Phase.ENDED, Phase.SUMMARY):
        _post(pygame.K_RETURN)


def _window(actions: tuple[Action, ...] = VIEWER_ACTIONS) -> Window:
    window = Window(Renderer("rgb_array", 320, 180), KeyInput(actions))
    window.set_road(ROAD_XY, 7.0)
    return window


def test_every_key_has_one_meaning_and_the_help_comes_from_the_map() -> None:
    codes = [code for binding in KEY_MAP for code in binding.codes]
    assert len(codes) == len(set(codes)) and {b.action for b in KEY_MAP} == set(Action)
    assert key_help(VIEWER_ACTIONS) == "Space pause · N next episode · Esc end"
    assert key_help(VIEWER_ACTIONS, paused=True) == "PAUSED · Space resumes · N next episode · Esc end"
    # the commands' --help spells the keys out (no heavy import there): the same text
    assert key_help(VIEWER_ACTIONS) == _options.VIEWER_KEYS_HELP
    assert key_help(DRIVE_ACTIONS) == _options.DRIVE_KEYS_HELP


def test_a_window_answers_only_its_actions(event_queue) -> None:
    keys = KeyInput(VIEWER_ACTIONS)
    for key in (pygame.K_a, pygame.K_n, pygame.K_r):
        _post(key)
    keys.poll()
    assert not keys.held and keys.take(Action.NEXT) and not keys.take(Action.NEXT) and not keys.presses
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    keys.poll()
    assert keys.quit_requested


def test_pause_holds_the_frame_until_escape_ends_the_window(event_queue, drawn, monkeypatch) -> None:
    window = _window()
    _post(pygame.K_SPACE)
    _escape_after(monkeypatch, 5)
    with pytest.raises(WindowClosedError):
        window.show(POSE, 10.0, 0.0, 0.0, ["REPLAY bob"])
    assert len(drawn) == 5 and drawn[0] == ["REPLAY bob", key_help(VIEWER_ACTIONS)]
    assert drawn[-1][-1].startswith("PAUSED")


def test_next_skips_drawing_until_the_next_road(event_queue, drawn) -> None:
    window = _window()
    _post(pygame.K_n)
    window.show(POSE, 10.0, 0.0, 0.0, [])
    window.show(POSE, 10.0, 0.0, 0.0, [])
    assert len(drawn) == 1 and window.skipping
    window.set_road(ROAD_XY, 7.0)
    window.show(POSE, 10.0, 0.0, 0.0, [])
    assert len(drawn) == 2


def test_ctrl_c_and_escape_end_a_with_block_quietly(event_queue) -> None:
    with _window() as window:
        raise KeyboardInterrupt
    assert window.stopped == "Ctrl-C"
    _post(pygame.K_ESCAPE)
    with _window() as window:
        window.show(POSE, 10.0, 0.0, 0.0, [])
    assert window.stopped == "ended in the window"


@pytest.mark.parametrize("where", ["draw", "events"])
def test_a_lost_display_is_an_os_error(event_queue, monkeypatch: pytest.MonkeyPatch, where: str) -> None:
    def gone(*args: object, **kwargs: object) -> None:
        raise pygame.error("video system not initialized")

    window = _window()
    monkeypatch.setattr(*((Renderer, "draw", gone) if where == "draw" else (pygame.event, "get", gone)))
    with pytest.raises(WindowLostError, match=r"window was lost \(video system not initialized\)") as caught:
        window.show(POSE, 10.0, 0.0, 0.0, [])
    assert isinstance(caught.value, OSError)


def _lose_display_after(monkeypatch: pytest.MonkeyPatch, n_polls: int) -> None:
    """pygame's event queue raises as when the X server goes away, from the n-th poll on."""
    get = pygame.event.get
    polls = {"n": 0}

    def get_until_lost(*args: object, **kwargs: object) -> list[pygame.event.Event]:
        polls["n"] += 1
        if polls["n"] >= n_polls:
            raise pygame.error("video system not initialized")
        return get(*args, **kwargs)

    monkeypatch.setattr(pygame.event, "get", get_until_lost)


def test_drive_keeps_the_episode_when_the_display_is_lost(event_queue, monkeypatch, tmp_path) -> None:
    out = tmp_path / "erin"
    _lose_display_after(monkeypatch, 30)
    with pytest.raises(WindowLostError, match=r"1 episode\(s\) of this session saved"):
        drive_session(
            "erin",
            out,
            n_episodes=2,
            road_length_m=300.0,
            countdown_s=0.0,
            render_mode="rgb_array",
            on_frame=_press_enter_when_asked,
        )
    (episode,) = load(out)
    assert episode.n_steps == 29 and episode.metadata.end_reason == SESSION_ENDED
    monkeypatch.undo()
    _escape_after(monkeypatch, 10)
    result = drive_session(
        "erin",
        out,
        mode="append",
        road_seed=1,
        countdown_s=0.0,
        render_mode="rgb_array",
        on_frame=_press_enter_when_asked,
    )
    assert result.episodes == [1] and len(load(out)) == 2


def test_drive_command_reports_a_lost_display_on_one_line_and_the_next_drive_appends(
    event_queue, monkeypatch, tmp_path, capsys
) -> None:
    out = tmp_path / "fay"
    argv = [
        "drive",
        "--driver",
        "fay",
        "--road-length",
        "300",
        "--out",
        str(out),
        "--headless",
        "--countdown",
        "0",
    ]
    _post(pygame.K_RETURN)  # start the run
    _lose_display_after(monkeypatch, 5)
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.startswith("hcs-gym drive: error: the window was lost") and error.count("\n") == 1
    assert [e.n_steps for e in load(out)] == [4]
    monkeypatch.undo()
    _post(pygame.K_RETURN)
    _escape_after(monkeypatch, 10)
    assert main([*argv, "--append"]) == 0
    assert len(load(out)) == 2


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    return record(
        _Zero(),
        DriverInfo("zoe", "scripted"),
        tmp_path / "zoe",
        n_episodes=2,
        road_seed=3,
        road_length_m=100.0,
        progress=False,
    )


def test_replay_of_a_dataset_without_episodes_is_an_error(tmp_path, capsys) -> None:
    import gymnasium as gym

    import hcs_gym
    from hcs_gym.recording.recorder import open_dataset

    env = gym.make(hcs_gym.ENV_ID)
    open_dataset(tmp_path / "empty", env).close()
    env.close()
    assert main(["replay", str(tmp_path / "empty")]) == 2
    assert capsys.readouterr().err == f"hcs-gym replay: error: {tmp_path / 'empty'} has no episodes\n"


def test_replay_window_shows_what_plays_and_escape_stops_it(
    event_queue, dataset, drawn, monkeypatch, capsys
) -> None:
    _escape_after(monkeypatch, 3)
    assert main(["replay", str(dataset), "--render"]) == 0
    out = capsys.readouterr().out
    assert "stopped (ended in the window) after 0 of 2 episode(s)" in out and "exact" not in out
    assert drawn[0][0] == "REPLAY  zoe  episode 0  (1/2)" and drawn[0][-1] == key_help(VIEWER_ACTIONS)


def test_replay_window_next_skips_and_ctrl_c_stops_without_a_traceback(
    event_queue, dataset, drawn, monkeypatch, capsys
) -> None:
    _post(pygame.K_n)  # episode 0 replays unseen; episode 1 is shown until Ctrl-C
    follow = Window.follow

    def interrupted_follow(self, env, info, command, lines):
        if len(drawn) > 3:
            raise KeyboardInterrupt
        follow(self, env, info, command, lines)

    monkeypatch.setattr(Window, "follow", interrupted_follow)
    assert main(["replay", str(dataset), "--render"]) == 0
    out = capsys.readouterr().out
    assert "stopped (Ctrl-C) after 1 of 2 episode(s)" in out and "replay is exact" in out
    assert drawn[0][0].endswith("(1/2)") and drawn[-1][0] == "REPLAY  zoe  episode 1  (2/2)"


def test_rollout_window_shows_the_model_and_closing_it_keeps_the_finished_episodes(
    event_queue, monkeypatch, drawn, tmp_path, capsys
) -> None:
    agent = _Zero()
    agent.describe = lambda: "a coasting model"
    agent.representation = SimpleNamespace(to_dict=lambda: {})
    monkeypatch.setattr("agents.imitation.hcs.HCSAgent.load", lambda path: agent)
    _post(pygame.K_n)  # episode 0 is driven unseen to its end and recorded
    _escape_after(monkeypatch, 3)
    out = tmp_path / "model-v0"
    argv = ["rollout", "m.npz", "--episodes", "2", "--road-length", "100", "--render", "--record", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "stopped (ended in the window) after 1 of 2 episode(s)" in printed
    assert [e.index for e in load(out)] == [0]
    assert drawn[0][:2] == ["MODEL  m  episode 1/2  road 0", f"● REC {out}"]
    assert drawn[-1][0] == "MODEL  m  episode 2/2  road 1"
