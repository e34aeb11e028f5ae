"""hcs-gym: learning, validating and replicating human control strategy in driving.

Importing the package registers ``HCSDriving-v0`` with Gymnasium (see :mod:`hcs_gym.env`).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hcs-gym")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0"
