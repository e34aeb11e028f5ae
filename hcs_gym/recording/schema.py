"""The versioned metadata of one recorded episode: fixed key names, JSON on disk, checked on load.

Every episode of a recording carries one :class:`EpisodeMetadata` document, stored as a JSON string
in the ``hcs_gym_metadata`` attribute of the episode's HDF5 group (plain Minari shows it in
``dataset.storage.get_episode_metadata``). JSON rather than Minari's flattened attributes because a
road's segment list and a driver's parameters are nested lists and dicts that HDF5 attributes cannot
hold. Version 1 keys, all always present (``None`` where a key does not apply):

======================  ======================================================================
``schema_version``      integer, this module's :data:`SCHEMA_VERSION` when written
``driver``              the driver's name (a preset such as ``"stan"``, a person's name, a model)
``driver_kind``         ``"human"``, ``"scripted"`` or ``"model"``
``driver_params``       the driver's parameters (a preset's true parameters, the keyboard ramp
                        rates, a model's file) as a JSON object
``noise_seed``          the seed of the driver's motor noise (scripted drivers), else ``None``
``road_spec``           ``Road.spec``: rebuilds the road exactly with ``Road.from_spec``
``reset_options``       the other ``env.reset`` options (e.g. ``speed_mps``), JSON
``reset_seed``          the ``seed`` passed to ``env.reset`` (``None`` if none)
``initial_state``       ``{"state": [v_xi, v_eta, theta_dot], "pose": [x_m, y_m, psi_rad]}``
``vehicle_params``      the vehicle model's parameters (``hcs_gym.dynamics``), JSON
``dt_s``                the step, s
``env_id``              Gymnasium id, e.g. ``"HCSDriving-v0"``; ``env_version`` its version
``env_kwargs``          the keyword arguments the env was made with (minus ``render_mode``)
``package_version``     ``hcs_gym.__version__`` of the recorder
``timestamp``           ISO 8601 UTC time at which the episode ended
``n_steps``             T, the number of commands in the episode
``end_reason``          ``info["end_reason"]`` of the last step, or ``"session_ended"`` when a
                        person ended a drive before the episode ended
``perturbation``        the injected command perturbation (``Perturbation.spec``) or ``None``
======================  ======================================================================
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

SCHEMA_VERSION = 1
DRIVER_KINDS = ("human", "scripted", "model")
SESSION_ENDED = "session_ended"
"""``end_reason`` of an episode a person ended early (Esc, closed window, Ctrl-C)."""


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and dataclasses inside ``value`` to plain JSON types."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(dataclasses.asdict(value))
    if isinstance(value, Mapping):
        return {str(key): to_jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


@dataclass(frozen=True)
class EpisodeMetadata:
    """What one episode is: who drove, on which road, from which state, with which software.

    See the module docstring for the meaning and unit of every field.
    """

    driver: str
    driver_kind: str
    driver_params: dict[str, Any]
    noise_seed: int | None
    road_spec: dict[str, Any] | None
    reset_options: dict[str, Any]
    reset_seed: int | None
    initial_state: dict[str, list[float]]
    vehicle_params: dict[str, Any] | None
    dt_s: float
    env_id: str
    env_version: int | None
    env_kwargs: dict[str, Any]
    package_version: str
    timestamp: str
    n_steps: int
    end_reason: str | None
    perturbation: dict[str, Any] | None
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        if self.driver_kind not in DRIVER_KINDS:
            raise ValueError(f"driver_kind {self.driver_kind!r} is not one of {DRIVER_KINDS}")
        if not isinstance(self.driver, str) or not self.driver:
            raise ValueError(f"driver must be a non-empty string, got {self.driver!r}")
        if self.n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {self.n_steps}")
        if not self.dt_s > 0:
            raise ValueError(f"dt_s must be > 0, got {self.dt_s}")

    def to_dict(self) -> dict[str, Any]:
        """The metadata as a plain JSON-compatible dict (every key, always)."""
        return to_jsonable(dataclasses.asdict(self))

    def to_json(self) -> str:
        """Strict JSON (no NaN/inf), keys sorted, so equal metadata gives equal text."""
        return json.dumps(self.to_dict(), sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str, source: str) -> EpisodeMetadata:
        """Parse and check a stored document; ``source`` names the file in every error."""
        try:
            document = json.loads(text)
        except json.JSONDecodeError as error:
            raise ValueError(f"{source}: episode metadata is not valid JSON ({error})") from None
        if not isinstance(document, dict):
            raise ValueError(f"{source}: episode metadata is not a JSON object")
        version = document.get("schema_version")
        if not isinstance(version, int) or version < 1:
            raise ValueError(f"{source}: episode metadata has no valid schema_version ({version!r})")
        if version > SCHEMA_VERSION:
            raise ValueError(
                f"{source}: episode metadata schema_version {version} is newer than this hcs-gym "
                f"understands ({SCHEMA_VERSION}); upgrade hcs-gym"
            )
        names = {field.name for field in dataclasses.fields(cls)}
        missing = sorted(names - document.keys())
        unknown = sorted(document.keys() - names)
        if missing or unknown:
            raise ValueError(f"{source}: episode metadata keys missing {missing}, unknown {unknown}")
        try:
            return cls(**document)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{source}: bad episode metadata: {error}") from None
