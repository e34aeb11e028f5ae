"""Batched simulation core shared by :class:`~hcs_gym.env.HCSDrivingEnv` and the vector env.

* :mod:`hcs_gym.simulation.config` - :class:`EnvConfig`, everything that fixes an env's dynamics,
  roads and scoring, validated;
* :mod:`hcs_gym.simulation.columns` - the layout of the per-car arrays, packed parameters and info;
* :mod:`hcs_gym.simulation.kernels` - the compiled per-car step and reset and their serial and
  threaded drivers (car i of a vector env is bit-identical to a single env with the same seed);
* :mod:`hcs_gym.simulation.threads` - numba's worker threads, started to wait passively;
* :mod:`hcs_gym.simulation.core` - :class:`Simulation`, N cars and their roads around the kernels, and
  :func:`simulation_bytes`, the memory it takes (checked before a vector env allocates it).
"""

from hcs_gym.simulation.columns import INFO_KEYS
from hcs_gym.simulation.config import EnvConfig, check_road, check_speed
from hcs_gym.simulation.core import SERIAL_MAX_CARS, Simulation, StepOutput, new_step_output, simulation_bytes
from hcs_gym.simulation.threads import start_worker_threads

__all__ = [
    "INFO_KEYS",
    "SERIAL_MAX_CARS",
    "EnvConfig",
    "Simulation",
    "StepOutput",
    "check_road",
    "check_speed",
    "new_step_output",
    "simulation_bytes",
    "start_worker_threads",
]
