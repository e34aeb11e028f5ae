"""Argument checks shared by every estimator, env and command, and the one not-fitted error.

Each check returns the value in its canonical Python type or raises ValueError naming the argument and
what was given, so a caller can validate everything before any work starts.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable
from typing import Any

SEED_LIMIT = 2**63
"""Seeds are integers in [0, 2**63): what numpy's generators and the counter-based road hash accept."""


class NotFittedError(ValueError, RuntimeError):
    """An estimator or policy was used (``predict``, ``score``, ``save``, ...) before ``fit`` or ``load``.

    A ValueError, like scikit-learn's, and a RuntimeError, so either ``except`` catches it.
    """


def is_integer(value: Any) -> bool:
    """True for Python and numpy integers, False for bool (``True`` is not a count)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def check_positive_int(value: Any, name: str) -> int:
    """``value`` as an int >= 1, else ValueError naming ``name``."""
    if not is_integer(value) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def check_non_negative_int(value: Any, name: str) -> int:
    """``value`` as an int >= 0, else ValueError naming ``name``."""
    if not is_integer(value) or value < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


def check_seed(value: Any, name: str = "seed") -> int:
    """``value`` as an int in [0, 2**63), else ValueError naming ``name``."""
    if not is_integer(value) or not 0 <= value < SEED_LIMIT:
        raise ValueError(f"{name} must be an integer in [0, 2**63), got {value!r}")
    return int(value)


def check_seeds(seeds: int | Iterable[int], name: str = "seeds") -> list[int]:
    """One or more distinct seeds (each as :func:`check_seed`), as a list of ints."""
    values = [seeds] if is_integer(seeds) else list(seeds)  # type: ignore[arg-type]
    if not values:
        raise ValueError(f"{name} must hold at least one seed")
    checked = [check_seed(s, name) for s in values]
    if len(set(checked)) != len(checked):
        raise ValueError(f"{name} must not repeat, got {checked}")
    return checked
