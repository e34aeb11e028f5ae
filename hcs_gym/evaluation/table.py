"""Column tables of evaluation results: per-episode rows, aggregate and consistency rows, CSV, Markdown.

A :class:`Table` is a few named, equally long, read-only numpy columns (bool, int, float or str) -
plain numpy and the csv module rather than pandas: the tables are small, and a dependency-free file
format keeps ``hcs_gym`` light. CSV files start with two comment lines, the format version and the
column types, so :meth:`Table.from_csv` restores the exact columns (floats are written with
``repr``, which round-trips); ``pandas.read_csv(path, comment="#")`` reads them too.

:class:`EvaluationTable` is what :func:`hcs_gym.evaluation.evaluate` returns: one row per episode
(``episode``, ``road`` - the index of the road in the list evaluated -, ``road_name``, ``seed``,
``start_speed_mps``, then the criteria of :mod:`hcs_gym.evaluation.criteria`). Its :meth:`summary`
has one row per numeric criterion: count, mean, std, min, max over the episodes, and ``cv_seeds``,
the long-term consistency (the article's first task-independent criterion) - per road, the
coefficient of variation std / |mean| of the criterion over the seeds driven on it (0 when all runs
agree), averaged over the roads with at least two seeds. Statistics ignore NaN entries (a criterion
undefined for an episode, such as tight-turn speed on a road without tight turns); std is the sample
standard deviation (ddof = 1).
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hcs_gym.evaluation.criteria import CRITERIA, CRITERION_NAMES

TABLE_FORMAT_VERSION = 1
_MAGIC = "# hcs-gym table"
_KINDS = {"b": "bool", "i": "int", "f": "float", "s": "str"}
_NONE = "—"  # shown for NaN in Markdown

KEY_COLUMNS = ("episode", "road", "road_name", "seed", "start_speed_mps")
"""The columns of an :class:`EvaluationTable` that say which episode a row is."""
AGGREGATE_ROWS = ("mean", "std", "cv_seeds")
"""Statistics :meth:`EvaluationTable.to_markdown` appends below the episodes."""


def _kind(array: np.ndarray) -> str:
    if array.dtype == np.bool_:
        return "b"
    if np.issubdtype(array.dtype, np.integer):
        return "i"
    if np.issubdtype(array.dtype, np.floating):
        return "f"
    return "s"


def _column(name: str, values: Any) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 1:
        raise ValueError(f"table column {name!r} must be 1-D, got shape {array.shape}")
    if array.dtype == object or array.dtype.kind == "U":
        array = np.array([str(v) for v in array], dtype=object)
    elif array.dtype.kind not in "biuf":
        raise ValueError(f"table column {name!r} has unsupported dtype {array.dtype}")
    elif array.dtype.kind == "u":
        array = array.astype(np.int64)
    array = array.copy()
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Table:
    """Named columns of equal length (bool, int, float or str; module docstring)."""

    columns: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        columns = {str(name): _column(str(name), values) for name, values in self.columns.items()}
        lengths = {len(v) for v in columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"table columns differ in length: { {k: len(v) for k, v in columns.items()} }")
        object.__setattr__(self, "columns", columns)

    @classmethod
    def from_rows(cls, rows: Sequence[Mapping[str, Any]], names: Sequence[str] | None = None) -> Table:
        """A table from dicts sharing the same keys (``names``: column order, default the first row's)."""
        if not rows and names is None:
            raise ValueError("a table from no rows needs its column names")
        names = list(rows[0]) if names is None else list(names)
        return cls({n: [row[n] for row in rows] for n in names})

    @classmethod
    def concat(cls, tables: Sequence[Table], **replace: Sequence[Any]) -> Table:
        """The rows of ``tables`` one after the other (same column names, in order), as this class;
        ``replace`` gives whole new columns, e.g. ``seed=`` the noise seed of each run's driver."""
        if not tables:
            raise ValueError("concat needs at least one table")
        names = tables[0].names
        if any(t.names != names for t in tables):
            raise ValueError(f"concat needs tables with the same columns, got {[t.names for t in tables]}")
        columns = {n: np.concatenate([t.columns[n] for t in tables]) for n in names}
        unknown = sorted(set(replace) - set(names))
        if unknown:
            raise ValueError(f"concat cannot replace unknown columns {unknown}")
        return cls({**columns, **replace})

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.columns)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise KeyError(f"no column {name!r}; columns: {list(self.columns)}")
        return self.columns[name]

    def rows(self) -> list[dict[str, Any]]:
        """The rows as dicts of Python scalars."""
        return [
            {n: v[i].item() if isinstance(v[i], np.generic) else v[i] for n, v in self.columns.items()}
            for i in range(len(self))
        ]

    def equals(self, other: Table) -> bool:
        """Same names, kinds and values (NaN equal to NaN)."""
        if self.names != other.names:
            return False
        for name in self.names:
            a, b = self.columns[name], other.columns[name]
            if _kind(a) != _kind(b) or len(a) != len(b):
                return False
            same = np.array_equal(a, b, equal_nan=True) if _kind(a) == "f" else np.array_equal(a, b)
            if not same:
                return False
        return True

    # -- files --------------------------------------------------------------------------------------
    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV (module docstring); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        kinds = [_kind(v) for v in self.columns.values()]
        with path.open("w", newline="", encoding="utf-8") as f:
            f.write(f"{_MAGIC} format_version={TABLE_FORMAT_VERSION}\n")
            f.write(f"# kinds={','.join(kinds)}\n")
            writer = csv.writer(f)
            writer.writerow(self.names)
            for i in range(len(self)):
                writer.writerow(
                    _cell_text(v[i], k) for v, k in zip(self.columns.values(), kinds, strict=True)
                )
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> Table:
        """Read a table written by :meth:`to_csv` (ValueError naming the file if it is not one)."""
        path = Path(path)
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as error:
            raise ValueError(f"{path}: cannot read the table: {error}") from None
        if len(lines) < 3 or not lines[0].startswith(_MAGIC) or not lines[1].startswith("# kinds="):
            raise ValueError(f"{path}: not an hcs-gym table (missing the '{_MAGIC}' header lines)")
        version = lines[0].rpartition("format_version=")[2]
        if version != str(TABLE_FORMAT_VERSION):
            raise ValueError(
                f"{path}: table format_version {version!r}, this hcs-gym reads {TABLE_FORMAT_VERSION}"
            )
        kinds = lines[1].removeprefix("# kinds=").split(",")
        records = list(csv.reader(lines[2:]))
        names = records[0]
        if len(kinds) != len(names) or any(k not in _KINDS for k in kinds):
            raise ValueError(f"{path}: column kinds {kinds} do not match the columns {names}")
        body = records[1:]
        if any(len(r) != len(names) for r in body):
            raise ValueError(f"{path}: a row does not have {len(names)} cells")
        try:
            columns = {n: _parse([r[j] for r in body], kinds[j]) for j, n in enumerate(names)}
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None
        return cls(columns)

    def to_markdown(self, columns: Sequence[str] | None = None, digits: int = 4) -> str:
        """A GitHub Markdown table of the chosen columns (all by default), floats to ``digits``
        significant digits, NaN as a dash."""
        names = list(self.names if columns is None else columns)
        for name in names:
            self[name]
        cells = [[_display(self.columns[n][i], digits) for n in names] for i in range(len(self))]
        return markdown_table(names, cells)


def _cell_text(value: Any, kind: str) -> str:
    if kind == "f":
        return repr(float(value))
    if kind == "b":
        return "True" if value else "False"
    return str(value)


def _parse(cells: list[str], kind: str) -> np.ndarray:
    if kind == "f":
        return np.array([float(c) for c in cells], dtype=np.float64)
    if kind == "i":
        return np.array([int(c) for c in cells], dtype=np.int64)
    if kind == "b":
        bad = [c for c in cells if c not in ("True", "False")]
        if bad:
            raise ValueError(f"bool cell {bad[0]!r} is neither True nor False")
        return np.array([c == "True" for c in cells], dtype=np.bool_)
    return np.array(cells, dtype=object)


def _display(value: Any, digits: int) -> str:
    if isinstance(value, float | np.floating):
        return _NONE if math.isnan(value) else f"{value:.{digits}g}"
    return str(value)


def markdown_table(names: Sequence[str], cells: Iterable[Sequence[str]]) -> str:
    """A GitHub Markdown table of display strings."""
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    lines += ["| " + " | ".join(row) + " |" for row in cells]
    return "\n".join(lines)


# --- the evaluation table -------------------------------------------------------------------------
_UNITS = {c.name: c.unit for c in CRITERIA}


class EvaluationTable(Table):
    """Per-episode skill criteria (module docstring) with aggregate and consistency statistics."""

    def __post_init__(self) -> None:
        super().__post_init__()
        missing = [n for n in (*KEY_COLUMNS, "completed", "end_reason") if n not in self.columns]
        if missing:
            raise ValueError(f"an evaluation table needs the columns {missing}")

    @property
    def criteria(self) -> tuple[str, ...]:
        """The numeric criteria columns (not the keys, not end_reason)."""
        return tuple(n for n in self.names if n not in KEY_COLUMNS and _kind(self.columns[n]) != "s")

    @property
    def completion_rate(self) -> float:
        """Share of episodes that reached the road's end."""
        return float(np.mean(self.columns["completed"])) if len(self) else math.nan

    def end_reasons(self) -> dict[str, int]:
        """How many episodes ended for each reason."""
        return dict(Counter(self.columns["end_reason"].tolist()))

    def statistic(self, name: str, statistic: str) -> float:
        """One statistic (``count``, ``mean``, ``std``, ``min``, ``max``, ``cv_seeds``) of a criterion."""
        values = self[name].astype(np.float64)
        if statistic == "cv_seeds":
            return self._cv_seeds(values)
        defined = values[~np.isnan(values)]
        if statistic == "count":
            return float(defined.size)
        if defined.size == 0 or (statistic == "std" and defined.size < 2):
            return math.nan
        functions = {"mean": np.mean, "min": np.min, "max": np.max, "std": lambda v: np.std(v, ddof=1)}
        if statistic not in functions:
            raise ValueError(f"unknown statistic {statistic!r}; use count, mean, std, min, max or cv_seeds")
        return float(functions[statistic](defined))

    def _cv_seeds(self, values: np.ndarray) -> float:
        roads = self.columns["road"]
        cvs = []
        for road in np.unique(roads):
            runs = values[(roads == road) & ~np.isnan(values)]
            if runs.size >= 2:
                spread, centre = np.std(runs, ddof=1), abs(np.mean(runs))
                cvs.append(0.0 if spread == 0.0 else spread / centre if centre > 0.0 else math.inf)
        return float(np.mean(cvs)) if cvs else math.nan

    def summary(self) -> Table:
        """One row per numeric criterion: unit, count, mean, std, min, max, cv_seeds (module docstring);
        ``completed``'s mean is the completion rate."""
        stats = ("count", "mean", "std", "min", "max", "cv_seeds")
        rows = [
            {"criterion": n, "unit": _UNITS.get(n, ""), **{s: self.statistic(n, s) for s in stats}}
            for n in self.criteria
        ]
        return Table.from_rows(rows, ["criterion", "unit", *stats])

    def _aggregate_cells(self, names: Sequence[str], digits: int) -> list[list[str]]:
        """The :data:`AGGREGATE_ROWS` laid out like the episode rows (keys blank, end_reason as
        counts in the mean row), as display strings."""
        counts = ", ".join(f"{reason} {n}" for reason, n in sorted(self.end_reasons().items()))
        criteria = set(self.criteria)
        cells = []
        for stat in AGGREGATE_ROWS:
            row = []
            for name in names:
                if name in criteria:
                    row.append(_display(self.statistic(name, stat), digits))
                elif name == "end_reason":
                    row.append(counts if stat == "mean" else "")
                else:
                    row.append(f"**{stat}**" if name == names[0] else "")
            cells.append(row)
        return cells

    def to_markdown(
        self, columns: Sequence[str] | None = None, digits: int = 4, aggregates: bool = True
    ) -> str:
        """The episode rows, then (``aggregates``) the mean / std / cv_seeds rows, as one Markdown table."""
        names = list(self.names if columns is None else columns)
        table = super().to_markdown(names, digits)
        if not aggregates or len(self) == 0:
            return table
        return table + "\n" + markdown_table(names, self._aggregate_cells(names, digits)).split("\n", 2)[2]

    @classmethod
    def from_csv(cls, path: str | Path) -> EvaluationTable:
        table = Table.from_csv(path)
        try:
            return cls(table.columns)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None

    @classmethod
    def from_results(
        cls, keys: Sequence[Mapping[str, Any]], criteria: Sequence[Mapping[str, Any]]
    ) -> EvaluationTable:
        """A table from each episode's key columns and its :func:`skill_criteria` dict."""
        if len(keys) != len(criteria):
            raise ValueError(f"{len(keys)} episode keys for {len(criteria)} criteria rows")
        rows = [{**k, **c} for k, c in zip(keys, criteria, strict=True)]
        return cls(Table.from_rows(rows, [*KEY_COLUMNS, *CRITERION_NAMES]).columns)
