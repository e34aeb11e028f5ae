"""Projection of poses onto a road's median, and the preview points ahead of them (compiled kernels).

Projection (:func:`locate`) searches from the car's previous piece to its neighbours - O(1) per step,
never a scan of the road; preview points (:func:`preview_into`) walk the pieces ahead, rotating a
radius vector by the fixed preview spacing instead of calling sin/cos per point. The env's kernels
inline both; :class:`~hcs_gym.road.geometry.Road` calls them through :func:`evaluate_rows`,
:func:`nearest_rows`, :func:`project_many` and :func:`preview_into`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba as nb
import numpy as np

from hcs_gym.kernel_cache import sources_fingerprint
from hcs_gym.layout import N_PREVIEW, PREVIEW_SPACING_M
from hcs_gym.road.table import (
    T_COS0,
    T_COS_STEP,
    T_CX,
    T_CY,
    T_KAPPA,
    T_LENGTH,
    T_PSI0,
    T_S0,
    T_SIN0,
    T_SIN_STEP,
    T_X0,
    T_Y0,
)


@nb.njit(cache=True, inline="always")
def _project_on_row(table: np.ndarray, row: int, x: float, y: float) -> tuple:
    """(distance along the piece from its start, lateral offset + left) of point (x, y)."""
    kappa = table[row, T_KAPPA]
    if kappa == 0.0:
        dx = x - table[row, T_X0]
        dy = y - table[row, T_Y0]
        c0 = table[row, T_COS0]
        s0 = table[row, T_SIN0]
        return dx * c0 + dy * s0, dy * c0 - dx * s0
    vx = x - table[row, T_CX]
    vy = y - table[row, T_CY]
    r0x = table[row, T_SIN0] / kappa  # start radius vector (start point - centre)
    r0y = -table[row, T_COS0] / kappa
    angle = math.atan2(r0x * vy - r0y * vx, r0x * vx + r0y * vy)
    dist = math.sqrt(vx * vx + vy * vy)
    return angle / kappa, 1.0 / kappa - dist if kappa > 0.0 else 1.0 / kappa + dist


@nb.njit(cache=True, inline="always")
def locate(table: np.ndarray, begin: int, count: int, seg: int, x: float, y: float) -> tuple:
    """Projection of (x, y) searched from piece ``seg`` (relative to ``begin``) to its neighbours.

    Returns ``(seg, arc_length_m, lateral_offset_m, median_heading_rad)``. Walks forward while the
    point lies beyond the piece's end, else backward while it lies before its start; each step is
    one neighbour, so the cost is O(pieces crossed since the last call).
    """
    row = begin + seg
    d, offset = _project_on_row(table, row, x, y)
    moved = False
    while d > table[row, T_LENGTH] and seg < count - 1:
        seg += 1
        row += 1
        d, offset = _project_on_row(table, row, x, y)
        moved = True
    if not moved:
        while d < 0.0 and seg > 0:
            seg -= 1
            row -= 1
            d, offset = _project_on_row(table, row, x, y)
            if d > table[row, T_LENGTH]:  # between two pieces' normals (far on a bend's inside)
                d = table[row, T_LENGTH]
                break
    return seg, table[row, T_S0] + d, offset, table[row, T_PSI0] + table[row, T_KAPPA] * d


@nb.njit(cache=True, inline="always")
def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


def _compile(stamp: int) -> tuple[Callable[..., None], ...]:
    """The kernels Python calls, their cache entries tied to the sources they inline
    (:mod:`hcs_gym.kernel_cache`)."""

    @nb.njit(cache=True, inline="always")
    def preview_into(
        table: np.ndarray,
        begin: int,
        count: int,
        seg: int,
        s: float,
        x: float,
        y: float,
        cos_psi: float,
        sin_psi: float,
        out: np.ndarray,
        i: int,
        offset: int,
    ) -> None:
        """Write the 15 preview points' body-frame x to ``out[i, offset:offset+15]`` and y after them.

        ``(seg, s)`` must be the projection of (x, y) that :func:`locate` returned.

        Points at arc lengths s + j * 100/15 (j = 1..15) on the median, walking forward from piece ``seg``;
        within a piece the next point is the previous one advanced by the spacing (a straight step or a
        rotation by the precomputed angle kappa * spacing), so sin/cos run only when a piece is entered.
        """
        if stamp < 0:  # never true: ties the cache entry to the inlined sources
            return
        k = seg
        row = begin + k
        seg_end = table[row, T_S0] + table[row, T_LENGTH]
        fresh = True
        kappa = px = py = qx = qy = cx = cy = step_c = step_s = 0.0
        for j in range(N_PREVIEW):
            sj = s + (j + 1) * PREVIEW_SPACING_M
            while sj > seg_end and k < count - 1:
                k += 1
                row += 1
                seg_end = table[row, T_S0] + table[row, T_LENGTH]
                fresh = True
            if fresh:
                kappa = table[row, T_KAPPA]
                d = sj - table[row, T_S0]
                if kappa == 0.0:
                    step_c = PREVIEW_SPACING_M * table[row, T_COS0]
                    step_s = PREVIEW_SPACING_M * table[row, T_SIN0]
                    px = table[row, T_X0] + d * table[row, T_COS0]
                    py = table[row, T_Y0] + d * table[row, T_SIN0]
                else:
                    cx = table[row, T_CX]
                    cy = table[row, T_CY]
                    step_c = table[row, T_COS_STEP]
                    step_s = table[row, T_SIN_STEP]
                    vx = x - cx
                    vy = y - cy
                    dist = math.sqrt(vx * vx + vy * vy)
                    if j == 0 and k == seg and dist > 1e-9:
                        # the car's own arc: its projection is the radial one, q = v R / |v|; the first
                        # point is that radius vector turned by kappa * spacing - no sin/cos needed
                        scale = 1.0 / (abs(kappa) * dist)
                        qx = (vx * step_c - vy * step_s) * scale
                        qy = (vx * step_s + vy * step_c) * scale
                    else:
                        psi = table[row, T_PSI0] + kappa * d
                        qx = math.sin(psi) / kappa
                        qy = -math.cos(psi) / kappa
                    px = cx + qx
                    py = cy + qy
                fresh = False
            elif kappa == 0.0:
                px += step_c
                py += step_s
            else:
                qx, qy = qx * step_c - qy * step_s, qx * step_s + qy * step_c
                px = cx + qx
                py = cy + qy
            ex = px - x
            ey = py - y
            out[i, offset + j] = cos_psi * ex + sin_psi * ey
            out[i, offset + N_PREVIEW + j] = cos_psi * ey - sin_psi * ex

    @nb.njit(cache=True)
    def evaluate_rows(table: np.ndarray, rows: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
        """Median (x_m, y_m, psi_rad) at arc lengths ``s`` on pieces ``rows``, written to ``out``."""
        if stamp < 0:
            return
        for i in range(s.shape[0]):
            row = rows[i]
            d = s[i] - table[row, T_S0]
            kappa = table[row, T_KAPPA]
            if kappa == 0.0:
                out[i, 0] = table[row, T_X0] + d * table[row, T_COS0]
                out[i, 1] = table[row, T_Y0] + d * table[row, T_SIN0]
                out[i, 2] = table[row, T_PSI0]
            else:
                psi = table[row, T_PSI0] + kappa * d
                out[i, 0] = table[row, T_CX] + math.sin(psi) / kappa
                out[i, 1] = table[row, T_CY] - math.cos(psi) / kappa
                out[i, 2] = psi

    @nb.njit(cache=True)
    def nearest_rows(table: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """For each pose, the real piece (not lead/tail) nearest to it - a full scan, for cold starts."""
        n_rows = table.shape[0]
        if stamp < 0:
            return np.zeros(0, dtype=np.int64)
        rows = np.empty(poses.shape[0], dtype=np.int64)
        for i in range(poses.shape[0]):
            best = math.inf
            best_row = 1
            for row in range(1, n_rows - 1):
                d, offset = _project_on_row(table, row, poses[i, 0], poses[i, 1])
                along = max(d - table[row, T_LENGTH], 0.0) + max(-d, 0.0)
                dist = math.hypot(along, offset)
                if dist < best:
                    best = dist
                    best_row = row
            rows[i] = best_row
        return rows

    @nb.njit(cache=True)
    def project_many(table: np.ndarray, rows: np.ndarray, poses: np.ndarray, out: np.ndarray) -> None:
        """(arc length, lateral offset, heading error) of each pose, searched from ``rows``, into ``out``."""
        if stamp < 0:
            return
        for i in range(poses.shape[0]):
            _, s, offset, heading = locate(table, 0, table.shape[0], rows[i], poses[i, 0], poses[i, 1])
            out[i, 0] = s
            out[i, 1] = offset
            out[i, 2] = wrap_angle(poses[i, 2] - heading)

    return preview_into, evaluate_rows, nearest_rows, project_many


preview_into, evaluate_rows, nearest_rows, project_many = _compile(sources_fingerprint(__name__))
