"""Hidden-unit activation functions of the variable cascade network (article: "Variable Activation
Functions"), their derivatives, and the candidate pools named ``"variable"``, ``"sinusoidal"`` and
``"sigmoidal"``.

An activation is named by a string: ``"sigmoid"``, ``"gaussian"``, ``"j0"`` (Bessel J0), or
``"sin<f>"`` / ``"cos<f>"`` with a frequency f > 0 (``"sin2"`` is sin(2 s), ``"cos0.5"`` is
cos(0.5 s); plain ``"sin"`` means f = 1), where s is the unit's net input. Inside the numba kernels an
activation is a pair (kind code, frequency), see :func:`activation_code`.

Formulas (s = net input):

========== ============================== =======================
name       g(s)                           g'(s)
========== ============================== =======================
sigmoid    1 / (1 + e^-s) - 1/2            1/4 - g^2
gaussian   exp(-s^2 / 2)                   -s g
j0         J0(s)                           -J1(s)
sin<f>     sin(f s)                        f cos(f s)
cos<f>     cos(f s)                        -f sin(f s)
========== ============================== =======================

The sigmoid and Gaussian are Fahlman & Lebiere's (cascor 1.2: symmetric sigmoid in [-1/2, 1/2],
Gaussian exp(-s^2/2)). The article lists "the Gaussian function, Bessel functions, and sinusoidal
functions of various frequency"; the menus below are this package's choice (see
:data:`CANDIDATE_POOLS`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numba
import numpy as np

from agents.cascade.bessel import bessel_j0_j1

SIGMOID, GAUSSIAN, BESSEL_J0, SINE, COSINE = 0, 1, 2, 3, 4
_KIND_BY_NAME = {"sigmoid": SIGMOID, "gaussian": GAUSSIAN, "j0": BESSEL_J0, "sin": SINE, "cos": COSINE}
_SINUSOID = re.compile(r"^(sin|cos)(\d+(?:\.\d+)?)?$")

_SINUSOIDS = tuple(f"{wave}{f}" for f in range(1, 7) for wave in ("sin", "cos"))

#: Candidate menus. Each unit's candidate slots take their activations from the menu: a fresh
#: random subset (without replacement) when the menu has at least as many names as there are
#: slots, else the menu cycled over the slots (see :func:`candidate_activations`). Sinusoids of
#: frequencies 1..6 per standardised input unit span the slow trend to beyond the fastest
#: component of the article's f3 (5 pi x on [-1, 1] is about 9 rad per standard deviation of x, a
#: frequency-2 to -6 unit reaches it with input weights of order 1); the net-input weights are
#: trained, so these are starting scales. "variable" adds the sigmoid, the Gaussian and Bessel J0
#: to the 12 sinusoids: 12 of its 15 names (80 %) are sinusoidal, the share of sinusoidal units
#: the article reports among those selected ("as many as 80 percent", refs. [24, 25]).
CANDIDATE_POOLS: dict[str, tuple[str, ...]] = {
    "variable": ("sigmoid", "gaussian", "j0", *_SINUSOIDS),
    "sinusoidal": _SINUSOIDS,
    "sigmoidal": ("sigmoid",),
}


def activation_code(name: str) -> tuple[int, float]:
    """Parse an activation name into (kind code, frequency); ValueError names a bad one."""
    if name in ("sigmoid", "gaussian", "j0"):
        return _KIND_BY_NAME[name], 1.0
    match = _SINUSOID.match(name)
    if match is None:
        raise ValueError(
            f"unknown activation {name!r}: use 'sigmoid', 'gaussian', 'j0', 'sin<f>' or 'cos<f>' (f > 0)"
        )
    frequency = 1.0 if match.group(2) is None else float(match.group(2))
    if frequency <= 0.0:
        raise ValueError(f"activation {name!r}: the frequency must be > 0")
    return _KIND_BY_NAME[match.group(1)], frequency


def resolve_menu(activations: str | Sequence[str]) -> tuple[str, ...]:
    """The menu of activation names meant by a pool name or an explicit list (validated)."""
    if isinstance(activations, str):
        if activations not in CANDIDATE_POOLS:
            raise ValueError(
                f"unknown activation pool {activations!r}: use one of {sorted(CANDIDATE_POOLS)} or a list"
            )
        return CANDIDATE_POOLS[activations]
    menu = tuple(activations)
    if not menu:
        raise ValueError("activations: the explicit list is empty")
    for name in menu:
        if not isinstance(name, str):
            raise ValueError(f"activations: {name!r} is not an activation name")
        activation_code(name)
    return menu


def candidate_activations(menu: Sequence[str], n_candidates: int, rng: np.random.Generator) -> list[str]:
    """The activation of each of ``n_candidates`` slots for one unit: a random subset of the menu
    if it is long enough, otherwise the menu repeated in order."""
    if n_candidates < 1:
        raise ValueError(f"n_candidates must be >= 1, got {n_candidates}")
    if len(menu) >= n_candidates:
        return [menu[i] for i in rng.choice(len(menu), size=n_candidates, replace=False)]
    return [menu[c % len(menu)] for c in range(n_candidates)]


def pool_codes(names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Kind codes (int64) and frequencies (float64) of a list of activation names."""
    codes = [activation_code(name) for name in names]
    return (
        np.array([c[0] for c in codes], dtype=np.int64),
        np.array([c[1] for c in codes], dtype=np.float64),
    )


@numba.njit(cache=True)
def activate(kind: int, frequency: float, s: float) -> tuple[float, float]:
    """Value g(s) and derivative g'(s) of one activation at net input s."""
    if kind == SIGMOID:
        if s < -40.0:
            return -0.5, 0.0
        value = 1.0 / (1.0 + math.exp(-s)) - 0.5
        return value, 0.25 - value * value
    if kind == GAUSSIAN:
        value = math.exp(-0.5 * s * s)
        return value, -s * value
    if kind == BESSEL_J0:
        j0, j1 = bessel_j0_j1(s)
        return j0, -j1
    fs = frequency * s
    if kind == SINE:
        return math.sin(fs), frequency * math.cos(fs)
    return math.cos(fs), -frequency * math.sin(fs)


@numba.njit(cache=True)
def activate_array(kind: int, frequency: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise :func:`activate` over an array of net inputs: (values, derivatives)."""
    values = np.empty_like(s)
    slopes = np.empty_like(s)
    for k in range(s.shape[0]):
        values[k], slopes[k] = activate(kind, frequency, s[k])
    return values, slopes


def activate_columns(
    nets: np.ndarray, kinds: np.ndarray, frequencies: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Values and derivatives of column c of ``nets`` (N, n_c) under activation c of the pool."""
    values = np.empty_like(nets)
    slopes = np.empty_like(nets)
    for c in range(nets.shape[1]):
        values[:, c], slopes[:, c] = activate_array(
            int(kinds[c]), float(frequencies[c]), np.ascontiguousarray(nets[:, c])
        )
    return values, slopes
