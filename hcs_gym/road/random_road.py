"""Seeded random roads: :class:`RandomRoadConfig` and :func:`random_road`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from hcs_gym.checks import check_seed
from hcs_gym.layout import PREVIEW_HORIZON_M
from hcs_gym.limits import MAX_ROAD_LENGTH_M, MAX_TABLE_ROWS, check_count, check_length_m
from hcs_gym.road.geometry import Road
from hcs_gym.road.random_rows import generate_random_rows
from hcs_gym.road.table import N_TABLE_COLUMNS, T_KAPPA, T_LENGTH

MIN_BEND_AND_STRAIGHT_M = 5.0
"""Shortest bend + straight, m: bounds a random road's rows (the table's memory)."""


@dataclass(frozen=True)
class RandomRoadConfig:
    """Parameters of :func:`random_road` (defaults: our choice for a 2 km country road).

    Radii 50-400 m (at mu = 1 a 50 m bend takes about 18 m/s at 0.7 g), bends of 15-90 degrees,
    straights of 20-250 m after a 50 m lead-in, 8 m wide (|lateral offset| <= 4 m stays on the road).
    Length, radii, straights and lead-in are at most 100 km (:data:`hcs_gym.limits.MAX_ROAD_LENGTH_M`),
    so with bends and straights of at least 5 m a road has at most 40,006 table rows.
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
        check_length_m(self.length_m, "random road length_m")
        if not (math.isfinite(self.width_m) and self.width_m > 0.0):
            raise ValueError(f"random road width_m must be positive, got {self.width_m!r}")
        radii = check_range("radius_range_m", self.radius_range_m, 0.0, MAX_ROAD_LENGTH_M)
        if radii[0] <= 0.5 * self.width_m:
            raise ValueError(f"random road radii must exceed half the width, got {self.radius_range_m!r}")
        angles = check_range("turn_angle_range_rad", self.turn_angle_range_rad, 1e-6, 0.5 * math.pi)
        straights = check_range("straight_range_m", self.straight_range_m, 0.0, MAX_ROAD_LENGTH_M)
        if not (math.isfinite(self.lead_in_m) and self.lead_in_m >= 0.0):
            raise ValueError(f"random road lead_in_m must be >= 0, got {self.lead_in_m!r}")
        check_length_m(self.lead_in_m, "random road lead_in_m")
        if radii[0] * angles[0] + straights[0] < MIN_BEND_AND_STRAIGHT_M:
            raise ValueError(
                "random road bends and straights too short: min radius x min turn angle + min straight must "
                f"be >= {MIN_BEND_AND_STRAIGHT_M} m, got {radii[0] * angles[0] + straights[0]:.3g} m"
            )
        object.__setattr__(self, "radius_range_m", radii)
        object.__setattr__(self, "turn_angle_range_rad", angles)
        object.__setattr__(self, "straight_range_m", straights)
        check_count(self.max_table_rows, "random road table rows", MAX_TABLE_ROWS)  # holds by the bounds
        g = np.array(
            [self.length_m, self.width_m, *radii, *angles, *straights, self.lead_in_m], dtype=np.float64
        )
        g.flags.writeable = False
        object.__setattr__(self, "_array", g)

    def as_array(self) -> np.ndarray:
        """The packed vector :func:`~hcs_gym.road.random_rows.generate_random_rows` reads (``G_*``)."""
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
        """The road these parameters generate from ``seed`` (an integer in [0, 2**63))."""
        seed = check_seed(seed, "random road seed")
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
