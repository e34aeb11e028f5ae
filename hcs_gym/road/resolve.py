"""The env's ``road`` argument and reset option, turned into a Road."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hcs_gym.road.geometry import Road
from hcs_gym.road.highway import from_highway_env, highway_env_road
from hcs_gym.road.random_road import random_road
from hcs_gym.road.shapes import s_curve

ROAD_GENERATORS = {"random_road": random_road, "s_curve": s_curve, "from_highway_env": from_highway_env}


def resolve_road(value: Any) -> Road | None:
    """Turn an env's ``road`` argument or reset option into a Road (None: a seeded random road).

    Accepted: ``None`` or ``"random"`` (seeded random roads), a :class:`Road`, a road spec
    (:attr:`Road.spec`), a generator call ``{"generator": "random_road" | "s_curve" |
    "from_highway_env", **keyword arguments}``, or a highway-env env id such as ``"racetrack-v1"``.
    """
    if value is None or (isinstance(value, str) and value == "random"):
        return None
    if isinstance(value, Road):
        return value
    if isinstance(value, Mapping):
        if "segments" in value:
            return Road.from_spec(value)
        kwargs = dict(value)
        name = kwargs.pop("generator", None)
        if name not in ROAD_GENERATORS:
            raise ValueError(
                f"unknown road kind {name!r}: a road generator dict needs 'generator' in "
                f"{sorted(ROAD_GENERATORS)}"
            )
        try:
            return ROAD_GENERATORS[name](**kwargs)
        except TypeError as err:
            raise ValueError(f"bad arguments for road generator {name!r}: {err}") from err
    if isinstance(value, str):
        import gymnasium as gym
        import highway_env  # noqa: F401  (registers the highway-env ids)

        entry = gym.registry[value].entry_point if value in gym.registry else None
        if not (isinstance(entry, str) and entry.startswith("highway_env")):
            raise ValueError(
                f"unknown road kind {value!r}: use 'random', a highway-env env id such as 'racetrack-v1', "
                "a Road, a road spec or a generator dict"
            )
        return highway_env_road(value)
    raise ValueError(
        f"unknown road kind: expected a Road, a spec dict or a string, got {type(value).__name__}"
    )
