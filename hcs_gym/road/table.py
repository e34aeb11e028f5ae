"""The segment table: how the compiled kernels read a road.

One row per piece (columns ``T_*``): a virtual straight of ``LEAD_LENGTH_M`` before the start, the
road's segments (arcs cut into pieces of at most 90 degrees, so one ``atan2`` measures the angle along
a piece unambiguously), and a virtual final straight of ``TAIL_LENGTH_M`` ("the median continues
straight"). Arc rows also hold their centre and the rotation by the preview spacing, so preview
points advance along an arc without a sin/cos per point.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba as nb
import numpy as np

from hcs_gym.kernel_cache import sources_fingerprint
from hcs_gym.layout import PREVIEW_SPACING_M
from hcs_gym.limits import MAX_TABLE_ROWS, check_count

LEAD_LENGTH_M = 1.0e3
"""Virtual straight before the start, m (cars that roll back past s = 0 stay on the table)."""
TAIL_LENGTH_M = 1.0e9
"""Virtual straight after the end, m: "the median continues straight"."""
MAX_PIECE_SWEEP_RAD = 0.5 * math.pi
"""Largest angle an arc piece turns through, rad."""

(T_S0, T_X0, T_Y0, T_PSI0, T_COS0, T_SIN0, T_KAPPA, T_LENGTH, T_CX, T_CY, T_COS_STEP, T_SIN_STEP) = range(12)
N_TABLE_COLUMNS = 12
"""Columns: start arc length m, start x m, y m, heading rad, its cos and sin, curvature 1/m, length m,
arc centre x m, y m (0 on straights), cos and sin of the turn over one preview spacing."""


@nb.njit(cache=True, inline="always")
def write_row(
    table: np.ndarray, row: int, s0: float, x0: float, y0: float, psi0: float, kappa: float, length: float
) -> tuple:
    """Fill one table row; return the piece's end pose (x1, y1, psi1)."""
    c0 = math.cos(psi0)
    s0_ = math.sin(psi0)
    table[row, T_S0] = s0
    table[row, T_X0] = x0
    table[row, T_Y0] = y0
    table[row, T_PSI0] = psi0
    table[row, T_COS0] = c0
    table[row, T_SIN0] = s0_
    table[row, T_KAPPA] = kappa
    table[row, T_LENGTH] = length
    if kappa == 0.0:
        table[row, T_CX] = 0.0
        table[row, T_CY] = 0.0
        table[row, T_COS_STEP] = 1.0
        table[row, T_SIN_STEP] = 0.0
        return x0 + length * c0, y0 + length * s0_, psi0
    cx = x0 - s0_ / kappa
    cy = y0 + c0 / kappa
    table[row, T_CX] = cx
    table[row, T_CY] = cy
    table[row, T_COS_STEP] = math.cos(kappa * PREVIEW_SPACING_M)
    table[row, T_SIN_STEP] = math.sin(kappa * PREVIEW_SPACING_M)
    psi1 = psi0 + kappa * length
    return cx + math.sin(psi1) / kappa, cy - math.cos(psi1) / kappa, psi1


@nb.njit(cache=True, inline="always")
def write_lead(table: np.ndarray, row: int, x: float, y: float, psi: float) -> None:
    """Write the virtual lead straight that ends at the start pose (x, y, psi)."""
    write_row(
        table,
        row,
        -LEAD_LENGTH_M,
        x - LEAD_LENGTH_M * math.cos(psi),
        y - LEAD_LENGTH_M * math.sin(psi),
        psi,
        0.0,
        LEAD_LENGTH_M,
    )


@nb.njit(cache=True, inline="always")
def write_segment(
    table: np.ndarray, row: int, s: float, x: float, y: float, psi: float, kappa: float, length: float
) -> tuple:
    """Write one segment as pieces of at most MAX_PIECE_SWEEP_RAD; return (row, s, x, y, psi) after it."""
    n_pieces = 1 if kappa == 0.0 else max(1, math.ceil(abs(kappa) * length / MAX_PIECE_SWEEP_RAD - 1e-9))
    piece = length / n_pieces
    for _ in range(n_pieces):
        x, y, psi = write_row(table, row, s, x, y, psi, kappa, piece)
        s += piece
        row += 1
    return row, s, x, y, psi


def _compile(stamp: int) -> Callable[..., int]:
    """The cached table builder, its cache entry tied to the sources it inlines
    (:mod:`hcs_gym.kernel_cache`)."""

    @nb.njit(cache=True)
    def build_table(
        table: np.ndarray, begin: int, start_pose: np.ndarray, lengths: np.ndarray, kappas: np.ndarray
    ) -> int:
        """Write the rows of a road (lead, pieces, tail) from row ``begin``; return the number of rows."""
        if stamp < 0:  # never true: ties the cache entry to the inlined sources
            return -1
        x, y, psi = start_pose[0], start_pose[1], start_pose[2]
        write_lead(table, begin, x, y, psi)
        row = begin + 1
        s = 0.0
        for k in range(lengths.shape[0]):
            row, s, x, y, psi = write_segment(table, row, s, x, y, psi, kappas[k], lengths[k])
        write_row(table, row, s, x, y, psi, 0.0, TAIL_LENGTH_M)
        return row + 1 - begin

    return build_table


build_table = _compile(sources_fingerprint(__name__))


def table_rows(lengths: np.ndarray, kappas: np.ndarray) -> int:
    """Rows :func:`build_table` writes for these segments; ValueError beyond
    :data:`hcs_gym.limits.MAX_TABLE_ROWS` (counted in float64, so no count overflows)."""
    sweeps = np.abs(kappas) * lengths / MAX_PIECE_SWEEP_RAD - 1e-9
    pieces = float(np.where(kappas == 0.0, 1.0, np.maximum(1.0, np.ceil(sweeps))).sum())
    what = "a road's segment-table rows (one per straight, one per 90 degrees of arc)"
    check_count(pieces + 2, what, MAX_TABLE_ROWS)
    return int(pieces) + 2
