"""Random roads generated in compiled code, so a vector env can autoreset thousands of cars at once.

:func:`generate_random_rows` writes a road's segment-table rows straight from a seed and the packed
generator parameters (indices ``G_*``, see :class:`hcs_gym.road.random_road.RandomRoadConfig`); the
draws are SplitMix64's (:mod:`hcs_gym.hashing`), identical in every env, serial or parallel.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba as nb
import numpy as np

from hcs_gym.hashing import uniform
from hcs_gym.kernel_cache import sources_fingerprint
from hcs_gym.road.table import TAIL_LENGTH_M, write_lead, write_row, write_segment

(G_LENGTH, G_WIDTH, G_R_MIN, G_R_MAX, G_A_MIN, G_A_MAX, G_L_MIN, G_L_MAX, G_LEAD_IN) = range(9)
"""Indices of the packed parameters: length m, width m, radius range m, turn angle range rad, straight range
m, lead-in m."""


def _compile(stamp: int) -> Callable[..., int]:
    """The cached generator, its cache entry tied to the sources it inlines (:mod:`hcs_gym.kernel_cache`)."""

    @nb.njit(cache=True)
    def generate_random_rows(table: np.ndarray, begin: int, seed: int, g: np.ndarray) -> int:
        """Write a random road's rows from ``begin``; return the number of rows (see RandomRoadConfig).

        Alternating arcs and straights after a straight lead-in; radius log-uniform, turn angle uniform,
        turn direction a fair coin flipped when it would take the heading beyond +-90 degrees of the
        start heading (so x increases along the road and it never crosses itself); the last segment is
        cut so the road is exactly ``length_m`` long.
        """
        if stamp < 0:  # never true: ties the cache entry to the inlined sources
            return -1
        state = np.uint64(seed)
        length = g[G_LENGTH]
        x, y, psi, s = 0.0, 0.0, 0.0, 0.0
        write_lead(table, begin, x, y, psi)
        row = begin + 1
        lead = min(g[G_LEAD_IN], length)
        if lead > 0.0:
            row, s, x, y, psi = write_segment(table, row, s, x, y, psi, 0.0, lead)
        log_ratio = math.log(g[G_R_MAX] / g[G_R_MIN])
        while s < length:
            state, u_radius = uniform(state)
            state, u_angle = uniform(state)
            state, u_side = uniform(state)
            radius = g[G_R_MIN] * math.exp(log_ratio * u_radius)
            angle = g[G_A_MIN] + (g[G_A_MAX] - g[G_A_MIN]) * u_angle
            side = 1.0 if u_side < 0.5 else -1.0
            if abs(psi + side * angle) > 0.5 * math.pi:
                side = -side
            row, s, x, y, psi = write_segment(
                table, row, s, x, y, psi, side / radius, min(radius * angle, length - s)
            )
            if s >= length:
                break
            state, u_straight = uniform(state)
            straight = g[G_L_MIN] + (g[G_L_MAX] - g[G_L_MIN]) * u_straight
            row, s, x, y, psi = write_segment(table, row, s, x, y, psi, 0.0, min(straight, length - s))
        write_row(table, row, s, x, y, psi, 0.0, TAIL_LENGTH_M)
        return row + 1 - begin

    return generate_random_rows


generate_random_rows = _compile(sources_fingerprint(__name__))
