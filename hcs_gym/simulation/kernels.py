"""The compiled per-car step and reset, and the serial and threaded drivers that run them.

One set of per-car functions (:func:`_update_car`) advances the car (:func:`hcs_gym.dynamics.advance_car`),
projects it on its road (:func:`hcs_gym.road.projection.locate`), scores the step, detects the
episode's end and writes the observation and info; a serial driver runs it for the single env and a
``prange`` driver for N cars. Both run the same per-car code without fast-math, so car i of a vector
env is bit-identical to a single env with the same seed, autoresets included (a car's roads come from
a counter-based hash of its reset key and episode index, :func:`hcs_gym.hashing.episode_seed`, so no
Python runs per car when thousands of cars reset). Array layouts: :mod:`hcs_gym.simulation.columns`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from hcs_gym.dynamics import COS_PSI, PSI, SIN_PSI, V_ETA, V_XI, YAW_RATE, X, Y, advance_car
from hcs_gym.hashing import episode_seed
from hcs_gym.kernel_cache import sources_fingerprint
from hcs_gym.layout import (
    END_NONE,
    END_OFF_ROAD,
    END_ROAD_END,
    END_SPIN_OUT,
    END_TIME_LIMIT,
    FORCE_MAX_N,
    FORCE_MIN_N,
    OBS_FORCE,
    OBS_PREVIEW,
    OBS_STEER,
    OBS_V_ETA,
    OBS_V_XI,
    OBS_YAW_RATE,
    SPIN_HEADING_ERROR_RAD,
    SPIN_MIN_SPEED_MPS,
    SPIN_SIDESLIP_RAD,
    STEER_LIMIT_RAD,
)
from hcs_gym.road.projection import locate, preview_into, wrap_angle
from hcs_gym.road.random_rows import G_WIDTH, generate_random_rows
from hcs_gym.road.table import T_PSI0, T_S0, T_X0, T_Y0
from hcs_gym.simulation.columns import (
    C_ARC,
    C_ENERGY,
    C_HALF_WIDTH,
    C_HEADING_ERROR,
    C_LAT_ACC,
    C_LON_ACC,
    C_OFFSET,
    C_PREV_DELTA,
    C_PREV_FORCE,
    C_ROAD_LENGTH,
    C_START_SPEED,
    I_ARC,
    I_CLIPPED,
    I_ENERGY,
    I_HEADING,
    I_LAT,
    I_LON,
    I_OFFSET,
    I_PSI,
    I_ROAD_LENGTH,
    I_SPEED,
    I_X,
    I_Y,
    K_BEGIN,
    K_CLIPPED,
    K_COUNT,
    K_END,
    K_EPISODE,
    K_KEY,
    K_SEG,
    K_STEPS,
    RESET_DEFAULT_ROAD,
    RESET_SKIP,
    S_ACTION_REPEAT,
    S_DEFAULT_BEGIN,
    S_DEFAULT_COUNT,
    S_DEFAULT_HALF_WIDTH,
    S_DEFAULT_LENGTH,
    S_DEFAULT_RANDOM,
    S_DEFAULT_SPEED,
    S_DT,
    S_LATERAL_PENALTY,
    S_PRIVATE_ROWS,
    S_TIME_LIMIT_STEPS,
)

# the action space is float32: clip to its float32 bounds so an in-range float32 action is never "clipped"
_STEER_LIMIT_F32 = float(np.float32(STEER_LIMIT_RAD))
_FORCE_MIN_F32 = float(np.float32(FORCE_MIN_N))
_FORCE_MAX_F32 = float(np.float32(FORCE_MAX_N))
_SPIN_TAN = math.tan(SPIN_SIDESLIP_RAD)


# --- compiled per-car functions -------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def _observe(
    i: int, car_f: np.ndarray, car_i: np.ndarray, table: np.ndarray, obs: np.ndarray, info: np.ndarray
) -> None:
    """Write car i's observation row and info column from its (already projected) state."""
    obs[i, OBS_V_XI] = car_f[i, V_XI]
    obs[i, OBS_V_ETA] = car_f[i, V_ETA]
    obs[i, OBS_YAW_RATE] = car_f[i, YAW_RATE]
    obs[i, OBS_STEER] = car_f[i, C_PREV_DELTA]
    obs[i, OBS_FORCE] = car_f[i, C_PREV_FORCE]
    preview_into(
        table,
        car_i[i, K_BEGIN],
        car_i[i, K_COUNT],
        car_i[i, K_SEG],
        car_f[i, C_ARC],
        car_f[i, X],
        car_f[i, Y],
        car_f[i, COS_PSI],
        car_f[i, SIN_PSI],
        obs,
        i,
        OBS_PREVIEW,
    )
    info[I_X, i] = car_f[i, X]
    info[I_Y, i] = car_f[i, Y]
    info[I_PSI, i] = car_f[i, PSI]
    info[I_ARC, i] = car_f[i, C_ARC]
    info[I_OFFSET, i] = car_f[i, C_OFFSET]
    info[I_HEADING, i] = car_f[i, C_HEADING_ERROR]
    info[I_SPEED, i] = math.sqrt(car_f[i, V_XI] * car_f[i, V_XI] + car_f[i, V_ETA] * car_f[i, V_ETA])
    info[I_LAT, i] = car_f[i, C_LAT_ACC]
    info[I_LON, i] = car_f[i, C_LON_ACC]
    info[I_ENERGY, i] = car_f[i, C_ENERGY]
    info[I_CLIPPED, i] = car_i[i, K_CLIPPED]
    info[I_ROAD_LENGTH, i] = car_f[i, C_ROAD_LENGTH]


@nb.njit(cache=True, inline="always")
def _start_car(i: int, car_f: np.ndarray, car_i: np.ndarray, table: np.ndarray) -> None:
    """Put car i at the start of its road, on the median, heading along it, at its start speed."""
    row = car_i[i, K_BEGIN] + 1
    psi = table[row, T_PSI0]
    car_f[i, X] = table[row, T_X0]
    car_f[i, Y] = table[row, T_Y0]
    car_f[i, PSI] = psi
    car_f[i, COS_PSI] = math.cos(psi)
    car_f[i, SIN_PSI] = math.sin(psi)
    car_f[i, V_XI] = 0.0
    car_f[i, V_ETA] = car_f[i, C_START_SPEED]
    car_f[i, YAW_RATE] = 0.0
    for col in (C_ARC, C_OFFSET, C_HEADING_ERROR, C_ENERGY, C_LAT_ACC, C_LON_ACC, C_PREV_DELTA, C_PREV_FORCE):
        car_f[i, col] = 0.0
    car_i[i, K_SEG] = 1
    car_i[i, K_STEPS] = 0
    car_i[i, K_END] = END_NONE
    car_i[i, K_CLIPPED] = 0


@nb.njit(cache=True, inline="always")
def _place_default_road(
    i: int, car_f: np.ndarray, car_i: np.ndarray, table: np.ndarray, sim: np.ndarray, gen: np.ndarray
) -> None:
    """Give car i the env's default road for its current episode: a random road or the fixed one."""
    if sim[S_DEFAULT_RANDOM] > 0.0:
        begin = i * int(sim[S_PRIVATE_ROWS])
        count = generate_random_rows(table, begin, episode_seed(car_i[i, K_KEY], car_i[i, K_EPISODE]), gen)
        car_f[i, C_ROAD_LENGTH] = table[begin + count - 1, T_S0]
        car_f[i, C_HALF_WIDTH] = 0.5 * gen[G_WIDTH]
    else:
        begin = int(sim[S_DEFAULT_BEGIN])
        count = int(sim[S_DEFAULT_COUNT])
        car_f[i, C_ROAD_LENGTH] = sim[S_DEFAULT_LENGTH]
        car_f[i, C_HALF_WIDTH] = sim[S_DEFAULT_HALF_WIDTH]
    car_i[i, K_BEGIN] = begin
    car_i[i, K_COUNT] = count


@nb.njit(cache=True, inline="always")
def _step_car(
    i: int,
    actions: np.ndarray,
    car_f: np.ndarray,
    car_i: np.ndarray,
    table: np.ndarray,
    vp: np.ndarray,
    sim: np.ndarray,
    reward: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
) -> None:
    """Apply car i's (float32) action for ``action_repeat`` physics steps; score and end the step."""
    delta = float(actions[i, 0])
    force = float(actions[i, 1])
    clipped = 0
    if delta > _STEER_LIMIT_F32 or delta < -_STEER_LIMIT_F32:
        delta = min(max(delta, -_STEER_LIMIT_F32), _STEER_LIMIT_F32)
        clipped = 1
    if force > _FORCE_MAX_F32 or force < _FORCE_MIN_F32:
        force = min(max(force, _FORCE_MIN_F32), _FORCE_MAX_F32)
        clipped = 1
    car_i[i, K_CLIPPED] = clipped
    car_f[i, C_PREV_DELTA] = delta
    car_f[i, C_PREV_FORCE] = force
    dt = sim[S_DT]
    road_length = car_f[i, C_ROAD_LENGTH]
    half_width = car_f[i, C_HALF_WIDTH]
    begin = car_i[i, K_BEGIN]
    count = car_i[i, K_COUNT]
    total = 0.0
    end = END_NONE
    for _ in range(int(sim[S_ACTION_REPEAT])):
        lat, lon, work = advance_car(car_f, i, delta, force, vp, dt)
        car_f[i, C_LAT_ACC] = lat
        car_f[i, C_LON_ACC] = lon
        car_f[i, C_ENERGY] += work
        seg, s, offset, heading = locate(table, begin, count, car_i[i, K_SEG], car_f[i, X], car_f[i, Y])
        progress = min(s, road_length) - min(car_f[i, C_ARC], road_length)
        car_i[i, K_SEG] = seg
        car_f[i, C_ARC] = s
        car_f[i, C_OFFSET] = offset
        heading_error = wrap_angle(car_f[i, PSI] - heading)
        car_f[i, C_HEADING_ERROR] = heading_error
        car_i[i, K_STEPS] += 1
        scaled = offset / half_width
        total += progress - sim[S_LATERAL_PENALTY] * scaled * scaled * dt
        v_xi = car_f[i, V_XI]
        v_eta = car_f[i, V_ETA]
        if abs(offset) > half_width:
            end = END_OFF_ROAD
        elif abs(heading_error) > SPIN_HEADING_ERROR_RAD or (
            v_xi * v_xi + v_eta * v_eta > SPIN_MIN_SPEED_MPS * SPIN_MIN_SPEED_MPS
            and abs(v_xi) > _SPIN_TAN * v_eta
        ):
            end = END_SPIN_OUT
        elif s >= road_length:
            end = END_ROAD_END
        elif car_i[i, K_STEPS] >= sim[S_TIME_LIMIT_STEPS]:
            end = END_TIME_LIMIT
        if end != END_NONE:
            break
    car_i[i, K_END] = end
    reward[i] = total
    terminated[i] = END_ROAD_END <= end <= END_SPIN_OUT
    truncated[i] = end == END_TIME_LIMIT


@nb.njit(cache=True, inline="always")
def _update_car(
    i: int,
    actions: np.ndarray,
    autoreset: np.ndarray,
    car_f: np.ndarray,
    car_i: np.ndarray,
    table: np.ndarray,
    vp: np.ndarray,
    sim: np.ndarray,
    gen: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    info: np.ndarray,
) -> None:
    """One env step of car i: its pending autoreset (next-step mode) or its action."""
    if autoreset[i]:
        car_i[i, K_EPISODE] += 1
        _place_default_road(i, car_f, car_i, table, sim, gen)
        car_f[i, C_START_SPEED] = sim[S_DEFAULT_SPEED]
        _start_car(i, car_f, car_i, table)
        reward[i] = 0.0
        terminated[i] = False
        truncated[i] = False
    else:
        _step_car(i, actions, car_f, car_i, table, vp, sim, reward, terminated, truncated)
    _observe(i, car_f, car_i, table, obs, info)


@nb.njit(cache=True, inline="always")
def _first_bad_action(actions: np.ndarray, autoreset: np.ndarray) -> int:
    """Index of the first car that steps (no autoreset) with a non-finite action, else -1."""
    for i in range(actions.shape[0]):
        if not autoreset[i] and not (np.isfinite(actions[i, 0]) and np.isfinite(actions[i, 1])):
            return i
    return -1


def _make_kernels(parallel: bool) -> tuple:
    """The step driver (serial or threaded over cars) and the reset kernel, compiled and cached."""
    stamp = (sources_fingerprint(__name__), parallel)  # in the closure: see hcs_gym.kernel_cache

    @nb.njit(cache=True, parallel=parallel)
    def step_cars(
        actions: np.ndarray,
        autoreset: np.ndarray,
        car_f: np.ndarray,
        car_i: np.ndarray,
        table: np.ndarray,
        vp: np.ndarray,
        sim: np.ndarray,
        gen: np.ndarray,
        obs: np.ndarray,
        reward: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        info: np.ndarray,
    ) -> int:
        """Step every car; returns -1, or the index of a non-finite action (then nothing changed)."""
        if stamp[0] < 0:  # never true: ties the cache entry to the inlined sources
            return -2
        bad = _first_bad_action(actions, autoreset)
        if bad >= 0:
            return bad
        for i in nb.prange(actions.shape[0]):
            _update_car(
                i,
                actions,
                autoreset,
                car_f,
                car_i,
                table,
                vp,
                sim,
                gen,
                obs,
                reward,
                terminated,
                truncated,
                info,
            )
        return -1

    @nb.njit(cache=True)
    def reset_cars(
        modes: np.ndarray,
        speeds: np.ndarray,
        car_f: np.ndarray,
        car_i: np.ndarray,
        table: np.ndarray,
        sim: np.ndarray,
        gen: np.ndarray,
        obs: np.ndarray,
        info: np.ndarray,
    ) -> None:
        """Start a new episode for cars with ``modes[i]`` = RESET_DEFAULT_ROAD (road for their current
        episode index) or RESET_ROAD_PLACED (road region already set), at ``speeds[i]`` m/s."""
        if stamp[0] < 0:
            return
        for i in range(modes.shape[0]):
            if modes[i] == RESET_SKIP:
                continue
            if modes[i] == RESET_DEFAULT_ROAD:
                _place_default_road(i, car_f, car_i, table, sim, gen)
            car_f[i, C_START_SPEED] = speeds[i]
            _start_car(i, car_f, car_i, table)
            _observe(i, car_f, car_i, table, obs, info)

    return step_cars, reset_cars


# Both drivers run the same per-car code (_update_car), without fast-math, so they agree bit for bit.
step_cars_serial, reset_cars = _make_kernels(parallel=False)
step_cars_parallel, _ = _make_kernels(parallel=True)
