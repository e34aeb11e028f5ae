"""Batched simulation core shared by :class:`~hcs_gym.env.HCSDrivingEnv` and the vector env.

One set of compiled per-car functions (:func:`_update_car`) advances the car, projects it on its road,
scores the step, detects the episode's end and writes the observation and info; a serial driver runs
it for the single env and a ``prange`` driver for N cars. Both run the same per-car code without
fast-math, so car i of a vector env is bit-identical to a single env with the same seed, autoresets
included (a car's roads come from a counter-based hash of its reset key and episode index, see
:func:`hcs_gym.road.episode_seed`, so no Python runs per car when thousands of cars reset).

Per-car state lives in two arrays: ``car_f`` (N, ``N_CAR_FLOATS``) float64 - the vehicle state
``[0:6]`` of :mod:`hcs_gym.dynamics` then the columns ``C_*`` - and ``car_i`` (N, ``N_CAR_INTS``) int64
(columns ``K_*``). Roads live in one segment table: N private regions of ``private_rows`` rows for
random roads, then shared regions for given roads.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from hcs_gym import dynamics as _dynamics_module
from hcs_gym import road as _road_module
from hcs_gym.dynamics import (
    COS_PSI,
    DEFAULT_VEHICLE,
    N_CAR_ROW,
    PSI,
    SIN_PSI,
    V_ETA,
    V_XI,
    YAW_RATE,
    VehicleParams,
    X,
    Y,
    advance_car,
)
from hcs_gym.road import (
    G_WIDTH,
    N_PREVIEW,
    N_TABLE_COLUMNS,
    PREVIEW_HORIZON_M,
    T_PSI0,
    T_S0,
    T_X0,
    T_Y0,
    RandomRoadConfig,
    Road,
    episode_seed,
    generate_random_rows,
    locate,
    preview_into,
    resolve_road,
    wrap_angle,
)

DT_S = 0.02
STEER_LIMIT_RAD = 0.2
FORCE_MIN_N = -8000.0
FORCE_MAX_N = 4000.0
OBS_SIZE = 5 + 2 * N_PREVIEW
STATE_SLICE = slice(0, 3)
COMMAND_SLICE = slice(3, 5)
PREVIEW_X_SLICE = slice(5, 5 + N_PREVIEW)
PREVIEW_Y_SLICE = slice(5 + N_PREVIEW, 5 + 2 * N_PREVIEW)
# the action space is float32: clip to its float32 bounds so an in-range float32 action is never "clipped"
_STEER_LIMIT_F32 = float(np.float32(STEER_LIMIT_RAD))
_FORCE_MIN_F32 = float(np.float32(FORCE_MIN_N))
_FORCE_MAX_F32 = float(np.float32(FORCE_MAX_N))

DEFAULT_SPEED_MPS = 20.0
DEFAULT_TIME_LIMIT_S = 300.0
DEFAULT_LATERAL_PENALTY_MPS = 5.0
SPIN_SIDESLIP_RAD = 0.5
SPIN_HEADING_ERROR_RAD = 0.5 * math.pi
SPIN_MIN_SPEED_MPS = 1.0
_SPIN_TAN = math.tan(SPIN_SIDESLIP_RAD)

# car_f columns after the kernels' working row (vehicle state [0:6], cos/sin psi [6:8])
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
# car_i columns
K_BEGIN, K_COUNT, K_SEG, K_STEPS, K_EPISODE, K_KEY, K_END, K_CLIPPED = range(8)
N_CAR_INTS = 8
# rows of the (N_INFO, N) float64 info array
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
I_POSE = slice(0, 3)
I_ARC, I_OFFSET, I_HEADING, I_SPEED, I_LAT, I_LON, I_ENERGY, I_CLIPPED, I_ROAD_LENGTH = range(3, 12)
N_INFO = 12
# episode ends
END_NONE, END_ROAD_END, END_OFF_ROAD, END_SPIN_OUT, END_TIME_LIMIT = range(5)
END_REASONS = ("", "road_end", "off_road", "spin_out", "time_limit")
# packed simulation parameters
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
RESET_OPTION_KEYS = ("road", "speed_mps")
# up to this many cars one thread steps them all: waking the second thread costs more than it saves
SERIAL_MAX_CARS = 64


@dataclass(frozen=True)
class EnvConfig:
    """Everything that fixes an env's dynamics, roads and scoring (validated; see HCSDrivingEnv)."""

    road: Road | None = None
    random_road: RandomRoadConfig = field(default_factory=RandomRoadConfig)
    speed_mps: float = DEFAULT_SPEED_MPS
    action_repeat: int = 1
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    lateral_penalty_mps: float = DEFAULT_LATERAL_PENALTY_MPS
    vehicle: VehicleParams = DEFAULT_VEHICLE

    @classmethod
    def build(
        cls,
        road: Any = None,
        random_road: RandomRoadConfig | Mapping[str, Any] | None = None,
        speed_mps: float = DEFAULT_SPEED_MPS,
        action_repeat: int = 1,
        time_limit_s: float = DEFAULT_TIME_LIMIT_S,
        lateral_penalty_mps: float = DEFAULT_LATERAL_PENALTY_MPS,
        vehicle: VehicleParams | Mapping[str, Any] | None = None,
    ) -> EnvConfig:
        """Validate the env's keyword arguments (ValueError naming the argument)."""
        if isinstance(vehicle, Mapping):
            vehicle = VehicleParams(**vehicle)
        vehicle = vehicle or DEFAULT_VEHICLE
        if isinstance(random_road, Mapping):
            random_road = RandomRoadConfig(**random_road)
        random_road = random_road or RandomRoadConfig()
        if (
            isinstance(action_repeat, bool)
            or not isinstance(action_repeat, (int, np.integer))
            or action_repeat < 1
        ):
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        if not (math.isfinite(time_limit_s) and time_limit_s > 0.0):
            raise ValueError(f"time_limit_s must be finite and > 0, got {time_limit_s!r}")
        if not (math.isfinite(lateral_penalty_mps) and lateral_penalty_mps >= 0.0):
            raise ValueError(f"lateral_penalty_mps must be finite and >= 0, got {lateral_penalty_mps!r}")
        resolved = check_road(resolve_road(road), "road")
        return cls(
            resolved,
            random_road,
            check_speed(speed_mps, vehicle, "speed_mps"),
            int(action_repeat),
            float(time_limit_s),
            float(lateral_penalty_mps),
            vehicle,
        )

    @property
    def time_limit_steps(self) -> int:
        """Physics steps (of DT_S) before the episode is truncated."""
        return round(self.time_limit_s / DT_S)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable description (the road as its spec)."""
        return {
            "road": None if self.road is None else self.road.spec,
            "random_road": self.random_road.to_dict(),
            "speed_mps": self.speed_mps,
            "action_repeat": self.action_repeat,
            "time_limit_s": self.time_limit_s,
            "lateral_penalty_mps": self.lateral_penalty_mps,
            "vehicle": self.vehicle.to_dict(),
        }


def check_speed(speed_mps: Any, vehicle: VehicleParams, name: str) -> float:
    """A start speed in [0, top speed] m/s, else ValueError naming ``name``."""
    try:
        speed = float(speed_mps)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of m/s, got {speed_mps!r}") from None
    top = vehicle.top_speed_mps()
    if not (math.isfinite(speed) and 0.0 <= speed <= top):
        raise ValueError(f"{name} must be in [0, {top:.2f}] m/s (the car's top speed), got {speed_mps!r}")
    return speed


def check_road(road: Road | None, name: str) -> Road | None:
    """Reject roads shorter than the preview horizon."""
    if road is not None and road.length_m < PREVIEW_HORIZON_M:
        raise ValueError(
            f"{name} is {road.length_m:.1f} m long, shorter than the {PREVIEW_HORIZON_M:.0f} m preview "
            "horizon"
        )
    return road


# --- compiled per-car functions -------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def _observe(
    i: int, car_f: np.ndarray, car_i: np.ndarray, table: np.ndarray, obs: np.ndarray, info: np.ndarray
) -> None:
    """Write car i's observation row and info column from its (already projected) state."""
    obs[i, 0] = car_f[i, V_XI]
    obs[i, 1] = car_f[i, V_ETA]
    obs[i, 2] = car_f[i, YAW_RATE]
    obs[i, 3] = car_f[i, C_PREV_DELTA]
    obs[i, 4] = car_f[i, C_PREV_FORCE]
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
        5,
    )
    info[0, i] = car_f[i, X]
    info[1, i] = car_f[i, Y]
    info[2, i] = car_f[i, PSI]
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
    for i in range(actions.shape[0]):
        if not autoreset[i] and not (np.isfinite(actions[i, 0]) and np.isfinite(actions[i, 1])):
            return i
    return -1


def _inlined_sources_fingerprint() -> int:
    """Hash of the modules whose compiled functions the drivers inline.

    Numba's cache only watches the cached function's own file; the drivers below capture this
    number in their closure, which numba's cache key includes, so editing dynamics.py or road.py
    recompiles them instead of silently reusing stale machine code.
    """
    digest = hashlib.sha256()
    for module in (_dynamics_module, _road_module):
        digest.update(Path(module.__file__).read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")


def _make_kernels(parallel: bool) -> tuple:
    """The step driver (serial or threaded over cars) and the reset kernel, compiled and cached."""
    stamp = (_inlined_sources_fingerprint(), parallel)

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


@nb.njit(cache=True, parallel=True)
def _touch(x: np.ndarray) -> None:
    for i in nb.prange(x.shape[0]):
        x[i] = 0.0


def start_worker_threads() -> None:
    """Start numba's worker threads, with GNU OpenMP told to wait passively if nobody said otherwise.

    OpenMP's default is to spin between parallel regions; on a machine whose cores are busy with
    other work (or with PyTorch's threads) the spinning workers steal the time of the working ones
    and a step of 4096 cars became 3-5 times slower in our measurements. ``OMP_WAIT_POLICY=passive``
    is set only while numba's pool starts (the OpenMP runtime reads it when it loads) and removed
    again, so libraries loaded later see the environment unchanged; nothing happens if the pool is
    already running or the variable is set.
    """
    try:
        nb.threading_layer()
        return
    except ValueError:  # not started yet
        pass
    if "OMP_WAIT_POLICY" in os.environ:
        _touch(np.zeros(1))
        return
    os.environ["OMP_WAIT_POLICY"] = "passive"
    try:
        _touch(np.zeros(1))
    finally:
        del os.environ["OMP_WAIT_POLICY"]


# --- Python side ------------------------------------------------------------------------------------
class StepOutput(NamedTuple):
    """Arrays one step writes: obs (N, 35) float32, reward (N,), flags (N,), info (N_INFO, N) float64."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: np.ndarray


def new_step_output(n_cars: int) -> StepOutput:
    return StepOutput(
        np.empty((n_cars, OBS_SIZE), dtype=np.float32),
        np.empty(n_cars),
        np.empty(n_cars, dtype=np.bool_),
        np.empty(n_cars, dtype=np.bool_),
        np.empty((N_INFO, n_cars)),
    )


class Simulation:
    """N cars, their roads and the compiled kernels; the envs are thin shells around this.

    Attributes the envs (and recorders, through them) read: ``car_f``, ``car_i`` (see module
    docstring), ``config``, ``n_cars``.
    """

    MAX_SHARED_ROADS = 16

    def __init__(self, n_cars: int, config: EnvConfig, fresh_outputs: bool) -> None:
        self.n_cars = int(n_cars)
        self.config = config
        self._step_kernel = step_cars_serial
        if self.n_cars > SERIAL_MAX_CARS:
            start_worker_threads()
            self._step_kernel = step_cars_parallel
        self._fresh = fresh_outputs
        self._vp = config.vehicle.as_array()
        self._gen = config.random_road.as_array()
        self._private_rows = config.random_road.max_table_rows
        self.car_f = np.zeros((self.n_cars, N_CAR_FLOATS))
        self.car_i = np.zeros((self.n_cars, N_CAR_INTS), dtype=np.int64)
        self.car_i[:, K_KEY] = -1  # never reset
        self._table = np.empty((self.n_cars * self._private_rows, N_TABLE_COLUMNS))
        self._table.fill(0.0)  # touch every page now, not on first use inside the stepping loop
        self._shared: list[tuple[Road, int, int]] = []  # (road, begin row, rows)
        self._custom_roads = np.full(self.n_cars, None, dtype=object)  # per car: given Road or None
        self._any_custom = False
        self._reset_seeds: list[int | None] = [None] * self.n_cars
        self._sim = np.zeros(N_SIM_PARAMS)
        self._sim[S_DT] = DT_S
        self._sim[S_TIME_LIMIT_STEPS] = config.time_limit_steps
        self._sim[S_LATERAL_PENALTY] = config.lateral_penalty_mps
        self._sim[S_ACTION_REPEAT] = config.action_repeat
        self._sim[S_DEFAULT_SPEED] = config.speed_mps
        self._sim[S_PRIVATE_ROWS] = self._private_rows
        self._sim[S_DEFAULT_RANDOM] = 1.0 if config.road is None else 0.0
        if config.road is not None:
            self._set_default_road(config.road)
        self._no_autoreset = np.zeros(self.n_cars, dtype=np.bool_)
        self.last = new_step_output(self.n_cars)

    # -- roads ---------------------------------------------------------------------------------------
    def _set_default_road(self, road: Road) -> None:
        begin, count = self._shared_region(road)
        self._sim[S_DEFAULT_BEGIN] = begin
        self._sim[S_DEFAULT_COUNT] = count
        self._sim[S_DEFAULT_LENGTH] = road.length_m
        self._sim[S_DEFAULT_HALF_WIDTH] = 0.5 * road.width_m

    def _shared_region(self, road: Road) -> tuple[int, int]:
        """Rows of ``road`` in the shared part of the table (added, or reused if already there)."""
        for known, begin, count in self._shared:
            if known is road:
                return begin, count
        if len(self._shared) >= self.MAX_SHARED_ROADS:
            self._drop_unused_shared_roads()
        begin = self._table.shape[0]
        self._table = np.concatenate([self._table, road.table])
        self._shared.append((road, begin, road.table.shape[0]))
        return begin, road.table.shape[0]

    def _drop_unused_shared_roads(self) -> None:
        default_begin = int(self._sim[S_DEFAULT_BEGIN]) if self._sim[S_DEFAULT_RANDOM] == 0.0 else -1
        private_end = self.n_cars * self._private_rows
        kept, parts, new_begin = [], [self._table[:private_end]], private_end
        old_begins = self.car_i[:, K_BEGIN].copy()
        for road, begin, count in self._shared:
            users = old_begins == begin
            if begin == default_begin or users.any():
                self.car_i[users, K_BEGIN] = new_begin
                if begin == default_begin:
                    self._sim[S_DEFAULT_BEGIN] = new_begin
                kept.append((road, new_begin, count))
                parts.append(self._table[begin : begin + count])
                new_begin += count
        self._table = np.concatenate(parts)
        self._shared = kept

    def road(self, i: int) -> Road:
        """The Road car i is driving this episode (random roads are rebuilt from their seed)."""
        if self.car_i[i, K_KEY] < 0:
            raise RuntimeError("reset the env before asking for its road")
        custom = self._custom_roads[i]
        if custom is not None:
            return custom
        if self.config.road is not None:
            return self.config.road
        return self.config.random_road.road(self.road_seed(i))

    def road_seed(self, i: int) -> int | None:
        """Seed of car i's random road this episode (None when it drives a given road)."""
        if self._custom_roads[i] is not None or self.config.road is not None:
            return None
        return int(episode_seed(int(self.car_i[i, K_KEY]), int(self.car_i[i, K_EPISODE])))

    # -- episodes ------------------------------------------------------------------------------------
    def reset(
        self,
        mask: np.ndarray,
        keys: Sequence[int | None],
        seeds: Sequence[int | None],
        options: Mapping[str, Any] | None,
    ) -> StepOutput:
        """Start episodes for the cars in ``mask``.

        ``keys[i]``: a new reset key (the car's first episode, index 0) or None (the car's next
        episode; a car never reset before must get a key). ``seeds[i]`` is recorded in the metadata.
        ``options``: ``{"road": ..., "speed_mps": ...}`` (see HCSDrivingEnv.reset).
        """
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(RESET_OPTION_KEYS)}")
        road = check_road(resolve_road(options["road"]), "options['road']") if "road" in options else None
        speed = (
            check_speed(options["speed_mps"], self.config.vehicle, "options['speed_mps']")
            if "speed_mps" in options
            else self.config.speed_mps
        )
        cars = np.flatnonzero(mask)
        out = self._copy_of_last() if self._fresh else self.last
        for i in cars:
            if keys[i] is None and self.car_i[i, K_KEY] < 0:
                raise ValueError(f"car {i} has never been reset: it needs a key")
        modes = np.zeros(self.n_cars, dtype=np.int8)
        modes[cars] = RESET_DEFAULT_ROAD
        if road is not None:
            begin, count = self._shared_region(road)
            self.car_i[cars, K_BEGIN] = begin
            self.car_i[cars, K_COUNT] = count
            self.car_f[cars, C_ROAD_LENGTH] = road.length_m
            self.car_f[cars, C_HALF_WIDTH] = 0.5 * road.width_m
            modes[cars] = RESET_ROAD_PLACED
        for i in cars:
            if keys[i] is None:
                self.car_i[i, K_EPISODE] += 1
            else:
                self.car_i[i, K_KEY] = keys[i]
                self.car_i[i, K_EPISODE] = 0
                self._reset_seeds[i] = seeds[i]
        self._custom_roads[cars] = road
        self._any_custom = self._any_custom or road is not None
        reset_cars(
            modes,
            np.full(self.n_cars, speed),
            self.car_f,
            self.car_i,
            self._table,
            self._sim,
            self._gen,
            out.obs,
            out.info,
        )
        return out

    def autoreset(self, mask: np.ndarray, out: StepOutput) -> None:
        """Start the next episode (default road and speed) of the cars in ``mask``, writing into ``out``."""
        self.car_i[mask, K_EPISODE] += 1
        self._custom_roads[mask] = None
        modes = mask.astype(np.int8) * RESET_DEFAULT_ROAD
        reset_cars(
            modes,
            np.full(self.n_cars, self.config.speed_mps),
            self.car_f,
            self.car_i,
            self._table,
            self._sim,
            self._gen,
            out.obs,
            out.info,
        )

    def _copy_of_last(self) -> StepOutput:
        return StepOutput(*(a.copy() for a in self.last))

    def step(self, actions: np.ndarray, autoreset: np.ndarray | None = None) -> StepOutput:
        """One env step of every car: float32 ``actions`` (N, 2); cars in ``autoreset`` start a new
        episode instead (next-step autoreset). Outputs are new arrays if the simulation was made with
        ``fresh_outputs`` (a vector env hands them to the caller), else reused buffers."""
        out = new_step_output(self.n_cars) if self._fresh else self.last
        if autoreset is None:
            autoreset = self._no_autoreset
        elif self._any_custom:
            self._custom_roads[autoreset] = None
        bad = self._step_kernel(
            actions,
            autoreset,
            self.car_f,
            self.car_i,
            self._table,
            self._vp,
            self._sim,
            self._gen,
            out.obs,
            out.reward,
            out.terminated,
            out.truncated,
            out.info,
        )
        if bad >= 0:
            raise ValueError(f"action {actions[bad].tolist()} of car {bad} is not finite (NaN or inf)")
        self.last = out
        return out

    def end_codes(self) -> np.ndarray:
        """(N,) END_* code of each car's last step (0 while the episode runs)."""
        return self.car_i[:, K_END]

    def episode_metadata(self, i: int) -> dict[str, Any]:
        """JSON-serialisable record that rebuilds car i's episode exactly (with its actions)."""
        road = self.road(i)
        return {
            "format_version": 1,
            "dt_s": DT_S,
            "reset_seed": self._reset_seeds[i],
            "reset_key": int(self.car_i[i, K_KEY]),
            "episode_index": int(self.car_i[i, K_EPISODE]),
            "road_seed": self.road_seed(i),
            "road": road.spec,
            "start_speed_mps": float(self.car_f[i, C_START_SPEED]),
            "initial_state": [*road.start_pose.tolist(), 0.0, float(self.car_f[i, C_START_SPEED]), 0.0],
            "config": self.config.to_dict(),
        }
