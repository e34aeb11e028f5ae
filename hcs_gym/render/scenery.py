"""Scenery of the driver's view: the sky gradient, the ground hazing towards the horizon, distant hills."""

from __future__ import annotations

import numpy as np

from hcs_gym.render.camera import PerspectiveCamera
from hcs_gym.render.palette import GROUND_FAR_COLOUR, GROUND_NEAR_COLOUR, SKY_HORIZON_COLOUR, SKY_TOP_COLOUR

HAZE_DEPTH_M = 250.0


def background_rgb(camera: PerspectiveCamera) -> np.ndarray:
    """Sky gradient over the horizon, ground hazing with depth below it: (H, W, 3) uint8."""
    rows = np.arange(camera.height_px) + 0.5
    sky_t = np.clip(rows / camera.horizon_row, 0.0, 1.0)[:, None]
    sky = (1 - sky_t) * np.array(SKY_TOP_COLOUR) + sky_t * np.array(SKY_HORIZON_COLOUR)
    below = np.maximum(rows - camera.horizon_row, 1e-6)
    haze = (1.0 - np.exp(-camera.focal_px * camera.eye_height_m / below / HAZE_DEPTH_M))[:, None]
    ground = (1 - haze) * np.array(GROUND_NEAR_COLOUR) + haze * np.array(GROUND_FAR_COLOUR)
    column = np.where((rows < camera.horizon_row)[:, None], sky, ground)
    return np.repeat(np.round(column).astype(np.uint8)[:, None, :], camera.width_px, axis=1)


def hill_elevation_rad(azimuth_rad: np.ndarray) -> np.ndarray:
    """Elevation of the distant hill line above the horizon at world azimuths (a fixed landscape)."""
    a = azimuth_rad
    degrees = (
        0.45
        + 0.9 * (0.5 + 0.5 * np.sin(2 * a + 0.3)) * (0.6 + 0.4 * np.sin(5 * a + 1.1))
        + 0.3 * np.sin(11 * a + 2.0) ** 2
        + 0.1 * np.sin(23 * a + 0.7)
    )
    return np.radians(degrees)
