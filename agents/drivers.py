"""Scripted drivers by name: the presets, the test and tuning drivers, or any importable policy.

:func:`make_driver` resolves a driver ``spec``:

* a preset's name (:data:`agents.scripted.PRESETS`), a test driver's
  (:data:`agents.test_drivers.TEST_DRIVERS`) or a tuning driver's
  (:data:`agents.tuning_drivers.TUNING_DRIVERS`), with motor-noise seed ``seed``;
* ``module:attribute`` - a class or factory of an SB3-style policy (``predict(observation, state,
  episode_start, deterministic)``, batched or single) in an importable module, called with
  ``seed=seed`` when it takes a ``seed`` argument, else with none. This imports and runs that
  module's code, as ``python -c "import module"`` would: name only modules you trust. Recorded
  datasets and model files never run code; only this explicit choice does.

:func:`driver_label` is the name a spec's recordings carry (the attribute's name for
``module:attribute``), :func:`driver_names` the named drivers.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

from agents.scripted import PRESETS, preset
from agents.test_drivers import TEST_DRIVERS, make_test_driver
from agents.tuning_drivers import TUNING_DRIVERS, make_tuning_driver


def driver_names() -> list[str]:
    """Every named driver: presets, then test drivers, then tuning drivers."""
    return [*PRESETS, *TEST_DRIVERS, *TUNING_DRIVERS]


def driver_label(spec: str) -> str:
    """The driver name recordings of ``spec`` carry: the name itself, or ``attribute`` of
    ``module:attribute``."""
    return spec.rpartition(":")[2] if ":" in spec else spec


def _imported(spec: str) -> Any:
    module_name, _, attribute = spec.partition(":")
    if not module_name or not attribute or ":" in attribute:
        raise ValueError(
            f"driver {spec!r}: give a driver's name or MODULE:ATTRIBUTE (e.g. mypkg.drivers:MyDriver)"
        )
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ValueError(f"driver {spec!r}: cannot import module {module_name!r} ({error})") from error
    target: Any = module
    for part in attribute.split("."):
        if not hasattr(target, part):
            raise ValueError(f"driver {spec!r}: module {module_name!r} has no attribute {attribute!r}")
        target = getattr(target, part)
    return target


def _takes_seed(factory: Any) -> bool:
    try:
        parameters = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False
    return "seed" in parameters or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())


def make_driver(spec: str, seed: int = 0) -> Any:
    """The driver ``spec`` names (module docstring) with motor-noise seed ``seed``; ValueError naming
    the spec when it names nothing, cannot be imported, or is not a policy."""
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"driver must be a non-empty name, got {spec!r}")
    if spec in PRESETS:
        return preset(spec, seed=seed)
    if spec in TEST_DRIVERS:
        return make_test_driver(spec, seed)
    if spec in TUNING_DRIVERS:
        return make_tuning_driver(spec, seed)
    if ":" not in spec:
        raise ValueError(
            f"unknown driver {spec!r}; named drivers: {', '.join(driver_names())}, or MODULE:ATTRIBUTE"
        )
    factory = _imported(spec)
    if not callable(factory):
        raise ValueError(f"driver {spec!r}: {type(factory).__name__} is not a class or factory")
    driver = factory(seed=seed) if _takes_seed(factory) else factory()
    if not callable(getattr(driver, "predict", None)):
        raise ValueError(f"driver {spec!r} made a {type(driver).__name__}, which has no predict method")
    return driver
