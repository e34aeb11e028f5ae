"""The learning curve of an RL run: held-out completion and speed against wall time and samples.

:class:`EvalPoint` is one periodic evaluation; :func:`write_curve_csv` / :func:`read_curve_csv` keep a
run's curve as ``evaluations.csv``; :func:`plot_curves` draws one or more runs (completion rate and
average speed against training wall time and against samples) to a PNG with matplotlib's Agg backend.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

CURVE_FILE = "evaluations.csv"
CURVE_PLOT = "evaluations.png"
END_REASON_COLUMNS = ("off_road", "spin_out", "time_limit")


@dataclass(frozen=True)
class EvalPoint:
    """The policy after ``samples`` env steps (decisions), ``train_wall_s`` seconds of training
    (periodic evaluations and checkpoints excluded) and ``wall_s`` seconds in all, on the held-out roads."""

    samples: int
    train_wall_s: float
    wall_s: float
    completion_rate: float
    average_speed_mps: float  # progress along the median / time, mean over the roads
    off_road: int
    spin_out: int
    time_limit: int


def write_curve_csv(points: Sequence[EvalPoint], path: Path) -> None:
    names = [f.name for f in fields(EvalPoint)]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=names)
        writer.writeheader()
        for point in points:
            writer.writerow(asdict(point))


def read_curve_csv(path: Path) -> list[EvalPoint]:
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    types = {f.name: f.type for f in fields(EvalPoint)}
    return [
        EvalPoint(**{k: (int(v) if types[k] in ("int", int) else float(v)) for k, v in row.items()})
        for row in rows
    ]


def plot_curves(runs: Mapping[str, Sequence[EvalPoint]], path: Path, target: float | None = None) -> None:
    """Completion rate (top) and average speed (bottom) against training wall time (left) and samples
    (right), one line per run; ``target`` draws a horizontal line on the completion plots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharey="row")
    for name, points in runs.items():
        wall = [p.train_wall_s / 60.0 for p in points]
        samples = [p.samples / 1e6 for p in points]
        for col, x in enumerate((wall, samples)):
            axes[0, col].plot(x, [100.0 * p.completion_rate for p in points], marker="o", ms=3, label=name)
            axes[1, col].plot(x, [p.average_speed_mps for p in points], marker="o", ms=3, label=name)
    for col, label in enumerate(("training wall time (min)", "samples (million decisions)")):
        axes[1, col].set_xlabel(label)
        if target is not None:
            axes[0, col].axhline(100.0 * target, color="grey", ls="--", lw=1)
    axes[0, 0].set_ylabel("held-out roads completed (%)")
    axes[1, 0].set_ylabel("average speed (m/s)")
    axes[0, 0].set_ylim(-2, 102)
    axes[0, 0].legend(loc="lower right")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
