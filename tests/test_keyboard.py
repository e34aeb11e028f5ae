"""A person's input → commands (hcs_gym.recording.keyboard) and the recorded drive session, headless."""

from __future__ import annotations

import numpy as np
import pygame
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hcs_gym.layout import DT_S, FORCE_MAX_N, FORCE_MIN_N, OBS_V_ETA, OBS_V_XI, STEER_LIMIT_RAD
from hcs_gym.recording import load, replay
from hcs_gym.recording.keyboard import (
    ControlKeys,
    GamepadAxes,
    HumanDriver,
    InputTracker,
    RampRates,
    gamepad_command,
    ramp_command,
)
from hcs_gym.recording.schema import SESSION_ENDED
from hcs_gym.recording.session import Phase, SessionFrame, drive_session

LOW = np.array([-STEER_LIMIT_RAD, FORCE_MIN_N])
HIGH = np.array([STEER_LIMIT_RAD, FORCE_MAX_N])
RATES = RampRates()


def _post(key: int, down: bool = True) -> None:
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=key))


def _press_enter_when_asked(frame: SessionFrame) -> None:
    """A person who starts every run and closes the summary."""
    if frame.phase in (Phase.WAITING, Phase.ENDED, Phase.SUMMARY):
        _post(pygame.K_RETURN)


def _hold(
    keys: ControlKeys, n_steps: int, start: np.ndarray | None = None, speeds_mps: np.ndarray | None = None
) -> np.ndarray:
    command = np.zeros(2) if start is None else start
    speeds_mps = np.zeros(n_steps) if speeds_mps is None else speeds_mps
    out = []
    for speed in speeds_mps[:n_steps]:
        command = ramp_command(command, keys, LOW, HIGH, DT_S, RATES, speed)
        out.append(command)
    return np.array(out)


def test_held_keys_ramp_at_their_rates_to_the_stops():
    k = np.arange(1, 61)
    left_gas = _hold(ControlKeys(left=True, gas=True), 60)
    np.testing.assert_allclose(
        left_gas[:, 0], np.minimum(STEER_LIMIT_RAD, k * RATES.steer_radps * DT_S), atol=1e-12
    )
    np.testing.assert_allclose(left_gas[:, 1], np.minimum(FORCE_MAX_N, k * RATES.gas_nps * DT_S), atol=1e-9)
    right_brake = _hold(ControlKeys(right=True, brake=True), 60)
    np.testing.assert_allclose(
        right_brake[:, 0], -np.minimum(STEER_LIMIT_RAD, k * RATES.steer_radps * DT_S), atol=1e-12
    )
    np.testing.assert_allclose(
        right_brake[:, 1], np.maximum(FORCE_MIN_N, -k * RATES.brake_nps * DT_S), atol=1e-9
    )
    # released: back to the centre and to 0 N at the release rates
    released = _hold(ControlKeys(), 30, start=left_gas[-1])
    np.testing.assert_allclose(
        released[:, 0], np.maximum(0.0, STEER_LIMIT_RAD - k[:30] * RATES.centre_radps * DT_S), atol=1e-12
    )
    np.testing.assert_allclose(
        released[:, 1], np.maximum(0.0, FORCE_MAX_N - k[:30] * RATES.release_nps * DT_S), atol=1e-9
    )


def test_brake_wins_over_gas_and_opposite_keys_cancel():
    both = _hold(ControlKeys(left=True, right=True, gas=True, brake=True), 10)
    assert np.all(both[:, 0] == 0.0) and np.all(np.diff(both[:, 1]) < 0)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.booleans(), st.booleans(), st.booleans(), st.booleans()), min_size=1, max_size=200)
)
def test_any_key_sequence_stays_within_limits_and_rates(sequence):
    command = np.zeros(2)
    max_steer_step = max(RATES.steer_radps, RATES.centre_radps) * DT_S
    max_force_step = max(RATES.gas_nps, RATES.brake_nps, RATES.release_nps) * DT_S
    for left, right, gas, brake in sequence:
        new = ramp_command(command, ControlKeys(left, right, gas, brake), LOW, HIGH, DT_S, RATES)
        assert np.all(new >= LOW) and np.all(new <= HIGH)
        assert abs(new[0] - command[0]) <= max_steer_step + 1e-12
        assert abs(new[1] - command[1]) <= max_force_step + 1e-9
        command = new


def test_gamepad_axes_map_to_the_article_ranges():
    assert np.array_equal(gamepad_command(0.0, 0.0, LOW, HIGH), [0.0, 0.0])
    assert np.array_equal(gamepad_command(0.05, -0.05, LOW, HIGH), [0.0, 0.0])  # inside the dead zone
    np.testing.assert_allclose(gamepad_command(-1.0, -1.0, LOW, HIGH), [STEER_LIMIT_RAD, FORCE_MAX_N])
    np.testing.assert_allclose(gamepad_command(1.0, 1.0, LOW, HIGH), [-STEER_LIMIT_RAD, FORCE_MIN_N])
    half = 0.08 + 0.5 * (1 - 0.08)
    np.testing.assert_allclose(
        gamepad_command(-half, half, LOW, HIGH), [STEER_LIMIT_RAD / 2, FORCE_MIN_N / 2]
    )


class _FakeJoystick:
    def __init__(self, axes: list[float]) -> None:
        self.axes = axes

    def get_axis(self, index: int) -> float:
        return self.axes[index]

    def get_name(self) -> str:
        return "fake pad"


def test_human_driver_reads_a_gamepad():
    driver = HumanDriver(LOW, HIGH, DT_S, InputTracker(), joystick=_FakeJoystick([-1.0, 1.0]))
    action, state = driver.predict(np.zeros(35, np.float32), episode_start=np.array([True]))
    assert state is None and action.dtype == np.float32
    np.testing.assert_allclose(action, [STEER_LIMIT_RAD, FORCE_MIN_N], rtol=1e-6)
    assert driver.params["input"] == "gamepad" and driver.params["joystick_name"] == "fake pad"


@settings(max_examples=40, deadline=None)
@given(st.floats(10.0, 60.0), st.floats(0.0, 1.0))
def test_a_full_stick_asks_the_same_lateral_acceleration_at_every_speed(speed_mps, stick):
    """Above 10 m/s the range shrinks as (v0/v)^2, so v^2 * delta (lateral acceleration x L) is fixed."""
    observation = np.zeros(35, np.float32)
    observation[OBS_V_ETA] = speed_mps
    driver = HumanDriver(LOW, HIGH, DT_S, InputTracker(), joystick=_FakeJoystick([-1.0, stick]))
    steer = float(driver.predict(observation)[0][0])
    np.testing.assert_allclose(steer * speed_mps**2, STEER_LIMIT_RAD * 10.0**2, rtol=1e-5)
    assert GamepadAxes().steer_range(5.0) == 1.0  # slower: the whole range
    assert abs(steer - STEER_LIMIT_RAD * min(1.0, (10.0 / speed_mps) ** 2)) < 1e-6
    with pytest.raises(ValueError, match="full_range_speed_mps"):
        GamepadAxes(full_range_speed_mps=0.0)


def test_tracker_follows_posted_key_events(event_queue):
    tracker = InputTracker()
    for key in (pygame.K_a, pygame.K_w, pygame.K_SPACE):
        _post(key)
    tracker.poll()
    assert tracker.controls() == ControlKeys(left=True, gas=True) and tracker.paused
    _post(pygame.K_a, down=False)
    _post(pygame.K_DOWN)
    _post(pygame.K_SPACE)
    tracker.poll()
    assert tracker.controls() == ControlKeys(gas=True, brake=True) and not tracker.paused
    pygame.event.post(pygame.event.Event(pygame.WINDOWFOCUSLOST))
    tracker.poll()
    assert tracker.controls() == ControlKeys() and not tracker.quit_requested
    _post(pygame.K_ESCAPE)
    tracker.poll()
    assert tracker.quit_requested


def test_drive_session_records_the_commands_the_keys_give(event_queue, tmp_path):
    _post(pygame.K_UP)
    _post(pygame.K_LEFT)  # held for the whole drive: the car ramps to full lock and leaves the road
    result = drive_session(
        "alice",
        tmp_path / "alice-v0",
        road_seed=7,
        road_length_m=300.0,
        countdown_s=0.0,
        render_mode="rgb_array",
        on_frame=_press_enter_when_asked,
    )
    assert result.episodes == [0] and result.end_reasons == ["off_road"]
    (episode,) = load(tmp_path / "alice-v0")
    speeds = np.hypot(episode.observations[:-1, OBS_V_XI], episode.observations[:-1, OBS_V_ETA])
    expected = _hold(ControlKeys(left=True, gas=True), episode.n_steps, speeds_mps=speeds).astype(np.float32)
    assert np.array_equal(episode.commands, expected)
    meta = episode.metadata
    assert (meta.driver, meta.driver_kind, meta.end_reason) == ("alice", "human", "off_road")
    assert (
        meta.driver_params["input"] == "keyboard" and meta.driver_params["steer_radps"] == RATES.steer_radps
    )
    assert meta.road_spec["source"]["seed"] == 7
    assert replay(tmp_path / "alice-v0")[0].exact


def test_escape_ends_the_session_and_keeps_the_drive(event_queue, tmp_path):
    pygame.time.set_timer(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE), 300, loops=1)
    result = drive_session(
        "bob",
        tmp_path / "bob",
        n_episodes=3,
        countdown_s=0.0,
        render_mode="rgb_array",
        on_frame=_press_enter_when_asked,
    )
    assert result.end_reasons == [SESSION_ENDED]
    (episode,) = load(tmp_path / "bob")
    assert episode.n_steps > 0 and episode.metadata.end_reason == SESSION_ENDED
    assert np.all(episode.commands == 0.0)  # no key was pressed
    assert replay(tmp_path / "bob")[0].exact


def test_a_paused_session_steps_nothing(event_queue, tmp_path):
    _post(pygame.K_SPACE)
    pygame.time.set_timer(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE), 200, loops=1)
    result = drive_session("carol", tmp_path / "carol", render_mode="rgb_array")
    assert result.episodes == [] and load(tmp_path / "carol") == []


def test_asking_for_a_missing_gamepad_is_an_error_before_anything_is_written(event_queue, tmp_path):
    with pytest.raises(ValueError, match="no joystick"):
        drive_session("dave", tmp_path / "dave", input_mode="gamepad", render_mode="rgb_array")
    assert not (tmp_path / "dave").exists()
