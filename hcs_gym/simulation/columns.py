"""Layout of the simulation's per-car arrays, its packed parameters and its info rows.

Per-car state lives in two arrays: ``car_f`` (N, ``N_CAR_FLOATS``) float64 - the kernels' working row
of :mod:`hcs_gym.dynamics` (vehicle state ``[0:6]``, cos/sin psi ``[6:8]``) then the columns ``C_*`` -
and ``car_i`` (N, ``N_CAR_INTS``) int64 (columns ``K_*``). Steps write an (``N_INFO``, N) float64 info
array (rows ``I_*``); the kernels read the env's settings from a packed vector (indices ``S_*``).
"""

from __future__ import annotations

from hcs_gym.dynamics import N_CAR_ROW

# car_f columns after the kernels' working row: arc length m, lateral offset m, heading error rad,
# cumulative tractive energy J, lateral and longitudinal acceleration m/s^2, previous command (rad, N),
# road length m, half road width m, start speed m/s
(
    C_ARC,
    C_OFFSET,
    C_HEADING_ERROR,
    C_ENERGY,
    C_LAT_ACC,
    C_LON_ACC,
    C_PREV_DELTA,
    C_PREV_FORCE,
    C_ROAD_LENGTH,
    C_HALF_WIDTH,
    C_START_SPEED,
) = range(N_CAR_ROW, N_CAR_ROW + 11)
N_CAR_FLOATS = N_CAR_ROW + 11
# car_i columns: first table row and rows of the road, current piece, physics steps, episode index,
# reset key, END_* code of the last step, 1 if the last action was clipped
K_BEGIN, K_COUNT, K_SEG, K_STEPS, K_EPISODE, K_KEY, K_END, K_CLIPPED = range(8)
N_CAR_INTS = 8
# rows of the (N_INFO, N) float64 info array: pose (x m, y m, psi rad), then INFO_KEYS in order
I_X, I_Y, I_PSI = range(3)
I_POSE = slice(I_X, I_PSI + 1)
INFO_KEYS = (
    "arc_length_m",
    "lateral_offset_m",
    "heading_error_rad",
    "speed_mps",
    "lat_accel_mps2",
    "lon_accel_mps2",
    "energy_J",
    "action_clipped",
    "road_length_m",
)
I_ARC, I_OFFSET, I_HEADING, I_SPEED, I_LAT, I_LON, I_ENERGY, I_CLIPPED, I_ROAD_LENGTH = range(3, 12)
N_INFO = 12
# packed simulation parameters: physics step s, time limit in physics steps, lateral penalty m/s, action
# repeat, 1.0 if the default road is random, the default road's first table row, rows, length m and half
# width m, default start speed m/s, table rows of each car's private region
(
    S_DT,
    S_TIME_LIMIT_STEPS,
    S_LATERAL_PENALTY,
    S_ACTION_REPEAT,
    S_DEFAULT_RANDOM,
    S_DEFAULT_BEGIN,
    S_DEFAULT_COUNT,
    S_DEFAULT_LENGTH,
    S_DEFAULT_HALF_WIDTH,
    S_DEFAULT_SPEED,
    S_PRIVATE_ROWS,
) = range(11)
N_SIM_PARAMS = 11
# reset modes of reset_cars
RESET_SKIP, RESET_DEFAULT_ROAD, RESET_ROAD_PLACED = range(3)
