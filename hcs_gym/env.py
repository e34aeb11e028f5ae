"""``HCSDriving-v0``: the article's driving simulator as a Gymnasium environment."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from hcs_gym.checks import check_real_array, check_seed
from hcs_gym.dynamics import N_STATE, VEHICLE_STATE_NAMES, VehicleParams
from hcs_gym.layout import (
    COMMAND_SLICE,
    DEFAULT_LATERAL_PENALTY_MPS,
    DEFAULT_SPEED_MPS,
    DEFAULT_TIME_LIMIT_S,
    DT_S,
    END_REASONS,
    FORCE_MAX_N,
    FORCE_MIN_N,
    N_PREVIEW,
    OBS_PREVIEW,
    OBS_SIZE,
    PREVIEW_HORIZON_M,
    PREVIEW_SPACING_M,
    PREVIEW_X_SLICE,
    PREVIEW_Y_SLICE,
    SPIN_HEADING_ERROR_RAD,
    SPIN_SIDESLIP_RAD,
    STATE_SLICE,
    STEER_LIMIT_RAD,
)
from hcs_gym.road import RandomRoadConfig, Road
from hcs_gym.simulation import EnvConfig, Simulation
from hcs_gym.simulation.columns import (
    C_PREV_DELTA,
    C_PREV_FORCE,
    I_ARC,
    I_CLIPPED,
    I_ENERGY,
    I_HEADING,
    I_LAT,
    I_LON,
    I_OFFSET,
    I_POSE,
    I_ROAD_LENGTH,
    I_SPEED,
    K_END,
    K_KEY,
    K_STEPS,
)
from hcs_gym.simulation.core import check_reset_options

__all__ = [
    "COMMAND_SLICE",
    "DEFAULT_LATERAL_PENALTY_MPS",
    "DEFAULT_SPEED_MPS",
    "DEFAULT_TIME_LIMIT_S",
    "DT_S",
    "END_REASONS",
    "FORCE_MAX_N",
    "FORCE_MIN_N",
    "N_PREVIEW",
    "OBS_SIZE",
    "PREVIEW_HORIZON_M",
    "PREVIEW_SPACING_M",
    "PREVIEW_X_SLICE",
    "PREVIEW_Y_SLICE",
    "SPIN_HEADING_ERROR_RAD",
    "SPIN_SIDESLIP_RAD",
    "STATE_SLICE",
    "STEER_LIMIT_RAD",
    "VEHICLE_STATE_NAMES",
    "HCSDrivingEnv",
    "action_space",
    "observation_space",
]

# Generous physical bounds of the observation (never clipped): speeds up to 100 m/s (the top speed is
# 56.7 m/s and no start speed may exceed it), yaw rates up to 20 rad/s, preview points within the 100 m
# horizon plus the car's distance from the median (at most half the road width, +1 step, at the end).
ACTION_LAYOUT = " = [delta_rad, P_f_N]"
"""What the action's values are, for error messages."""
OBS_SPEED_BOUND_MPS = 100.0
OBS_YAW_RATE_BOUND_RADPS = 20.0
OBS_PREVIEW_BOUND_M = 250.0


def observation_space() -> spaces.Box:
    """Box (35,) float32 in physical units; see the HCSDrivingEnv docstring for each index."""
    high = np.empty(OBS_SIZE, dtype=np.float32)
    low = np.empty(OBS_SIZE, dtype=np.float32)
    high[STATE_SLICE] = (OBS_SPEED_BOUND_MPS, OBS_SPEED_BOUND_MPS, OBS_YAW_RATE_BOUND_RADPS)
    low[STATE_SLICE] = (-OBS_SPEED_BOUND_MPS, 0.0, -OBS_YAW_RATE_BOUND_RADPS)
    high[COMMAND_SLICE] = (STEER_LIMIT_RAD, FORCE_MAX_N)
    low[COMMAND_SLICE] = (-STEER_LIMIT_RAD, FORCE_MIN_N)
    high[OBS_PREVIEW:] = OBS_PREVIEW_BOUND_M
    low[OBS_PREVIEW:] = -OBS_PREVIEW_BOUND_M
    return spaces.Box(low, high, dtype=np.float32)


def action_space() -> spaces.Box:
    """Box (2,) float32: [delta_rad in [-0.2, 0.2], P_f_N in [-8000, 4000]] (eq. 30-31)."""
    return spaces.Box(
        np.array([-STEER_LIMIT_RAD, FORCE_MIN_N], dtype=np.float32),
        np.array([STEER_LIMIT_RAD, FORCE_MAX_N], dtype=np.float32),
        dtype=np.float32,
    )


class HCSDrivingEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    The driving simulator of Nechyba & Xu, "Human Control Strategy: Abstraction, Verification, and
    Replication" (Experiment section, Fig. 4): a car with independent steering and a single
    gas/brake force follows a winding road, seeing the road's median as 15 points over the 100 m
    ahead. The car is the nonlinear single-track model of :mod:`hcs_gym.dynamics` (Fiala tyres
    sharing a friction circle, drag, rolling resistance, a 100 kW power limit; top speed 56.7 m/s);
    roads are tangent-continuous chains of straights and arcs (:mod:`hcs_gym.road`). One step is
    ``DT_S`` = 0.02 s (50 Hz) times ``action_repeat``.

    ## Action Space

    `Box([-0.2, -8000], [0.2, 4000], (2,), float32)`, physical units (eq. 30-31):

    | index | action | unit |
    |---|---|---|
    | 0 | delta, steering angle (+ left) | rad |
    | 1 | P_f, longitudinal force on the front tyres (negative = brake) | N |

    The action is cast to float32 first (so a stored float32 action replays bit-exactly); values
    outside the limits are clipped to them and ``info["action_clipped"]`` is True; an action with a
    NaN or inf (also after the cast: beyond +-3.4e38), of a shape other than (2,), or not of real
    numbers (float or int; bool, complex, object and string arrays are refused) raises ValueError
    and leaves the car unchanged.
    RL code can use ``gymnasium.wrappers.RescaleAction(env, -1, 1)``.

    ## Observation Space

    `Box(-bounds, bounds, (35,), float32)`, physical units, in the article's order (eq. 32-34):

    | index | observation | unit |
    |---|---|---|
    | 0 | v_xi, lateral velocity of the car (body frame, + to the left) | m/s |
    | 1 | v_eta, longitudinal velocity (body frame, + forward; never negative) | m/s |
    | 2 | theta_dot, yaw rate (+ counter-clockwise) | rad/s |
    | 3 | delta of u_{k-1}: the steering command that produced this state (0 at reset) | rad |
    | 4 | P_f of u_{k-1}: the force command that produced this state (0 at reset) | N |
    | 5..19 | x_1..x_15: preview points of the road median, body frame, forward | m |
    | 20..34 | y_1..y_15: the same points, body frame, to the left | m |

    Preview point j lies on the median at arc length j * 100/15 m (j = 1..15) ahead of the car's
    projection onto the median; past the road's end the median continues straight along its final
    heading. Slices: ``STATE_SLICE``, ``COMMAND_SLICE``, ``PREVIEW_X_SLICE``, ``PREVIEW_Y_SLICE``.
    The bounds (+-100 m/s, +-20 rad/s, +-250 m) are generous physical limits, never clipped.

    ## Rewards

    Per 0.02 s physics step: the forward progress along the median (m; arc length gained, capped at
    the road's end - not speed, which would reward circling) minus a lateral penalty
    ``lateral_penalty_mps * (lateral_offset / (width / 2))^2 * 0.02 s``: at the road's edge the car
    forfeits ``lateral_penalty_mps`` (default 5) metres of progress per second, on the median
    nothing. A step's reward sums its ``action_repeat`` physics steps. A completed road scores its
    length minus the accumulated penalty.

    ## Starting State

    On the median at the road's start (arc length 0), heading along it, moving straight ahead at
    ``speed_mps`` (default 20 m/s) with no lateral velocity or yaw rate; the previous command is
    (0, 0). The road is a seeded random road by default (:class:`hcs_gym.road.RandomRoadConfig`:
    2 km, 8 m wide, radii 50-400 m, bends of 15-90 degrees, straights of 20-250 m after a 50 m
    lead-in), drawn from the env's ``np_random``: ``reset(seed=s)`` draws a 63-bit reset key and
    episode e of that seed drives the road of seed ``road.episode_seed(key, e)``.

    ## Episode End

    ``info["end_reason"]`` appears at the final step:

    * ``"road_end"`` (terminated): the arc length reached the road's length - the only *completed*
      episode;
    * ``"off_road"`` (terminated): |lateral offset| of the car's centre > width / 2;
    * ``"spin_out"`` (terminated): |sideslip| = |atan(v_xi / v_eta)| > 0.5 rad at a speed above
      1 m/s, or |heading error| > pi/2 (the car faces backwards);
    * ``"time_limit"`` (truncated): ``time_limit_s`` (default 300 s = 15,000 steps; 2 km needs only
      6.7 m/s on average) elapsed.

    Checked after every physics step, off_road first, then spin_out, road_end, time_limit (an action
    repeat stops at the first end). Stepping on after an end continues the physics; call ``reset()``.
    ``step()`` or ``render()`` before the first ``reset()`` raises ``gymnasium.error.ResetNeeded``
    (as ``gym.make``'s OrderEnforcing wrapper does).

    ## Arguments

    ```python
    import gymnasium as gym
    import hcs_gym  # registers HCSDriving-v0
    env = gym.make("HCSDriving-v0", render_mode=None, road=None, random_road=None, speed_mps=20.0,
                   action_repeat=1, time_limit_s=300.0, lateral_penalty_mps=5.0, vehicle=None)
    ```

    * ``render_mode``: None, ``"human"`` (a pygame window at 50 fps: the driver's perspective view,
      HUD and map of :mod:`hcs_gym.render`) or ``"rgb_array"`` (the same frame as an array).
    * ``road``: the road of every episode: None / ``"random"`` (seeded random roads), a
      :class:`~hcs_gym.road.Road`, a road spec, a generator dict such as
      ``{"generator": "s_curve", "radius_m": 60}``, or a highway-env env id like ``"racetrack-v1"``
      (see :func:`hcs_gym.road.resolve_road`).
    * ``random_road``: keyword arguments of :class:`~hcs_gym.road.RandomRoadConfig`.
    * ``speed_mps``: start speed, in [0, top speed]; ``action_repeat``: physics steps per env step,
      an integer in [1, time-limit steps]; ``time_limit_s`` >= ``DT_S``; ``lateral_penalty_mps`` >= 0;
      ``vehicle``: a :class:`~hcs_gym.dynamics.VehicleParams` or its keyword arguments.

    Numbers must be finite real numbers (int or float; a bool or a string raises ValueError naming
    the argument), integers must be integers; ``random_road`` and ``vehicle`` dicts with unknown keys
    raise ValueError listing the known ones.

    ``reset(seed=None, options=None)``: ``seed`` None or an integer in [0, 2**63) (the road hash
    takes 64 bits; Gymnasium itself takes any integer >= 0); ``options`` None or a dict
    (anything else raises ValueError) with the keys ``{"road": <any value ``road`` takes>,
    "speed_mps": float}`` for this episode only; other keys, a road shorter than the 100 m preview
    horizon or a speed outside [0, top speed] raise ValueError.

    ``info`` of every step and reset: ``"pose"`` (np.ndarray (3,) float64, world x_m, y_m, psi_rad),
    ``"arc_length_m"``, ``"lateral_offset_m"`` (+ left of the median), ``"heading_error_rad"``,
    ``"speed_mps"`` (|velocity| of the centre of gravity), ``"lat_accel_mps2"`` and
    ``"lon_accel_mps2"`` (body-frame specific forces, mean over the last physics step),
    ``"energy_J"`` (cumulative positive tractive work, the "fuel"), ``"action_clipped"`` (bool),
    ``"road_length_m"``, and at the final step ``"end_reason"``.

    For recorders: ``env.unwrapped.car_state`` (np.ndarray (6,) float64 copy: x_m, y_m, psi_rad,
    v_xi_mps, v_eta_mps, yaw_rate_radps - ``VEHICLE_STATE_NAMES``), ``env.unwrapped.road`` (the episode's
    :class:`~hcs_gym.road.Road`; ``road.spec`` rebuilds it), ``env.unwrapped.elapsed_steps``
    (physics steps this episode) and ``env.unwrapped.episode_metadata`` (JSON-serialisable: reset
    seed and key, episode index, road seed and spec, initial state, the full env configuration -
    with the actions, everything needed to replay the episode exactly).

    ## Version History

    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        render_mode: str | None = None,
        road: Any = None,
        random_road: RandomRoadConfig | dict[str, Any] | None = None,
        speed_mps: float = DEFAULT_SPEED_MPS,
        action_repeat: int = 1,
        time_limit_s: float = DEFAULT_TIME_LIMIT_S,
        lateral_penalty_mps: float = DEFAULT_LATERAL_PENALTY_MPS,
        vehicle: VehicleParams | dict[str, Any] | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.config = EnvConfig.build(
            road, random_road, speed_mps, action_repeat, time_limit_s, lateral_penalty_mps, vehicle
        )
        if self.config.action_repeat > 1:
            self.metadata = {
                **self.metadata,
                "render_fps": self.metadata["render_fps"] / self.config.action_repeat,
            }
        self.observation_space = observation_space()
        self.action_space = action_space()
        self._sim = Simulation(1, self.config, fresh_outputs=False)
        self._all = np.ones(1, dtype=np.bool_)
        self._road: Road | None = None  # built lazily: random roads live in the kernel's table
        self._renderer: Any = None

    # -- gymnasium API ---------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        if seed is not None:
            seed = check_seed(seed)
        options = check_reset_options(options)
        super().reset(seed=seed)
        fresh_key = seed is not None or self._sim.car_i[0, K_KEY] < 0
        key = int(self.np_random.integers(0, 2**63)) if fresh_key else None
        out = self._sim.reset(self._all, [key], [seed], options)
        self._road = None
        if self._renderer is not None:
            self._renderer.set_road(self.road.median_xy(), self.road.width_m)
        if self.render_mode == "human":
            self.render()
        return out.obs[0].copy(), self._info(out.info, 0)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if not self._sim.all_reset:
            raise ResetNeeded("HCSDrivingEnv: call reset() before step()")
        a = check_real_array(action, (2,), "action", ACTION_LAYOUT).astype(np.float32, copy=False)
        out = self._sim.step(a.reshape(1, 2))
        end = int(self._sim.car_i[0, K_END])
        if self.render_mode == "human":
            self.render()
        return (
            out.obs[0].copy(),
            float(out.reward[0]),
            bool(out.terminated[0]),
            bool(out.truncated[0]),
            self._info(out.info, end),
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if not self._sim.all_reset:
            raise ResetNeeded("HCSDrivingEnv: call reset() before render()")
        if self._renderer is None:
            from hcs_gym.render import Renderer

            self._renderer = Renderer(self.render_mode, fps=round(self.metadata["render_fps"]))
            self._renderer.set_road(self.road.median_xy(), self.road.width_m)
        info = self._sim.last.info[:, 0]
        car = self._sim.car_f[0]
        hud = (
            f"{info[I_ARC]:6.0f} / {info[I_ROAD_LENGTH]:.0f} m",
            f"offset {info[I_OFFSET]:+5.2f} m",
            f"t {self.elapsed_steps * DT_S:6.1f} s",
        )
        return self._renderer.draw(
            car[0:3].copy(), float(info[I_SPEED]), float(car[C_PREV_DELTA]), float(car[C_PREV_FORCE]), hud
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()

    # -- what recorders and drivers read ----------------------------------------------------------
    @property
    def road(self) -> Road:
        """The Road of the current episode."""
        if self._road is None:
            self._road = self._sim.road(0)
        return self._road

    @property
    def car_state(self) -> np.ndarray:
        """(6,) float64 copy of the car's state: x_m, y_m, psi_rad, v_xi_mps, v_eta_mps, yaw_rate_radps."""
        return self._sim.car_f[0, :N_STATE].copy()

    @property
    def elapsed_steps(self) -> int:
        """Physics steps (of DT_S) since the last reset."""
        return int(self._sim.car_i[0, K_STEPS])

    @property
    def episode_metadata(self) -> dict[str, Any]:
        """JSON-serialisable record that, with the actions, rebuilds this episode exactly."""
        return {"env_id": "HCSDriving-v0", **self._sim.episode_metadata(0)}

    @staticmethod
    def _info(values: np.ndarray, end: int) -> dict[str, Any]:
        v = values[:, 0].tolist()
        info = {
            "pose": np.array(v[I_POSE]),
            "arc_length_m": v[I_ARC],
            "lateral_offset_m": v[I_OFFSET],
            "heading_error_rad": v[I_HEADING],
            "speed_mps": v[I_SPEED],
            "lat_accel_mps2": v[I_LAT],
            "lon_accel_mps2": v[I_LON],
            "energy_J": v[I_ENERGY],
            "action_clipped": v[I_CLIPPED] > 0.0,
            "road_length_m": v[I_ROAD_LENGTH],
        }
        if end:
            info["end_reason"] = END_REASONS[end]
        return info
