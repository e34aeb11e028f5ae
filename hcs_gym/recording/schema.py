"""The versioned metadata of one recorded episode: fixed key names, JSON on disk, checked on load.

Every episode of a recording carries one :class:`EpisodeMetadata` document, stored as a JSON string
in the ``hcs_gym_metadata`` attribute of the episode's HDF5 group (plain Minari shows it in
``dataset.storage.get_episode_metadata``). JSON rather than Minari's flattened attributes because a
road's segment list and a driver's parameters are nested lists and dicts that HDF5 attributes cannot
hold. Version 4 keys, all always present (``None`` where a key does not apply):

======================  ======================================================================
``schema_version``      integer, this module's :data:`SCHEMA_VERSION` when written
``source``              ``"hcs-gym"`` (recorded in the env) or ``"imported:<format>"`` (converted
                        from another simulator's log: no env to replay on)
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
``env_id``              Gymnasium id, ``"HCSDriving-v0"`` (``None`` only when imported);
                        ``env_version`` its version
``env_kwargs``          the keyword arguments the env was made with (minus ``render_mode``)
``package_version``     ``hcs_gym.__version__`` of the recorder
``timestamp``           ISO 8601 UTC time at which the episode ended
``n_steps``             T, the number of commands in the episode
``end_reason``          ``info["end_reason"]`` of the last step, or ``"session_ended"`` when a
                        person ended a drive before the episode ended
``perturbation``        the injected command perturbation (``Perturbation.spec``) or ``None``
``pace``                how fast a person's paced drive really ran (``hcs_gym.render.pace``):
                        ``real_time_factor_mean``, ``real_time_factor_min`` (the slowest second),
                        ``fps_mean``, ``fps_target``; ``None`` for other drivers
``teaching``            a teaching run's record (``hcs-gym teach``): ``teachers`` (name, kind and
                        file of each), ``blend``, ``reference`` (the file of lambda_Gamma),
                        ``window_symbols``, ``advice_switches`` ([step, on] for every switch of
                        the advice), ``teacher_p``; ``None`` for other runs
======================  ======================================================================

Per-step fields are info keys (arrays of T + 1 rows, the reset's first): a teaching run adds
:data:`ADVICE_INFO` (the advice shown for o_k, [delta_rad, P_f_N]), :data:`ADVICE_ON_INFO` (whether it
was shown) and :data:`LEARNING_P_INFO` (p of eq. 39 after step k, NaN until the first window is full).

The one rule for fields added to recordings: every addition bumps :data:`SCHEMA_VERSION` once and
:meth:`EpisodeMetadata.from_json` fills the new metadata keys of older documents with their "does not
apply" value, so every older recording still loads; new info keys are optional (older episodes lack
them). Version 1 documents (no ``source``) are read as ``source="hcs-gym"``, version 1 and 2 documents
(no ``pace``) as ``pace=None``, version 1 to 3 documents (no ``teaching``) as ``teaching=None``.
A recording is data, never
code: :func:`check_env_spec` accepts only the env id hcs-gym registers and keyword arguments of its
``__init__`` with the types and ranges it takes, and roads only as specs (a generator call could
make any Gymnasium env), before anything is made from them.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import gymnasium as gym
import numpy as np

import hcs_gym
from hcs_gym.dynamics import VehicleParams
from hcs_gym.env import HCSDrivingEnv
from hcs_gym.layout import DEFAULT_TIME_LIMIT_S, DT_S
from hcs_gym.recording.manifest import MAX_EPISODE_STEPS
from hcs_gym.road import RandomRoadConfig, Road
from hcs_gym.simulation import EnvConfig

SCHEMA_VERSION = 4
ADVICE_INFO = "advice"
"""Info key of a teaching run's advice for each observation, [delta_rad, P_f_N] (schema version 4)."""
ADVICE_ON_INFO = "advice_on"
"""Info key: whether the advice was shown at each observation (bool)."""
LEARNING_P_INFO = "learning_p"
"""Info key: p of eq. (39) after each step, NaN before the first full window."""
NAN_ALLOWED_INFOS = (LEARNING_P_INFO,)
"""Info keys whose NaN means "not defined yet" rather than damage."""
DRIVER_KINDS = ("human", "scripted", "model")
SESSION_ENDED = "session_ended"
"""``end_reason`` of an episode a person ended early (Esc, closed window, Ctrl-C)."""
SOURCE_HCS_GYM = "hcs-gym"
IMPORTED_PREFIX = "imported:"
"""``source`` of a dataset converted from another simulator's log: ``"imported:<format>"``."""
_IMPORTED_SOURCE = re.compile(rf"{IMPORTED_PREFIX}[\w.+-]+")

_MAPPING, _NONE, _INT, _REAL, _STR = "an object", "null", "an integer", "a number", "a string"
_FIELD_TYPES: dict[str, tuple[str, ...]] = {
    "driver": (_STR,),
    "driver_kind": (_STR,),
    "driver_params": (_MAPPING,),
    "noise_seed": (_INT, _NONE),
    "road_spec": (_MAPPING, _NONE),
    "reset_options": (_MAPPING,),
    "reset_seed": (_INT, _NONE),
    "initial_state": (_MAPPING,),
    "vehicle_params": (_MAPPING, _NONE),
    "dt_s": (_REAL,),
    "env_id": (_STR, _NONE),
    "env_version": (_INT, _NONE),
    "env_kwargs": (_MAPPING,),
    "package_version": (_STR,),
    "timestamp": (_STR,),
    "n_steps": (_INT,),
    "end_reason": (_STR, _NONE),
    "perturbation": (_MAPPING, _NONE),
    "pace": (_MAPPING, _NONE),
    "teaching": (_MAPPING, _NONE),
    "source": (_STR,),
    "schema_version": (_INT,),
}
"""The JSON type(s) of every metadata key."""
ENV_KWARG_TYPES: dict[str, tuple[str, ...]] = {
    "road": (_MAPPING, _NONE),
    "random_road": (_MAPPING, _NONE),
    "speed_mps": (_REAL,),
    "action_repeat": (_INT,),
    "time_limit_s": (_REAL,),
    "lateral_penalty_mps": (_REAL,),
    "vehicle": (_MAPPING, _NONE),
}
"""The JSON type(s) a recording may give each ``HCSDrivingEnv.__init__`` argument (``road``: a spec)."""
RESET_OPTION_TYPES: dict[str, tuple[str, ...]] = {"speed_mps": (_REAL,)}
"""The reset options a recording may carry (its road is ``road_spec``)."""


def _is(value: Any, kind: str) -> bool:
    if kind == _MAPPING:
        return isinstance(value, Mapping)
    if kind == _NONE:
        return value is None
    if kind == _STR:
        return isinstance(value, str)
    if isinstance(value, bool | np.bool_):
        return False
    if kind == _INT:
        return isinstance(value, Integral)
    return isinstance(value, Real) and math.isfinite(value)


def _type_problem(value: Any, kinds: tuple[str, ...]) -> str | None:
    """None if ``value`` is one of the JSON ``kinds``, else what is wrong."""
    if any(_is(value, kind) for kind in kinds):
        return None
    finite = " (finite)" if _REAL in kinds else ""
    return f"must be {' or '.join(kinds)}{finite}, got {type(value).__name__} {value!r:.60}"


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
    env_id: str | None
    env_version: int | None
    env_kwargs: dict[str, Any]
    package_version: str
    timestamp: str
    n_steps: int
    end_reason: str | None
    perturbation: dict[str, Any] | None
    pace: dict[str, float] | None = None
    teaching: dict[str, Any] | None = None
    source: str = SOURCE_HCS_GYM
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        for name, kinds in _FIELD_TYPES.items():
            problem = _type_problem(getattr(self, name), kinds)
            if problem is not None:
                raise ValueError(f"{name} {problem}")
        if self.driver_kind not in DRIVER_KINDS:
            raise ValueError(f"driver_kind {self.driver_kind!r} is not one of {DRIVER_KINDS}")
        if not self.driver:
            raise ValueError(f"driver must be a non-empty string, got {self.driver!r}")
        if self.n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {self.n_steps}")
        if not self.dt_s > 0:
            raise ValueError(f"dt_s must be > 0, got {self.dt_s}")
        if self.source != SOURCE_HCS_GYM and not _IMPORTED_SOURCE.fullmatch(self.source):
            raise ValueError(
                f"source must be {SOURCE_HCS_GYM!r} or '{IMPORTED_PREFIX}<format>', got {self.source!r}"
            )
        if self.pace is not None and not all(_is(value, _REAL) for value in self.pace.values()):
            raise ValueError(f"pace values must be finite numbers, got {self.pace!r:.80}")
        if self.env_id is None and not self.imported:
            raise ValueError(
                f"env_id is None, but only an imported dataset has no env (source {self.source!r})"
            )

    @property
    def imported(self) -> bool:
        """Whether the episode was converted from another simulator's log (it has no env to replay on)."""
        return self.source.startswith(IMPORTED_PREFIX)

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
        except (json.JSONDecodeError, RecursionError) as error:
            raise ValueError(f"{source}: episode metadata is not valid JSON ({error})") from None
        if not isinstance(document, dict):
            raise ValueError(f"{source}: episode metadata is a JSON {type(document).__name__}, not an object")
        version = document.get("schema_version")
        if not _is(version, _INT) or version < 1:
            raise ValueError(f"{source}: episode metadata has no valid schema_version ({version!r})")
        if version > SCHEMA_VERSION:
            raise ValueError(
                f"{source}: episode metadata schema_version {version} is newer than this hcs-gym "
                f"understands ({SCHEMA_VERSION}); upgrade hcs-gym"
            )
        if version == 1:
            document = {"source": SOURCE_HCS_GYM, **document}
        if version <= 2:
            document = {"pace": None, **document}
        if version <= 3:
            document = {"teaching": None, **document}
        names = {field.name for field in dataclasses.fields(cls)}
        missing = sorted(names - document.keys())
        unknown = sorted(document.keys() - names)
        if missing or unknown:
            raise ValueError(f"{source}: episode metadata keys missing {missing}, unknown {unknown}")
        try:
            return cls(**document)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{source}: bad episode metadata: {error}") from None


def _check_options(options: Any, types: Mapping[str, tuple[str, ...]], what: str) -> None:
    """Every key of ``options`` known and of its JSON type, else ValueError naming ``what[key]``."""
    if not isinstance(options, Mapping):
        raise ValueError(f"{what} must be an object, got {type(options).__name__}")
    for key, value in options.items():
        if key not in types:
            raise ValueError(f"{what}[{key!r}] is not accepted (known: {sorted(types)})")
        problem = _type_problem(value, types[key])
        if problem is not None:
            raise ValueError(f"{what}[{key!r}] {problem}")


def _check_road_spec(spec: Any, what: str) -> None:
    """None or a road spec (never a generator call: those can make other envs)."""
    if spec is None:
        return
    if not isinstance(spec, Mapping) or "segments" not in spec:
        raise ValueError(f"{what} must be a road spec (Road.spec, with 'segments') or null, got {spec!r:.60}")
    try:
        Road.from_spec(spec)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{what} is not a valid road spec: {error}") from None


def _env_parameters() -> list[str]:
    """The configuration arguments of ``HCSDrivingEnv.__init__`` (``render_mode`` is the caller's)."""
    parameters = inspect.signature(HCSDrivingEnv.__init__).parameters
    return [name for name in parameters if name not in ("self", "render_mode")]


def check_env_spec(meta: EpisodeMetadata, source: str) -> None:
    """Refuse (ValueError naming ``source``, the key and what is wrong) a recording whose env is not
    the one hcs-gym registers or whose env arguments, road or reset options that env does not take.

    Called before any env is made from a recording: an imported dataset has no env at all.
    """
    if meta.imported:
        raise ValueError(f"{source} was imported from a log ({meta.source}): it has no env to replay on")
    if meta.env_id != hcs_gym.ENV_ID:
        raise ValueError(
            f"{source}: env_id {meta.env_id!r} is not an env hcs-gym registers ({hcs_gym.ENV_ID!r})"
        )
    version = gym.spec(hcs_gym.ENV_ID).version
    if meta.env_version is not None and meta.env_version != version:
        raise ValueError(f"{source}: env_version {meta.env_version} is not {hcs_gym.ENV_ID}'s ({version})")
    kwargs = meta.env_kwargs
    try:
        unknown = sorted(set(kwargs) - set(_env_parameters()))
        if unknown:
            raise ValueError(
                f"env_kwargs {unknown} are not arguments of {hcs_gym.ENV_ID} ({_env_parameters()})"
            )
        _check_options(kwargs, ENV_KWARG_TYPES, "env_kwargs")
        _check_road_spec(kwargs.get("road"), "env_kwargs['road']")
        _check_road_spec(meta.road_spec, "road_spec")
        _check_options(meta.reset_options, RESET_OPTION_TYPES, "reset_options")
        for key, config in (("random_road", RandomRoadConfig), ("vehicle", VehicleParams)):
            if kwargs.get(key) is not None:
                try:
                    config(**kwargs[key])
                except (TypeError, ValueError) as error:
                    raise ValueError(f"env_kwargs[{key!r}]: {error}") from None
        try:
            EnvConfig.build(**kwargs)
        except (TypeError, ValueError) as error:
            raise ValueError(f"env_kwargs: {error}") from None
    except ValueError as error:
        raise ValueError(f"{source}: {error}") from None


def episode_step_limit(meta: EpisodeMetadata, source: str) -> int:
    """The most steps an episode of ``meta`` can have: its env's time limit (``env_kwargs``'
    ``time_limit_s``, default 300 s = 15,000 steps of 0.02 s, over ``action_repeat``), at most
    :data:`MAX_EPISODE_STEPS`; an imported log has no env: :data:`MAX_EPISODE_STEPS`. ValueError
    naming ``source`` if those arguments are malformed."""
    if meta.imported:
        return MAX_EPISODE_STEPS
    kwargs = meta.env_kwargs
    time_limit_s = kwargs.get("time_limit_s", DEFAULT_TIME_LIMIT_S)
    action_repeat = kwargs.get("action_repeat", 1)
    if not _is(time_limit_s, _REAL) or time_limit_s <= 0:
        raise ValueError(
            f"{source}: env_kwargs['time_limit_s'] must be a finite number > 0, got {time_limit_s!r}"
        )
    if not _is(action_repeat, _INT) or action_repeat < 1:
        raise ValueError(
            f"{source}: env_kwargs['action_repeat'] must be an integer >= 1, got {action_repeat!r}"
        )
    physics_steps = min(round(time_limit_s / DT_S), MAX_EPISODE_STEPS)
    return min(math.ceil(physics_steps / action_repeat), MAX_EPISODE_STEPS)
