"""Bounds on sizes taken from files, options and arguments, checked before anything is allocated.

One rule for the whole project (``docs/limits.md`` has it as a table): a number that fixes how much
memory or work something takes - a history length, a delay, a road's length, a count of cars - is
checked against the bound below, and an allocation whose size follows from such numbers is estimated
and refused when it exceeds half the machine's memory. Every refusal is a ValueError naming the
thing, the value and the bound. This module imports nothing from the project but :mod:`hcs_gym.layout`.
"""

from __future__ import annotations

import math
import os

from hcs_gym.layout import DEFAULT_TIME_LIMIT_S, DT_S

EPISODE_STEPS = round(DEFAULT_TIME_LIMIT_S / DT_S)
"""Steps of an episode at the env's default time limit (300 s at 50 Hz: 15,000). Bound of an input
representation's ``n_s``, ``n_c``, ``tau`` and ``delay`` and of the spans they make (eq. 11): a
sample reaching further back, or a target further ahead, than one episode never exists in one."""
MAX_ROAD_LENGTH_M = 100_000.0
"""Bound of a road's length and of every segment length, straight, lead-in and arc radius, m
(100 km): five times what a car at its top speed (about 57 m/s) covers in a 300 s episode."""
MAX_ROAD_SEGMENTS = 100_000
"""Bound of a road's segment count: one segment per metre of a 100 km road (the 1 m pieces of
:func:`hcs_gym.road.from_highway_env` are the finest segments the project makes)."""
MAX_TABLE_ROWS = 2 * MAX_ROAD_SEGMENTS + 2
"""Bound of a road's segment-table rows (:mod:`hcs_gym.road.table`: one per straight, one per
90 degrees of an arc, plus the lead and the tail); 19 MB of float64."""
MEMORY_FRACTION = 0.5
"""Largest share of the machine's physical memory one allocation estimated from input may take."""
_GIB = 2**30


def physical_memory_bytes() -> int | None:
    """The machine's physical memory, bytes (psutil if installed, else ``os.sysconf``); None if unknown."""
    try:
        import psutil  # optional: not a dependency of hcs-gym
    except ImportError:
        pass
    else:
        return int(psutil.virtual_memory().total)
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):  # no sysconf (Windows) or an unknown name
        return None


def check_memory(n_bytes: float, what: str, purpose: str) -> None:
    """ValueError when ``n_bytes`` (an estimate) exceeds :data:`MEMORY_FRACTION` of the machine's
    memory: ``"{what} needs about N GiB for {purpose}; this machine has M GiB; ..."``. Nothing is
    checked when the machine's memory cannot be read."""
    total = physical_memory_bytes()
    if total is None or n_bytes <= MEMORY_FRACTION * total:
        return
    raise ValueError(
        f"{what} needs about {_gib(n_bytes)} for {purpose}; this machine has {_gib(total)}; at most half "
        "of it may be used"
    )


def _gib(n_bytes: float) -> str:
    """``n_bytes`` in GiB, e.g. "0.75 GiB", "283 GiB", "12,100 GiB"."""
    gib = n_bytes / _GIB
    return f"{gib:,.0f} GiB" if gib >= 100 else f"{gib:.3g} GiB"


def check_steps(value: int, name: str, limit: int = EPISODE_STEPS) -> int:
    """``value`` (a count of env steps) if at most ``limit`` (:data:`EPISODE_STEPS`), else ValueError."""
    if value > limit:
        raise ValueError(
            f"{name} must be at most {limit} steps (one {limit * DT_S:g} s episode at {1 / DT_S:g} Hz), "
            f"got {value}"
        )
    return value


def check_length_m(value: float, name: str, limit: float = MAX_ROAD_LENGTH_M) -> float:
    """``value`` (m) if finite and at most ``limit`` (:data:`MAX_ROAD_LENGTH_M`), else ValueError."""
    if not (math.isfinite(value) and value <= limit):
        raise ValueError(
            f"{name} must be finite and at most {limit:.0f} m ({limit / 1000:g} km), got {value!r}"
        )
    return value


def check_count(value: float, name: str, limit: int) -> float:
    """``value`` (a count, maybe counted in float64) if at most ``limit``, else ValueError."""
    if not value <= limit:
        raise ValueError(f"{name} must be at most {limit}, got {value:.0f}")
    return value
