"""The :class:`Road`: an immutable chain of straights and arcs, its spec, and geometry queries.

A road is a start pose (x_m, y_m, psi_rad) and a list of segments ``(length_m, curvature_per_m)``
(curvature 0 = straight, > 0 = turning left); it is parameterised by the arc length ``s`` of its
median, from 0 at the start to ``length_m`` at the end. Before the start and past the end the median
continues straight along the first / final heading (so preview points past the road's end lie on that
straight). Its segment table (:mod:`hcs_gym.road.table`) is what the compiled kernels read.

Bounds (:mod:`hcs_gym.limits`), checked before the table is allocated: at most 100 km long, at most
100,000 segments and 200,002 table rows.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from hcs_gym.layout import N_PREVIEW
from hcs_gym.limits import MAX_ROAD_SEGMENTS, check_count, check_length_m, check_memory
from hcs_gym.road.projection import evaluate_rows, nearest_rows, preview_into, project_many
from hcs_gym.road.table import N_TABLE_COLUMNS, T_KAPPA, T_S0, build_table, table_rows

ROAD_SPEC_VERSION = 1
"""``format_version`` of :attr:`Road.spec`."""


class Projection(NamedTuple):
    """Where poses lie relative to the median: arc length, offset (+ left), heading error (+ ccw)."""

    arc_length_m: np.ndarray
    lateral_offset_m: np.ndarray
    heading_error_rad: np.ndarray


class Road:
    """An immutable road: start pose, segments (length_m, curvature_per_m), width.

    ``Road.from_spec(road.spec)`` rebuilds it exactly (the spec is JSON-serialisable).
    """

    __slots__ = ("_curvatures", "_length", "_lengths", "_source", "_start", "_table", "_width")

    def __init__(
        self,
        lengths_m: Sequence[float] | np.ndarray,
        curvatures_per_m: Sequence[float] | np.ndarray,
        width_m: float,
        start_pose: Sequence[float] = (0.0, 0.0, 0.0),
        source: Mapping[str, Any] | None = None,
    ) -> None:
        lengths = np.array(lengths_m, dtype=np.float64).reshape(-1)
        kappas = np.array(curvatures_per_m, dtype=np.float64).reshape(-1)
        start = np.array(start_pose, dtype=np.float64).reshape(-1)
        if lengths.size == 0 or lengths.shape != kappas.shape:
            raise ValueError(
                f"a road needs >= 1 segment and as many curvatures as lengths, got {lengths.size} lengths "
                f"and {kappas.size} curvatures"
            )
        if not (np.isfinite(lengths).all() and (lengths > 0.0).all()):
            raise ValueError(
                f"road segment lengths must be finite and > 0, got {lengths[~(lengths > 0)][:3]}"
            )
        check_count(lengths.size, "a road's number of segments", MAX_ROAD_SEGMENTS)
        check_length_m(float(lengths.sum()), "road length (the sum of its segment lengths)")
        if not np.isfinite(kappas).all():
            raise ValueError("road segment curvatures must be finite")
        width = float(width_m)
        if not (math.isfinite(width) and width > 0.0):
            raise ValueError(f"road width_m must be finite and > 0, got {width_m!r}")
        tight = np.flatnonzero(np.abs(kappas) * 0.5 * width >= 1.0)
        if tight.size:
            k = int(tight[0])
            raise ValueError(
                f"road segment {k} has radius {1.0 / abs(kappas[k]):.3g} m, not more than half the road "
                f"width ({0.5 * width:.3g} m): its inner edge would fold"
            )
        if start.shape != (3,) or not np.isfinite(start).all():
            raise ValueError(
                f"road start_pose must be 3 finite numbers (x_m, y_m, psi_rad), got {start_pose!r}"
            )
        table = np.empty((table_rows(lengths, kappas), N_TABLE_COLUMNS))
        build_table(table, 0, start, lengths, kappas)
        for array in (lengths, kappas, start, table):
            array.flags.writeable = False
        self._lengths, self._curvatures, self._start, self._table = lengths, kappas, start, table
        self._width = width
        self._length = float(table[-1, T_S0])
        self._source = dict(source) if source is not None else None

    # -- description ---------------------------------------------------------------------------
    @property
    def length_m(self) -> float:
        """Arc length of the median from start to end."""
        return self._length

    @property
    def width_m(self) -> float:
        """Full width; the car is off the road when |lateral offset| > width_m / 2."""
        return self._width

    @property
    def start_pose(self) -> np.ndarray:
        """(x_m, y_m, psi_rad) of the median's start."""
        return self._start

    @property
    def segment_lengths_m(self) -> np.ndarray:
        return self._lengths

    @property
    def segment_curvatures_per_m(self) -> np.ndarray:
        return self._curvatures

    @property
    def table(self) -> np.ndarray:
        """The read-only segment table the kernels use (rows: lead, pieces, tail; columns ``T_*``)."""
        return self._table

    @property
    def spec(self) -> dict[str, Any]:
        """JSON-serialisable description; ``Road.from_spec(spec)`` rebuilds this road exactly."""
        return {
            "format_version": ROAD_SPEC_VERSION,
            "width_m": self._width,
            "start_pose": self._start.tolist(),
            "segments": np.column_stack([self._lengths, self._curvatures]).tolist(),
            "source": self._source,
        }

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> Road:
        """Rebuild a road from :attr:`spec` (ValueError naming what is missing or wrong)."""
        if not isinstance(spec, Mapping):
            raise ValueError(f"a road spec must be a mapping, got {type(spec).__name__}")
        version = spec.get("format_version")
        if version != ROAD_SPEC_VERSION:
            raise ValueError(f"road spec format_version must be {ROAD_SPEC_VERSION}, got {version!r}")
        missing = [k for k in ("width_m", "start_pose", "segments") if k not in spec]
        if missing:
            raise ValueError(f"road spec lacks {missing}")
        segments = _spec_segments(spec["segments"])
        return cls(segments[:, 0], segments[:, 1], spec["width_m"], spec["start_pose"], spec.get("source"))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Road):
            return NotImplemented
        return (
            self._width == other._width
            and np.array_equal(self._start, other._start)
            and np.array_equal(self._lengths, other._lengths)
            and np.array_equal(self._curvatures, other._curvatures)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        kind = (self._source or {}).get("generator", "custom")
        return f"Road({kind}, {self._length:.1f} m, {self._lengths.size} segments, {self._width:g} m wide)"

    # -- geometry ------------------------------------------------------------------------------
    def _rows_of(self, arc_length_m: np.ndarray) -> np.ndarray:
        rows = np.searchsorted(self._table[:, T_S0], arc_length_m, side="right") - 1
        return np.clip(rows, 0, self._table.shape[0] - 1)

    def point_at(self, arc_length_m: np.ndarray | float) -> np.ndarray:
        """World (x_m, y_m) of the median at arc lengths (any shape; result has a trailing 2)."""
        s = np.asarray(arc_length_m, dtype=np.float64)
        out = np.empty((s.size, 3))
        evaluate_rows(self._table, self._rows_of(s.ravel()), s.ravel(), out)
        return out[:, :2].reshape(*s.shape, 2)

    def heading_at(self, arc_length_m: np.ndarray | float) -> np.ndarray:
        """Heading (rad, counter-clockwise from +x, not wrapped) of the median at arc lengths."""
        s = np.asarray(arc_length_m, dtype=np.float64)
        out = np.empty((s.size, 3))
        evaluate_rows(self._table, self._rows_of(s.ravel()), s.ravel(), out)
        return out[:, 2].reshape(s.shape)

    def curvature_at(self, arc_length_m: np.ndarray | float) -> np.ndarray:
        """Curvature (1/m, + left) of the median at arc lengths."""
        s = np.asarray(arc_length_m, dtype=np.float64)
        return self._table[self._rows_of(s.ravel()), T_KAPPA].reshape(s.shape)

    def median_xy(self, spacing_m: float = 1.0) -> np.ndarray:
        """(M, 2) world points of the median from start to end, ``spacing_m`` apart (end included)."""
        if not (math.isfinite(spacing_m) and spacing_m > 0.0):
            raise ValueError(f"median_xy spacing_m must be > 0, got {spacing_m!r}")
        points = self._length / spacing_m + 2  # each point: s, its row, a 3-vector of output and a copy
        check_memory(points * 8 * 8, f"median_xy spacing_m={spacing_m!r}", f"the points of {self!r}")
        s = np.arange(0.0, self._length, spacing_m)
        return self.point_at(np.append(s, self._length))

    def project(self, poses: np.ndarray, arc_length_hint_m: np.ndarray | float | None = None) -> Projection:
        """Project world poses (N, 3) or (3,) onto the median.

        With ``arc_length_hint_m`` (the previous arc length) the search starts there and walks to the
        neighbouring pieces - what the env does every step; without it every piece is examined and
        the nearest is refined the same way.
        """
        p = np.asarray(poses, dtype=np.float64)
        single = p.ndim == 1
        p = np.atleast_2d(p)
        if p.shape[1] != 3:
            raise ValueError(f"poses must have shape (N, 3) or (3,), got {np.shape(poses)}")
        if arc_length_hint_m is None:
            start_rows = nearest_rows(self._table, p)
        else:
            hint = np.broadcast_to(np.asarray(arc_length_hint_m, dtype=np.float64), (p.shape[0],))
            start_rows = self._rows_of(hint)
        out = np.empty((p.shape[0], 3))
        project_many(self._table, start_rows, p, out)
        result = Projection(out[:, 0], out[:, 1], out[:, 2])
        return Projection(*(float(a[0]) for a in result)) if single else result

    def preview_points(
        self, poses: np.ndarray, arc_length_hint_m: np.ndarray | float | None = None
    ) -> np.ndarray:
        """(N, 15, 2) body-frame (x forward, y left) median points 100/15 ... 100 m ahead of each pose's
        projection onto the median (``arc_length_hint_m`` as in :meth:`project`)."""
        p = np.atleast_2d(np.asarray(poses, dtype=np.float64))
        s = np.atleast_1d(self.project(p, arc_length_hint_m).arc_length_m)
        out = np.empty((p.shape[0], 2 * N_PREVIEW))
        rows = self._rows_of(s)
        for i in range(p.shape[0]):
            preview_into(
                self._table, 0, self._table.shape[0], int(rows[i]), s[i], p[i, 0], p[i, 1],
                math.cos(p[i, 2]), math.sin(p[i, 2]), out, i, 0,
            )  # fmt: skip
        return np.stack([out[:, :N_PREVIEW], out[:, N_PREVIEW:]], axis=-1)


_SEGMENT_FIELDS = ("length_m", "curvature_per_m")


def _spec_segments(value: Any) -> np.ndarray:
    """A road spec's ``segments`` ``[[length_m, curvature_per_m], ...]`` as an (n, 2) float64 array;
    ValueError naming the segment and the field that is not a number."""
    shape_error = ValueError(
        f"road spec segments must be [[length_m, curvature_per_m], ...], got {value!r:.80}"
    )
    if isinstance(value, np.ndarray):
        if value.ndim != 2 or value.shape[1] != 2:
            raise ValueError(
                f"road spec segments must be [[length_m, curvature_per_m], ...], got shape {value.shape}"
            )
        value = value.tolist()
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise shape_error
    check_count(len(value), "a road's number of segments", MAX_ROAD_SEGMENTS)
    for index, segment in enumerate(value):
        if (
            isinstance(segment, str | bytes)
            or not isinstance(segment, Sequence | np.ndarray)
            or len(segment) != 2
        ):
            raise ValueError(
                f"road spec segment {index} must be [length_m, curvature_per_m], got {segment!r:.80}"
            )
        for field, number in zip(_SEGMENT_FIELDS, segment, strict=True):
            if isinstance(number, bool) or not isinstance(number, numbers.Real):
                raise ValueError(f"road spec segment {index} {field!r}: {number!r:.80} is not a number")
    return np.array(value, dtype=np.float64).reshape(-1, 2)
