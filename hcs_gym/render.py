"""The driver's view of HCSDriving-v0 (the article's Fig. 4), drawn with pygame-ce.

Fig. 4 of the article shows the simulator's interface: "a perspective preview of the road ahead" with
independent steering, brake and gas. The article gives no camera parameters, so this module chooses
them as a careful reader would and states them here:

* **Camera.** A pinhole at the car's reference point (the pose of ``info["pose"]``), on the car's
  centre line, at the eye height of a seated driver, ``EYE_HEIGHT_M`` = 1.2 m, looking horizontally
  along the car's heading (no pitch or roll; the model has none) with a horizontal field of view of
  ``FIELD_OF_VIEW_DEG`` = 60 degrees, about what a desk monitor subtends. The horizon sits at
  ``HORIZON_ROW_FRACTION`` = 0.4 of the image height (a shifted principal point, not a pitched camera,
  so ground lines stay exact). A ground point at depth ``d`` ahead and ``l`` to the left lands at
  pixel ``col = W/2 - f l / d``, ``row = horizon + f h / d`` with focal length
  ``f = (W/2) / tan(fov/2)``; pixel ``(c, r)`` covers ``[c, c+1) x [r, r+1)``, so a point at
  ``(col, row)`` is stored in ``frame[int(row), int(col)]``. The frustum's near plane is the depth
  at which the ground leaves the image two rows below its bottom edge (3.2 m at 960 x 540; nothing
  nearer is visible, and clipped polygons stay within the image's rows, which pygame's scan-line fill
  would otherwise visit one by one); its far plane is ``FAR_M`` = 600 m (within two pixels of the
  horizon at the default size).
* **Road.** The road surface, both edge lines (centred on the edges at +-width/2, the off-road limit)
  and the dashed median (``DASH_LENGTH_M`` = 3 m painted every ``DASH_PERIOD_M`` = 9 m of arc length,
  counted from the road's start, so the dashes stream past at the car's speed) are ground polygons
  built from the median polyline and its left/right offsets by width/2 along the vertex normals. Each
  is clipped against the near and far planes on the ground (Sutherland-Hodgman, compiled with numba;
  exact, because a projective map sends lines to lines) before projection, so roads that curve
  behind the car or pass beside it draw correctly. Painted lines are ``MARKING_WIDTH_M`` = 0.15 m
  wide but never thinner than ``MIN_MARKING_PX`` on screen, so they stay visible up to the horizon
  as they would on an anti-aliased display. A transverse bar in ``FINISH_COLOUR`` marks the road's end.
* **Only the visible part is drawn.** The polyline is cut into chunks of ``CHUNK_POINTS`` points with
  bounding circles; each frame a vectorised test keeps the chunks that meet the view frustum (ahead,
  within ``FAR_M``, inside the side planes), so the cost follows what is on screen, not the road's
  length, and road that loops back into view is not missed. Vertices are thinned by powers of two
  where a chord stays within ``LOD_TOLERANCE_PX`` of the polyline on screen (straights and far bends
  need few), and vertices whose whole neighbourhood is outside the view are dropped, which keeps the
  polygons small (pygame's fill visits every edge on every row).
* **Scenery.** A sky gradient, a ground plane that hazes towards the horizon and a distant hill line
  fixed in world azimuth (it turns with the car, the cue a driver uses to feel yaw).
* **HUD.** Speed in km/h and mph, steering angle (degrees and rad) on a bar over the steering range,
  a gas/brake bar for P_f over the article's range (eq. 30-31, the limits of :mod:`hcs_gym.env`),
  caller-provided lines (``"REC ●"``, elapsed time) and a north-up map inset of the whole road with
  the car's position and heading.

``render_mode="rgb_array"`` draws on an off-screen 24-bit surface (no window, no display module; works
with ``SDL_VIDEODRIVER=dummy``) whose bytes are already in RGB order, so a frame is one copy.
``render_mode="human"`` draws the same frame into a window and holds ``fps`` frames per second with
``pygame.time.Clock``; it calls only ``pygame.event.pump()`` on the event queue, so a keyboard driver
still finds every key event there. One human window exists per process (pygame has one display).

This module is imported lazily by :mod:`hcs_gym.env`, so importing ``hcs_gym`` never imports pygame.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal

import numba
import numpy as np
from scipy.ndimage import maximum_filter1d

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # after the prompt switch

from hcs_gym.env import FORCE_MAX_N, FORCE_MIN_N, STEER_LIMIT_RAD

Colour = tuple[int, int, int]

# --- camera and scene geometry (see the module docstring for the reasons) ---
EYE_HEIGHT_M = 1.2
FIELD_OF_VIEW_DEG = 60.0
HORIZON_ROW_FRACTION = 0.4
NEAR_PLANE_ROWS_BELOW = 2.0
FAR_M = 600.0
MARKING_WIDTH_M = 0.15
MIN_MARKING_PX = 1.2
DASH_LENGTH_M = 3.0
DASH_PERIOD_M = 9.0
FINISH_LENGTH_M = 1.0
CHUNK_POINTS = 32
LOD_LEVELS = 7
LOD_TOLERANCE_PX = 0.25
HAZE_DEPTH_M = 250.0

# --- colours (RGB) ---
SKY_TOP_COLOUR: Colour = (62, 118, 196)
SKY_HORIZON_COLOUR: Colour = (186, 212, 236)
HILL_COLOUR: Colour = (112, 138, 150)
GROUND_NEAR_COLOUR: Colour = (58, 112, 46)
GROUND_FAR_COLOUR: Colour = (132, 158, 120)
ROAD_COLOUR: Colour = (78, 78, 84)
EDGE_COLOUR: Colour = (244, 244, 244)
MEDIAN_COLOUR: Colour = (250, 198, 36)
FINISH_COLOUR: Colour = (214, 38, 38)
HUD_TEXT_COLOUR: Colour = (240, 240, 240)
HUD_PANEL_COLOUR: Colour = (22, 24, 30)
HUD_TRACK_COLOUR: Colour = (70, 72, 80)
MAP_ROAD_COLOUR: Colour = (200, 200, 206)
GAS_COLOUR: Colour = (70, 200, 90)
BRAKE_COLOUR: Colour = (225, 60, 50)
CAR_MARKER_COLOUR: Colour = (255, 214, 0)

RenderMode = Literal["human", "rgb_array"]
KMH_PER_MPS = 3.6
MPH_PER_MPS = 3600.0 / 1609.344
#: Pixel format of the off-screen canvas: 24-bit with the red byte first, so its buffer is an RGB frame.
_RGB24_MASKS = (0x0000FF, 0x00FF00, 0xFF0000, 0)


# ----------------------------------------------------------------------------------------------------
# Perspective camera: the one implementation of the projection (drawing and `project` both use it)
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PerspectiveCamera:
    """Pinhole camera at eye height above the ground plane, looking along the car's heading.

    Camera coordinates of a ground point are ``(depth_m, lateral_m)``: distance ahead along the
    heading and distance to the left of it.
    """

    width_px: int
    height_px: int
    fov_deg: float = FIELD_OF_VIEW_DEG
    eye_height_m: float = EYE_HEIGHT_M
    horizon_row_fraction: float = HORIZON_ROW_FRACTION
    far_m: float = FAR_M

    @cached_property
    def focal_px(self) -> float:
        """Focal length in pixels, from the horizontal field of view."""
        return 0.5 * self.width_px / np.tan(np.radians(0.5 * self.fov_deg))

    @cached_property
    def near_m(self) -> float:
        """Depth of the near plane: where the ground leaves the image, two rows below its bottom edge.

        Nothing visible is nearer, and polygons clipped here stay within a few rows of the image
        (pygame rasterises every row a polygon spans, on the surface or not).
        """
        return self.focal_px * self.eye_height_m / (self.height_px + NEAR_PLANE_ROWS_BELOW - self.horizon_row)

    @property
    def centre_col(self) -> float:
        return 0.5 * self.width_px

    @property
    def horizon_row(self) -> float:
        return self.horizon_row_fraction * self.height_px

    @cached_property
    def half_fov_rad(self) -> float:
        return float(np.radians(0.5 * self.fov_deg))

    @staticmethod
    def rotate_to_camera(vectors_world: np.ndarray, psi_rad: float) -> np.ndarray:
        """World vectors (..., 2) -> camera axes (..., 2) = (along heading, to the left)."""
        c, s = np.cos(psi_rad), np.sin(psi_rad)
        x, y = vectors_world[..., 0], vectors_world[..., 1]
        return np.stack([c * x + s * y, c * y - s * x], axis=-1)

    def to_camera(self, points_world: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """World ground points (..., 2) -> camera coordinates (..., 2) = (depth_m, lateral_m)."""
        return self.rotate_to_camera(points_world - pose[:2], pose[2])

    def to_pixels(self, camera_points: np.ndarray) -> np.ndarray:
        """Camera coordinates (..., 2) with depth > 0 -> pixel (col, row) (..., 2), unbounded."""
        inverse_depth = 1.0 / camera_points[..., 0]
        col = self.centre_col - self.focal_px * camera_points[..., 1] * inverse_depth
        row = self.horizon_row + self.focal_px * self.eye_height_m * inverse_depth
        return np.stack([col, row], axis=-1)

    def project(self, points_world: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Pixel (col, row) of world ground points (K, 2); NaN where outside the frustum or the image."""
        camera_points = self.to_camera(points_world, pose)
        depth = camera_points[..., 0]
        in_depth = (depth >= self.near_m) & (depth <= self.far_m)
        safe = np.where(in_depth[..., None], camera_points, 1.0)
        pixels = self.to_pixels(safe)
        col, row = pixels[..., 0], pixels[..., 1]
        visible = in_depth & (col >= 0) & (col < self.width_px) & (row >= 0) & (row < self.height_px)
        return np.where(visible[..., None], pixels, np.nan)

    def clip_depth(self, polygon: np.ndarray) -> np.ndarray:
        """Clip a polygon (n, 2) in camera coordinates to near_m <= depth <= far_m (Sutherland-Hodgman)."""
        return _clip_to_depth_band(np.ascontiguousarray(polygon, dtype=np.float64), self.near_m, self.far_m)

    def in_depth_range(self, camera_points: np.ndarray) -> np.ndarray:
        """Boolean (...) : the point's depth is within [near_m, far_m]."""
        depth = camera_points[..., 0]
        return (depth >= self.near_m) & (depth <= self.far_m)

    def outside_planes(self, camera_points: np.ndarray, margin_m: np.ndarray | float) -> np.ndarray:
        """Boolean (4, ...): the points lie more than ``margin_m`` beyond the frustum's near, far, left
        and right planes (ground half-planes)."""
        depth, lateral = camera_points[..., 0], camera_points[..., 1]
        cos_h, sin_h = np.cos(self.half_fov_rad), np.sin(self.half_fov_rad)
        return np.stack(
            [
                depth + margin_m < self.near_m,
                depth - margin_m > self.far_m,
                lateral * cos_h - depth * sin_h > margin_m,
                -lateral * cos_h - depth * sin_h > margin_m,
            ]
        )

    def marking_half_width(self, half_width_m: float, depth_m: np.ndarray) -> np.ndarray:
        """Half-width (m) of a painted line at these depths: its own, or wide enough for MIN_MARKING_PX."""
        return np.maximum(half_width_m, 0.5 * MIN_MARKING_PX * np.maximum(depth_m, 0.0) / self.focal_px)


@numba.njit(cache=True)
def _clip_to_depth_band(polygon: np.ndarray, near: float, far: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a polygon (n, 2) of (depth, lateral) to near <= depth <= far.

    Returns the clipped polygon (m, 2), possibly empty; vertex order is kept. The loop is sequential
    by nature (each output vertex depends on the previous edge), hence numba.
    """
    current = polygon
    for plane in range(2):
        n = current.shape[0]
        if n == 0:
            break
        bound, sign = (near, 1.0) if plane == 0 else (far, -1.0)
        out = np.empty((2 * n, 2))
        m = 0
        for i in range(n):
            j = (i + 1) % n
            d_i = sign * (current[i, 0] - bound)
            d_j = sign * (current[j, 0] - bound)
            if d_i >= 0.0:
                out[m] = current[i]
                m += 1
            if (d_i >= 0.0) != (d_j >= 0.0):
                t = d_i / (d_i - d_j)
                out[m, 0] = current[i, 0] + t * (current[j, 0] - current[i, 0])
                out[m, 1] = current[i, 1] + t * (current[j, 1] - current[i, 1])
                m += 1
        current = out[:m]
    return current


def strip_polygons(centres: np.ndarray, normals: np.ndarray, half_widths: np.ndarray) -> np.ndarray:
    """Polygons (..., 2n, 2) of strips around centre polylines (..., n, 2): left side out, right side back.

    ``normals`` (..., n, 2) are unit left normals, ``half_widths`` (..., n) in metres.
    """
    offset = normals * half_widths[..., None]
    return np.concatenate([centres + offset, (centres - offset)[..., ::-1, :]], axis=-2)


# ----------------------------------------------------------------------------------------------------
# Road geometry prepared once per road (set_road)
# ----------------------------------------------------------------------------------------------------
def _vertex_normals(points: np.ndarray) -> np.ndarray:
    """Unit left normals (M, 2) at polyline vertices: normal to the bisector of the adjacent segments."""
    segments = np.diff(points, axis=0)
    segments /= np.linalg.norm(segments, axis=1, keepdims=True)
    tangents = np.empty_like(points)
    tangents[0], tangents[-1] = segments[0], segments[-1]
    tangents[1:-1] = segments[:-1] + segments[1:]
    reversal = np.linalg.norm(tangents, axis=1) < 1e-9  # a cusp: keep the outgoing segment's direction
    tangents[1:-1][reversal[1:-1]] = segments[1:][reversal[1:-1]]
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    return np.column_stack([-tangents[:, 1], tangents[:, 0]])


def _interpolate_polyline(
    points: np.ndarray, normals: np.ndarray, arc_m: np.ndarray, at_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Points and unit normals at arc lengths ``at_m`` (any shape) along the polyline."""
    xy = np.stack([np.interp(at_m, arc_m, points[:, k]) for k in range(2)], axis=-1)
    nn = np.stack([np.interp(at_m, arc_m, normals[:, k]) for k in range(2)], axis=-1)
    return xy, nn / np.linalg.norm(nn, axis=-1, keepdims=True)


@dataclass(frozen=True)
class _TransverseMarkings:
    """Short painted strips (dashes, the finish bar): centre polylines (k, n, 2), unit normals (k, n, 2),
    half-width, and the chunks (k, 2) holding each strip's two ends (it is drawn if either is visible)."""

    centres: np.ndarray
    normals: np.ndarray
    half_width_m: float
    chunk: np.ndarray
    colour: Colour


class _RoadScene:
    """The road as drawn: median polyline, vertex normals, culling chunks, dashes and finish bar."""

    def __init__(self, median_xy: np.ndarray, width_m: float) -> None:
        step = np.linalg.norm(np.diff(median_xy, axis=0), axis=1)
        points = np.concatenate([median_xy[:1], median_xy[1:][step > 0.0]])  # drop repeated points
        if len(points) < 2:
            raise ValueError("set_road: median_xy must hold at least two distinct points")
        self.points = points
        self.width_m = float(width_m)
        self.normals = _vertex_normals(points)
        self.arc_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        self.spacing_m = self.arc_m[-1] / (len(points) - 1)
        self.index = np.arange(len(points))
        self.chunk_starts = np.arange(0, len(points) - 1, CHUNK_POINTS)
        self.chunk_centres, self.chunk_radii = self._chunk_circles()
        self.lod_curvature = self._lod_curvatures()
        self.lod_chord_sq_m2 = (2.0 ** np.arange(1, LOD_LEVELS + 1) * self.spacing_m) ** 2
        self.markings = (self._dashes(), self._finish_bar())

    def _chunk_circles(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounding circles of the chunks [start, start + CHUNK_POINTS] (end included), road width added."""
        count = len(self.points)
        ends = np.minimum(self.chunk_starts + CHUNK_POINTS, count - 1)
        pad = np.minimum(self.chunk_starts[:, None] + np.arange(CHUNK_POINTS + 1), ends[:, None])
        members = self.points[pad]  # (J, CHUNK_POINTS + 1, 2), the last point repeated in a short chunk
        centres = 0.5 * (members.min(axis=1) + members.max(axis=1))
        radii = np.linalg.norm(members - centres[:, None], axis=2).max(axis=1)
        return centres, radii + 0.5 * self.width_m + MARKING_WIDTH_M

    def chunk_of_arc(self, arc_m: np.ndarray) -> np.ndarray:
        """Chunk id holding each arc length."""
        vertex = np.clip(np.searchsorted(self.arc_m, arc_m, side="right") - 1, 0, len(self.points) - 2)
        return vertex // CHUNK_POINTS

    def _dashes(self) -> _TransverseMarkings:
        """Median dashes [k P, k P + D] (three points each, so curved dashes bend) along the whole road."""
        starts = np.arange(0.0, self.arc_m[-1] - 1e-9, DASH_PERIOD_M)
        along = starts[:, None] + np.array([0.0, 0.5, 1.0]) * DASH_LENGTH_M
        along = np.minimum(along, self.arc_m[-1])
        centres, normals = _interpolate_polyline(self.points, self.normals, self.arc_m, along)
        chunks = self.chunk_of_arc(along[:, [0, -1]])
        return _TransverseMarkings(centres, normals, 0.5 * MARKING_WIDTH_M, chunks, MEDIAN_COLOUR)

    def _finish_bar(self) -> _TransverseMarkings:
        """A bar across the road over its last FINISH_LENGTH_M (its centre line runs right edge -> left)."""
        at = np.array([max(self.arc_m[-1] - 0.5 * FINISH_LENGTH_M, 0.0)])
        centre, normal = _interpolate_polyline(self.points, self.normals, self.arc_m, at)
        half = 0.5 * self.width_m * normal
        centres = np.stack([centre - half, centre + half], axis=1)  # (1, 2, 2)
        tangent = np.column_stack([normal[:, 1], -normal[:, 0]])  # the bar's "normal" is the road tangent
        return _TransverseMarkings(
            centres,
            np.repeat(tangent[:, None], 2, axis=1),
            0.5 * FINISH_LENGTH_M,
            self.chunk_of_arc(np.repeat(at[:, None], 2, axis=1)),
            FINISH_COLOUR,
        )

    def visible_runs(self, camera: PerspectiveCamera, pose: np.ndarray) -> tuple[np.ndarray, list[range]]:
        """Chunk visibility (J,) and the index ranges (end included) of consecutive visible chunks."""
        outside = camera.outside_planes(camera.to_camera(self.chunk_centres, pose), self.chunk_radii)
        visible = ~outside.any(axis=0)
        ids = np.flatnonzero(visible)
        if len(ids) == 0:
            return visible, []
        breaks = np.flatnonzero(np.diff(ids) > 1)
        first = np.concatenate([[ids[0]], ids[breaks + 1]])
        last = np.concatenate([ids[breaks], [ids[-1]]])
        count = len(self.points)
        runs = [
            range(self.chunk_starts[a], min(self.chunk_starts[b] + CHUNK_POINTS, count - 1) + 1)
            for a, b in zip(first, last, strict=True)
        ]
        return visible, runs

    def _lod_curvatures(self) -> np.ndarray:
        """(LOD_LEVELS, M): the largest curvature (1/m) within +-2^k vertices of each vertex, k = 1.."""
        headings = np.unwrap(np.arctan2(*np.diff(self.points, axis=0).T[::-1]))
        curvature = np.zeros(len(self.points))
        curvature[1:-1] = np.abs(np.diff(headings)) / self.spacing_m
        return np.stack(
            [maximum_filter1d(curvature, size=2 * 2**k + 1, mode="nearest") for k in range(1, LOD_LEVELS + 1)]
        )

    def drawn_vertices(
        self, run: range, median_camera: np.ndarray, camera: PerspectiveCamera, margin_m: float
    ) -> np.ndarray:
        """Indices into the run of the vertices to draw this frame.

        Vertex i is kept when it is a multiple of its stride 2^k, the longest whose chord's sagitta
        (2^k ds)^2 kappa / 8 over the local curvature stays below ``LOD_TOLERANCE_PX`` at the vertex's
        depth: straights keep a vertex every 2^LOD_LEVELS, far bends few, near bends all. Then a
        vertex is dropped where it and both its neighbours lie more than ``margin_m`` (the widest
        strip's half-width) beyond one frustum plane: the triangle it removes from any strip is
        outside that convex half-plane, so the visible image is exactly unchanged.
        """
        index = self.index[run.start : run.stop]
        depth = np.maximum(median_camera[:, 0], camera.near_m)
        tolerance_m = LOD_TOLERANCE_PX * depth / camera.focal_px
        sagitta_m = self.lod_chord_sq_m2[:, None] * self.lod_curvature[:, run.start : run.stop] / 8.0
        stride = np.left_shift(1, (sagitta_m <= tolerance_m).sum(axis=0))
        keep = index % stride == 0
        keep[0] = keep[-1] = True
        kept = np.flatnonzero(keep)
        outside = camera.outside_planes(median_camera[kept], margin_m)
        hidden = (outside[:, :-2] & outside[:, 1:-1] & outside[:, 2:]).any(axis=0)
        return kept[np.concatenate([[True], ~hidden, [True]])] if len(kept) > 2 else kept


# ----------------------------------------------------------------------------------------------------
# Fonts and static pictures
# ----------------------------------------------------------------------------------------------------
def _hud_font_path() -> str | None:
    """DejaVu Sans Mono as shipped with matplotlib (fixed-width digits, has '●', 'δ', '°'), else None.

    pygame's bundled freesansbold has no '●', the glyph a recorder shows next to "REC".
    """
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSansMono.ttf"
    return str(path) if path.is_file() else None


def _background_rgb(camera: PerspectiveCamera) -> np.ndarray:
    """Sky gradient over the horizon, ground hazing with depth below it: (H, W, 3) uint8."""
    rows = np.arange(camera.height_px) + 0.5
    sky_t = np.clip(rows / camera.horizon_row, 0.0, 1.0)[:, None]
    sky = (1 - sky_t) * np.array(SKY_TOP_COLOUR) + sky_t * np.array(SKY_HORIZON_COLOUR)
    below = np.maximum(rows - camera.horizon_row, 1e-6)
    haze = (1.0 - np.exp(-camera.focal_px * camera.eye_height_m / below / HAZE_DEPTH_M))[:, None]
    ground = (1 - haze) * np.array(GROUND_NEAR_COLOUR) + haze * np.array(GROUND_FAR_COLOUR)
    column = np.where((rows < camera.horizon_row)[:, None], sky, ground)
    return np.repeat(np.round(column).astype(np.uint8)[:, None, :], camera.width_px, axis=1)


def _hill_elevation_rad(azimuth_rad: np.ndarray) -> np.ndarray:
    """Elevation of the distant hill line above the horizon at world azimuths (a fixed landscape)."""
    a = azimuth_rad
    degrees = (
        0.45
        + 0.9 * (0.5 + 0.5 * np.sin(2 * a + 0.3)) * (0.6 + 0.4 * np.sin(5 * a + 1.1))
        + 0.3 * np.sin(11 * a + 2.0) ** 2
        + 0.1 * np.sin(23 * a + 0.7)
    )
    return np.radians(degrees)


# ----------------------------------------------------------------------------------------------------
# The renderer
# ----------------------------------------------------------------------------------------------------
class Renderer:
    """Draws HCSDriving-v0's frame: driver's perspective view, HUD and road map (see module docstring).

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
        pygame.surfarray.blit_array(self._background, _background_rgb(self.camera).transpose(1, 0, 2))
        pygame.font.init()
        self._hud = _Hud(self._canvas)
        self._scene: _RoadScene | None = None
        self._map: _MapInset | None = None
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
        self._scene = _RoadScene(median, width_m)
        self._map = _MapInset(self._scene, self._hud.map_rect, self._canvas)

    def draw(
        self,
        pose: Sequence[float] | np.ndarray,
        speed_mps: float,
        steer_rad: float,
        force_N: float,
        hud_lines: Sequence[str] = (),
    ) -> np.ndarray | None:
        """Draw one frame at pose (x_m, y_m, psi_rad).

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
        self._map.draw(canvas, pose_array)
        self._hud.draw(canvas, speed_mps, steer_rad, force_N, hud_lines)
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

    def _polygon(self, camera_polygon: np.ndarray, colour: Colour) -> None:
        """Clip a camera-coordinate polygon to the frustum's depth range, project it and fill it."""
        clipped = self.camera.clip_depth(camera_polygon)
        if len(clipped) >= 3:
            pygame.draw.polygon(self._canvas, colour, self.camera.to_pixels(clipped).tolist())

    def _draw_hills(self, psi_rad: float) -> None:
        camera = self.camera
        cols = np.linspace(0.0, camera.width_px, 97)
        azimuth = psi_rad + np.arctan((camera.centre_col - cols) / camera.focal_px)
        rows = camera.horizon_row - camera.focal_px * np.tan(_hill_elevation_rad(azimuth))
        outline = np.column_stack([cols, rows]).tolist()
        outline += [(camera.width_px, camera.horizon_row), (0.0, camera.horizon_row)]
        pygame.draw.polygon(self._canvas, HILL_COLOUR, outline)

    def _draw_road(self, scene: _RoadScene, pose: np.ndarray) -> None:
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

    def _draw_markings(self, marking: _TransverseMarkings, candidates: np.ndarray, pose: np.ndarray) -> None:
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


# ----------------------------------------------------------------------------------------------------
# HUD and map inset
# ----------------------------------------------------------------------------------------------------
class _Hud:
    """Speed, steering and gas/brake read-outs (bottom left), caller lines (top left), map box (top right).

    All parts are opaque (an alpha blend costs more than the whole road on a 24-bit canvas) and kept in
    the canvas's pixel format, so each is a plain copy.
    """

    def __init__(self, canvas: pygame.Surface) -> None:
        self._canvas_format = canvas
        width_px, height_px = canvas.get_size()
        self.scale = s = height_px / 540.0
        font_path = _hud_font_path()
        self._fonts = {
            size: pygame.font.Font(font_path, max(8, round(points * s)))
            for size, points in (("large", 30), ("medium", 16), ("small", 12))
        }
        self.margin = round(10 * s)
        self.panel_rect = pygame.Rect(
            self.margin, height_px - self.margin - round(148 * s), round(310 * s), round(148 * s)
        )
        side = round(190 * s)
        self.map_rect = pygame.Rect(width_px - side - self.margin, self.margin, side, side)
        inset = round(14 * s)
        bar_width = self.panel_rect.width - 4 * inset
        self.steer_bar = pygame.Rect(2 * inset, round(74 * s), bar_width, round(8 * s))
        self.force_bar = pygame.Rect(2 * inset, round(116 * s), bar_width, round(12 * s))
        self._text_cache: dict[tuple[str, str], pygame.Surface] = {}
        self._panel = self._static_panel()

    def _static_panel(self) -> pygame.Surface:
        """The panel's fixed parts: background, bar tracks, zero ticks and end labels."""
        panel = pygame.Surface(self.panel_rect.size, 0, self._canvas_format)
        panel.fill(HUD_PANEL_COLOUR)
        steer, force = self.steer_bar, self.force_bar
        for bar, zero_x in ((steer, steer.centerx), (force, self._force_zero_x())):
            pygame.draw.rect(panel, HUD_TRACK_COLOUR, bar)
            pygame.draw.line(panel, HUD_TEXT_COLOUR, (zero_x, bar.top - 3), (zero_x, bar.bottom + 2))
        gap = round(6 * self.scale)
        panel.blit(*self._label("L", midright=(steer.left - gap, steer.centery)))
        panel.blit(*self._label("R", midleft=(steer.right + gap, steer.centery)))
        panel.blit(*self._label("BRAKE", topleft=(force.left, force.bottom + 2)))
        panel.blit(*self._label("GAS", topright=(force.right, force.bottom + 2)))
        return panel

    def _label(self, text: str, **anchor: tuple[int, int]) -> tuple[pygame.Surface, pygame.Rect]:
        image = self._text("small", text)
        return image, image.get_rect(**anchor)

    def _force_zero_x(self) -> int:
        """Panel x of P_f = 0 on the gas/brake bar (brake gets 8000/12000 of its length)."""
        fraction = -FORCE_MIN_N / (FORCE_MAX_N - FORCE_MIN_N)
        return self.force_bar.left + round(fraction * self.force_bar.width)

    def _text(self, size: str, text: str) -> pygame.Surface:
        """Rendered text, cached (the cache is emptied when it grows past a few hundred entries)."""
        key = (size, text)
        image = self._text_cache.get(key)
        if image is None:
            if len(self._text_cache) > 256:
                self._text_cache.clear()
            image = self._fonts[size].render(text, True, HUD_TEXT_COLOUR, HUD_PANEL_COLOUR)
            image = image.convert(self._canvas_format)
            self._text_cache[key] = image
        return image

    def draw(
        self, canvas: pygame.Surface, speed_mps: float, steer_rad: float, force_N: float, lines: Sequence[str]
    ) -> None:
        s = self.scale
        x0, y0 = self.panel_rect.topleft
        left = x0 + round(14 * s)
        canvas.blit(self._panel, (x0, y0))
        speed = self._text("large", f"{speed_mps * KMH_PER_MPS:5.1f} km/h")
        speed_rect = canvas.blit(speed, (left, y0 + round(8 * s)))
        mph = self._text("medium", f"{speed_mps * MPH_PER_MPS:5.1f} mph")
        canvas.blit(mph, mph.get_rect(bottomleft=(speed_rect.right + round(12 * s), speed_rect.bottom - 3)))
        steer_text = f"steer {np.degrees(steer_rad):+5.1f}°  {steer_rad:+.3f} rad"
        canvas.blit(self._text("medium", steer_text), (left, y0 + round(50 * s)))
        # steering: + is to the left (counter-clockwise), so the marker moves left of centre
        steer = self.steer_bar.move(x0, y0)
        fraction = float(np.clip(steer_rad / STEER_LIMIT_RAD, -1.0, 1.0))
        marker_x = steer.centerx - round(fraction * 0.5 * steer.width)
        pygame.draw.rect(canvas, CAR_MARKER_COLOUR, (marker_x - 3, steer.top - 3, 6, steer.height + 6))
        canvas.blit(self._text("medium", f"gas/brake  P_f {force_N:+6.0f} N"), (left, y0 + round(92 * s)))
        # gas/brake: P_f over [FORCE_MIN_N, FORCE_MAX_N], filled from zero
        force = self.force_bar.move(x0, y0)
        zero_x = x0 + self._force_zero_x()
        clipped = float(np.clip(force_N, FORCE_MIN_N, FORCE_MAX_N))
        if clipped > 0:
            length = round(clipped / FORCE_MAX_N * (force.right - zero_x))
            pygame.draw.rect(canvas, GAS_COLOUR, (zero_x, force.top, length, force.height))
        elif clipped < 0:
            length = round(clipped / FORCE_MIN_N * (zero_x - force.left))
            pygame.draw.rect(canvas, BRAKE_COLOUR, (zero_x - length, force.top, length, force.height))
        y = self.margin
        for line in lines:
            image = self._text("medium", line)
            box = image.get_rect(topleft=(self.margin, y)).inflate(round(12 * s), round(6 * s))
            box.topleft = (self.margin, y)
            canvas.fill(HUD_PANEL_COLOUR, box)
            canvas.blit(image, image.get_rect(center=box.center))
            y = box.bottom + round(4 * s)


class _MapInset:
    """North-up map of the whole road fitted into a square, with the car drawn on it each frame."""

    def __init__(self, scene: _RoadScene, rect: pygame.Rect, canvas: pygame.Surface) -> None:
        self.rect = rect
        margin = 0.08 * rect.width
        low, high = scene.points.min(axis=0), scene.points.max(axis=0)
        extent = max(float((high - low).max()), 1e-9)
        self.scale = (rect.width - 2 * margin) / extent
        self.centre_m = 0.5 * (low + high)
        self.picture = pygame.Surface(rect.size, 0, canvas)
        self.picture.fill(HUD_PANEL_COLOUR)
        pygame.draw.rect(self.picture, HUD_TRACK_COLOUR, self.picture.get_rect(), 1)
        stride = max(1, len(scene.points) // 2000)  # a map needs no more vertices than that
        outline = (self.to_map(scene.points[::stride]) - np.array(rect.topleft)).tolist()
        line_px = max(3, round(scene.width_m * self.scale))
        pygame.draw.lines(self.picture, MAP_ROAD_COLOUR, False, outline, line_px)
        for point, colour in ((outline[0], GAS_COLOUR), (outline[-1], FINISH_COLOUR)):
            pygame.draw.circle(self.picture, colour, point, line_px + 1)

    def to_map(self, points_world: np.ndarray) -> np.ndarray:
        """World points (..., 2) -> canvas pixels (..., 2), world +y up."""
        relative = (points_world - self.centre_m) * self.scale
        return np.array(self.rect.center) + np.stack([relative[..., 0], -relative[..., 1]], axis=-1)

    def draw(self, canvas: pygame.Surface, pose: np.ndarray) -> None:
        canvas.blit(self.picture, self.rect)
        size = 0.07 * self.rect.width
        heading = np.array([np.cos(pose[2]), -np.sin(pose[2])])  # screen rows grow downwards
        side = np.array([-heading[1], heading[0]])
        centre = self.to_map(pose[:2])
        triangle = np.array([heading, -0.6 * heading + 0.6 * side, -0.6 * heading - 0.6 * side])
        outline = (centre + size * triangle).tolist()
        pygame.draw.polygon(canvas, CAR_MARKER_COLOUR, outline)
        pygame.draw.polygon(canvas, HUD_PANEL_COLOUR, outline, 1)
