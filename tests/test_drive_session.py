"""A person's drive (hcs_gym.recording.session, hcs-gym drive) driven by a synthetic person, headless.

The person posts pygame key events from ``on_frame`` (or before the command starts), as real keys
would arrive; the session runs off screen (``render_mode="rgb_array"`` / ``--headless``).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from itertools import count

import numpy as np
import pygame
import pytest

import hcs_gym.recording.session as session_module
from agents.cli import build_parser, main
from agents.commands._options import perturbation_of
from hcs_gym.layout import DEFAULT_SPEED_MPS
from hcs_gym.recording import load
from hcs_gym.recording.perturbation import DEMONSTRATION_PERTURBATION
from hcs_gym.recording.schema import SESSION_ENDED, EpisodeMetadata
from hcs_gym.recording.session import (
    DRIVE_SPEED_MPS,
    Phase,
    SessionFrame,
    display_problem,
    drive_session,
)
from hcs_gym.render import Renderer
from hcs_gym.render.hud import HudOverlay
from hcs_gym.render.pace import PaceMeter

Script = dict[int, list[tuple[int, bool]]]
"""Key events (key, down) posted at the driving frame showing step k of a run."""


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[tuple[list[str], HudOverlay | None]]:
    """The HUD lines and overlay of every frame drawn."""
    frames: list[tuple[list[str], HudOverlay | None]] = []
    draw = Renderer.draw

    def recording_draw(self, pose, speed_mps, steer_rad, force_N, hud_lines=(), overlay=None):
        frames.append((list(hud_lines), overlay))
        return draw(self, pose, speed_mps, steer_rad, force_N, hud_lines, overlay)

    monkeypatch.setattr(Renderer, "draw", recording_draw)
    return frames


def _post(key: int, down: bool = True) -> None:
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=key))


class Person:
    """Presses Enter when asked (after ``wait_frames`` frames of each prompt) and plays ``script``."""

    def __init__(self, script: Script | None = None, wait_frames: int = 0) -> None:
        self.script = script or {}
        self.wait_frames = wait_frames
        self.frames: list[SessionFrame] = []
        self._waited = 0

    def __call__(self, frame: SessionFrame) -> None:
        self.frames.append(frame)
        if frame.phase in (Phase.WAITING, Phase.ENDED, Phase.SUMMARY):
            self._waited += 1
            if self._waited > self.wait_frames:
                _post(pygame.K_RETURN)
                self._waited = 0
        elif frame.phase is Phase.DRIVING:
            for key, down in self.script.get(frame.step, []):
                _post(key, down)


def _drive(out, person: Callable[[SessionFrame], None], **kwargs):
    settings = {"road_length_m": 300.0, "countdown_s": 0.0, "render_mode": "rgb_array", **kwargs}
    return drive_session("pat", out, on_frame=person, **settings)


TAP: Script = {1: [(pygame.K_LEFT, True)], 11: [(pygame.K_LEFT, False)], 40: [(pygame.K_ESCAPE, True)]}
"""Left held for the 10 steps 2..11 (0.2 s), then Esc."""


def test_a_tap_at_90_kmh_moves_the_steering_at_most_0_02_rad(event_queue, tmp_path) -> None:
    _drive(tmp_path / "fast", Person(TAP), speed_mps=25.0)
    (episode,) = load(tmp_path / "fast")
    steer = episode.commands[:, 0]
    assert episode.n_steps == 40 and np.count_nonzero(np.diff(steer, prepend=0.0) > 0) == 10
    assert 0.01 < steer.max() <= 0.02  # 0.5 rad/s x (10 / 25)^2 x 0.2 s = 0.016 rad
    assert episode.metadata.reset_options["speed_mps"] == 25.0
    _drive(tmp_path / "slow", Person(TAP), speed_mps=5.0)  # below 10 m/s: the full 0.5 rad/s
    np.testing.assert_allclose(load(tmp_path / "slow")[0].commands[:, 0].max(), 0.1, rtol=1e-6)


def test_runs_wait_for_enter_count_down_and_say_why_they_ended(event_queue, tmp_path, drawn) -> None:
    person = Person({1: [(pygame.K_LEFT, True), (pygame.K_UP, True)]}, wait_frames=3)
    result = _drive(tmp_path / "runs", person, n_episodes=2, countdown_s=0.1)
    assert result.end_reasons == ["off_road", "off_road"] and result.episodes == [0, 1]
    phases = [frame.phase for frame in person.frames]
    first_drive = phases.index(Phase.DRIVING)
    # the car stands at the start while waiting for Enter (4 frames) and counting down (0.1 s = 5 steps)
    assert phases[:first_drive] == [Phase.WAITING] * 4 + [Phase.COUNTDOWN] * 5
    assert all(frame.step == 0 for frame in person.frames[:first_drive])
    assert person.frames[first_drive].step == 1
    overlays = [overlay for _, overlay in drawn]
    assert overlays[0].message[0] == "press Enter to start" and "Enter  start" in overlays[0].message
    assert overlays[0].message[1] == "run 1 of 2, from 10 m/s (36 km/h)"
    assert [o.countdown for o in overlays[4:9]] == ["1"] * 4 + ["GO"]
    ended = [o.message for o in overlays if o.message and "next run" in o.message[0]]
    assert ended and ended[0][0] == "OFF ROAD — press Enter for the next run"
    summary = overlays[-1].message
    assert summary[0] == "OFF ROAD — that was the last run" and summary[-1] == "press any key to close"
    assert summary[1].startswith("run 1: off road after") and summary[2].startswith("run 2: off road")
    episodes = load(tmp_path / "runs")
    assert [e.metadata.reset_seed for e in episodes] == [0, 1]
    assert all(e.metadata.env_kwargs["speed_mps"] == DRIVE_SPEED_MPS for e in episodes)
    for episode in episodes:
        pace = episode.metadata.pace
        assert set(pace) == {"real_time_factor_mean", "real_time_factor_min", "fps_mean", "fps_target"}
        assert pace["fps_target"] == 50.0 and pace["real_time_factor_min"] <= pace["real_time_factor_mean"]


def test_restart_discards_the_run_and_drives_its_road_again(event_queue, tmp_path) -> None:
    restarted: list[bool] = []
    enter = Person()

    def person(frame: SessionFrame) -> None:
        enter(frame)
        if frame.phase is Phase.DRIVING and frame.step == 20 and not restarted:
            _post(pygame.K_r)
            restarted.append(True)
        elif frame.phase is Phase.DRIVING and frame.step == 15 and restarted:
            _post(pygame.K_ESCAPE)

    result = _drive(tmp_path / "again", person, road_seed=4)
    assert result.restarts == 1 and result.end_reasons == [SESSION_ENDED]
    (episode,) = load(tmp_path / "again")
    assert episode.n_steps == 15 and episode.metadata.reset_seed == 4


def test_a_slow_machine_is_shown_and_stored(event_queue, tmp_path, drawn, monkeypatch) -> None:
    wall = count()
    monkeypatch.setattr(
        session_module, "PaceMeter", lambda step_s: PaceMeter(step_s, clock=lambda: 0.03 * next(wall))
    )
    _drive(tmp_path / "slow", Person({60: [(pygame.K_ESCAPE, True)]}))
    warnings = [overlay.warning for _, overlay in drawn if overlay.warning]
    assert warnings[0] == "SLOW: 0.67 x real time (33 of 50 fps) — close other programs"
    assert any(line == "  33 fps   0.67 x real time" for lines, _ in drawn for line in lines)
    pace = load(tmp_path / "slow")[0].metadata.pace
    np.testing.assert_allclose([pace["real_time_factor_mean"], pace["real_time_factor_min"]], 2 / 3)


def test_the_pace_meter_leaves_pauses_out_and_keeps_the_slowest_second() -> None:
    now = [0.0]
    meter = PaceMeter(0.02, window_steps=50, clock=lambda: now[0])

    def steps(intervals_s: list[float]) -> None:
        meter.tick()  # stepping starts (or resumes): no interval yet
        for interval in intervals_s:
            now[0] += interval
            meter.tick()

    steps([0.02] * 50 + [0.04] * 50)
    assert meter.real_time_factor == pytest.approx(0.5) and meter.slow
    now[0] += 100.0  # a pause
    meter.restart()
    steps([0.02] * 30)
    assert meter.real_time_factor == pytest.approx(1.0) and not meter.slow
    summary = meter.summary()
    assert summary["real_time_factor_min"] == pytest.approx(0.5)
    assert summary["real_time_factor_mean"] == pytest.approx(130 * 0.02 / (80 * 0.02 + 50 * 0.04))
    assert PaceMeter(0.02).summary() is None


def test_the_slowest_pace_is_never_faster_than_the_mean() -> None:
    """Full blocks at real time and a slow unfinished last block: the run's mean is below every
    full block, and the minimum must not claim the run was faster than it was."""
    now = [0.0]
    meter = PaceMeter(0.02, window_steps=50, clock=lambda: now[0])
    meter.tick()
    for interval in [0.02] * 50 + [0.2] * 10:
        now[0] += interval
        meter.tick()
    summary = meter.summary()
    assert summary["real_time_factor_mean"] == pytest.approx(60 * 0.02 / (50 * 0.02 + 10 * 0.2))
    assert summary["real_time_factor_min"] == summary["real_time_factor_mean"] < 1.0


def _parse(argv: list[str]) -> argparse.Namespace:
    return build_parser().parse_args(argv)


def test_a_perturbed_drive_stores_the_persons_command_as_intended(
    event_queue, tmp_path, drawn, monkeypatch
) -> None:
    out = tmp_path / "pulses"
    argv = ["drive", "--driver", "pat", "--road-length", "300", "--out", str(out), "--headless"]
    argv += ["--countdown", "0", "--speed", "15", "--steer-rate", "0.3", "--perturb", "0.01", "800"]
    argv += ["--perturb-fraction", "1"]
    draw = Renderer.draw

    def escape_at_frame_80(self, *args, **kwargs):
        if len(drawn) == 80:
            _post(pygame.K_ESCAPE)
        return draw(self, *args, **kwargs)

    monkeypatch.setattr(Renderer, "draw", escape_at_frame_80)
    _post(pygame.K_RETURN)
    assert main(argv) == 0
    (episode,) = load(out)
    meta = episode.metadata
    assert meta.perturbation == DEMONSTRATION_PERTURBATION.spec(0) | {"active_fraction": 1.0}
    assert (meta.driver_params["steer_radps"], meta.driver_params["centre_radps"]) == (0.3, 0.6)
    assert meta.reset_options["speed_mps"] == 15.0
    assert np.all(episode.intended_commands == 0.0)  # no key: the person commanded nothing
    pulses = episode.commands
    assert np.all(pulses[:50] == pulses[0]) and np.any(pulses[50] != pulses[0]) and np.all(pulses[0] != 0)
    markers = [overlay.pulse for _, overlay in drawn if overlay is not None and overlay.pulse is not None]
    np.testing.assert_allclose(markers[0], pulses[0], rtol=1e-6)
    assert "perturbed ±0.01 rad ±800 N" in drawn[-1][0][0]


def test_record_and_drive_share_the_demonstrations_perturbation_defaults() -> None:
    import agents.compare.recipes as recipes

    assert recipes.DEMONSTRATION_PERTURBATION is DEMONSTRATION_PERTURBATION
    for command, driver, speed in (("record", "stan", DEFAULT_SPEED_MPS), ("drive", "pat", DRIVE_SPEED_MPS)):
        args = _parse([command, "--driver", driver, "--perturb", "0.01", "800"])
        assert perturbation_of(args) == DEMONSTRATION_PERTURBATION
        assert args.speed == speed
    assert _parse(["record", "--driver", "stan"]).speed == 20.0  # record's start speed is the env's


@pytest.mark.parametrize(
    ("extra", "problem"),
    [
        ([], "drive needs a real display: SDL_VIDEODRIVER=dummy draws no window"),
        (["--speed", "90"], "--speed must be in [0, "),
        (["--steer-rate", "0"], "--steer-rate must be in (0, 10] rad/s, got 0"),
        (["--gamepad-deadzone", "1.5"], "--gamepad-deadzone: GamepadAxes.deadzone must be in [0, 1)"),
        (
            ["--perturb", "0.01", "800", "--perturb-hold", "0"],
            "argument --perturb-hold: must be an integer in [1, 15000] steps, got 0",
        ),
    ],
)
def test_drive_refuses_bad_settings_and_a_missing_display_before_anything_is_written(
    tmp_path, monkeypatch, capsys, extra: list[str], problem: str
) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    out = tmp_path / "nobody"
    assert main(["drive", "--driver", "pat", "--out", str(out), *extra]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"hcs-gym drive: error: {problem}") and error.count("\n") == 1
    assert not out.exists()


def test_display_problems() -> None:
    assert display_problem({}, "linux") == "neither DISPLAY nor WAYLAND_DISPLAY is set"
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux") is None
    assert display_problem({"DISPLAY": ":0", "SDL_VIDEODRIVER": "offscreen"}, "linux") is not None
    assert display_problem({}, "darwin") is None and display_problem({}, "win32") is None


def test_version_2_metadata_loads_without_a_pace(event_queue, tmp_path) -> None:
    _drive(tmp_path / "old", Person({3: [(pygame.K_ESCAPE, True)]}))
    document = load(tmp_path / "old")[0].metadata.to_dict()
    assert document["schema_version"] == 4 and document["pace"] is not None
    del document["pace"]
    document["schema_version"] = 2
    meta = EpisodeMetadata.from_json(json.dumps(document), "old")
    assert meta.pace is None and meta.schema_version == 2
    with pytest.raises(ValueError, match="pace values must be finite numbers"):
        EpisodeMetadata.from_json(json.dumps({**document, "schema_version": 3, "pace": {"fps": "x"}}), "bad")


class FakeX11:
    """libX11's XSetIOErrorHandler, recording the handlers the drive window installs."""

    def __init__(self) -> None:
        self.handlers: list[object] = []

        def set_handler(handler: object) -> int:
            self.handlers.append(handler)
            return 0

        self.XSetIOErrorHandler = set_handler


def test_a_lost_x_connection_commits_the_run_before_xlib_ends_the_process(
    event_queue, tmp_path, monkeypatch, capsys
) -> None:
    """Xlib's fatal IO error ends the process from C: the installed handler saves the run first."""
    import os

    from hcs_gym.render import x11

    fake = FakeX11()
    monkeypatch.setattr(x11, "libx11", lambda: fake)
    saved_at_exit: list[int] = []

    def exit_process(status: int) -> None:
        saved_at_exit.append(len(load(tmp_path / "lost")))  # what a process ending here would leave
        raise SystemExit(status)

    monkeypatch.setattr(os, "_exit", exit_process)  # the handler's own exit, not pytest's

    class LosesTheServer(Person):
        def __call__(self, frame: SessionFrame) -> None:
            super().__call__(frame)
            if frame.phase is Phase.DRIVING and frame.step == 30:
                assert fake.handlers == [x11._HANDLER]
                x11.on_x_io_error(None)  # the X server goes away mid-run: what Xlib calls

    with pytest.raises(SystemExit) as ended:
        _drive(tmp_path / "lost", LosesTheServer())
    assert ended.value.code == x11.X_IO_ERROR_EXIT_STATUS and saved_at_exit == [1]
    (episode,) = load(tmp_path / "lost")
    assert episode.metadata.end_reason == "session_ended" and 25 <= episode.n_steps <= 31
    assert "the X connection was lost; 1 episode(s) of this session saved in" in capsys.readouterr().err
    assert fake.handlers[-1] is None  # the previous handler (none) is put back


def test_the_x_guard_does_nothing_off_x11() -> None:
    from hcs_gym.render.x11 import x_connection_guard

    with x_connection_guard(lambda: "nothing") as installed:  # SDL_VIDEODRIVER=dummy here
        assert installed is False
