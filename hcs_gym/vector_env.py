"""``HCSDriving-v0`` for N cars at once: a natively batched ``gymnasium.vector.VectorEnv``.

All N cars advance in one compiled kernel call per step (see :mod:`hcs_gym.simulation`), threaded
over cars when there are more than ``SERIAL_MAX_CARS`` (64) of them (numba's OpenMP threads, started
to wait passively, see :func:`hcs_gym.simulation.threads.start_worker_threads`). Car i follows
exactly - bit for bit - the trajectory of a single :class:`~hcs_gym.env.HCSDrivingEnv` reset with
seed ``seed + i`` (or ``seed[i]``) and driven with the same actions, through autoresets too.

Autoreset modes (``metadata["autoreset_mode"]``), as Gymnasium's own vector envs define them:

* ``AutoresetMode.NEXT_STEP`` (default): the step after an episode ended resets that car, ignoring
  its action, and returns the new episode's first observation with reward 0 and no end flags.
* ``AutoresetMode.SAME_STEP`` (what Stable-Baselines3's VecEnv semantics need): the ending step
  returns the *new* episode's first observation; the final observation and info are in
  ``infos["final_obs"]`` (object array) and ``infos["final_info"]``, masked by ``infos["_final_obs"]``.

``infos`` hold the single env's keys as arrays over cars (``"pose"`` is (N, 3)), each with its
Gymnasium mask ``"_key"``; ``"end_reason"`` (object array, None where the episode goes on) appears
when some car's episode ended. Arrays returned by ``step`` and ``reset`` are new each call.

``reset(seed=..., options=...)`` takes the single env's options (``"road"``, ``"speed_mps"``, applied
to every car reset) plus Gymnasium's ``"reset_mask"`` (a bool array (N,)) to reset only some cars.
Autoresets always use the env's default road and speed. ``render_mode`` must be None.

Bad input raises as in the single env: ``step`` before every car was reset raises
``gymnasium.error.ResetNeeded``; actions not of real numbers or not of shape (N, 2), options that are
not a dict or have unknown keys, and seeds that are not integers in [0, 2**63) (``seed + i`` included)
raise ValueError.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hcs_gym.checks import check_positive_int, check_real_array, check_seed, is_integer
from hcs_gym.dynamics import N_STATE
from hcs_gym.env import ACTION_LAYOUT, action_space, observation_space
from hcs_gym.layout import (
    DEFAULT_LATERAL_PENALTY_MPS,
    DEFAULT_SPEED_MPS,
    DEFAULT_TIME_LIMIT_S,
    END_REASONS,
    OBS_SIZE,
)
from hcs_gym.limits import check_memory
from hcs_gym.road import Road
from hcs_gym.simulation import EnvConfig, Simulation, StepOutput, simulation_bytes
from hcs_gym.simulation.columns import I_ARC, I_CLIPPED, I_POSE, INFO_KEYS, K_KEY
from hcs_gym.simulation.core import RESET_OPTION_KEYS, check_reset_options

_END_NAMES = np.array([None, *END_REASONS[1:]], dtype=object)


class HCSDrivingVectorEnv(VectorEnv):
    """N independent cars of ``HCSDriving-v0`` in one batched simulation (module docstring)."""

    def __init__(
        self,
        num_envs: int,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        road: Any = None,
        random_road: dict[str, Any] | None = None,
        speed_mps: float = DEFAULT_SPEED_MPS,
        action_repeat: int = 1,
        time_limit_s: float = DEFAULT_TIME_LIMIT_S,
        lateral_penalty_mps: float = DEFAULT_LATERAL_PENALTY_MPS,
        vehicle: dict[str, Any] | None = None,
    ) -> None:
        num_envs = check_positive_int(num_envs, "num_envs")
        if render_mode is not None:
            raise ValueError(
                f"HCSDrivingVectorEnv does not render (render_mode must be None, got {render_mode!r})"
            )
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            supported = [AutoresetMode.NEXT_STEP.value, AutoresetMode.SAME_STEP.value]
            raise ValueError(f"autoreset_mode must be one of {supported}, got {autoreset_mode!r}") from None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode {mode.value!r} is not supported (use NextStep or SameStep)")
        self.num_envs = num_envs
        self.render_mode = None
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.config = EnvConfig.build(
            road, random_road, speed_mps, action_repeat, time_limit_s, lateral_penalty_mps, vehicle
        )
        spaces = num_envs * (10 * (OBS_SIZE + 2) + 2)  # batched spaces: float32 low/high, bool masks; flags
        needed = simulation_bytes(num_envs, self.config) + spaces
        check_memory(needed, f"num_envs={num_envs}", "the simulation's arrays")
        self.single_observation_space = observation_space()
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._sim = Simulation(self.num_envs, self.config, fresh_outputs=True)
        self._pending = np.zeros(self.num_envs, dtype=np.bool_)  # next-step autoresets
        self._all_true = np.ones(self.num_envs, dtype=np.bool_)
        self._all_true.flags.writeable = False

    # -- gymnasium API ---------------------------------------------------------------------------
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        options = check_reset_options(options, (*RESET_OPTION_KEYS, "reset_mask"))
        mask = self._reset_mask(options.pop("reset_mask", None))
        seeds = self._seeds(seed)
        if is_integer(seed):
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        keys: list[int | None] = [None] * self.num_envs
        for i in np.flatnonzero(mask):
            if seeds[i] is not None or self._sim.car_i[i, K_KEY] < 0:
                keys[i] = int(seeding.np_random(seeds[i])[0].integers(0, 2**63))
        out = self._sim.reset(mask, keys, seeds, options)
        self._pending[mask] = False
        return out.obs, self._infos(out, mask)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._sim.all_reset:
            raise ResetNeeded(
                f"HCSDrivingVectorEnv: call reset() before step() (cars {self._sim.never_reset()} have "
                "never been reset)"
            )
        layout = ACTION_LAYOUT + " per car"
        a = check_real_array(actions, (self.num_envs, 2), "actions", layout).astype(np.float32, copy=False)
        out = self._sim.step(a, self._pending)
        ended = out.terminated | out.truncated
        infos = self._infos(out, self._all_true, ended)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if ended.any():
                infos = self._restart_ended(out, ended, infos)
        else:
            self._pending = ended
        return out.obs, out.reward, out.terminated, out.truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release: no subprocesses, no windows."""

    # -- what recorders read ----------------------------------------------------------------------
    @property
    def car_states(self) -> np.ndarray:
        """(N, 6) float64 copy of every car's state (x_m, y_m, psi_rad, v_xi, v_eta, yaw_rate)."""
        return self._sim.car_f[:, :N_STATE].copy()

    def road(self, i: int) -> Road:
        """The Road car i drives this episode."""
        return self._sim.road(self._car_index(i))

    def episode_metadata(self, i: int) -> dict[str, Any]:
        """JSON-serialisable record of car i's episode (see HCSDrivingEnv.episode_metadata)."""
        return {"env_id": "HCSDriving-v0", **self._sim.episode_metadata(self._car_index(i))}

    # -- helpers -----------------------------------------------------------------------------------
    def _car_index(self, i: int) -> int:
        if not (is_integer(i) and 0 <= i < self.num_envs):
            raise ValueError(f"car index must be an integer in [0, {self.num_envs}), got {i!r}")
        return int(i)

    def _reset_mask(self, mask: Any) -> np.ndarray:
        if mask is None:
            return np.ones(self.num_envs, dtype=np.bool_)
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
            raise ValueError(
                f"options['reset_mask'] must be a bool numpy array of shape ({self.num_envs},), got {mask!r}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask'] must select at least one car")
        return mask

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if is_integer(seed):
            first = check_seed(seed)
            return [check_seed(first + i, f"seed + {i} (car {i}'s seed)") for i in range(self.num_envs)]
        if not isinstance(seed, Sequence | np.ndarray) or isinstance(seed, str | bytes):
            raise ValueError(
                f"seed must be None, an integer in [0, 2**63) or a list of {self.num_envs}, got {seed!r}"
            )
        if len(seed) != self.num_envs:
            raise ValueError(f"seed must be an int or a list of {self.num_envs} seeds, got {len(seed)} seeds")
        return [None if s is None else check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]

    def _infos(self, out: StepOutput, mask: np.ndarray, ended: np.ndarray | None = None) -> dict[str, Any]:
        """Gymnasium-style batched info: each key an array over cars plus its ``_key`` mask."""
        info = out.info
        mask = mask if mask is self._all_true else mask.copy()
        infos: dict[str, Any] = {"pose": info[I_POSE].T, "_pose": mask}
        for row, key in enumerate(INFO_KEYS, start=I_ARC):
            infos[key] = info[row] > 0.0 if row == I_CLIPPED else info[row]
            infos["_" + key] = mask
        if ended is not None and ended.any():
            cars = np.flatnonzero(ended)
            reasons = np.empty(self.num_envs, dtype=object)  # None where the episode goes on
            reasons[cars] = _END_NAMES[self._sim.end_codes()[cars]]
            infos["end_reason"] = reasons
            infos["_end_reason"] = ended
        return infos

    def _restart_ended(self, out: StepOutput, ended: np.ndarray, infos: dict[str, Any]) -> dict[str, Any]:
        """Same-step autoreset: keep the final obs/info, start the ended cars' next episodes."""
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(ended):
            final_obs[i] = out.obs[i].copy()
        final_info = {key: value for key, value in infos.items() if not key.startswith("_")}
        final_info = {k: (v.copy() if k != "end_reason" else v) for k, v in final_info.items()}
        final_info.update({"_" + key: ended for key in final_info})
        restarted = StepOutput(out.obs, out.reward, out.terminated, out.truncated, out.info.copy())
        self._sim.autoreset(ended, restarted)
        new_infos = self._infos(restarted, self._all_true)
        new_infos.update(
            {"final_obs": final_obs, "_final_obs": ended, "final_info": final_info, "_final_info": ended}
        )
        return new_infos
