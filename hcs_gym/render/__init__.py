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
  a gas/brake bar for P_f over the article's range (eq. 30-31, the limits of :mod:`hcs_gym.layout`),
  caller-provided lines (``"REC ●"``, elapsed time) and a north-up map inset of the whole road with
  the car's position and heading. A window adds a :class:`~hcs_gym.render.hud.HudOverlay`: a large
  countdown, a centred message panel (below the map), a warning line in warning colours and a
  perturbation marker (the read-out panel outlined in ``PULSE_COLOUR``, the pulse labelled above it);
  :mod:`hcs_gym.render.pace` measures the frame rate and real-time factor a window achieves.

``render_mode="rgb_array"`` draws on an off-screen 24-bit surface (no window, no display module; works
with ``SDL_VIDEODRIVER=dummy``) whose bytes are already in RGB order, so a frame is one copy.
``render_mode="human"`` draws the same frame into a window and holds ``fps`` frames per second with
``pygame.time.Clock``; it calls only ``pygame.event.pump()`` on the event queue, so a keyboard driver
still finds every key event there. One human window exists per process (pygame has one display).

This module is imported lazily by :mod:`hcs_gym.env`, so importing ``hcs_gym`` never imports pygame.
"""

from __future__ import annotations

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # before any module of the package imports pygame

from hcs_gym.render.camera import (
    EYE_HEIGHT_M,
    FAR_M,
    FIELD_OF_VIEW_DEG,
    HORIZON_ROW_FRACTION,
    MIN_MARKING_PX,
    NEAR_PLANE_ROWS_BELOW,
    PerspectiveCamera,
    strip_polygons,
)
from hcs_gym.render.hud import KMH_PER_MPS, MPH_PER_MPS, HudOverlay
from hcs_gym.render.palette import (
    BRAKE_COLOUR,
    CAR_MARKER_COLOUR,
    EDGE_COLOUR,
    FINISH_COLOUR,
    GAS_COLOUR,
    GROUND_FAR_COLOUR,
    GROUND_NEAR_COLOUR,
    HILL_COLOUR,
    HUD_PANEL_COLOUR,
    HUD_TEXT_COLOUR,
    HUD_TRACK_COLOUR,
    MAP_ROAD_COLOUR,
    MEDIAN_COLOUR,
    PULSE_COLOUR,
    ROAD_COLOUR,
    SKY_HORIZON_COLOUR,
    SKY_TOP_COLOUR,
    WARNING_PANEL_COLOUR,
    WARNING_TEXT_COLOUR,
    Colour,
)
from hcs_gym.render.renderer import Renderer, RenderMode
from hcs_gym.render.scene import (
    CHUNK_POINTS,
    DASH_LENGTH_M,
    DASH_PERIOD_M,
    FINISH_LENGTH_M,
    LOD_LEVELS,
    LOD_TOLERANCE_PX,
    MARKING_WIDTH_M,
)
from hcs_gym.render.scenery import HAZE_DEPTH_M

__all__ = [
    "BRAKE_COLOUR",
    "CAR_MARKER_COLOUR",
    "CHUNK_POINTS",
    "DASH_LENGTH_M",
    "DASH_PERIOD_M",
    "EDGE_COLOUR",
    "EYE_HEIGHT_M",
    "FAR_M",
    "FIELD_OF_VIEW_DEG",
    "FINISH_COLOUR",
    "FINISH_LENGTH_M",
    "GAS_COLOUR",
    "GROUND_FAR_COLOUR",
    "GROUND_NEAR_COLOUR",
    "HAZE_DEPTH_M",
    "HILL_COLOUR",
    "HORIZON_ROW_FRACTION",
    "HUD_PANEL_COLOUR",
    "HUD_TEXT_COLOUR",
    "HUD_TRACK_COLOUR",
    "KMH_PER_MPS",
    "LOD_LEVELS",
    "LOD_TOLERANCE_PX",
    "MAP_ROAD_COLOUR",
    "MARKING_WIDTH_M",
    "MEDIAN_COLOUR",
    "MIN_MARKING_PX",
    "MPH_PER_MPS",
    "NEAR_PLANE_ROWS_BELOW",
    "PULSE_COLOUR",
    "ROAD_COLOUR",
    "SKY_HORIZON_COLOUR",
    "SKY_TOP_COLOUR",
    "WARNING_PANEL_COLOUR",
    "WARNING_TEXT_COLOUR",
    "Colour",
    "HudOverlay",
    "PerspectiveCamera",
    "RenderMode",
    "Renderer",
    "strip_polygons",
]
