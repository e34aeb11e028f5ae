"""hcs-gym: learning, validating and replicating human control strategy in driving.

Importing the package registers ``HCSDriving-v0`` with Gymnasium (see :mod:`hcs_gym.env`), by string
entry points so that importing stays light and ``gym.make("hcs_gym:HCSDriving-v0")`` works in fresh
subprocess workers; ``gym.make_vec("HCSDriving-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds the natively batched :class:`hcs_gym.vector_env.HCSDrivingVectorEnv`.
"""

from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import register, registry

try:
    __version__ = version("hcs-gym")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0"

ENV_ID = "HCSDriving-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="hcs_gym.env:HCSDrivingEnv",
        vector_entry_point="hcs_gym.vector_env:HCSDrivingVectorEnv",
    )
