"""Rendering (hcs_gym.render): the pixel where a road feature projects has that feature's colour.

Roads here are plain arrays (a straight and circular arcs), so every expected position is a closed
form. A point is drawn in ``frame[int(row), int(col)]`` of its projected ``(col, row)``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import ClassVar

import numpy as np
import pygame
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hcs_gym.render import (
    BRAKE_COLOUR,
    CAR_MARKER_COLOUR,
    DASH_LENGTH_M,
    DASH_PERIOD_M,
    EDGE_COLOUR,
    EYE_HEIGHT_M,
    FIELD_OF_VIEW_DEG,
    FINISH_COLOUR,
    GAS_COLOUR,
    HORIZON_ROW_FRACTION,
    MAP_ROAD_COLOUR,
    MEDIAN_COLOUR,
    PULSE_COLOUR,
    ROAD_COLOUR,
    WARNING_PANEL_COLOUR,
    HudOverlay,
    Renderer,
)

WIDTH_M = 7.0
W_PX, H_PX = 960, 540
ROAD_COLOURS = (ROAD_COLOUR, EDGE_COLOUR, MEDIAN_COLOUR, FINISH_COLOUR)


def straight_median(length_m: float = 1000.0) -> np.ndarray:
    x = np.arange(0.0, length_m + 0.5, 1.0)
    return np.column_stack([x, np.zeros_like(x)])


def arc_geometry(radius_m: float, s_m: np.ndarray, offset_m: float | np.ndarray = 0.0) -> np.ndarray:
    """Points at arc length s along a circle starting at the origin heading +x, offset to the left.

    radius_m > 0 turns left (centre at (0, R)), < 0 turns right.
    """
    angle = np.asarray(s_m) / radius_m
    median = np.stack([radius_m * np.sin(angle), radius_m * (1.0 - np.cos(angle))], axis=-1)
    normal = np.stack([-np.sin(angle), np.cos(angle)], axis=-1)
    return median + np.asarray(offset_m)[..., None] * normal


def arc_pose(radius_m: float, s_m: float) -> np.ndarray:
    x, y = arc_geometry(radius_m, np.array(s_m))
    return np.array([x, y, s_m / radius_m])


def colour_at(frame: np.ndarray, pixels: np.ndarray) -> list[tuple[int, int, int]]:
    assert np.isfinite(pixels).all(), f"expected visible points, got pixels {pixels}"
    cols, rows = pixels[:, 0].astype(int), pixels[:, 1].astype(int)
    return [tuple(int(c) for c in frame[r, col]) for r, col in zip(rows, cols, strict=True)]


def dash_middles(first_s_m: float, last_s_m: float) -> np.ndarray:
    """Arc lengths of the middles of the median dashes between two arc lengths."""
    k = np.arange(np.ceil(first_s_m / DASH_PERIOD_M), np.floor(last_s_m / DASH_PERIOD_M) + 1)
    return k * DASH_PERIOD_M + 0.5 * DASH_LENGTH_M


@pytest.fixture(scope="module")
def renderer() -> Iterator[Renderer]:
    r = Renderer("rgb_array", W_PX, H_PX)
    yield r
    r.close()


# --- projection ---------------------------------------------------------------------------------------
def test_project_matches_the_pinhole_closed_form(renderer: Renderer) -> None:
    focal = 0.5 * W_PX / np.tan(np.radians(0.5 * FIELD_OF_VIEW_DEG))
    horizon = HORIZON_ROW_FRACTION * H_PX
    depth = np.array([4.0, 10.0, 37.5, 250.0])
    lateral = np.array([0.0, 2.0, -5.0, 30.0])
    psi = 0.7
    pose = np.array([12.0, -3.0, psi])
    forward, left = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
    points = pose[:2] + depth[:, None] * forward + lateral[:, None] * left
    expected = np.column_stack([0.5 * W_PX - focal * lateral / depth, horizon + focal * EYE_HEIGHT_M / depth])
    np.testing.assert_allclose(renderer.project(points, pose), expected, rtol=1e-12)


def test_project_is_nan_outside_the_view(renderer: Renderer) -> None:
    pose = np.array([0.0, 0.0, 0.0])
    points = np.array(
        [
            [-10.0, 0.0],  # behind the driver
            [1.0, 0.0],  # ahead but below the bottom edge of the image
            [700.0, 0.0],  # beyond the far plane
            [20.0, 30.0],  # outside the 60 degree field of view
            [20.0, 0.0],  # visible
        ]
    )
    pixels = renderer.project(points, pose)
    assert np.isnan(pixels[:4]).all()
    assert np.isfinite(pixels[4]).all()


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-500, 500),
    st.floats(-500, 500),
    st.floats(-np.pi, np.pi),
    st.floats(-np.pi, np.pi),
)
def test_project_is_invariant_under_rigid_motions(dx: float, dy: float, rotation: float, psi: float) -> None:
    camera_renderer = Renderer("rgb_array", 320, 180)
    depth = np.array([5.0, 12.0, 40.0, 90.0])
    lateral = np.array([0.5, -2.0, 6.0, -10.0])
    pose = np.array([3.0, 4.0, psi])
    forward, left = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
    points = pose[:2] + depth[:, None] * forward + lateral[:, None] * left
    c, s = np.cos(rotation), np.sin(rotation)
    moved_points = points @ np.array([[c, s], [-s, c]]) + [dx, dy]
    moved_pose = np.array([*(pose[:2] @ np.array([[c, s], [-s, c]]) + [dx, dy]), psi + rotation])
    np.testing.assert_allclose(
        camera_renderer.project(moved_points, moved_pose), camera_renderer.project(points, pose), atol=1e-6
    )


# --- colours where road features project ------------------------------------------------------------
@pytest.mark.parametrize("car_x_m", [50.0, 503.0])
def test_straight_road_features_have_their_colours(renderer: Renderer, car_x_m: float) -> None:
    renderer.set_road(straight_median(), WIDTH_M)
    pose = np.array([car_x_m, 0.0, 0.0])
    frame = renderer.draw(pose, 20.0, 0.0, 0.0)
    s = dash_middles(car_x_m + 7.0, car_x_m + 30.0)
    on_median = np.column_stack([s, np.zeros_like(s)])
    to_gap, to_left = np.array([0.5 * DASH_PERIOD_M, 0.0]), np.array([0.0, 0.5 * WIDTH_M])
    in_gaps = on_median + to_gap
    left_edge, right_edge = on_median + to_left, on_median - to_left
    lanes = np.concatenate([on_median + 0.5 * to_left, on_median - 0.5 * to_left])
    assert colour_at(frame, renderer.project(on_median, pose)) == [MEDIAN_COLOUR] * len(s)
    assert colour_at(frame, renderer.project(in_gaps, pose)) == [ROAD_COLOUR] * len(s)
    assert colour_at(frame, renderer.project(left_edge, pose)) == [EDGE_COLOUR] * len(s)
    assert colour_at(frame, renderer.project(right_edge, pose)) == [EDGE_COLOUR] * len(s)
    assert colour_at(frame, renderer.project(lanes, pose)) == [ROAD_COLOUR] * len(lanes)
    grass = np.array([[car_x_m + 20.0, 9.0], [car_x_m + 20.0, -9.0]])
    assert not set(colour_at(frame, renderer.project(grass, pose))) & set(ROAD_COLOURS)


@pytest.mark.parametrize("radius_m", [60.0, -60.0, 250.0, -250.0])
def test_arc_road_features_have_their_colours(renderer: Renderer, radius_m: float) -> None:
    s_grid = np.arange(0.0, 600.0 + 0.5, 1.0)
    renderer.set_road(arc_geometry(radius_m, s_grid), WIDTH_M)
    car_s = 100.0
    pose = arc_pose(radius_m, car_s)
    frame = renderer.draw(pose, 20.0, 0.0, 0.0)
    s = dash_middles(car_s + 8.0, car_s + 30.0)
    inner = 0.5 * WIDTH_M * np.sign(radius_m)  # the edge on the inside of the bend stays in view
    checks = {
        MEDIAN_COLOUR: arc_geometry(radius_m, s),
        EDGE_COLOUR: arc_geometry(radius_m, s, inner),
        ROAD_COLOUR: np.concatenate(
            [arc_geometry(radius_m, s + 0.5 * DASH_PERIOD_M), arc_geometry(radius_m, s, 0.5 * inner)]
        ),
    }
    for colour, points in checks.items():
        assert colour_at(frame, renderer.project(points, pose)) == [colour] * len(points), colour


def test_near_plane_clipping_keeps_the_road_under_the_car(renderer: Renderer) -> None:
    """The road strip starts behind the driver; clipped correctly it fills the image's bottom rows."""
    renderer.set_road(straight_median(), WIDTH_M)
    pose = np.array([400.0, 0.0, 0.0])
    frame = renderer.draw(pose, 0.0, 0.0, 0.0)
    near = renderer.camera.near_m
    lane = np.array([[400.0 + 1.01 * near, -0.25 * WIDTH_M], [400.0 + 1.5 * near, -0.25 * WIDTH_M]])
    assert colour_at(frame, renderer.project(lane, pose)) == [ROAD_COLOUR, ROAD_COLOUR]


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 550.0), st.floats(-20.0, 20.0), st.floats(-np.pi, np.pi))
def test_no_ground_paint_above_the_horizon(s_m: float, offset_m: float, heading: float) -> None:
    """From any pose (on or off the road, any heading) nothing of the road reaches the sky."""
    r = Renderer("rgb_array", 480, 270)
    r.set_road(arc_geometry(80.0, np.arange(0.0, 601.0)), WIDTH_M)
    x, y = arc_geometry(80.0, np.array(s_m), offset_m)
    frame = r.draw(np.array([x, y, heading]), 10.0, 0.0, 0.0)
    sky = frame[: int(r.camera.horizon_row), : int(0.75 * 480)]  # the map inset sits top right
    for colour in ROAD_COLOURS:
        assert not (sky == colour).all(axis=-1).any(), colour


def test_finish_bar_is_drawn_at_the_road_end(renderer: Renderer) -> None:
    renderer.set_road(straight_median(300.0), WIDTH_M)
    pose = np.array([285.0, 0.0, 0.0])
    frame = renderer.draw(pose, 10.0, 0.0, 0.0)
    bar = np.array([[299.5, 1.0], [299.5, -2.0]])
    assert colour_at(frame, renderer.project(bar, pose)) == [FINISH_COLOUR, FINISH_COLOUR]


# --- HUD and map ------------------------------------------------------------------------------------
def count_colour(region: np.ndarray, colour: tuple[int, int, int]) -> int:
    return int((region == colour).all(axis=-1).sum())


def test_gas_brake_bar_length_is_proportional_to_the_force(renderer: Renderer) -> None:
    renderer.set_road(straight_median(), WIDTH_M)
    pose = np.array([50.0, 0.0, 0.0])

    def bar_pixels(force_n: float, colour: tuple[int, int, int]) -> int:
        frame = renderer.draw(pose, 10.0, 0.0, force_n)
        return count_colour(frame[H_PX // 2 :], colour)  # the HUD panel is in the bottom half

    assert bar_pixels(0.0, GAS_COLOUR) == bar_pixels(0.0, BRAKE_COLOUR) == 0
    assert bar_pixels(-2000.0, GAS_COLOUR) == 0 and bar_pixels(2000.0, BRAKE_COLOUR) == 0
    full_gas, half_gas = bar_pixels(4000.0, GAS_COLOUR), bar_pixels(2000.0, GAS_COLOUR)
    full_brake, half_brake = bar_pixels(-8000.0, BRAKE_COLOUR), bar_pixels(-4000.0, BRAKE_COLOUR)
    assert half_gas > 0 and abs(full_gas / half_gas - 2.0) < 0.05
    assert half_brake > 0 and abs(full_brake / half_brake - 2.0) < 0.05
    assert bar_pixels(9000.0, GAS_COLOUR) == full_gas  # beyond the article's range the bar is full
    # The article's range is asymmetric (eq. 30): full brake is twice as long as full gas.
    assert abs(full_brake / full_gas - 2.0) < 0.05


def test_steering_marker_moves_left_for_positive_steering(renderer: Renderer) -> None:
    renderer.set_road(straight_median(), WIDTH_M)
    pose = np.array([50.0, 0.0, 0.0])

    def marker_col(steer_rad: float) -> float:
        bottom = renderer.draw(pose, 10.0, steer_rad, 0.0)[H_PX // 2 :]
        return float(np.flatnonzero((bottom == CAR_MARKER_COLOUR).all(axis=-1).any(axis=0)).mean())

    left, centre, right = marker_col(0.2), marker_col(0.0), marker_col(-0.2)
    assert left < centre < right
    assert abs((centre - left) - (right - centre)) <= 1.0


def test_map_shows_the_road_and_the_car(renderer: Renderer) -> None:
    median = arc_geometry(150.0, np.arange(0.0, 801.0))
    renderer.set_road(median, WIDTH_M)
    pose = arc_pose(150.0, 200.0)
    frame = renderer.draw(pose, 10.0, 0.0, 0.0)
    car_pixel = renderer.map_pixels(pose[None, :2])
    road_pixel = renderer.map_pixels(median[[500]])
    assert colour_at(frame, car_pixel) == [CAR_MARKER_COLOUR]
    assert colour_at(frame, road_pixel) == [MAP_ROAD_COLOUR]


def test_hud_lines_and_readings_change_only_the_hud(renderer: Renderer) -> None:
    renderer.set_road(straight_median(), WIDTH_M)
    pose = np.array([50.0, 0.0, 0.0])
    plain = renderer.draw(pose, 10.0, 0.0, 0.0)
    with_lines = renderer.draw(pose, 10.0, 0.0, 0.0, hud_lines=("REC ●", "t = 3.20 s"))
    faster = renderer.draw(pose, 30.0, 0.0, 0.0)
    changed_by_lines = np.argwhere((plain != with_lines).any(axis=-1))
    changed_by_speed = np.argwhere((plain != faster).any(axis=-1))
    assert len(changed_by_lines) and len(changed_by_speed)
    # caller lines sit top left, readings bottom left: the road view between them is untouched
    assert changed_by_lines[:, 0].max() < 0.25 * H_PX and changed_by_lines[:, 1].max() < 0.4 * W_PX
    assert changed_by_speed[:, 0].min() > 0.6 * H_PX and changed_by_speed[:, 1].max() < 0.4 * W_PX


def _changed(plain: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(row, col) of every pixel that differs."""
    return np.argwhere((plain != frame).any(axis=-1))


def test_overlay_parts_sit_where_a_driver_looks_for_them(renderer: Renderer) -> None:
    renderer.set_road(straight_median(), WIDTH_M)
    pose = np.array([50.0, 0.0, 0.0])
    lines = ("REC ●", "t = 3.20 s")
    plain = renderer.draw(pose, 10.0, 0.0, 0.0, lines)
    map_rows, map_cols = (10, 200), (760, 950)  # the map inset's box at 960 x 540
    # the countdown and a message: in the middle of the view, clear of the lines, the map and the read-outs
    for overlay in (HudOverlay(countdown="3"), HudOverlay(message=("OFF ROAD — press Enter", "run 1"))):
        changed = _changed(plain, renderer.draw(pose, 10.0, 0.0, 0.0, lines, overlay))
        rows, cols = changed[:, 0], changed[:, 1]
        assert len(changed) and rows.min() > 0.15 * H_PX and rows.max() < 0.7 * H_PX
        assert cols.min() > 0.1 * W_PX and cols.max() < 0.9 * W_PX
        assert not np.any((rows <= map_rows[1]) & (cols >= map_cols[0]))
    # the warning: a line under the caller lines, in its colours
    warned = renderer.draw(pose, 10.0, 0.0, 0.0, lines, HudOverlay(warning="SLOW: 0.72 x real time"))
    changed = _changed(plain, warned)
    assert changed[:, 0].max() < 0.25 * H_PX and changed[:, 1].max() < 0.5 * W_PX
    assert (warned[changed[:, 0], changed[:, 1]] == WARNING_PANEL_COLOUR).all(axis=-1).any()
    # the perturbation marker: around and above the read-outs, in its colour
    pulsed = renderer.draw(pose, 10.0, 0.0, 0.0, lines, HudOverlay(pulse=(0.012, -640.0)))
    changed = _changed(plain, pulsed)
    assert changed[:, 0].min() > 0.5 * H_PX and changed[:, 1].max() < 0.4 * W_PX
    assert (pulsed[changed[:, 0], changed[:, 1]] == PULSE_COLOUR).all(axis=-1).mean() > 0.5


# --- frames -------------------------------------------------------------------------------------------
def test_rgb_array_frames_have_shape_dtype_and_are_deterministic() -> None:
    median = arc_geometry(-120.0, np.arange(0.0, 901.0))
    pose = arc_pose(-120.0, 37.0)
    frames = []
    for _ in range(2):
        r = Renderer("rgb_array", 640, 360)
        r.set_road(median, 6.0)
        frames += [r.draw(pose, 17.0, -0.05, 1200.0, ["REC ●"]), r.draw(pose, 17.0, -0.05, 1200.0, ["REC ●"])]
        r.close()
    first = frames[0]
    assert first.shape == (360, 640, 3) and first.dtype == np.uint8
    assert first.flags["C_CONTIGUOUS"] and first.flags["WRITEABLE"]
    for other in frames[1:]:
        np.testing.assert_array_equal(other, first)
    assert frames[0] is not frames[1]  # a fresh array each frame, so recorded frames never alias


def test_human_mode_opens_draws_and_leaves_key_events_in_the_queue() -> None:
    r = Renderer("human", 480, 270)
    try:
        assert pygame.display.get_surface().get_size() == (480, 270)
        r.set_road(straight_median(), WIDTH_M)
        pygame.event.clear()
        for key in (pygame.K_UP, pygame.K_LEFT):
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, mod=0, unicode="", scancode=0))
        assert r.draw(np.array([50.0, 0.0, 0.0]), 10.0, 0.0, 0.0, ["REC ●"]) is None
        assert r.draw(np.array([51.0, 0.0, 0.0]), 10.0, 0.0, 0.0) is None
        keys = [event.key for event in pygame.event.get(pygame.KEYDOWN)]
        assert keys == [pygame.K_UP, pygame.K_LEFT]
    finally:
        r.close()
    assert not pygame.display.get_init()
    r.close()  # closing twice is harmless


# --- bad input ----------------------------------------------------------------------------------------
def test_bad_arguments_raise_clear_errors(renderer: Renderer) -> None:
    with pytest.raises(ValueError, match="render_mode"):
        Renderer("ansi")
    with pytest.raises(ValueError, match="width_px"):
        Renderer("rgb_array", 100, 50)
    fresh = Renderer("rgb_array", 320, 180)
    with pytest.raises(RuntimeError, match="set_road"):
        fresh.draw((0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="median_xy"):
        fresh.set_road(np.zeros((10, 3)), WIDTH_M)
    with pytest.raises(ValueError, match="NaN"):
        fresh.set_road(np.array([[0.0, 0.0], [np.nan, 1.0]]), WIDTH_M)
    with pytest.raises(ValueError, match="distinct"):
        fresh.set_road(np.zeros((5, 2)), WIDTH_M)
    with pytest.raises(ValueError, match="width_m"):
        fresh.set_road(straight_median(), -1.0)
    fresh.set_road(straight_median(), WIDTH_M)
    with pytest.raises(ValueError, match="pose"):
        fresh.draw((0.0, np.inf, 0.0), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="force_N"):
        fresh.draw((0.0, 0.0, 0.0), 0.0, 0.0, np.nan)
    with pytest.raises(ValueError, match="points_world"):
        fresh.project(np.zeros(4), (0.0, 0.0, 0.0))


# --- through the environment ----------------------------------------------------------------------
def env_frame_and_state(seed: int, steps: int) -> tuple[np.ndarray, dict, object]:
    import gymnasium as gym

    env = gym.make("HCSDriving-v0", render_mode="rgb_array")
    _, info = env.reset(seed=seed)
    for _ in range(steps):
        _, _, _, _, info = env.step(np.array([0.0, 500.0], dtype=np.float32))
    frame = env.render()
    road = env.unwrapped.road
    env.close()
    return frame, info, road


@pytest.mark.parametrize("steps", [0, 150])
def test_env_frame_shows_the_episode_road_where_it_projects(steps: int) -> None:
    frame, info, road = env_frame_and_state(seed=3, steps=steps)
    assert frame.shape == (540, 960, 3) and frame.dtype == np.uint8
    pose = info["pose"]
    s = dash_middles(info["arc_length_m"] + 8.0, info["arc_length_m"] + 25.0)
    median = road.point_at(s)
    heading = road.heading_at(s)
    left = np.column_stack([-np.sin(heading), np.cos(heading)])
    camera_twin = Renderer("rgb_array")  # the env's renderer has the default size: same camera
    assert colour_at(frame, camera_twin.project(median, pose)) == [MEDIAN_COLOUR] * len(s)
    lanes = np.concatenate([median + 0.25 * road.width_m * left, median - 0.25 * road.width_m * left])
    assert colour_at(frame, camera_twin.project(lanes, pose)) == [ROAD_COLOUR] * len(lanes)
    edges = np.concatenate([median + 0.5 * road.width_m * left, median - 0.5 * road.width_m * left])
    edge_pixels = camera_twin.project(edges, pose)
    visible = np.isfinite(edge_pixels).all(axis=1)
    assert visible.sum() >= len(s)  # at least one edge is in view along this stretch
    assert colour_at(frame, edge_pixels[visible]) == [EDGE_COLOUR] * int(visible.sum())


def test_env_frames_are_deterministic_for_a_seed() -> None:
    first, _, _ = env_frame_and_state(seed=11, steps=40)
    second, _, _ = env_frame_and_state(seed=11, steps=40)
    np.testing.assert_array_equal(first, second)


def test_env_human_mode_draws_on_reset_and_step_and_keeps_key_events() -> None:
    import gymnasium as gym

    env = gym.make("HCSDriving-v0", render_mode="human")
    try:
        env.reset(seed=0)
        assert pygame.display.get_surface() is not None
        pygame.event.clear()
        pygame.event.post(
            pygame.event.Event(pygame.KEYDOWN, key=pygame.K_DOWN, mod=0, unicode="", scancode=0)
        )
        env.step(np.array([0.0, 0.0], dtype=np.float32))
        assert env.render() is None
        assert [event.key for event in pygame.event.get(pygame.KEYDOWN)] == [pygame.K_DOWN]
    finally:
        env.close()
    assert not pygame.display.get_init()


class _ClipRecorder:
    """Stands in for moviepy's ImageSequenceClip: keeps what RecordVideo hands to the encoder."""

    calls: ClassVar[list[dict]] = []

    def __init__(self, frames: list[np.ndarray], fps: float) -> None:
        self.frames, self.fps = list(frames), fps

    def write_videofile(self, path: str, logger: object = None) -> None:
        _ClipRecorder.calls.append({"frames": self.frames, "fps": self.fps, "path": path})


def test_record_video_gets_every_frame_at_the_env_frame_rate(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:
    """RecordVideo's side of the contract, with the encoder (moviepy, not installed here) replaced."""
    import sys
    import types

    import gymnasium as gym
    from gymnasium.wrappers import RecordVideo

    modules = {name: types.ModuleType(name) for name in ("moviepy", "moviepy.video", "moviepy.video.io")}
    clip_module = types.ModuleType("moviepy.video.io.ImageSequenceClip")
    clip_module.ImageSequenceClip = _ClipRecorder
    modules["moviepy.video.io.ImageSequenceClip"] = clip_module
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    _ClipRecorder.calls.clear()

    folder = tmp_path / "videos"
    env = RecordVideo(
        gym.make("HCSDriving-v0", render_mode="rgb_array"),
        str(folder),
        episode_trigger=lambda episode: episode == 0,
        disable_logger=True,
    )
    env.reset(seed=5)
    for _ in range(30):
        env.step(np.array([0.01, 1500.0], dtype=np.float32))
    env.close()
    (call,) = _ClipRecorder.calls
    assert call["fps"] == 50 and call["path"] == str(folder / "rl-video-episode-0.mp4")
    assert len(call["frames"]) == 31  # the reset frame and one per step
    assert all(f.shape == (540, 960, 3) and f.dtype == np.uint8 for f in call["frames"])
    assert not np.array_equal(call["frames"][0], call["frames"][-1])  # the car moved


def test_record_video_writes_an_mp4(tmp_path) -> None:
    pytest.importorskip("moviepy", reason="RecordVideo's encoder; not a dependency of hcs-gym")
    import gymnasium as gym
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"
    env = RecordVideo(gym.make("HCSDriving-v0", render_mode="rgb_array"), str(folder), disable_logger=True)
    env.reset(seed=0)
    for _ in range(25):
        env.step(np.array([0.0, 1000.0], dtype=np.float32))
    env.close()
    video = folder / "rl-video-episode-0.mp4"
    assert video.is_file() and video.stat().st_size > 0
