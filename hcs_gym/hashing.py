"""Counter-based random numbers from the SplitMix64 hash (Steele, Lea & Flood 2014).

A draw is a pure function of a key and a counter, so every car of a vector env gets the same numbers
as a single env with its seed, serial or threaded, and nothing has to be carried between episodes.
:func:`splitmix64` is written once and serves both sides: called as it is, it hashes numpy uint64
arrays element-wise (the scripted drivers' motor noise); compiled (:func:`mix64`), it runs inside the
env's kernels (random roads, :func:`episode_seed`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

GOLDEN_GAMMA = np.uint64(0x9E3779B97F4A7C15)
"""SplitMix64's Weyl-sequence increment (2^64 / golden ratio, odd)."""
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_SEED_MASK = np.uint64(0x7FFFFFFFFFFFFFFF)
UNIT_SCALE = 1.0 / 9007199254740992.0
"""2^-53: the top 53 bits of a hash times this are a uniform draw in [0, 1)."""


def splitmix64(z: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser, a bijective 64-bit hash: element-wise on uint64 arrays (or one uint64)."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


mix64 = nb.njit(cache=True, inline="always")(splitmix64)
""":func:`splitmix64` compiled, for the kernels."""


def unit_floats(hashes: np.ndarray) -> np.ndarray:
    """Uniform draws in [0, 1) from uint64 hashes (their top 53 bits), element-wise."""
    return (hashes >> np.uint64(11)).astype(np.float64) * UNIT_SCALE


@nb.njit(cache=True, inline="always")
def uniform(state: np.uint64) -> tuple:
    """Next SplitMix64 draw: returns (new_state, u in [0, 1))."""
    state = state + GOLDEN_GAMMA
    return state, float(mix64(state) >> np.uint64(11)) * UNIT_SCALE


@nb.njit(cache=True, inline="always")
def episode_seed(key: int, episode: int) -> int:
    """Seed of the road of episode ``episode`` of a car whose reset seed drew ``key`` (63-bit ints)."""
    mixed = mix64(np.uint64(key) ^ mix64(np.uint64(episode) * GOLDEN_GAMMA + np.uint64(1)))
    return np.int64(mixed & _SEED_MASK)
