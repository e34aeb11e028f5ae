"""The :class:`Simulation`: N cars, their roads and the compiled kernels; the envs are thin shells around it.

Roads live in one segment table: N private regions of ``private_rows`` rows for random roads, then
shared regions for given roads.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from hcs_gym.hashing import episode_seed
from hcs_gym.layout import DT_S, OBS_SIZE
from hcs_gym.road.geometry import Road
from hcs_gym.road.resolve import resolve_road
from hcs_gym.road.table import N_TABLE_COLUMNS
from hcs_gym.simulation.columns import (
    C_HALF_WIDTH,
    C_ROAD_LENGTH,
    C_START_SPEED,
    K_BEGIN,
    K_COUNT,
    K_END,
    K_EPISODE,
    K_KEY,
    N_CAR_FLOATS,
    N_CAR_INTS,
    N_INFO,
    N_SIM_PARAMS,
    RESET_DEFAULT_ROAD,
    RESET_ROAD_PLACED,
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
from hcs_gym.simulation.config import EnvConfig, check_road, check_speed
from hcs_gym.simulation.kernels import reset_cars, step_cars_parallel, step_cars_serial
from hcs_gym.simulation.threads import start_worker_threads

RESET_OPTION_KEYS = ("road", "speed_mps")
"""The options ``reset`` takes."""
SERIAL_MAX_CARS = 64
"""Up to this many cars one thread steps them all: waking the second thread costs more than it saves."""


class StepOutput(NamedTuple):
    """Arrays one step writes: obs (N, 35) float32, reward (N,), flags (N,), info (N_INFO, N) float64."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: np.ndarray


def check_reset_options(options: Any, allowed: Sequence[str] = RESET_OPTION_KEYS) -> dict[str, Any]:
    """``reset``'s ``options`` as a new dict: None or a mapping with keys from ``allowed``, else
    ValueError."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options must be a dict or None, got {type(options).__name__} {options!r}")
    unknown = sorted((key for key in options if key not in allowed), key=repr)
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(allowed)}")
    return dict(options)


def new_step_output(n_cars: int) -> StepOutput:
    """Fresh, uninitialised step outputs for ``n_cars`` cars."""
    return StepOutput(
        np.empty((n_cars, OBS_SIZE), dtype=np.float32),
        np.empty(n_cars),
        np.empty(n_cars, dtype=np.bool_),
        np.empty(n_cars, dtype=np.bool_),
        np.empty((N_INFO, n_cars)),
    )


def simulation_bytes(n_cars: int, config: EnvConfig) -> int:
    """About the bytes a :class:`Simulation` of ``n_cars`` cars allocates: per car its float and int
    rows, its private table rows (``config.random_road.max_table_rows``), two step outputs (the last
    and a fresh one), the flags and speeds of a reset; plus the table of ``config.road``."""
    step_output = 4 * OBS_SIZE + 8 + 2 + 8 * N_INFO
    per_car = (
        8 * (N_CAR_FLOATS + N_CAR_INTS + config.random_road.max_table_rows * N_TABLE_COLUMNS)
        + 2 * step_output
        + 8 * 3  # the custom road and reset seed of each car, a reset's start speed
        + 2  # autoreset and reset-mode flags
    )
    shared = 0 if config.road is None else config.road.table.nbytes
    return int(n_cars) * per_car + shared


class Simulation:
    """N cars, their roads and the compiled kernels; the envs are thin shells around this.

    Attributes the envs (and recorders, through them) read: ``car_f``, ``car_i`` (layout:
    :mod:`hcs_gym.simulation.columns`), ``config``, ``n_cars``.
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
        self.all_reset = False  # every car has started an episode (stepping needs it)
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
        options = check_reset_options(options)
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
        self.all_reset = self.all_reset or bool((self.car_i[:, K_KEY] >= 0).all())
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
            raise ValueError(
                f"action {actions[bad].tolist()} of car {bad} is not finite (NaN or inf; the action is cast "
                "to float32 first, which turns values beyond +-3.4e38 into inf)"
            )
        self.last = out
        return out

    def never_reset(self) -> list[int]:
        """Indices of the cars that have not started an episode yet."""
        return np.flatnonzero(self.car_i[:, K_KEY] < 0).tolist()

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
