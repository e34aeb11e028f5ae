"""Argument checks shared by every estimator, env and command, and the one not-fitted error.

Each check returns the value in its canonical Python type or raises ValueError naming the argument and
what was given, so a caller can validate everything before any work starts.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np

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


_KIND_NAMES = {"b": "bool", "c": "complex", "O": "Python object", "U": "string", "S": "bytes"}


def check_finite_number(
    value: Any, name: str, minimum: float | None = None, maximum: float | None = None
) -> float:
    """``value`` as a float: a real number (not a bool or a string), finite, in [minimum, maximum]
    (either bound optional), else ValueError naming ``name``."""
    number = math.nan
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        try:
            number = float(value)
        except OverflowError:  # an int beyond float's range
            number = math.inf
    ok = math.isfinite(number) and (minimum is None or number >= minimum)
    ok = ok and (maximum is None or number <= maximum)
    if not ok:
        bounds = "" if minimum is None else f" >= {minimum:g}"
        if maximum is not None:
            bounds = f" <= {maximum:g}" if minimum is None else f" in [{minimum:g}, {maximum:g}]"
        raise ValueError(f"{name} must be a finite real number{bounds}, got {value!r}")
    return number


def check_real_array(value: Any, shape: tuple[int, ...], name: str, layout: str = "") -> np.ndarray:
    """``value`` as a numpy array of real numbers (float or int dtype, not bool, complex, object or
    string) of exactly ``shape``, without a copy or a cast; else ValueError naming ``name``.
    ``layout`` (e.g. ``" = [delta_rad, P_f_N]"``) follows the shape in the message."""
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting, objects numpy cannot hold
        raise ValueError(f"{name} must be an array of shape {shape}{layout}, got {value!r}") from None
    if array.dtype.kind not in "iuf":
        kind = _KIND_NAMES.get(array.dtype.kind, str(array.dtype))
        raise ValueError(
            f"{name} must hold real numbers (float or int), got {kind} values (dtype {array.dtype})"
        )
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}{layout}, got shape {array.shape}")
    return array
