"""The :class:`Renderer`: draws HCSDriving-v0's frame (driver's view, HUD, map), off screen or in a window."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import pygame

from hcs_gym.render.camera import PerspectiveCamera, strip_polygons
from hcs_gym.render.hud import Hud, HudOverlay, MapInset
from hcs_gym.render.palette import ADVICE_COLOUR, EDGE_COLOUR, HILL_COLOUR, ROAD_COLOUR, Colour
from hcs_gym.render.scene import MARKING_WIDTH_M, RoadScene, TransverseMarkings
from hcs_gym.render.scenery import background_rgb, hill_elevation_rad

RenderMode = Literal["human", "rgb_array"]
#: Pixel format of the off-screen canvas: 24-bit with the red byte first, so its buffer is an RGB frame.
_RGB24_MASKS = (0x0000FF, 0x00FF00, 0xFF0000, 0)


class Renderer:
    """Draws HCSDriving-v0's frame: driver's perspective view, HUD and road map (see :mod:`hcs_gym.render`).

    Args:
        render_mode: ``"human"`` (a window, ``fps`` frames/s) or ``"rgb_array"`` (headless frames).
        width_px, height_px: frame size; the HUD scales with the height.
        fps: frame rate held in human mode.
    """

    def __init__(
        self, render_mode: RenderMode, width_px: int = 960, height_px: int = 540, fps: int = 50
    ) -> None:
        if render_mode not in ("human", "rgb_array"):
            raise ValueError(f"Renderer: render_mode must be 'human' or 'rgb_array', got {render_mode!r}")
        if int(width_px) != width_px or int(height_px) != height_px or width_px < 320 or height_px < 180:
            raise ValueError(
                f"Renderer: width_px x height_px must be whole numbers of at least 320 x 180, "
                f"got {width_px} x {height_px}"
            )
        if not fps > 0:
            raise ValueError(f"Renderer: fps must be positive, got {fps}")
        self.render_mode: RenderMode = render_mode
        self.fps = fps
        self.camera = PerspectiveCamera(int(width_px), int(height_px))
        size = (self.camera.width_px, self.camera.height_px)
        if render_mode == "human":
            try:
                pygame.display.init()
                self._canvas = pygame.display.set_mode(size)
            except pygame.error as error:
                raise RuntimeError(
                    f"Renderer: render_mode='human' needs a display ({error}); use render_mode='rgb_array' "
                    "(or SDL_VIDEODRIVER=dummy) on a headless machine"
                ) from error
            pygame.display.set_caption("HCSDriving-v0 — driver's view")
            self._clock: pygame.time.Clock | None = pygame.time.Clock()
        else:
            self._canvas = pygame.Surface(size, 0, 24, _RGB24_MASKS)
            self._clock = None
        self._background = self._canvas.copy()
        pygame.surfarray.blit_array(self._background, background_rgb(self.camera).transpose(1, 0, 2))
        pygame.font.init()
        self._hud = Hud(self._canvas)
        self._scene: RoadScene | None = None
        self._map: MapInset | None = None
        self._closed = False

    # --- public API ---------------------------------------------------------------------------------
    def set_road(self, median_xy: np.ndarray, width_m: float) -> None:
        """Use this road from now on: median polyline (M, 2) in world metres and the road width (m)."""
        median = np.asarray(median_xy, dtype=np.float64)
        if median.ndim != 2 or median.shape[1] != 2 or len(median) < 2:
            raise ValueError(f"set_road: median_xy must have shape (M >= 2, 2), got {median.shape}")
        if not np.isfinite(median).all():
            raise ValueError("set_road: median_xy contains NaN or inf")
        if not (np.isfinite(width_m) and width_m > 0):
            raise ValueError(f"set_road: width_m must be a positive finite number, got {width_m}")
        self._scene = RoadScene(median, width_m)
        self._map = MapInset(self._scene, self._hud.map_rect, self._canvas)

    def draw(
        self,
        pose: Sequence[float] | np.ndarray,
        speed_mps: float,
        steer_rad: float,
        force_N: float,
        hud_lines: Sequence[str] = (),
        overlay: HudOverlay | None = None,
    ) -> np.ndarray | None:
        """Draw one frame at pose (x_m, y_m, psi_rad), with ``hud_lines`` top left and ``overlay``.

        Returns the frame (H, W, 3) uint8 in rgb_array mode; in human mode shows it, keeps ``fps`` and
        returns None (only ``pygame.event.pump()`` touches the event queue).
        """
        if self._closed:
            raise RuntimeError("Renderer.draw: the renderer is closed")
        if self._scene is None or self._map is None:
            raise RuntimeError("Renderer.draw: call set_road(median_xy, width_m) first")
        pose_array = self._checked_pose(pose, "draw")
        readings = {"speed_mps": speed_mps, "steer_rad": steer_rad, "force_N": force_N}
        bad = [name for name, value in readings.items() if not np.isfinite(value)]
        if bad:
            raise ValueError(f"draw: {', '.join(bad)} must be finite, got {readings}")
        canvas = self._canvas
        canvas.blit(self._background, (0, 0))
        self._draw_hills(pose_array[2])
        self._draw_road(self._scene, pose_array)
        path = None if overlay is None else overlay.path_world
        if path is not None:
            self._draw_path(np.asarray(path, dtype=np.float64), pose_array)
        self._map.draw(canvas, pose_array, path)
        self._hud.draw(canvas, speed_mps, steer_rad, force_N, hud_lines, overlay)
        if self._clock is not None:
            pygame.event.pump()
            pygame.display.flip()
            self._clock.tick(self.fps)
            return None
        return self._frame_rgb()

    def project(self, points_world: np.ndarray, pose: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pixel (col, row) (K, 2) where ground points (K, 2) appear in the view; NaN where not visible.

        The point is drawn in ``frame[int(row), int(col)]``. Same maths as the drawing
        (:class:`PerspectiveCamera`).
        """
        points = np.asarray(points_world, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(f"project: points_world must have shape (K, 2), got {points.shape}")
        return self.camera.project(points, self._checked_pose(pose, "project"))

    def map_pixels(self, points_world: np.ndarray) -> np.ndarray:
        """Pixel (col, row) (K, 2) of world points (K, 2) on the map inset of the current road."""
        if self._map is None:
            raise RuntimeError("Renderer.map_pixels: call set_road(median_xy, width_m) first")
        points = np.asarray(points_world, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(f"map_pixels: points_world must have shape (K, 2), got {points.shape}")
        return self._map.to_map(points)

    def close(self) -> None:
        """Close the window (human mode). Safe to call twice."""
        if not self._closed and self.render_mode == "human":
            pygame.display.quit()
        self._closed = True

    # --- drawing --------------------------------------------------------------------------------------
    def _frame_rgb(self) -> np.ndarray:
        """Copy of the canvas (H, W, 3) uint8: its bytes are RGB already, so one copy suffices.

        The buffer view is released explicitly: a surface stays locked (and cannot be blitted to)
        while any view of its pixels lives.
        """
        height, width = self.camera.height_px, self.camera.width_px
        with memoryview(self._canvas.get_buffer()) as view:
            rows = np.frombuffer(view, dtype=np.uint8).reshape(height, self._canvas.get_pitch())
            frame = rows[:, : 3 * width].reshape(height, width, 3).copy()
            del rows
        return frame

    @staticmethod
    def _checked_pose(pose: Sequence[float] | np.ndarray, caller: str) -> np.ndarray:
        pose_array = np.asarray(pose, dtype=np.float64)
        if pose_array.shape != (3,) or not np.isfinite(pose_array).all():
            raise ValueError(f"{caller}: pose must be three finite numbers (x_m, y_m, psi_rad), got {pose}")
        return pose_array

    def _draw_path(self, path_world: np.ndarray, pose: np.ndarray) -> None:
        """A path of ground points (K, 2) as a line in the view, broken where it is not visible."""
        pixels = self.camera.project(path_world, pose)
        visible = np.isfinite(pixels).all(axis=1)
        run: list[tuple[float, float]] = []
        for point, seen in zip(pixels.tolist(), visible.tolist(), strict=True):
            if seen:
                run.append((point[0], point[1]))
                continue
            if len(run) > 1:
                pygame.draw.lines(self._canvas, ADVICE_COLOUR, False, run, 3)
            run = []
        if len(run) > 1:
            pygame.draw.lines(self._canvas, ADVICE_COLOUR, False, run, 3)

    def _polygon(self, camera_polygon: np.ndarray, colour: Colour) -> None:
        """Clip a camera-coordinate polygon to the frustum's depth range, project it and fill it."""
        clipped = self.camera.clip_depth(camera_polygon)
        if len(clipped) >= 3:
            pygame.draw.polygon(self._canvas, colour, self.camera.to_pixels(clipped).tolist())

    def _draw_hills(self, psi_rad: float) -> None:
        camera = self.camera
        cols = np.linspace(0.0, camera.width_px, 97)
        azimuth = psi_rad + np.arctan((camera.centre_col - cols) / camera.focal_px)
        rows = camera.horizon_row - camera.focal_px * np.tan(hill_elevation_rad(azimuth))
        outline = np.column_stack([cols, rows]).tolist()
        outline += [(camera.width_px, camera.horizon_row), (0.0, camera.horizon_row)]
        pygame.draw.polygon(self._canvas, HILL_COLOUR, outline)

    def _draw_road(self, scene: RoadScene, pose: np.ndarray) -> None:
        camera = self.camera
        visible_chunks, runs = scene.visible_runs(camera, pose)
        half_road = 0.5 * scene.width_m
        widest_m = half_road + float(camera.marking_half_width(0.5 * MARKING_WIDTH_M, np.array(camera.far_m)))
        for run in runs:
            median = camera.to_camera(scene.points[run.start : run.stop], pose)
            kept = scene.drawn_vertices(run, median, camera, widest_m)
            median = median[kept]
            normals = camera.rotate_to_camera(scene.normals[run.start : run.stop][kept], pose[2])
            self._polygon(strip_polygons(median, normals, np.full(len(median), half_road)), ROAD_COLOUR)
            for side in (1.0, -1.0):
                edge = median + side * half_road * normals
                half_width = camera.marking_half_width(0.5 * MARKING_WIDTH_M, edge[:, 0])
                self._polygon(strip_polygons(edge, normals, half_width), EDGE_COLOUR)
        for marking in scene.markings:
            self._draw_markings(marking, visible_chunks[marking.chunk].any(axis=1), pose)

    def _draw_markings(self, marking: TransverseMarkings, candidates: np.ndarray, pose: np.ndarray) -> None:
        """Draw the marks whose chunk is visible: whole ones directly, the ones cut by a plane clipped."""
        if not candidates.any():
            return
        camera = self.camera
        centres = camera.to_camera(marking.centres[candidates], pose)
        normals = camera.rotate_to_camera(marking.normals[candidates], pose[2])
        half_width = camera.marking_half_width(marking.half_width_m, centres[..., 0])
        polygons = strip_polygons(centres, normals, half_width)
        in_range = camera.in_depth_range(polygons)
        whole = in_range.all(axis=1)
        for outline in camera.to_pixels(polygons[whole]).tolist():
            pygame.draw.polygon(self._canvas, marking.colour, outline)
        for polygon in polygons[~whole & in_range.any(axis=1)]:
            self._polygon(polygon, marking.colour)
