"""The perspective camera: the one implementation of the driver's-view projection (drawing and
``Renderer.project`` both use it), the depth clipping of ground polygons, and painted-strip polygons."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

# camera geometry (see hcs_gym.render's docstring for the reasons)
EYE_HEIGHT_M = 1.2
FIELD_OF_VIEW_DEG = 60.0
HORIZON_ROW_FRACTION = 0.4
NEAR_PLANE_ROWS_BELOW = 2.0
FAR_M = 600.0
MIN_MARKING_PX = 1.2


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
