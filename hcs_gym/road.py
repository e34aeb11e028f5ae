"""Road geometry: tangent-continuous chains of straight segments and circular arcs.

A :class:`Road` is a start pose (x_m, y_m, psi_rad) and a list of segments ``(length_m,
curvature_per_m)`` (curvature 0 = straight, > 0 = turning left); it is parameterised by the arc length
``s`` of its median, from 0 at the start to ``length_m`` at the end. Before the start and past the end
the median continues straight along the first / final heading (so preview points past the
road's end lie on that straight).

The compiled kernels read a road as a *segment table*: one row per piece (columns ``T_*``), a
virtual straight of ``LEAD_LENGTH_M`` before the start, the segments (arcs cut into pieces of at most
90 degrees, so one ``atan2`` measures the angle along a piece unambiguously), and a virtual final
straight. Projection (:func:`locate`) searches from the car's previous piece - O(1) per step, never a
scan of the road; preview points (:func:`preview_into`) walk the pieces ahead, rotating a radius
vector by the fixed preview spacing instead of calling sin/cos per point.

Generators: :func:`random_road` (seeded, about 2 km by default), :func:`s_curve` (Fig. 9's
stability profiles) and :func:`from_highway_env` (highway-env lanes or an env's road network, e.g.
the track of ``racetrack-v1``). :func:`resolve_road` turns an env's ``road`` argument or reset option
into a Road.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import numba as nb
import numpy as np

ROAD_SPEC_VERSION = 1
N_PREVIEW = 15
PREVIEW_HORIZON_M = 100.0
PREVIEW_SPACING_M = PREVIEW_HORIZON_M / N_PREVIEW
LEAD_LENGTH_M = 1.0e3  # virtual straight before the start (cars that roll back past s = 0)
TAIL_LENGTH_M = 1.0e9  # virtual straight after the end: "the median continues straight"
MAX_PIECE_SWEEP_RAD = 0.5 * math.pi

# segment-table columns
(T_S0, T_X0, T_Y0, T_PSI0, T_COS0, T_SIN0, T_KAPPA, T_LENGTH, T_CX, T_CY, T_COS_STEP, T_SIN_STEP) = range(12)
N_TABLE_COLUMNS = 12

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_SEED_MASK = np.uint64(0x7FFFFFFFFFFFFFFF)


# --- counter-based random numbers (identical in every env, serial or parallel) ------------------
@nb.njit(cache=True, inline="always")
def _mix64(z: np.uint64) -> np.uint64:
    """SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit hash."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True, inline="always")
def _uniform(state: np.uint64) -> tuple:
    """Next SplitMix64 draw: returns (new_state, u in [0, 1))."""
    state = state + _GOLDEN
    return state, float(_mix64(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(cache=True, inline="always")
def episode_seed(key: int, episode: int) -> int:
    """Seed of the road of episode ``episode`` of a car whose reset seed drew ``key`` (63-bit ints)."""
    mixed = _mix64(np.uint64(key) ^ _mix64(np.uint64(episode) * _GOLDEN + np.uint64(1)))
    return np.int64(mixed & _SEED_MASK)


# --- segment table --------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def _write_row(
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
def _write_lead(table: np.ndarray, row: int, x: float, y: float, psi: float) -> None:
    _write_row(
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
def _write_segment(
    table: np.ndarray, row: int, s: float, x: float, y: float, psi: float, kappa: float, length: float
) -> tuple:
    """Write one segment as pieces of at most MAX_PIECE_SWEEP_RAD; return (row, s, x, y, psi) after it."""
    n_pieces = 1 if kappa == 0.0 else max(1, math.ceil(abs(kappa) * length / MAX_PIECE_SWEEP_RAD - 1e-9))
    piece = length / n_pieces
    for _ in range(n_pieces):
        x, y, psi = _write_row(table, row, s, x, y, psi, kappa, piece)
        s += piece
        row += 1
    return row, s, x, y, psi


@nb.njit(cache=True)
def build_table(
    table: np.ndarray, begin: int, start_pose: np.ndarray, lengths: np.ndarray, kappas: np.ndarray
) -> int:
    """Write the rows of a road (lead, pieces, tail) from row ``begin``; return the number of rows."""
    x, y, psi = start_pose[0], start_pose[1], start_pose[2]
    _write_lead(table, begin, x, y, psi)
    row = begin + 1
    s = 0.0
    for k in range(lengths.shape[0]):
        row, s, x, y, psi = _write_segment(table, row, s, x, y, psi, kappas[k], lengths[k])
    _write_row(table, row, s, x, y, psi, 0.0, TAIL_LENGTH_M)
    return row + 1 - begin


def table_rows(lengths: np.ndarray, kappas: np.ndarray) -> int:
    """Rows :func:`build_table` writes for these segments."""
    sweeps = np.abs(kappas) * lengths / MAX_PIECE_SWEEP_RAD - 1e-9
    pieces = np.where(kappas == 0.0, 1, np.maximum(1, np.ceil(sweeps))).astype(np.int64)
    return int(pieces.sum()) + 2


# --- random roads, generated in compiled code so a vector env can autoreset thousands of cars ----
(G_LENGTH, G_WIDTH, G_R_MIN, G_R_MAX, G_A_MIN, G_A_MAX, G_L_MIN, G_L_MAX, G_LEAD_IN) = range(9)
N_GENERATOR_PARAMS = 9
MIN_BEND_AND_STRAIGHT_M = 5.0  # shortest bend + straight: bounds a random road's rows (table memory)


@nb.njit(cache=True)
def generate_random_rows(table: np.ndarray, begin: int, seed: int, g: np.ndarray) -> int:
    """Write a random road's rows from ``begin``; return the number of rows (see RandomRoadConfig).

    Alternating arcs and straights after a straight lead-in; radius log-uniform, turn angle uniform,
    turn direction a fair coin flipped when it would take the heading beyond +-90 degrees of the
    start heading (so x increases along the road and it never crosses itself); the last segment is
    cut so the road is exactly ``length_m`` long.
    """
    state = np.uint64(seed)
    length = g[G_LENGTH]
    x, y, psi, s = 0.0, 0.0, 0.0, 0.0
    _write_lead(table, begin, x, y, psi)
    row = begin + 1
    lead = min(g[G_LEAD_IN], length)
    if lead > 0.0:
        row, s, x, y, psi = _write_segment(table, row, s, x, y, psi, 0.0, lead)
    log_ratio = math.log(g[G_R_MAX] / g[G_R_MIN])
    while s < length:
        state, u_radius = _uniform(state)
        state, u_angle = _uniform(state)
        state, u_side = _uniform(state)
        radius = g[G_R_MIN] * math.exp(log_ratio * u_radius)
        angle = g[G_A_MIN] + (g[G_A_MAX] - g[G_A_MIN]) * u_angle
        side = 1.0 if u_side < 0.5 else -1.0
        if abs(psi + side * angle) > 0.5 * math.pi:
            side = -side
        row, s, x, y, psi = _write_segment(
            table, row, s, x, y, psi, side / radius, min(radius * angle, length - s)
        )
        if s >= length:
            break
        state, u_straight = _uniform(state)
        straight = g[G_L_MIN] + (g[G_L_MAX] - g[G_L_MIN]) * u_straight
        row, s, x, y, psi = _write_segment(table, row, s, x, y, psi, 0.0, min(straight, length - s))
    _write_row(table, row, s, x, y, psi, 0.0, TAIL_LENGTH_M)
    return row + 1 - begin


@dataclass(frozen=True)
class RandomRoadConfig:
    """Parameters of :func:`random_road` (defaults: our choice for a 2 km country road).

    Radii 50-400 m (at mu = 1 a 50 m bend takes about 18 m/s at 0.7 g), bends of 15-90 degrees,
    straights of 20-250 m after a 50 m lead-in, 8 m wide (|lateral offset| <= 4 m stays on the road).
    """

    length_m: float = 2000.0
    width_m: float = 8.0
    radius_range_m: tuple[float, float] = (50.0, 400.0)
    turn_angle_range_rad: tuple[float, float] = (math.pi / 12.0, math.pi / 2.0)
    straight_range_m: tuple[float, float] = (20.0, 250.0)
    lead_in_m: float = 50.0
    _array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        def check_range(name: str, value: Sequence[float], low: float, high: float) -> tuple[float, float]:
            pair = tuple(float(v) for v in value)
            if len(pair) != 2 or not (low <= pair[0] <= pair[1] <= high) or not all(map(math.isfinite, pair)):
                raise ValueError(
                    f"random road {name} must be (min, max) with {low} <= min <= max <= {high}, got {value!r}"
                )
            return pair  # type: ignore[return-value]

        if not (math.isfinite(self.length_m) and self.length_m >= PREVIEW_HORIZON_M):
            raise ValueError(f"random road length_m must be >= {PREVIEW_HORIZON_M} m, got {self.length_m!r}")
        if not (math.isfinite(self.width_m) and self.width_m > 0.0):
            raise ValueError(f"random road width_m must be positive, got {self.width_m!r}")
        radii = check_range("radius_range_m", self.radius_range_m, 0.0, 1e6)
        if radii[0] <= 0.5 * self.width_m:
            raise ValueError(f"random road radii must exceed half the width, got {self.radius_range_m!r}")
        angles = check_range("turn_angle_range_rad", self.turn_angle_range_rad, 1e-6, 0.5 * math.pi)
        straights = check_range("straight_range_m", self.straight_range_m, 0.0, 1e6)
        if not (math.isfinite(self.lead_in_m) and self.lead_in_m >= 0.0):
            raise ValueError(f"random road lead_in_m must be >= 0, got {self.lead_in_m!r}")
        if radii[0] * angles[0] + straights[0] < MIN_BEND_AND_STRAIGHT_M:
            raise ValueError(
                "random road bends and straights too short: min radius x min turn angle + min straight must "
                f"be >= {MIN_BEND_AND_STRAIGHT_M} m, got {radii[0] * angles[0] + straights[0]:.3g} m"
            )
        object.__setattr__(self, "radius_range_m", radii)
        object.__setattr__(self, "turn_angle_range_rad", angles)
        object.__setattr__(self, "straight_range_m", straights)
        g = np.array(
            [self.length_m, self.width_m, *radii, *angles, *straights, self.lead_in_m], dtype=np.float64
        )
        g.flags.writeable = False
        object.__setattr__(self, "_array", g)

    def as_array(self) -> np.ndarray:
        """The packed vector :func:`generate_random_rows` reads (indices ``G_*``)."""
        return self._array

    @property
    def max_table_rows(self) -> int:
        """Upper bound on the rows of any road these parameters generate."""
        shortest_pair = self.radius_range_m[0] * self.turn_angle_range_rad[0] + self.straight_range_m[0]
        pairs = math.ceil(max(self.length_m - self.lead_in_m, 0.0) / shortest_pair) + 1
        return 2 * pairs + 4

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable keyword arguments of :func:`random_road`."""
        d = asdict(self)
        d.pop("_array")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def road(self, seed: int) -> Road:
        """The road these parameters generate from ``seed`` (a non-negative 63-bit integer)."""
        seed = int(seed)
        if not 0 <= seed < 2**63:
            raise ValueError(f"random road seed must be in [0, 2**63), got {seed}")
        table = np.empty((self.max_table_rows, N_TABLE_COLUMNS))
        n_rows = generate_random_rows(table, 0, seed, self._array)
        pieces = table[1 : n_rows - 1]
        return Road(
            pieces[:, T_LENGTH].copy(),
            pieces[:, T_KAPPA].copy(),
            self.width_m,
            source={"generator": "random_road", "seed": seed, **self.to_dict()},
        )


def random_road(seed: int, **config: Any) -> Road:
    """A seeded random road; keyword arguments are those of :class:`RandomRoadConfig`."""
    return RandomRoadConfig(**config).road(seed)


# --- the Road ------------------------------------------------------------------------------------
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
        segments = np.asarray(spec["segments"], dtype=np.float64)
        if segments.ndim != 2 or segments.shape[1] != 2:
            raise ValueError(
                f"road spec segments must be [[length_m, curvature_per_m], ...], got shape {segments.shape}"
            )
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
        _evaluate(self._table, self._rows_of(s.ravel()), s.ravel(), out)
        return out[:, :2].reshape(*s.shape, 2)

    def heading_at(self, arc_length_m: np.ndarray | float) -> np.ndarray:
        """Heading (rad, counter-clockwise from +x, not wrapped) of the median at arc lengths."""
        s = np.asarray(arc_length_m, dtype=np.float64)
        out = np.empty((s.size, 3))
        _evaluate(self._table, self._rows_of(s.ravel()), s.ravel(), out)
        return out[:, 2].reshape(s.shape)

    def curvature_at(self, arc_length_m: np.ndarray | float) -> np.ndarray:
        """Curvature (1/m, + left) of the median at arc lengths."""
        s = np.asarray(arc_length_m, dtype=np.float64)
        return self._table[self._rows_of(s.ravel()), T_KAPPA].reshape(s.shape)

    def median_xy(self, spacing_m: float = 1.0) -> np.ndarray:
        """(M, 2) world points of the median from start to end, ``spacing_m`` apart (end included)."""
        if not (math.isfinite(spacing_m) and spacing_m > 0.0):
            raise ValueError(f"median_xy spacing_m must be > 0, got {spacing_m!r}")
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
            start_rows = _nearest_rows(self._table, p)
        else:
            hint = np.broadcast_to(np.asarray(arc_length_hint_m, dtype=np.float64), (p.shape[0],))
            start_rows = self._rows_of(hint)
        out = np.empty((p.shape[0], 3))
        _project_many(self._table, start_rows, p, out)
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


# --- kernels shared by Road's methods and the env ---------------------------------------------------
@nb.njit(cache=True)
def _evaluate(table: np.ndarray, rows: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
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
def _nearest_rows(table: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """For each pose, the real piece (not lead/tail) nearest to it - a full scan, for cold starts."""
    n_rows = table.shape[0]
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
def _project_many(table: np.ndarray, rows: np.ndarray, poses: np.ndarray, out: np.ndarray) -> None:
    for i in range(poses.shape[0]):
        _, s, offset, heading = locate(table, 0, table.shape[0], rows[i], poses[i, 0], poses[i, 1])
        out[i, 0] = s
        out[i, 1] = offset
        out[i, 2] = wrap_angle(poses[i, 2] - heading)


# --- other generators -------------------------------------------------------------------------------
def s_curve(
    radius_m: float,
    turn_angle_rad: float = 0.5 * math.pi,
    lead_in_m: float = 100.0,
    lead_out_m: float = 100.0,
    width_m: float = 8.0,
) -> Road:
    """Fig. 9's s-curve: a straight lead-in, a left arc and a right arc of radius R, a straight lead-out."""
    for name, value, low in (("radius_m", radius_m, 0.5 * width_m), ("turn_angle_rad", turn_angle_rad, 0.0)):
        if not (math.isfinite(value) and value > low):
            raise ValueError(f"s_curve {name} must be finite and > {low:g}, got {value!r}")
    if not (0.0 <= lead_in_m < math.inf and 0.0 <= lead_out_m < math.inf):
        raise ValueError(
            f"s_curve lead_in_m and lead_out_m must be finite and >= 0, got {lead_in_m}, {lead_out_m}"
        )
    segments = [
        (lead_in_m, 0.0),
        (radius_m * turn_angle_rad, 1.0 / radius_m),
        (radius_m * turn_angle_rad, -1.0 / radius_m),
        (lead_out_m, 0.0),
    ]
    segments = [seg for seg in segments if seg[0] > 0.0]
    source = {
        "generator": "s_curve",
        "radius_m": radius_m,
        "turn_angle_rad": turn_angle_rad,
        "lead_in_m": lead_in_m,
        "lead_out_m": lead_out_m,
        "width_m": width_m,
    }
    return Road([s[0] for s in segments], [s[1] for s in segments], width_m, source=source)


def _highway_edges(source: Any, start_edge: tuple[str, str] | None) -> tuple[list[list[Any]], str]:
    """Ordered lists of parallel highway-env lanes, one list per edge, and a label for the source."""
    from highway_env.road.lane import AbstractLane
    from highway_env.road.road import RoadNetwork

    label = type(source).__name__
    if isinstance(source, str):
        import gymnasium as gym
        import highway_env  # noqa: F401  (registers the highway-env ids)

        env = gym.make(source)
        try:
            env.reset(seed=0)
            network = env.unwrapped.road.network
        finally:
            env.close()
        label, source = source, network
    elif hasattr(source, "unwrapped") and hasattr(source.unwrapped, "road"):
        if source.unwrapped.road is None:
            raise ValueError("from_highway_env: reset the highway-env env first (it has no road yet)")
        source = source.unwrapped.road.network
    if isinstance(source, AbstractLane):
        return [[source]], label
    if isinstance(source, RoadNetwork):
        graph = source.graph
        if not graph:
            raise ValueError("from_highway_env: the road network has no lanes")
        node = start_edge[0] if start_edge else next(iter(graph))
        target = start_edge[1] if start_edge else next(iter(graph[node]))
        if target not in graph.get(node, {}):
            raise ValueError(f"from_highway_env: no edge {node!r} -> {target!r} in the network")
        edges, seen = [], set()
        while (node, target) not in seen:
            seen.add((node, target))
            edges.append(list(graph[node][target]))
            successors = graph.get(target, {})
            if not successors:
                break
            node, target = target, next(iter(successors))
        return edges, label
    if isinstance(source, Sequence) and source and all(isinstance(lane, AbstractLane) for lane in source):
        return [[lane] for lane in source], label
    raise ValueError(
        "from_highway_env: source must be a highway-env env id, env, RoadNetwork, lane or list of lanes, "
        f"got {type(source).__name__}"
    )


def _edge_samples(lanes: Sequence[Any], spacing_m: float, last: bool) -> tuple[np.ndarray, ...]:
    """Median samples of one edge: mean of the lanes' centre lines at equal fractions of their length."""
    from highway_env.road.lane import CircularLane, StraightLane

    n = max(2, math.ceil(np.mean([lane.length for lane in lanes]) / spacing_m))
    fractions = np.linspace(0.0, 1.0, n + 1)[: None if last else -1]
    points = np.zeros((fractions.size, 2))
    tangents = np.zeros((fractions.size, 2))
    for lane in lanes:
        for k, f in enumerate(fractions):
            points[k] += lane.position(f * lane.length, 0.0)
            heading = lane.heading_at(f * lane.length)
            tangents[k] += (math.cos(heading), math.sin(heading))
    points /= len(lanes)
    headings = np.arctan2(tangents[:, 1], tangents[:, 0])
    if all(type(lane) is StraightLane for lane in lanes):
        curvature = np.zeros(fractions.size)
    elif all(type(lane) is CircularLane for lane in lanes) and len({lane.direction for lane in lanes}) == 1:
        curvature = np.full(fractions.size, lanes[0].direction / np.mean([lane.radius for lane in lanes]))
    else:
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
        curvature = np.gradient(np.unwrap(headings), arc)
    return points, headings, curvature


def from_highway_env(
    source: Any,
    lane: int | None = None,
    start_edge: tuple[str, str] | None = None,
    width_m: float | None = None,
    piece_length_m: float = 1.0,
    settle_length_m: float = 5.0,
) -> Road:
    """Convert highway-env lanes into a Road.

    ``source``: a highway-env env id (e.g. ``"racetrack-v1"``; the env is made and reset with seed 0),
    an env, its ``RoadNetwork`` (edges followed from ``start_edge``, default the first, through each
    node's first successor until an edge repeats - one lap of a closed track), a lane or a list of
    lanes in driving order. ``lane=None`` takes the median of the whole carriageway (the mean of the
    parallel lanes' centre lines) and the sum of their widths; ``lane=k`` the k-th lane's centre line
    and width. ``width_m`` overrides the width.

    highway-env's hand-drawn tracks do not join exactly (racetrack-v1's lanes meet with gaps of up to
    0.35 m and kinks of 1-2 degrees), so the road is *fitted*: pieces of ``piece_length_m`` whose
    curvature is the lanes' own (0 or +-1/radius for straight and circular lanes, finite differences
    otherwise) plus a critically damped correction towards the lanes' centre line with distance
    constant ``settle_length_m``; equal consecutive curvatures are merged. The result is tangent-
    continuous; a single straight or circular lane converts to one exact segment, and on racetrack-v1
    the road stays within 0.25 m of highway-env's lane centres (median 4 cm). highway-env's
    coordinates are kept as they are (its screen draws y downwards, so plots of ours show its tracks
    mirrored).
    """
    edges, label = _highway_edges(source, start_edge)
    if lane is not None and any(lane >= len(edge) or lane < -len(edge) for edge in edges):
        raise ValueError(
            f"from_highway_env: lane {lane} does not exist on every edge ({[len(e) for e in edges]} lanes)"
        )
    selected = [edge if lane is None else [edge[lane]] for edge in edges]
    samples = [_edge_samples(lanes, 0.5, k == len(selected) - 1) for k, lanes in enumerate(selected)]
    points = np.concatenate([s[0] for s in samples])
    headings = np.concatenate([s[1] for s in samples])
    curvatures = np.concatenate([s[2] for s in samples])
    width = float(width_m) if width_m is not None else float(sum(ln.width_at(0.0) for ln in selected[0]))
    lengths, kappas = _fit_arc_chain(points, headings, curvatures, piece_length_m, settle_length_m)
    start = (points[0, 0], points[0, 1], headings[0])
    source_spec = {
        "generator": "from_highway_env",
        "source": label,
        "lane": lane,
        "start_edge": list(start_edge) if start_edge else None,
    }
    return Road(lengths, kappas, width, start, source=source_spec)


def _fit_arc_chain(
    points: np.ndarray, headings: np.ndarray, curvatures: np.ndarray, piece_m: float, settle_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tangent-continuous arc chain following target samples (see :func:`from_highway_env`)."""
    chords = np.hypot(*np.diff(points, axis=0).T)
    to_end = np.concatenate([np.cumsum(chords[::-1])[::-1], [0.0]])  # target length left from sample i
    target_length = float(to_end[0])
    x, y, psi = float(points[0, 0]), float(points[0, 1]), float(headings[0])
    i = 0
    last = points.shape[0] - 1
    lengths: list[float] = []
    kappas: list[float] = []
    travelled = 0.0
    while True:
        # nearest target sample in a window ahead of the previous one
        window = slice(max(i - 2, 0), min(i + 12, last) + 1)
        i = window.start + int(np.argmin(np.hypot(points[window, 0] - x, points[window, 1] - y)))
        c, s = math.cos(headings[i]), math.sin(headings[i])
        dx, dy = x - points[i, 0], y - points[i, 1]
        along = dx * c + dy * s
        # offset and heading error relative to the target curve near sample i (second order in along)
        offset = dy * c - dx * s - 0.5 * curvatures[i] * along * along
        remaining = to_end[i] - along
        if remaining <= 1e-6 or travelled > 2.0 * target_length + 100.0:
            break
        err_heading = float(wrap_angle(psi - headings[i] - curvatures[i] * along))
        kappa = curvatures[i] - 2.0 * err_heading / settle_m - offset / settle_m**2
        if abs(kappa - curvatures[i]) < 1e-6:  # within 25 um and 2.5 urad: keep the lanes' own curvature
            kappa = float(curvatures[i])
        step = min(piece_m, remaining)
        if kappas and kappa == kappas[-1]:
            lengths[-1] += step
        else:
            lengths.append(step)
            kappas.append(kappa)
        if kappa == 0.0:
            x, y = x + step * math.cos(psi), y + step * math.sin(psi)
        else:
            x += (math.sin(psi + kappa * step) - math.sin(psi)) / kappa
            y -= (math.cos(psi + kappa * step) - math.cos(psi)) / kappa
            psi += kappa * step
        travelled += step
    return np.asarray(lengths), np.asarray(kappas)


@functools.lru_cache(maxsize=8)
def _highway_env_road(env_id: str) -> Road:
    """from_highway_env(env_id), converted once per process (Roads are immutable)."""
    return from_highway_env(env_id)


# --- the env's road argument / reset option --------------------------------------------------------
ROAD_GENERATORS = {"random_road": random_road, "s_curve": s_curve, "from_highway_env": from_highway_env}


def resolve_road(value: Any) -> Road | None:
    """Turn an env's ``road`` argument or reset option into a Road (None: a seeded random road).

    Accepted: ``None`` or ``"random"`` (seeded random roads), a :class:`Road`, a road spec
    (:attr:`Road.spec`), a generator call ``{"generator": "random_road" | "s_curve" |
    "from_highway_env", **keyword arguments}``, or a highway-env env id such as ``"racetrack-v1"``.
    """
    if value is None or (isinstance(value, str) and value == "random"):
        return None
    if isinstance(value, Road):
        return value
    if isinstance(value, Mapping):
        if "segments" in value:
            return Road.from_spec(value)
        kwargs = dict(value)
        name = kwargs.pop("generator", None)
        if name not in ROAD_GENERATORS:
            raise ValueError(
                f"unknown road kind {name!r}: a road generator dict needs 'generator' in "
                f"{sorted(ROAD_GENERATORS)}"
            )
        try:
            return ROAD_GENERATORS[name](**kwargs)
        except TypeError as err:
            raise ValueError(f"bad arguments for road generator {name!r}: {err}") from err
    if isinstance(value, str):
        import gymnasium as gym
        import highway_env  # noqa: F401  (registers the highway-env ids)

        entry = gym.registry[value].entry_point if value in gym.registry else None
        if not (isinstance(entry, str) and entry.startswith("highway_env")):
            raise ValueError(
                f"unknown road kind {value!r}: use 'random', a highway-env env id such as 'racetrack-v1', "
                "a Road, a road spec or a generator dict"
            )
        return _highway_env_road(value)
    raise ValueError(
        f"unknown road kind: expected a Road, a spec dict or a string, got {type(value).__name__}"
    )
