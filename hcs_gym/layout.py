"""The constants of ``HCSDriving-v0``: time step, command limits, observation layout, defaults.

One place for the numbers every part of the project shares (the env, its compiled core, the renderer,
the representation, the agents): the article's command limits (eq. 30-31), the observation's layout
(eq. 32-34) with a named index per scalar, the road preview, the episode-end rules and the env's
defaults. This module imports nothing from the project.
"""

from __future__ import annotations

import math

# --- time ------------------------------------------------------------------------------------------
DT_S = 0.02
"""Physics step, s (50 Hz); an env step is ``action_repeat`` of them."""

# --- commands (eq. 30-31) ----------------------------------------------------------------------------
STEER_LIMIT_RAD = 0.2
"""|delta| limit of the steering command, rad."""
FORCE_MIN_N = -8000.0
"""Lower limit of the front-tyre force P_f, N (full braking)."""
FORCE_MAX_N = 4000.0
"""Upper limit of the front-tyre force P_f, N (full gas)."""

# --- road preview ------------------------------------------------------------------------------------
N_PREVIEW = 15
"""Preview points of the road median in every observation."""
PREVIEW_HORIZON_M = 100.0
"""Arc length, m, from the car's projection on the median to the farthest preview point."""
PREVIEW_SPACING_M = PREVIEW_HORIZON_M / N_PREVIEW
"""Arc length, m, between consecutive preview points (point j lies j * spacing ahead, j = 1..15)."""

# --- observation (eq. 32-34): float32, physical units ------------------------------------------------
OBS_V_XI = 0
"""Observation index of v_xi, the lateral velocity (body frame, + to the left), m/s."""
OBS_V_ETA = 1
"""Observation index of v_eta, the longitudinal velocity (body frame, + forward), m/s."""
OBS_YAW_RATE = 2
"""Observation index of theta_dot, the yaw rate (+ counter-clockwise), rad/s."""
OBS_STEER = 3
"""Observation index of delta of u_{k-1}, the steering command that produced this state, rad."""
OBS_FORCE = 4
"""Observation index of P_f of u_{k-1}, the force command that produced this state, N."""
OBS_PREVIEW = 5
"""Observation index of the first preview point's forward coordinate x_1, m (then x_2..x_15, y_1..y_15)."""
OBS_SIZE = OBS_PREVIEW + 2 * N_PREVIEW
"""Length of an observation (35)."""
STATE_SLICE = slice(OBS_V_XI, OBS_YAW_RATE + 1)
"""The car's state (v_xi m/s, v_eta m/s, theta_dot rad/s): indices 0..2."""
COMMAND_SLICE = slice(OBS_STEER, OBS_FORCE + 1)
"""The previous command (delta rad, P_f N): indices 3..4."""
PREVIEW_X_SLICE = slice(OBS_PREVIEW, OBS_PREVIEW + N_PREVIEW)
"""Preview points' body-frame forward coordinates x_1..x_15, m: indices 5..19."""
PREVIEW_Y_SLICE = slice(OBS_PREVIEW + N_PREVIEW, OBS_SIZE)
"""Preview points' body-frame left coordinates y_1..y_15, m: indices 20..34."""

# --- episode ends ------------------------------------------------------------------------------------
SPIN_SIDESLIP_RAD = 0.5
"""|sideslip| = |atan(v_xi / v_eta)| above which a moving car has spun out, rad."""
SPIN_HEADING_ERROR_RAD = 0.5 * math.pi
"""|heading error| above which the car faces backwards (spun out), rad."""
SPIN_MIN_SPEED_MPS = 1.0
"""Speed, m/s, below which the sideslip rule is not applied (it is undefined at standstill)."""
END_NONE, END_ROAD_END, END_OFF_ROAD, END_SPIN_OUT, END_TIME_LIMIT = range(5)
END_REASONS = ("", "road_end", "off_road", "spin_out", "time_limit")
"""``info["end_reason"]`` of each END_* code (END_NONE: the episode goes on)."""

# --- defaults of the env's arguments -----------------------------------------------------------------
DEFAULT_SPEED_MPS = 20.0
"""Start speed, m/s."""
DEFAULT_TIME_LIMIT_S = 300.0
"""Episode length before truncation, s."""
DEFAULT_LATERAL_PENALTY_MPS = 5.0
"""Progress, m per second, forfeited at the road's edge (scaled by (offset / half width)^2)."""
